//! Why a result of the default method may be untrustworthy, as typed values: the front ends
//! turn them into words ([`std::fmt::Display`]) and decide on the variants, never on the text.
use super::*;
use std::fmt;

/// A reason to doubt a result of the default method. Each carries the evidence as numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Warning {
    /// The anchors lie on one plane of the scene: a homography maps A's to B's within this
    /// fraction of their spread.
    CoplanarAnchors {
        /// The homography's residual, a fraction of the anchors' spread.
        residual: f64,
    },
    /// Fewer than [`FEW_FRAMES`] frames are timed.
    FewFrames {
        /// Frames timed.
        timed: usize,
    },
    /// The overlap is short against the shorter track.
    OverlapShort {
        /// The overlap, a fraction of the shorter track.
        fraction: f64,
    },
    /// A free warp's residuals are far above the tracks' own noise.
    GeometryInconsistent {
        /// The residual scale over the tracks' noise.
        ratio: f64,
    },
    /// A frame's points time it weakly.
    TimingWeak {
        /// The frames' median timing standard error, frames of B.
        se_frames: f64,
    },
    /// A warp kept only for straying from the affine line, which fits nearly as well.
    TimeModelUncertain {
        /// The warp's margin over the line (residual scales, line / warp − 1).
        margin: f64,
    },
    /// A free warp that fits as well as the affine line strays from it.
    NotAffine {
        /// The warp's RMS departure from the line, frames of B.
        strays_frames: f64,
    },
    /// Another offset fits nearly as well.
    Ambiguous {
        /// The runner-up's objective over the best, minus 1.
        margin: f64,
    },
    /// Few point pairs fit the geometry.
    GeometryPoor {
        /// The inlier ratio.
        inlier_ratio: f64,
    },
    /// Another common frame rate fits almost as well.
    RateUncertain {
        /// The fit's probability that another rate is right.
        doubt: f64,
    },
    /// The affine offset's standard error is large.
    OffsetUncertain {
        /// The standard error, frames.
        se_frames: f64,
    },
    /// A low confidence without a more specific cause.
    LowConfidence {
        /// The confidence.
        confidence: f64,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Warning::CoplanarAnchors { residual } => write!(
                f,
                "anchors on one plane: a homography maps A's to B's within {:.2} % of their spread, so they fix the epipolar geometry only through their noise; add anchors off that plane (at other depths), or leave them out when the tracks have 5 points or more",
                100.0 * residual
            ),
            Warning::FewFrames { timed } => write!(
                f,
                "few frames: {timed} frames are timed (at least {FEW_FRAMES} give a timing to rely on)"
            ),
            Warning::OverlapShort { fraction } => {
                write!(f, "overlap short: {:.0} % of the shorter track", 100.0 * fraction)
            }
            Warning::GeometryInconsistent { ratio } => write!(
                f,
                "geometry inconsistent: the residuals are {ratio:.1} times the tracks' own noise (systematic errors of the points, which a free warp fits)"
            ),
            Warning::TimingWeak { se_frames } => write!(
                f,
                "timing weak: a frame's points time it to {se_frames:.2} frames at this noise (they move little across their epipolar lines)"
            ),
            Warning::TimeModelUncertain { margin } => write!(
                f,
                "time model uncertain: the affine line fits within {:.0} % as well as the warp, which strays more than {AUTO_WARP_FRAMES:.0} frames from it",
                100.0 * margin
            ),
            Warning::NotAffine { strays_frames } => write!(
                f,
                "timing may not be affine: a free warp that fits as well strays {strays_frames:.1} frames (RMS) from the line"
            ),
            Warning::Ambiguous { margin } => write!(
                f,
                "timing ambiguous: another offset fits within {:.0} % as well (too little or too repetitive motion)",
                100.0 * margin
            ),
            Warning::GeometryPoor { inlier_ratio } => {
                write!(f, "geometry poor: only {:.0} % of the point pairs fit it", 100.0 * inlier_ratio)
            }
            Warning::RateUncertain { doubt } => write!(
                f,
                "frame rate uncertain: another common frame rate fits almost as well (a {:.0} % chance by the fit); the tracks' frame rates, when known, settle it",
                100.0 * doubt
            ),
            Warning::OffsetUncertain { se_frames } => write!(
                f,
                "offset uncertain: its standard error is {se_frames:.2} frame (the fits on the overlap's two halves differ, or the motion times it weakly)"
            ),
            Warning::LowConfidence { confidence } => write!(
                f,
                "low confidence {confidence:.2}: the residuals are large against the points' motion (noisy or inconsistent points)"
            ),
        }
    }
}
