//! Alignment with the epipolar geometry refined along the path — beyond the paper.
//!
//! With eight anchors the paper's rank cost is an algebraic epipolar residual with respect to the
//! F of eight noisy points, so its accuracy is that of F. Here F is re-estimated from everything
//! the alignment matches:
//!
//! ```text
//! repeat:  path  = DTW( min(d_S(a_i, b_j; F)², τ²) , penalty λ per non-diagonal step )
//!          pairs = anchors ∪ { (a_i^p, b^p(t_i)) : every point p, t_i the path's time of i }
//!          F     = robust IRLS fit on pairs (Sampson-weighted, Cauchy, then hard 3c cut)
//!          c     = max(c_min, 1.4826 · median d_S over the path's pairs)   (noise scale, px)
//! until the path stops changing; keep the iteration with the lowest objective
//! ```
//!
//! `τ = 3c` truncates the cost so that one bad point cannot veto a match, and `λ = κ c²` is a
//! temporal prior: small against the cost of a real mismatch (so a real pause of B still wins),
//! large enough to stop the path from zig-zagging along noise. B's points at the path's times
//! are Catmull–Rom interpolated, so F is not biased by the half-frame rounding of an integer
//! path. [`subframe_mapping`] then times each frame of A to a fraction of a frame of B.
//!
//! A path often carries little evidence: where a point moves along its epipolar line, or stands
//! still, any timing fits, and DTW's first-order prior lets the path drift. So once F is found
//! (searched with one point, alternated with several) the warp is taken from [`smooth_warp`] (a
//! prior on changes of tempo) inside a band around the DTW path, F is refitted once to the
//! anchors and the warp's pairs, and the warp found again ([`warp_refine`]). Clean tracks
//! (below [`WARP_MIN_NOISE_PX`]) and excerpts keep the DTW path.
use crate::cost::{LocalCost, SegmentEpipolar};
use crate::dtw::{dtw_with, Alignment, DtwOptions, Ends, StepWeights, Window};
use crate::geometry::{epipolar_line, fit_fundamental_robust, sampson, sampson_with, CameraModel, Pair};
use crate::par::Par;
use crate::seq::Sequence;
use crate::warp::{smooth_warp, warp_states, WarpPrior};
use crate::CoreError;
use nalgebra::{Matrix3, Vector3};

/// DTW with the caller's parallelism (the result does not depend on it).
fn dtw(cost: &impl LocalCost, opts: &DtwOptions, par: Par) -> Result<Alignment, CoreError> {
    dtw_with(cost, opts, par)
}

/// Scale (px) of the first iteration: generous, since the initial F may be poor.
pub(crate) const INITIAL_SCALE_PX: f64 = 4.0;
/// Floor of the noise scale: below a fifth of a pixel the residuals are rounding and
/// interpolation, not noise, and a tighter scale only makes the fit brittle.
pub(crate) const MIN_SCALE_PX: f64 = 0.05;
/// Floor of the noise estimate used to weigh per-frame times against the smoothness prior: with
/// exact data the residuals are interpolation error, a few hundredths of a pixel.
pub(crate) const MIN_NOISE_PX: f64 = 0.05;
/// Truncation of the local cost, in noise scales.
pub const TAU_SCALES: f64 = 3.0;
/// Default temporal prior `κ` in `λ = κ c²` (measured on generated cases; see the README).
pub const DEFAULT_PENALTY: f64 = 0.5;
/// Alternations at most; the path usually stops changing after 3–5.
pub const MAX_ITERATIONS: usize = 12;

/// The search assumes anchors at least this noisy (px) whatever the tracks' noise: anchors are
/// clicked by hand, and precise tracks (a good tracker, 0.3 px) with 1 px anchors made the
/// anchors' eight-point F, unsearched, misalign 90 % of a crawl's frames (measured with
/// `viewsync track --evaluate`). Eight anchors fix F exactly, so their noise cannot be measured.
pub(crate) const ANCHOR_NOISE_FLOOR_PX: f64 = 0.5;

/// Glitch threshold of [`reject_glitches`]: this many noise σ, plus [`GLITCH_MARGIN_PX`].
pub(crate) const GLITCH_SCALES: f64 = 6.0;
/// Allowance (px) for the running median's lag at sharp turns of the motion.
pub(crate) const GLITCH_MARGIN_PX: f64 = 3.0;

mod affine;
pub use affine::*;
mod auto;
pub use auto::*;
mod align;
pub use repair::*;
mod repair;
pub use align::*;
mod clean;
pub use clean::*;
mod search;
pub use search::*;
mod refine;
pub use refine::*;
mod long;
pub use long::*;
mod warp_refine;
pub use warp_refine::*;
mod subframe;
pub use subframe::*;
mod resolution;
pub use resolution::*;
#[cfg(test)]
mod tests;
