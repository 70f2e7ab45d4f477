//! Typed errors of the numeric core.
use thiserror::Error;

/// Everything that can go wrong in the core on user data.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CoreError {
    /// Fewer anchor correspondences than the method needs.
    #[error("need at least {needed} anchor correspondences, got {got}")]
    TooFewAnchors {
        /// How many the method needs.
        needed: usize,
        /// How many were given.
        got: usize,
    },
    /// Anchors that cannot determine epipolar geometry.
    #[error("degenerate anchors: {0}")]
    DegenerateAnchors(String),
    /// A sequence with no frames.
    #[error("sequence {0} has no frames")]
    EmptySequence(&'static str),
    /// Two sequences with different point sets where they must match.
    #[error("sequences have {a} and {b} points per frame; they must be paired point by point")]
    PointCountMismatch {
        /// Points per frame in A.
        a: usize,
        /// Points per frame in B.
        b: usize,
    },
    /// A sequence too short for the requested pyramid.
    #[error(
        "sequence {which} has {len} frames, too short for a {levels}-level pyramid (the top level needs at least {min} frames, i.e. {needed} frames here)"
    )]
    TooShortForPyramid {
        /// Which sequence ("A" or "B").
        which: &'static str,
        /// Its length.
        len: usize,
        /// Requested levels.
        levels: usize,
        /// Minimum length of the top level.
        min: usize,
        /// Length needed at the finest level.
        needed: usize,
    },
    /// A DTW window that admits no monotone path.
    #[error("invalid DTW window: {0}")]
    InvalidWindow(String),
    /// Invalid numeric option.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// Too few points per frame to estimate the geometry without anchors.
    #[error("without anchors the epipolar method needs at least {needed} points per frame shared by both tracks (they share {shared})")]
    TooFewPoints {
        /// Points per frame needed.
        needed: usize,
        /// Points per frame the sequences share.
        shared: usize,
    },
    /// No timing makes the two sequences overlap by the minimum asked for.
    #[error(
        "the tracks do not overlap: no timing gives an overlap of at least {min_frames} frames with enough points"
    )]
    NoOverlap {
        /// The minimum overlap, frames.
        min_frames: usize,
    },
    /// The caller asked the work to stop.
    #[error("cancelled")]
    Cancelled,
    /// A track's coordinates have no measurable scale (every point at one place, or values too
    /// large or too far from the origin to compute with).
    #[error("track {track}: {source}")]
    Units {
        /// Which track ("A" or "B").
        track: &'static str,
        /// Why.
        source: crate::units::UnitsError,
    },
    /// A problem too large for the chosen method.
    #[error("problem too large: {0}")]
    TooLarge(String),
}
