//! Application errors.
use thiserror::Error;
use viewsync_core::CoreError;
use viewsync_io::IoError;

/// What can go wrong in an application.
#[derive(Debug, Error)]
pub enum AppError {
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The numeric core refused the data.
    #[error("{0}")]
    Core(#[from] CoreError),
    /// Inputs that do not fit together (named in the message).
    #[error("{0}")]
    Input(String),
    /// Plotting failed.
    #[error("plot {file}: {message}")]
    Plot {
        /// The output file.
        file: String,
        /// What failed.
        message: String,
    },
}
