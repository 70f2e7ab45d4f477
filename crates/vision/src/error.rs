//! Why tracking or rendering failed.
use thiserror::Error;
use viewsync_io::IoError;

/// What went wrong in the vision crate.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VisionError {
    /// Reading or writing a file (video, frames, paths).
    #[error(transparent)]
    Io(#[from] IoError),
    /// A setting out of range or missing (named by its field: `radius`, `point`, `start`,
    /// `strip`, `keyframes`, `videos`, `output`, …).
    #[error("{option}: {message}")]
    Options {
        /// The setting.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A target that cannot be tracked (outside the frame, nothing to see).
    #[error("{0}")]
    Target(String),
    /// One named target failed.
    #[error("point '{name}': {source}")]
    Point {
        /// The target's name.
        name: String,
        /// Why.
        source: Box<VisionError>,
    },
    /// Something about one video.
    #[error("{file}: {source}")]
    Video {
        /// The video.
        file: String,
        /// Why.
        source: Box<VisionError>,
    },
    /// Inputs that do not fit together (paths covering no common frames, …).
    #[error("{0}")]
    Input(String),
    /// The pipeline refused (e.g. stabilising on a point that is not tracked).
    #[error(transparent)]
    Pipeline(#[from] viewsync_pipeline::Error),
    /// The pose runtime is not installed (or cannot be started).
    #[error("{0}")]
    PoseRuntimeMissing(String),
    /// The pose runtime failed.
    #[error("{0}")]
    PoseRuntime(String),
    /// The caller cancelled the work.
    #[error("cancelled")]
    Cancelled,
    /// A value broke a type's invariant.
    #[error(transparent)]
    Types(#[from] viewsync_types::TypesError),
}

impl VisionError {
    /// A settings error.
    pub fn options(option: &'static str, message: impl Into<String>) -> Self {
        VisionError::Options {
            option,
            message: message.into(),
        }
    }
}
