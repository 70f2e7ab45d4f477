//! Why a case could not be generated.
use thiserror::Error;
use viewsync_types::TypesError;

/// What went wrong generating a case.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SynthError {
    /// A setting out of range (named by its field: `noise`, `focal_scale`, `excerpt`, …).
    #[error("{option}: {message}")]
    Options {
        /// The setting.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The source motion cannot make a case (too short, no such point).
    #[error("{0}")]
    Source(String),
    /// A generated value broke a type's invariant (e.g. settings so extreme that coordinates
    /// overflow).
    #[error("the generated case is not valid: {0}")]
    Types(#[from] TypesError),
    /// A bug: a state the generator should never reach.
    #[error("internal: {0}")]
    Internal(String),
}

impl SynthError {
    /// A settings error.
    pub fn options(option: &'static str, message: impl Into<String>) -> Self {
        SynthError::Options {
            option,
            message: message.into(),
        }
    }
}
