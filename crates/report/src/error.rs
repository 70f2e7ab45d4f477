//! Why a picture or report could not be made.
use thiserror::Error;
use viewsync_io::IoError;

/// What went wrong drawing or writing.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReportError {
    /// Writing the file.
    #[error(transparent)]
    Io(#[from] IoError),
    /// Drawing failed.
    #[error("plot {file}: {message}")]
    Plot {
        /// The output file.
        file: String,
        /// What failed.
        message: String,
    },
    /// Data a page could not hold (named in the message).
    #[error("{0}")]
    Invalid(String),
    /// A plot that would be too large to draw.
    #[error("{file}: {message}")]
    TooLarge {
        /// The output file.
        file: String,
        /// Why.
        message: String,
    },
}
