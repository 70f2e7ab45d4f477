//! Typed errors of the pipelines.
//!
//! Every variant says what is wrong in the words of the library (methods, anchors, points,
//! options by their field names); a front end (the command line, the Python package) turns the
//! variants that name an option into its own vocabulary. None of these messages names a
//! command-line flag.
use thiserror::Error;
use viewsync_core::CoreError;
use viewsync_types::TypesError;

/// What a pipeline refused or could not do.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// The numeric core refused the data (too few anchors, degenerate anchors, too short for a
    /// pyramid, too few points without anchors, …).
    #[error("{0}")]
    Core(#[from] CoreError),
    /// A value broke a type's invariant.
    #[error("{0}")]
    Types(#[from] TypesError),
    /// The two tracks have no point name in common.
    #[error("the tracks share no point name: A has {a}, B has {b}")]
    NoSharedPoints {
        /// A's points, listed.
        a: String,
        /// B's points, listed.
        b: String,
    },
    /// The method needs anchors (or more points per frame) and has none.
    #[error("{}", needs_anchors(.method, .min_points, *.shared))]
    NeedsAnchors {
        /// The method's name.
        method: &'static str,
        /// Without anchors, the points per frame that would do (`None`: anchors are required).
        min_points: Option<usize>,
        /// Points per frame the tracks share.
        shared: usize,
    },
    /// A point named in the options is not usable in a track.
    #[error("{option} '{point}': track {track} {problem}")]
    Point {
        /// The option that names it (`stabilize`, …).
        option: &'static str,
        /// The point.
        point: String,
        /// Which track ("A", "B", or a name).
        track: String,
        /// What is wrong.
        problem: String,
    },
    /// Options that do not go together, or a value out of range.
    #[error("{option}: {message}")]
    Options {
        /// The option at fault (by its field name: `accumulate`, `band`, `reference`, …).
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A track's coordinates have no measurable scale (every point at one place, or values too
    /// large or too far from the origin to compute with).
    #[error("track {track}: {source}")]
    Units {
        /// Which track ("A" or "B").
        track: &'static str,
        /// Why.
        source: viewsync_core::units::UnitsError,
    },
    /// Not enough inputs (tracks, library entries).
    #[error("{0}")]
    TooFew(String),
    /// The method produced no result the caller can use (e.g. coach without a geometry).
    #[error("{0}")]
    Unsupported(String),
    /// One pair of a multi-track job failed.
    #[error("{a} vs {b}: {source}")]
    Pair {
        /// First track's name.
        a: String,
        /// Second track's name.
        b: String,
        /// Why.
        source: Box<Error>,
    },
    /// The caller cancelled the work.
    #[error("cancelled")]
    Cancelled,
}

fn needs_anchors(method: &str, min_points: &Option<usize>, shared: usize) -> String {
    match min_points {
        None => format!("method {method} estimates F from the anchors: it needs anchors"),
        Some(p) => format!(
            "method {method} needs anchors, or at least {p} points per frame shared by both tracks (they share {shared})"
        ),
    }
}

impl Error {
    /// An options error.
    pub fn options(option: &'static str, message: impl Into<String>) -> Self {
        Error::Options {
            option,
            message: message.into(),
        }
    }

    /// True when the work was cancelled (here or in the core).
    pub fn is_cancelled(&self) -> bool {
        match self {
            Error::Cancelled | Error::Core(CoreError::Cancelled) => true,
            Error::Pair { source, .. } => source.is_cancelled(),
            _ => false,
        }
    }
}
