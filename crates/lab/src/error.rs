//! Errors of the laboratory.
use thiserror::Error;

/// What went wrong scoring, evaluating or benchmarking.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LabError {
    /// The pipeline refused.
    #[error(transparent)]
    Pipeline(#[from] viewsync_pipeline::Error),
    /// A case could not be generated.
    #[error(transparent)]
    Synth(#[from] viewsync_synth::SynthError),
    /// Tracking or rendering failed.
    #[error(transparent)]
    Vision(#[from] viewsync_vision::VisionError),
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] viewsync_io::IoError),
    /// The numeric core refused.
    #[error(transparent)]
    Core(#[from] viewsync_core::CoreError),
    /// A value broke a type's invariant.
    #[error(transparent)]
    Types(#[from] viewsync_types::TypesError),
    /// Inputs that do not fit together (a path and its truth, …).
    #[error("{0}")]
    Input(String),
    /// A setting out of range or unknown (named by its field: `seeds`, `motions`, `methods`, …).
    #[error("{option}: {message}")]
    Options {
        /// The setting.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
}

impl LabError {
    /// A settings error.
    pub fn options(option: &'static str, message: impl Into<String>) -> Self {
        LabError::Options {
            option,
            message: message.into(),
        }
    }
}
