//! How precisely the points' motion can time each frame: what a warp's per-frame accuracy is
//! limited by.
#[allow(unused_imports)]
use super::*;

/// Half-step (frames of B) of the central difference that gives B's velocity.
const VELOCITY_HALF_STEP: f64 = 0.5;

/// Per frame `i` of A, the Fisher information (per frame of B, squared) with which the points
/// time it at `times[i]` under `f`: `Σ_p (∂d_p/∂t)² / σ²`, where `d_p` is the signed Sampson
/// distance of `a_i^p ↔ b^p(t)` and `σ` = `scale` the residuals' noise scale.
///
/// With `l = Fᵀã` the epipolar line of `a_i^p` in B, `∂d_p/∂t = (l₁ ḃ₁ + l₂ ḃ₂) / √g`, `g` the
/// Sampson gradient and `ḃ` B's velocity (a central difference of the Catmull–Rom track). A
/// point that moves across its epipolar line times the frame; one moving along it, or standing
/// still, says nothing, however sharp the geometry. `1 / √I` is then the standard error of the
/// frame's time from that frame alone. `0` where `times[i]` is undefined or no point is seen.
pub fn timing_information(a: &Sequence, b: &Sequence, f: &Matrix3<f64>, times: &[f64], scale: f64) -> Vec<f64> {
    let m = b.len();
    let var = scale.max(MIN_NOISE_PX).powi(2);
    let top = m.saturating_sub(1) as f64;
    times
        .iter()
        .enumerate()
        .take(a.len())
        .map(|(i, &t)| {
            if !t.is_finite() || m < 2 {
                return 0.0;
            }
            let (lo, hi) = ((t - VELOCITY_HALF_STEP).max(0.0), (t + VELOCITY_HALF_STEP).min(top));
            let mut info = 0.0;
            for p in 0..a.n_points() {
                let pa = a.frame(i)[p];
                let (pb, b0, b1) = (b.interpolate(p, t), b.interpolate(p, lo), b.interpolate(p, hi));
                if !pa.iter().chain(&pb).chain(&b0).chain(&b1).all(|v| v.is_finite()) {
                    continue;
                }
                let l = epipolar_line(f, pa);
                let v = [(b1[0] - b0[0]) / (hi - lo), (b1[1] - b0[1]) / (hi - lo)];
                let g = crate::geometry::sampson_gradient2(f, pa, pb);
                if g > 0.0 {
                    let rate = (l[0] * v[0] + l[1] * v[1]) / g.sqrt();
                    info += rate * rate / var;
                }
            }
            info
        })
        .collect()
}
