//! Sub-frame timing: per-frame estimates, a Whittaker smoother, isotonic regression.
#[allow(unused_imports)]
use super::*;

/// Sub-frame step of the search for the best B time around a guess.
pub(super) const SUBFRAME_STEP: f64 = 0.05;
/// Half-width (frames of B) of that search.
pub(super) const SUBFRAME_RADIUS: f64 = 1.5;

/// Per frame `i` of A, the time `t̂_i` of B within ±1.5 frames of `times[i]` minimising
/// `E_i(t) = Σ_p w_p min(d_S(a_i^p, b^p(t))², τ²)` (B Catmull–Rom interpolated), refined by a
/// parabola through the best sample and its neighbours, and the curvature `E_i''(t̂_i)`: how
/// sharply frame `i` pins its time (0 for a point that does not move).
///
/// `times[k]` is the guess for frame `first + k` of A.
///
/// The plain definition: [`subframe_estimates`] gives the same values bit for bit, faster
/// (the property test `subframe_estimates_equal_the_reference` compares them).
pub fn subframe_estimates_reference(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    times: &[f64],
    tau: f64,
    first: usize,
) -> Vec<(f64, f64)> {
    let m = b.len();
    let top = (m.max(1) - 1) as f64;
    let t2 = tau * tau;
    let energy = |i: usize, t: f64| -> f64 {
        let mut s = 0.0;
        let mut w = 0.0;
        for p in 0..a.n_points() {
            let pa = a.frame(i)[p];
            let pb = b.interpolate(p, t);
            if pa[0].is_finite() && pa[1].is_finite() && pb[0].is_finite() && pb[1].is_finite() {
                let d = sampson(f, pa, pb);
                let wp = a.frame_weights(i)[p];
                s += wp * (d * d).min(t2);
                w += wp;
            }
        }
        if w > 0.0 {
            s / w
        } else {
            f64::INFINITY
        }
    };
    times
        .iter()
        .enumerate()
        .map(|(k, &t0)| {
            let i = first + k;
            let lo = (t0 - SUBFRAME_RADIUS).max(0.0);
            let hi = (t0 + SUBFRAME_RADIUS).min(top);
            let steps = (((hi - lo) / SUBFRAME_STEP).ceil() as usize).max(2);
            let h = (hi - lo) / steps as f64;
            let samples: Vec<f64> = (0..=steps).map(|k| energy(i, lo + h * k as f64)).collect();
            let k = (0..samples.len())
                .min_by(|&x, &y| samples[x].total_cmp(&samples[y]))
                .unwrap_or(0);
            if !samples[k].is_finite() || h <= 0.0 {
                return (t0, 0.0);
            }
            let tk = lo + h * k as f64;
            // Curvature over a one-frame baseline: E at ±½ frame around the minimum.
            let (e0, e1, e2) = (
                energy(i, (tk - 0.5).max(0.0)),
                samples[k],
                energy(i, (tk + 0.5).min(top)),
            );
            // A neighbour without a usable pair (B's point missing there) says nothing about
            // the curvature or the vertex: the estimate then stands alone with no weight.
            let curv = if e0.is_finite() && e2.is_finite() {
                ((e0 - 2.0 * e1 + e2) / 0.25).max(0.0)
            } else {
                0.0
            };
            if k > 0 && k + 1 < samples.len() && samples[k - 1].is_finite() && samples[k + 1].is_finite() {
                let (s0, s1, s2) = (samples[k - 1], samples[k], samples[k + 1]);
                let den = s0 - 2.0 * s1 + s2;
                if den > 0.0 {
                    return ((tk + 0.5 * h * (s0 - s2) / den).clamp(lo, hi), curv);
                }
            }
            (tk, curv)
        })
        .collect()
}

/// [`subframe_estimates_reference`], bit for bit, with what does not change between the
/// samples computed once: B's Catmull–Rom coefficients per frame interval, and per point of
/// frame `i` of A its homogeneous vector and `Fᵀã` (the energy's inner loop is otherwise
/// two thirds of an 18-joint alignment: interpolating and re-multiplying them).
pub fn subframe_estimates(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    times: &[f64],
    tau: f64,
    first: usize,
) -> Vec<(f64, f64)> {
    let m = b.len();
    let top = (m.max(1) - 1) as f64;
    let t2 = tau * tau;
    let spline = b.catmull_rom();
    let np = a.n_points();
    let ft = f.transpose();
    let mut pre: Vec<Option<(Vector3<f64>, Vector3<f64>)>> = vec![None; np];
    let set_frame = |i: usize, pre: &mut Vec<Option<(Vector3<f64>, Vector3<f64>)>>| {
        for (p, slot) in pre.iter_mut().enumerate() {
            let pa = a.frame(i)[p];
            *slot = (pa[0].is_finite() && pa[1].is_finite()).then(|| {
                let ah = Vector3::new(pa[0], pa[1], 1.0);
                (ah, ft * ah)
            });
        }
    };
    let energy = |i: usize, t: f64, pre: &[Option<(Vector3<f64>, Vector3<f64>)>]| -> f64 {
        let at = spline.locate(t);
        let mut s = 0.0;
        let mut w = 0.0;
        for (p, slot) in pre.iter().enumerate() {
            let Some((ah, fta)) = slot else { continue };
            let pb = spline.eval_at(p, at);
            if pb[0].is_finite() && pb[1].is_finite() {
                let d = sampson_with(f, ah, fta, pb);
                let wp = a.frame_weights(i)[p];
                s += wp * (d * d).min(t2);
                w += wp;
            }
        }
        if w > 0.0 {
            s / w
        } else {
            f64::INFINITY
        }
    };
    let mut samples = Vec::new();
    times
        .iter()
        .enumerate()
        .map(|(k, &t0)| {
            let i = first + k;
            set_frame(i, &mut pre);
            let lo = (t0 - SUBFRAME_RADIUS).max(0.0);
            let hi = (t0 + SUBFRAME_RADIUS).min(top);
            let steps = (((hi - lo) / SUBFRAME_STEP).ceil() as usize).max(2);
            let h = (hi - lo) / steps as f64;
            samples.clear();
            samples.extend((0..=steps).map(|k| energy(i, lo + h * k as f64, &pre)));
            let k = (0..samples.len())
                .min_by(|&x, &y| samples[x].total_cmp(&samples[y]))
                .unwrap_or(0);
            if !samples[k].is_finite() || h <= 0.0 {
                return (t0, 0.0);
            }
            let tk = lo + h * k as f64;
            let (e0, e1, e2) = (
                energy(i, (tk - 0.5).max(0.0), &pre),
                samples[k],
                energy(i, (tk + 0.5).min(top), &pre),
            );
            let curv = if e0.is_finite() && e2.is_finite() {
                ((e0 - 2.0 * e1 + e2) / 0.25).max(0.0)
            } else {
                0.0
            };
            if k > 0 && k + 1 < samples.len() && samples[k - 1].is_finite() && samples[k + 1].is_finite() {
                let (s0, s1, s2) = (samples[k - 1], samples[k], samples[k + 1]);
                let den = s0 - 2.0 * s1 + s2;
                if den > 0.0 {
                    return ((tk + 0.5 * h * (s0 - s2) / den).clamp(lo, hi), curv);
                }
            }
            (tk, curv)
        })
        .collect()
}

/// Weight of the smoothness term of [`smooth_mapping`] (per frame², against inverse variances
/// of the per-frame times): enough to carry a slow stretch (a foot in stance) on its neighbours,
/// small enough to keep the corners of a real pause within a frame or two.
pub(crate) const SMOOTHING: f64 = 10.0;

/// The sub-frame mapping: per-frame estimates ([`subframe_estimates`]) fused by a Whittaker
/// smoother, `min Σ w_i (t_i − t̂_i)² + λ Σ (t_{i+1} − 2t_i + t_{i−1})²` with `w_i` the
/// inverse variances `E_i'' / 2σ²` of the estimates and `λ` the smoothing — a penalty on changes
/// of speed, not on speed, so any constant tempo is free — then made non-decreasing and clamped
/// to B's span. Noise-free estimates (σ → 0) are kept as they are.
pub fn smooth_mapping(est: &[(f64, f64)], m: usize, smoothing: f64, sigma_px: f64) -> Vec<f64> {
    let n = est.len();
    let top = (m.max(1) - 1) as f64;
    if n < 3 {
        return isotonic(&est.iter().map(|e| e.0).collect::<Vec<_>>());
    }
    // Inverse variances: E_i'' ≈ 2·Σ v⊥² while var(t̂_i) ≈ 2σ² / E_i''.
    let s2 = (sigma_px * sigma_px).max(1e-12);
    let w: Vec<f64> = est.iter().map(|e| e.1 / (2.0 * s2) + 1e-6).collect();
    let lambda = smoothing;
    // Banded system A t = W t̂, A = W + λ DᵀD (pentadiagonal, symmetric positive definite).
    let mut d0 = w.clone();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    for k in 0..n - 2 {
        // Row k of D: [1, -2, 1] at columns k, k+1, k+2.
        let c = [1.0, -2.0, 1.0];
        for x in 0..3 {
            for y in x..3 {
                let v = lambda * c[x] * c[y];
                match y - x {
                    0 => d0[k + x] += v,
                    1 => d1[k + x] += v,
                    _ => d2[k + x] += v,
                }
            }
        }
    }
    let rhs: Vec<f64> = (0..n).map(|i| w[i] * est[i].0).collect();
    let t = solve_pentadiagonal(&d0, &d1, &d2, &rhs);
    isotonic(&t).into_iter().map(|v| v.clamp(0.0, top)).collect()
}

/// Solves a symmetric positive definite pentadiagonal system by banded LDLᵀ
/// (`d0` diagonal, `d1`/`d2` the first and second super-diagonals).
pub(super) fn solve_pentadiagonal(d0: &[f64], d1: &[f64], d2: &[f64], b: &[f64]) -> Vec<f64> {
    let n = d0.len();
    let mut dd = vec![0.0; n];
    let mut l1 = vec![0.0; n];
    let mut l2 = vec![0.0; n];
    for i in 0..n {
        let mut v = d0[i];
        if i >= 1 {
            v -= l1[i - 1] * l1[i - 1] * dd[i - 1];
        }
        if i >= 2 {
            v -= l2[i - 2] * l2[i - 2] * dd[i - 2];
        }
        dd[i] = v;
        if i + 1 < n {
            let mut u = d1[i];
            if i >= 1 {
                u -= l1[i - 1] * l2[i - 1] * dd[i - 1];
            }
            l1[i] = u / v;
        }
        if i + 2 < n {
            l2[i] = d2[i] / v;
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        if i >= 1 {
            y[i] -= l1[i - 1] * y[i - 1];
        }
        if i >= 2 {
            y[i] -= l2[i - 2] * y[i - 2];
        }
    }
    for i in 0..n {
        y[i] /= dd[i];
    }
    for i in (0..n).rev() {
        if i + 1 < n {
            y[i] -= l1[i] * y[i + 1];
        }
        if i + 2 < n {
            y[i] -= l2[i] * y[i + 2];
        }
    }
    y
}

/// The sub-frame mapping from a path: estimates around the path's times, smoothed.
/// Frames of A outside the path (`NaN` in `times`) stay `NaN`.
pub fn subframe_mapping(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    times: &[f64],
    tau: f64,
    sigma_px: f64,
) -> Vec<f64> {
    let covered: Vec<usize> = (0..times.len()).filter(|&i| times[i].is_finite()).collect();
    let mut out = vec![f64::NAN; times.len()];
    let (Some(&lo), Some(&hi)) = (covered.first(), covered.last()) else {
        return out;
    };
    // The covered frames are contiguous (a path visits every row between its ends).
    let est = subframe_estimates(a, b, f, &times[lo..=hi], tau, lo);
    let t = smooth_mapping(&est, b.len(), SMOOTHING, sigma_px);
    out[lo..=hi].copy_from_slice(&t);
    out
}

/// Least-squares non-decreasing fit (pool-adjacent-violators).
pub fn isotonic(y: &[f64]) -> Vec<f64> {
    let mut blocks: Vec<(f64, usize)> = Vec::with_capacity(y.len());
    for &v in y {
        blocks.push((v, 1));
        while blocks.len() > 1 {
            let (v2, n2) = blocks[blocks.len() - 1];
            let (v1, n1) = blocks[blocks.len() - 2];
            if v1 <= v2 {
                break;
            }
            blocks.pop();
            let last = blocks.len() - 1;
            blocks[last] = ((v1 * n1 as f64 + v2 * n2 as f64) / (n1 + n2) as f64, n1 + n2);
        }
    }
    blocks
        .into_iter()
        .flat_map(|(v, n)| std::iter::repeat_n(v, n))
        .collect()
}
