//! Cameras that film one event: B's time is an affine function of A's, `t_b = offset + rate·i`,
//! estimated jointly with the epipolar geometry from every point of every overlapping frame,
//! with open ends on both sequences (one may start first and the other end last).
//!
//! ```text
//! J(o, r) = min_F  (1/N) Σ_{i, p : 0 ≤ o + r·i ≤ m−1}  min(d_S(a_i^p, b^p(o + r·i); F)², τ²)
//! ```
//!
//! `b^p(t)` is Catmull–Rom interpolated, so `o` and `r` are continuous. The search is coarse to
//! fine: every integer offset at a set of candidate rates (the nominal one, 1, and the ratios of
//! common frame rates), F fitted robustly at each; then Nelder–Mead on `(o, r)` from the best,
//! the rate free within [`FREE_RATE_REACH`] of the candidate and kept only when it fits clearly
//! better (a BIC), with F refitted at every step. Two unknowns against thousands of residuals: the offset comes
//! out to a small fraction of a frame. Its standard error comes from the curvature of `J`.
//!
//! Two truncations `τ`, in robust noise scales: 3 where the frame rate is chosen (a wrong rate
//! must not win by fitting a few frames' gross errors), 10 where the offset is fitted. At a
//! timing a frame off, the fastest points' residuals are many noise scales: truncated at 3 they
//! stop counting, and the offset rests on the slow points, whose shift of time F absorbs as a
//! shift of camera B (real footage: cut offsets 35 → 42 of 48 within 1 frame, docs/eval.md).
#[allow(unused_imports)]
use super::*;

/// An affine time map from A's frame indices to B's (fractional) frame indices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineTime {
    /// B's time at A's frame 0.
    pub offset: f64,
    /// B frames per A frame.
    pub rate: f64,
}

impl AffineTime {
    /// B's time of A's frame `i`.
    pub fn at(&self, i: f64) -> f64 {
        self.offset + self.rate * i
    }

    /// A's frames `(first, last)` whose time lies inside B's `0..=m−1`, if any.
    pub fn overlap(&self, n: usize, m: usize) -> Option<(usize, usize)> {
        let top = (m.max(1) - 1) as f64 + 1e-9;
        let inside = |i: usize| {
            let t = self.at(i as f64);
            (-1e-9..=top).contains(&t)
        };
        let first = (0..n).find(|&i| inside(i))?;
        let last = (0..n).rev().find(|&i| inside(i))?;
        Some((first, last))
    }
}

/// Frame rates whose ratios are candidate rates of the coarse search.
pub const COMMON_FPS: [f64; 9] = [23.976, 24.0, 25.0, 29.97, 30.0, 48.0, 50.0, 59.94, 60.0];
/// Candidate rates are kept within this factor of 1 (beyond, one clip is not the same event).
pub const MAX_RATE: f64 = 2.5;
/// The default minimum overlap, as a fraction of the shorter sequence: a corner match of a few
/// frames must not win.
pub const DEFAULT_MIN_OVERLAP: f64 = 1.0 / 3.0;
/// The coarse search keeps at most this many point pairs per candidate (frames are strided).
const COARSE_MAX_PAIRS: usize = 1500;
/// Truncation of the objective that chooses the frame rate, in robust noise scales.
const AFFINE_TAU_SCALES: f64 = 3.0;
/// Truncation of the objective that fits the offset, in robust noise scales: wide enough that
/// the residuals a timing error of a frame or two gives the fastest points still count.
const WIDE_TAU_SCALES: f64 = 10.0;
/// The fine search looks this many frames either side of the coarse offset.
const FINE_OFFSET_REACH: f64 = 3.0;
/// Steps (frames) of the offset's curvature, each tried while the last gave none.
const CURVATURE_STEPS: [f64; 3] = [0.25, 0.5, 1.0];
/// The coarse search's scale: this fraction of the points' spread in the image, at least.
const COARSE_SCALE_OF_SPREAD: f64 = 0.01;
/// Nelder–Mead evaluations of the fine search.
const FINE_EVALUATIONS: usize = 80;
/// Frames (of A) per independent observation when turning the objective's curvature into a
/// standard error: pose errors are correlated over neighbouring frames and across the points
/// of one frame.
const CORRELATED_FRAMES: f64 = 3.0;

/// Settings of the affine fit.
#[derive(Debug, Clone, PartialEq)]
pub struct AffineParams {
    /// The overlap must cover at least this fraction of the shorter sequence.
    pub min_overlap: f64,
    /// The camera model.
    pub model: CameraModel,
    /// Candidate rates for the coarse search (empty: the nominal rate from the lengths, 1, and
    /// the ratios of [`COMMON_FPS`]).
    pub rates: Vec<f64>,
    /// Threads.
    pub par: Par,
}

impl Default for AffineParams {
    fn default() -> Self {
        Self {
            min_overlap: DEFAULT_MIN_OVERLAP,
            model: CameraModel::Perspective,
            rates: Vec::new(),
            par: Par::Seq,
        }
    }
}

/// The affine fit.
#[derive(Debug, Clone, PartialEq)]
pub struct AffineFit {
    /// The time map.
    pub time: AffineTime,
    /// The fundamental matrix (pixels, `ãᵀ F b̃ = 0`).
    pub f: Matrix3<f64>,
    /// A's first and last frame index inside the overlap.
    pub overlap: (usize, usize),
    /// Robust residual scale, px (1.4826 · median Sampson distance).
    pub scale_px: f64,
    /// Fraction of the pairs within 3 scales of their epipolar lines.
    pub inlier_ratio: f64,
    /// Point pairs used.
    pub pairs: usize,
    /// The objective at the optimum (mean truncated squared Sampson distance, px²).
    pub objective: f64,
    /// Standard error of the offset, frames of B: from the objective's curvature, or half the
    /// difference of the offsets the two halves of the overlap give, whichever is larger.
    pub offset_se: f64,
    /// Standard error of the rate, from the objective's curvature about the overlap's middle;
    /// at most [`MAX_DRIFT`] · rate when the rate is held at a candidate.
    pub rate_se: f64,
    /// The best objective among offsets at least 3 frames from the optimum, over the optimum's
    /// (≥ 1; near 1 means another timing explains the data about as well: ambiguous): the
    /// larger of the coarse search's ratio and that of its best far candidate refined on every
    /// frame.
    pub ambiguity_ratio: f64,
    /// The probability that another candidate frame rate is the right one, when the rate was
    /// chosen among candidates other than 1 (48 against 50 fps): `1 / (1 + e^Λ)`,
    /// `Λ = (N_eff/2)·ln(J₂/J₁)` the log-likelihood ratio of the runner-up's wide objective
    /// `J₂` against the chosen one's; counted only when the two rates' timings part by more
    /// than a frame over the overlap. 0 when the rates were given, or rate 1 was chosen (the
    /// same frame rate, the prior).
    pub rate_doubt: f64,
}

/// The candidate rates of the coarse search.
fn candidate_rates(n: usize, m: usize, given: &[f64]) -> Vec<f64> {
    if !given.is_empty() {
        return given.to_vec();
    }
    let mut r = vec![1.0];
    if n > 1 && m > 1 {
        r.push((m - 1) as f64 / (n - 1) as f64);
    }
    for a in COMMON_FPS {
        for b in COMMON_FPS {
            r.push(b / a);
        }
    }
    // Rates within 1 % of 1 (29.97 against 30) are 1 here: the free rate of the fine search
    // finds such drifts when the data ask for it.
    r.retain(|x| x.is_finite() && *x >= 1.0 / MAX_RATE && *x <= MAX_RATE && (*x == 1.0 || (x - 1.0).abs() > 0.01));
    r.sort_by(f64::total_cmp);
    r.dedup();
    // Rates closer than 0.2 % are one candidate.
    r.dedup_by(|x, y| (*x / *y - 1.0).abs() < 0.002 && *x != 1.0);
    r
}

/// Weight of B's point `p` at time `t` given B's missing samples: 0 within 1 frame of one
/// (interpolation undefined), rising linearly to 1 at 2 frames, so that a pair enters and
/// leaves the objective smoothly as the timing moves.
fn missing_fade(b: &Sequence, p: usize, t: f64) -> f64 {
    let k = t.floor() as i64;
    let mut w: f64 = 1.0;
    for s in (k - 2)..=(k + 2) {
        if s < 0 || s >= b.len() as i64 {
            continue;
        }
        if !b.frame(s as usize)[p][0].is_finite() {
            w = w.min(((t - s as f64).abs() - 1.0).clamp(0.0, 1.0));
        }
    }
    w
}

/// What every candidate timing of the search is scored on.
struct Problem<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    /// Each point's weight ([`cluster_weights`], A's and B's averaged).
    weights: &'a [f64],
    model: CameraModel,
    /// Frames of A a candidate's overlap must have.
    min_frames: f64,
}

/// One candidate timing's scores.
struct Scored {
    /// Mean squared distance truncated at [`AFFINE_TAU_SCALES`] noise scales: the choice of the
    /// frame rate.
    robust: f64,
    /// Mean squared distance truncated at [`WIDE_TAU_SCALES`] noise scales: the offset.
    wide: f64,
    /// The fitted geometry.
    f: Matrix3<f64>,
    /// Each pair's Sampson distance under `f`.
    d: Vec<f64>,
}

impl Problem<'_> {
    /// Point pairs of the time map (A's frames strided by `stride`), their weights and the frames
    /// of A they cover.
    fn pairs(&self, time: AffineTime, stride: usize) -> (Vec<Pair>, Vec<f64>, usize) {
        let (a, b) = (self.a, self.b);
        let (n, m) = (a.len(), b.len());
        let mut pairs = Vec::new();
        let mut w = Vec::new();
        let Some((first, last)) = time.overlap(n, m) else {
            return (pairs, w, 0);
        };
        let top = (m - 1) as f64;
        let mut empty = 0;
        for i in (first..=last).step_by(stride.max(1)) {
            let t = time.at(i as f64).clamp(0.0, top);
            // Frames fade in over B's first and last frame: the objective is continuous as a
            // frame enters or leaves the overlap, so no whole-frame offset is a false minimum.
            let edge = t.min(top - t).clamp(0.0, 1.0);
            let before = pairs.len();
            for p in 0..a.n_points() {
                let (pa, pb) = (a.frame(i)[p], b.interpolate(p, t));
                let fade = missing_fade(b, p, t);
                if pa.iter().chain(&pb).all(|v| v.is_finite()) && fade > 0.0 {
                    pairs.push((pa, pb));
                    // Not the estimator's confidences: they measured worse as weights on the real
                    // footage (docs/eval.md).
                    w.push(self.weights[p] * edge * fade);
                }
            }
            // A frame without a single pair does not overlap.
            empty += usize::from(pairs.len() == before);
        }
        // Frames with data, strided back to frames.
        let frames = ((last - first) / stride.max(1) + 1).saturating_sub(empty) * stride.max(1);
        (pairs, w, frames)
    }

    /// One candidate's objectives and fitted F (`None` when fewer than `min_frames` frames of A
    /// have a pair).
    fn evaluate(&self, time: AffineTime, stride: usize, scale: f64, init: Option<Matrix3<f64>>) -> Option<Scored> {
        let (model, min_frames) = (self.model, self.min_frames);
        let (pairs, prior, frames) = self.pairs(time, stride);
        let wsum: f64 = prior.iter().sum();
        if pairs.len() < 2 * model.min_points() || wsum <= 0.0 || (frames as f64) < min_frames {
            return None;
        }
        let (f, d) = fit_fundamental_robust(&pairs, &prior, init, scale, model);
        let mean = |scales: f64| {
            let tau2 = (scales * scale).powi(2);
            d.iter().zip(&prior).map(|(x, w)| w * (x * x).min(tau2)).sum::<f64>() / wsum
        };
        let (robust, wide) = (mean(AFFINE_TAU_SCALES), mean(WIDE_TAU_SCALES));
        (robust.is_finite() && wide.is_finite()).then_some(Scored { robust, wide, f, d })
    }

    /// The best offset at `time`'s rate within `reach` frames of its offset under objective
    /// `pick` ([`bracketed`]: a grid, then golden section; every frame used, F refitted from the
    /// previous step's): the offset, its objective (infinite when no candidate fits) and the
    /// last F.
    fn offset_at_rate(
        &self,
        time: AffineTime,
        reach: f64,
        scale: f64,
        f: Matrix3<f64>,
        pick: fn(&Scored) -> f64,
    ) -> (f64, f64, Matrix3<f64>) {
        let mut fc = f;
        let (o, j) = bracketed(
            |o| {
                let t = AffineTime {
                    offset: o,
                    rate: time.rate,
                };
                match self.evaluate(t, 1, scale, Some(fc)) {
                    Some(sc) => {
                        fc = sc.f;
                        pick(&sc)
                    }
                    None => f64::INFINITY,
                }
            },
            time.offset - reach,
            time.offset + reach,
            OFFSET_GRID_STEP,
            OFFSET_SEARCH_ITERATIONS,
        );
        (o, j, fc)
    }
}

/// Grid step (frames) of the offset searches before golden section: real footage's objective
/// has several minima within ±1.5 frames, and golden section alone settled in whichever basin
/// its first two probes favoured (docs/eval.md).
const OFFSET_GRID_STEP: f64 = 0.25;
/// Golden-section steps of [`Problem::offset_at_rate`]: its half-frame bracket to 3·10⁻⁵ frame
/// (the rate's choice and the half-overlap offsets need no more).
const OFFSET_SEARCH_ITERATIONS: usize = 20;
/// Golden-section steps of the final offset: its half-frame bracket to 3·10⁻⁷ frame, below any
/// digit reported.
const FINE_OFFSET_ITERATIONS: usize = 30;

/// The kernel radius of [`cluster_weights`], as a fraction of the sequence's spread: a face's
/// eyes, ears and nose lie within it, a skeleton's hips and root mostly not (docs/eval.md).
pub const CLUSTER_OF_SPREAD: f64 = 0.15;
/// Fewer samples than this leave two points' jitter uncorrelated in [`cluster_weights`].
const MIN_CORRELATION_SAMPLES: usize = 10;

/// Each point's frame-to-frame jitter: its coordinates' residuals from a 7-frame cubic
/// Savitzky–Golay fit, x and y of frame `i` at `2i` and `2i + 1` (`NaN` where undefined).
fn jitter(s: &Sequence) -> Vec<Vec<f64>> {
    let n = s.len();
    (0..s.n_points())
        .map(|p| {
            let (x, y) = s.point_track(p);
            let mut r = vec![f64::NAN; 2 * n];
            for (k, c) in [x, y].iter().enumerate() {
                for i in 3..n.saturating_sub(3) {
                    r[2 * i + k] = sg7_residual(c, i);
                }
            }
            r
        })
        .collect()
}

/// The correlation of two jitter series over the samples where both are defined (0 with fewer
/// than [`MIN_CORRELATION_SAMPLES`]).
fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let both: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if both.len() < MIN_CORRELATION_SAMPLES {
        return 0.0;
    }
    let k = both.len() as f64;
    let (mx, my) = (
        both.iter().map(|v| v.0).sum::<f64>() / k,
        both.iter().map(|v| v.1).sum::<f64>() / k,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in both {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    if sxx > 0.0 && syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    }
}

/// Per-point weights that let a tight cluster of points whose errors move together count about
/// as one point: `w_p = 1 / Σ_q max(0, ρ_pq) · mean_frames exp(−(|x_p − x_q| / r)²)`, with `ρ_pq`
/// the correlation of the two points' frame-to-frame jitter and `r` = [`CLUSTER_OF_SPREAD`] ·
/// spread. A pose estimator's face points (eyes, ears, nose of one small, often blurred head)
/// share their errors (jitter correlations 0.5–0.9 on the real footage); counted five times,
/// their bias outweighs the limbs' timing. Independent noise (generated cases) leaves the
/// weights near 1.
pub fn cluster_weights(s: &Sequence) -> Vec<f64> {
    let np = s.n_points();
    let r = CLUSTER_OF_SPREAD * rms_spread(s);
    if r.is_nan() || r <= 0.0 || np < 2 {
        return vec![1.0; np];
    }
    // Mean closeness of every two points over the frames where both are seen.
    let mut near = vec![0.0; np * np];
    let mut seen = vec![0.0; np * np];
    for f in 0..s.len() {
        let fr = s.frame(f);
        for p in 0..np {
            for q in 0..np {
                if fr[p][0].is_finite() && fr[q][0].is_finite() {
                    near[p * np + q] += (-((fr[p][0] - fr[q][0]).hypot(fr[p][1] - fr[q][1]) / r).powi(2)).exp();
                    seen[p * np + q] += 1.0;
                }
            }
        }
    }
    let jit = jitter(s);
    (0..np)
        .map(|p| {
            let shared: f64 = (0..np)
                .filter(|&q| q != p && seen[p * np + q] > 0.0)
                .map(|q| near[p * np + q] / seen[p * np + q] * correlation(&jit[p], &jit[q]).max(0.0))
                .sum();
            1.0 / (1.0 + shared)
        })
        .collect()
}

/// The spread of a sequence's points (RMS distance from their centroid), px. Not
/// [`ViewUnits`](crate::units::ViewUnits)' median distance: [`CLUSTER_OF_SPREAD`] and
/// `COARSE_SCALE_OF_SPREAD` were measured against this one.
fn rms_spread(s: &Sequence) -> f64 {
    let pts: Vec<[f64; 2]> = (0..s.len())
        .flat_map(|f| s.frame(f).to_vec())
        .filter(|p| p[0].is_finite())
        .collect();
    if pts.is_empty() {
        return 1.0;
    }
    let k = pts.len() as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / k,
        pts.iter().map(|p| p[1]).sum::<f64>() / k,
    ];
    (pts.iter()
        .map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
        .sum::<f64>()
        / k)
        .sqrt()
}

/// A clock's drift: clocks drift by parts per million and nominal rates (29.97 against 30) by
/// 0.1 %. The fine search's first step in the rate, and the standard error of a rate held at its
/// candidate (the free search would have moved it further).
pub const MAX_DRIFT: f64 = 0.005;

/// The free rate of the fine search is sought within this fraction of the coarse candidate's:
/// any rate between the common frame-rate ratios (a phone's average 29.83 fps, a clip slowed to
/// 0.87) is within reach of its nearest candidate (the widest gap, 25/24 to 30/25, is 15 %),
/// while the candidate stays the prior the evidence must overcome (a BIC, `RATE_BIC_FACTOR`).
pub const FREE_RATE_REACH: f64 = 0.10;

/// A free rate found in the outer tenth of [`FREE_RATE_REACH`] is the search pushing at its
/// bound, not an optimum: kept at the candidate (real 50 fps cuts of 50 frames went there,
/// fitting the pose noise, docs/eval.md "The rate, continuous").
const FREE_RATE_INSIDE: f64 = 0.9;

/// Another candidate frame rate must beat rate 1 by this many times the BIC's `ln N`.
const CANDIDATE_BIC_FACTOR: f64 = 1.0;

/// Rates other than 1 refined on every frame before the choice of the rate.
const RATE_FINALISTS: usize = 3;

/// A free rate must beat the candidate rate by this many times the BIC's `ln N` per parameter.
const RATE_BIC_FACTOR: f64 = 2.0;

/// Overlaps shorter than this many frames of A have no halves to compare.
const MIN_HALF_FRAMES: usize = 10;
/// Each half's offset is searched this many frames either side of the whole overlap's.
const HALF_SEARCH: f64 = 1.5;

/// Half the difference between the offsets fitted on the first and on the second half of the
/// overlap (A's frames), at the fitted rate, F refitted from the whole fit's: a one-sample
/// estimate of the offset's error from causes that change along the recording (0 when the
/// overlap is too short to halve or a half does not fit).
fn half_wander(problem: &Problem, (first, last): (usize, usize), time: AffineTime, f: Matrix3<f64>, scale: f64) -> f64 {
    if last + 1 < first + 2 * MIN_HALF_FRAMES {
        return 0.0;
    }
    let mid = (first + last) / 2;
    let offset_on = |lo: usize, hi: usize| -> Option<f64> {
        let a = problem.a.slice(lo, hi);
        let part = Problem {
            a: &a,
            min_frames: 0.8 * (hi + 1 - lo) as f64,
            ..*problem
        };
        // Offsets of the part: A's frame lo is the part's frame 0.
        let shift = time.rate * lo as f64;
        let start = AffineTime {
            offset: time.offset + shift,
            rate: time.rate,
        };
        let (o, j, _) = part.offset_at_rate(start, HALF_SEARCH, scale, f, |s| s.wide);
        j.is_finite().then_some(o - shift)
    };
    match (offset_on(first, mid), offset_on(mid + 1, last)) {
        (Some(x), Some(y)) => (x - y).abs() / 2.0,
        _ => 0.0,
    }
}

/// Minimum of `f` on `[lo, hi]` when it may have several: the best of a grid of step `step`,
/// then golden section within a step of it.
fn bracketed(mut f: impl FnMut(f64) -> f64, lo: f64, hi: f64, step: f64, iters: usize) -> (f64, f64) {
    let k = ((hi - lo) / step).round().max(1.0) as usize;
    let mut best = (lo, f64::INFINITY);
    for i in 0..=k {
        let x = lo + (hi - lo) * i as f64 / k as f64;
        let v = f(x);
        if v < best.1 {
            best = (x, v);
        }
    }
    let g = golden(&mut f, (best.0 - step).max(lo), (best.0 + step).min(hi), iters);
    if g.1 <= best.1 {
        g
    } else {
        best
    }
}

/// Golden-section minimum of `f` on `[lo, hi]`: the point and its value.
fn golden(mut f: impl FnMut(f64) -> f64, mut lo: f64, mut hi: f64, iters: usize) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iters {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 < f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// Nelder–Mead on two variables: the best point and its value.
fn nelder_mead(mut f: impl FnMut([f64; 2]) -> f64, start: [f64; 2], step: [f64; 2], evals: usize) -> ([f64; 2], f64) {
    let mut s = [start, [start[0] + step[0], start[1]], [start[0], start[1] + step[1]]];
    let mut v = [f(s[0]), f(s[1]), f(s[2])];
    let mut used = 3;
    while used < evals {
        let mut idx = [0, 1, 2];
        idx.sort_by(|&x, &y| v[x].total_cmp(&v[y]));
        let (b, g, w) = (idx[0], idx[1], idx[2]);
        let c = [(s[b][0] + s[g][0]) / 2.0, (s[b][1] + s[g][1]) / 2.0];
        let at = |k: f64| [c[0] + k * (s[w][0] - c[0]), c[1] + k * (s[w][1] - c[1])];
        let r = at(-1.0);
        let fr = f(r);
        used += 1;
        if fr < v[b] {
            let e = at(-2.0);
            let fe = f(e);
            used += 1;
            if fe < fr {
                s[w] = e;
                v[w] = fe;
            } else {
                s[w] = r;
                v[w] = fr;
            }
        } else if fr < v[g] {
            s[w] = r;
            v[w] = fr;
        } else {
            let k = at(0.5);
            let fk = f(k);
            used += 1;
            if fk < v[w] {
                s[w] = k;
                v[w] = fk;
            } else {
                for q in [g, w] {
                    s[q] = [(s[q][0] + s[b][0]) / 2.0, (s[q][1] + s[b][1]) / 2.0];
                    v[q] = f(s[q]);
                    used += 1;
                }
            }
        }
    }
    let k = (0..3).min_by(|&x, &y| v[x].total_cmp(&v[y])).unwrap_or(0);
    (s[k], v[k])
}

/// Fits the affine time map and the geometry. `a`, `b` in pixels, points paired by index.
///
/// The same as [`search_affine_time`] followed by [`AffineSearch::diagnose`].
pub fn fit_affine_time(a: &Sequence, b: &Sequence, params: &AffineParams) -> Result<AffineFit, CoreError> {
    Ok(search_affine_time(a, b, params)?.diagnose())
}

/// The affine fit's search, before the diagnostics: the timing, F and residuals, and what the
/// diagnostics need. A caller that may discard the fit (a first round before a repair, a warp
/// chosen instead) reads [`AffineSearch::fit`] and calls [`AffineSearch::diagnose`] only for
/// the fit it keeps: the diagnostics cost a few dozen refits of F.
#[derive(Debug, Clone)]
pub struct AffineSearch<'s> {
    a: &'s Sequence,
    b: &'s Sequence,
    weights: Vec<f64>,
    model: CameraModel,
    min_frames: f64,
    cands: Vec<AffineTime>,
    scored: Vec<Option<(f64, f64, Matrix3<f64>)>>,
    scale: f64,
    free_wins: bool,
    fit: AffineFit,
}

/// The fine objective: the wide objective at `x = (offset, rate)` at the noise scale `scale`,
/// F refitted from `f_init` (which it updates); infinite where the overlap is too short.
fn fine_objective(problem: &Problem, scale: f64, x: [f64; 2], f_init: &mut Matrix3<f64>) -> f64 {
    let t = AffineTime {
        offset: x[0],
        rate: x[1],
    };
    match t.overlap(problem.a.len(), problem.b.len()) {
        Some((f0, f1)) if ((f1 - f0 + 1) as f64) >= problem.min_frames => {
            match problem.evaluate(t, 1, scale, Some(*f_init)) {
                Some(s) => {
                    *f_init = s.f;
                    s.wide
                }
                None => f64::INFINITY,
            }
        }
        _ => f64::INFINITY,
    }
}

/// The affine fit's search: the coarse search over integer offsets and candidate rates, the
/// choice of the rate, and the fine search of `(offset, rate)`; see [`AffineSearch`].
pub fn search_affine_time<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    params: &AffineParams,
) -> Result<AffineSearch<'s>, CoreError> {
    let (n, m) = (a.len(), b.len());
    if n < 2 || m < 2 {
        return Err(CoreError::EmptySequence(if n < 2 { "A" } else { "B" }));
    }
    let model = params.model;
    let noise = (0.5 * (track_noise(a).powi(2) + track_noise(b).powi(2))).sqrt();
    let coarse_scale = (COARSE_SCALE_OF_SPREAD * rms_spread(a).min(rms_spread(b)))
        .max(2.0 * noise)
        .max(MIN_SCALE_PX);
    let stride = (n * a.n_points()).div_ceil(COARSE_MAX_PAIRS).max(1);
    let shorter = n.min(m) as f64;
    let min_frames = (params.min_overlap * shorter).ceil().max(2.0);
    let (wa, wb) = (cluster_weights(a), cluster_weights(b));
    let weights: Vec<f64> = wa.iter().zip(&wb).map(|(x, y)| (x + y) / 2.0).collect();
    let problem = Problem {
        a,
        b,
        weights: &weights,
        model,
        min_frames,
    };
    // Coarse: every integer offset at every candidate rate with enough overlap.
    let mut cands: Vec<AffineTime> = Vec::new();
    for r in candidate_rates(n, m, &params.rates) {
        let lo = -(r * (n - 1) as f64).floor() as i64;
        for o in lo..=(m as i64 - 1) {
            let t = AffineTime {
                offset: o as f64,
                rate: r,
            };
            if let Some((f0, f1)) = t.overlap(n, m) {
                let len_a = (f1 - f0 + 1) as f64;
                if len_a >= min_frames && len_a * r >= min_frames.min(shorter) - 1.0 {
                    cands.push(t);
                }
            }
        }
    }
    // Each candidate's robust objective, wide objective and F.
    let scored: Vec<Option<(f64, f64, Matrix3<f64>)>> = params.par.install(|| {
        use rayon::prelude::*;
        cands
            .par_iter()
            .map(|&t| {
                problem
                    .evaluate(t, stride, coarse_scale, None)
                    .map(|s| (s.robust, s.wide, s.f))
            })
            .collect()
    });
    let mut best: Option<(f64, AffineTime, Matrix3<f64>)> = None;
    for (t, s) in cands.iter().zip(&scored) {
        if let Some((j, _, f)) = s {
            if best.as_ref().is_none_or(|b| *j < b.0) {
                best = Some((*j, *t, *f));
            }
        }
    }
    let Some((_, mut t0, mut f0)) = best else {
        return Err(CoreError::NoOverlap {
            min_frames: min_frames as usize,
        });
    };
    // Rate 1 (the same frame rate) unless another rate fits clearly better: the best few rates
    // of the coarse search, each at its best sub-frame offset on every frame, and a BIC for
    // the choice (neighbouring candidates, 24/29.97 against 50/60, differ by a few frames over a
    // short clip: the strided coarse objective cannot tell them apart).
    let mut per_rate: Vec<(f64, AffineTime, Matrix3<f64>)> = Vec::new();
    for (t, s) in cands.iter().zip(&scored) {
        if let Some((j, _, f)) = s {
            match per_rate.iter_mut().find(|x| x.1.rate == t.rate) {
                Some(x) if *j < x.0 => *x = (*j, *t, *f),
                Some(_) => {}
                None => per_rate.push((*j, *t, *f)),
            }
        }
    }
    per_rate.sort_by(|x, y| x.0.total_cmp(&y.0));
    let same = per_rate.iter().find(|x| x.1.rate == 1.0).copied();
    let others: Vec<_> = per_rate
        .iter()
        .filter(|x| x.1.rate != 1.0)
        .take(RATE_FINALISTS)
        .copied()
        .collect();
    let mut rate_doubt = 0.0;
    if let (Some((_, t1, f1)), true) = (same, !others.is_empty() && t0.rate != 1.0 || others.len() > 1) {
        // (A candidate that `evaluate` accepts has at least `min_frames` frames of overlap.)
        // Each finalist at its best offset under the robust objective: (robust, wide there,
        // the timing, its F).
        let refine_offset = |t: AffineTime, f: Matrix3<f64>| -> (f64, f64, AffineTime, Matrix3<f64>) {
            let (o, j, fc) = problem.offset_at_rate(t, 1.0, coarse_scale, f, |s| s.robust);
            let t = AffineTime {
                offset: o,
                rate: t.rate,
            };
            let wide = problem
                .evaluate(t, 1, coarse_scale, Some(fc))
                .map_or(f64::INFINITY, |s| s.wide);
            (j, wide, t, fc)
        };
        let (j1, _, r1, g1) = refine_offset(t1, f1);
        // Among the other rates the wide objective chooses: the robust one saturates on close
        // rates (48 against 50 fps on real footage, docs/eval.md).
        let mut refined: Vec<_> = others.iter().map(|&(_, t, f)| refine_offset(t, f)).collect();
        refined.sort_by(|x, y| x.1.total_cmp(&y.1));
        let (jb, wb, rb, gb) = refined[0];
        let len = rb.overlap(n, m).map_or(n, |(a, b)| b - a + 1) as f64;
        let n_eff = (len / CORRELATED_FRAMES).max(2.0);
        if !(jb < j1 && n_eff * (j1 / jb).ln() > CANDIDATE_BIC_FACTOR * n_eff.ln()) {
            t0 = r1;
            f0 = g1;
        } else {
            t0 = rb;
            f0 = gb;
            // The runner-up among the other rates, when its timing parts from the chosen one's
            // by more than a frame at the overlap's ends.
            for &(j2, w2, r2, _) in &refined[1..] {
                let parts = (r2.rate - rb.rate).abs() * len > 1.0;
                if !parts {
                    continue;
                }
                for (x2, x1) in [(w2, wb), (j2, jb)] {
                    if x2.is_finite() && x1 > 0.0 {
                        let llr = 0.5 * n_eff * (x2 / x1).ln().max(0.0);
                        rate_doubt = f64::max(rate_doubt, 1.0 / (1.0 + llr.exp()));
                    }
                }
            }
        }
    }
    // The noise scale at the coarse optimum, then the fine search at that scale.
    let d0 = problem
        .evaluate(t0, 1, coarse_scale, Some(f0))
        .ok_or(CoreError::InvalidOption("degenerate timing".into()))?
        .d;
    let scale = (1.4826 * crate::stats::upper_median(&d0).unwrap_or(coarse_scale)).max(MIN_SCALE_PX);
    let mut f_cur = f0;
    let objective = |x: [f64; 2], f_init: &mut Matrix3<f64>| fine_objective(&problem, scale, x, f_init);
    let reach = FREE_RATE_REACH;
    let rate_step = reach.min(2.0 * MAX_DRIFT) * t0.rate / 2.0;
    let drift_ok = |r: f64| (r / t0.rate - 1.0).abs() <= reach;
    let mut f_fixed = f_cur;
    let (o_fixed, j_fixed) = bracketed(
        |o| objective([o, t0.rate], &mut f_fixed),
        t0.offset - FINE_OFFSET_REACH,
        t0.offset + FINE_OFFSET_REACH,
        OFFSET_GRID_STEP,
        FINE_OFFSET_ITERATIONS,
    );
    let (x, j_free) = nelder_mead(
        |x| {
            if drift_ok(x[1]) {
                objective(x, &mut f_cur)
            } else {
                f64::INFINITY
            }
        },
        [o_fixed, t0.rate],
        [0.5, rate_step],
        FINE_EVALUATIONS,
    );
    // The candidate rate (frame rates are what they say) unless a free rate (clock drift, an
    // odd frame rate) fits clearly better: a BIC for one more parameter.
    let overlap0 = t0.overlap(n, m).map_or(n, |(a, b)| b - a + 1) as f64;
    let n_eff0 = (overlap0 / CORRELATED_FRAMES).max(2.0);
    let inside = (x[1] / t0.rate - 1.0).abs() <= FREE_RATE_INSIDE * reach;
    let free_wins = inside && j_free < j_fixed && n_eff0 * (j_fixed / j_free).ln() > RATE_BIC_FACTOR * n_eff0.ln();
    let time = if free_wins {
        AffineTime {
            offset: x[0],
            rate: x[1],
        }
    } else {
        f_cur = f_fixed;
        AffineTime {
            offset: o_fixed,
            rate: t0.rate,
        }
    };
    let Scored { wide: j, f, d, .. } = problem
        .evaluate(time, 1, scale, Some(f_cur))
        .ok_or(CoreError::InvalidOption("degenerate timing".into()))?;
    let overlap = time.overlap(n, m).unwrap_or((0, n - 1));
    let inliers = d.iter().filter(|&&x| x <= 3.0 * scale).count();
    let fit = AffineFit {
        time,
        f,
        overlap,
        scale_px: (1.4826 * crate::stats::upper_median(&d).unwrap_or(scale)).max(MIN_SCALE_PX),
        inlier_ratio: inliers as f64 / d.len().max(1) as f64,
        pairs: d.len(),
        objective: j,
        offset_se: f64::NAN,
        rate_se: f64::NAN,
        ambiguity_ratio: f64::NAN,
        rate_doubt,
    };
    Ok(AffineSearch {
        a,
        b,
        weights,
        model,
        min_frames,
        cands,
        scored,
        scale,
        free_wins,
        fit,
    })
}

impl AffineSearch<'_> {
    /// The fit, its diagnostics ([`AffineFit::offset_se`], [`AffineFit::rate_se`],
    /// [`AffineFit::ambiguity_ratio`]) not yet computed: `NaN`.
    pub fn fit(&self) -> &AffineFit {
        &self.fit
    }

    /// The fit with its diagnostics: the offset's and the rate's standard errors (the
    /// objective's curvature, the two halves' wander) and the ambiguity.
    pub fn diagnose(self) -> AffineFit {
        let n = self.a.len();
        let problem = Problem {
            a: self.a,
            b: self.b,
            weights: &self.weights,
            model: self.model,
            min_frames: self.min_frames,
        };
        let (cands, scored, scale, free_wins) = (&self.cands, &self.scored, self.scale, self.free_wins);
        let AffineFit {
            time,
            f,
            overlap,
            objective: j,
            ..
        } = self.fit;
        let objective = |x: [f64; 2], f_init: &mut Matrix3<f64>| fine_objective(&problem, scale, x, f_init);
        // Curvature of J along the offset and the rate (central differences, F refitted).
        let mut ff = f;
        let mut jat = |o: f64, r: f64| objective([o, r], &mut ff);
        // A wider step where a kink of the objective (a pair fading at a missing sample) leaves the
        // quarter-frame curvature not positive: the basin's width, not the kink's, is the error.
        let mut d2o = 0.0;
        for h in CURVATURE_STEPS {
            d2o = (jat(time.offset + h, time.rate) + jat(time.offset - h, time.rate) - 2.0 * j) / (h * h);
            if d2o > 0.0 {
                break;
            }
        }
        let d2o = d2o.max(1e-12);
        // The rate turns about the overlap's middle (B's time there held), in a step that moves
        // its ends by half a frame, each F refitted from the optimum's: the curvature of the rate
        // alone, well above the refits' own noise (a quarter-frame step about A's frame 0 measured
        // that noise, often a negative curvature, on real footage).
        let c = (overlap.0 + overlap.1) as f64 / 2.0;
        let hr = 1.0 / ((overlap.1 - overlap.0).max(1) as f64);
        let at = |dr: f64| {
            let mut f0 = f;
            objective([time.offset - dr * c, time.rate + dr], &mut f0)
        };
        let d2r = ((at(hr) + at(-hr) - 2.0 * j) / (hr * hr)).max(1e-12);
        // −log L ≈ N_eff·J / (2σ²) with σ² ≈ J: var = 2σ² / (N_eff·J'').
        let n_eff = ((overlap.1 - overlap.0 + 1) as f64 / CORRELATED_FRAMES).max(1.0);
        let sigma2 = j.max(1e-12);
        // The curvature sees the residuals as independent beyond a few frames; a real keypoint's
        // bias that changes with the pose shifts the offset with the frames used instead (real
        // footage: ±1.5 frames between windows). The two halves of the overlap, each refitted,
        // measure that wander.
        let offset_se = (2.0 * sigma2 / (n_eff * d2o))
            .sqrt()
            .max(half_wander(&problem, overlap, time, f, scale));
        let rate_se = (2.0 * sigma2 / (n_eff * d2r)).sqrt();
        // A rate held at a candidate is known to the free search's reach at worst: beyond it, the
        // search would have moved it.
        let rate_se = if free_wins {
            rate_se
        } else {
            rate_se.min(MAX_DRIFT * time.rate)
        };
        // Ambiguity: the best coarse candidate at least 3 frames of B away from the optimum, on the
        // coarse (strided) objective and again refined on every frame at the fine noise scale
        // against the optimum; ambiguous only when both say so. The strided objective alone put
        // right timings of short real overlaps at confidences below 0.1 (a far candidate within
        // 1 %, clearly worse refined: docs/eval.md, "An ambiguity refined").
        let far_from = |t: &AffineTime| (t.at(n as f64 / 2.0) - time.at(n as f64 / 2.0)).abs() >= 3.0;
        let best_far = cands
            .iter()
            .zip(scored)
            .filter(|(t, _)| far_from(t))
            .filter_map(|(t, s)| s.map(|s| (s.1, *t, s.2)))
            .min_by(|x, y| x.0.total_cmp(&y.0));
        let j_coarse_best = scored.iter().flatten().map(|s| s.1).fold(f64::INFINITY, f64::min);
        let ambiguity_ratio = match best_far {
            Some((far, t, f_far)) => {
                let coarse = (far / j_coarse_best.max(1e-300)).max(1.0);
                let (_, j_far, _) = problem.offset_at_rate(t, 1.0, scale, f_far, |s| s.wide);
                let refined = if j_far.is_finite() {
                    (j_far / j.max(1e-300)).max(1.0)
                } else {
                    f64::INFINITY
                };
                coarse.max(refined)
            }
            None => f64::INFINITY,
        };
        AffineFit {
            offset_se,
            rate_se,
            ambiguity_ratio,
            ..self.fit
        }
    }
}

#[cfg(test)]
mod continuity {
    use super::*;

    /// Two views of 12 points on a moving body, 60 frames.
    fn views() -> (Sequence, Sequence) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for f in 0..60 {
            for p in 0..12 {
                let (u, s) = (p as f64, f as f64 * 0.1);
                let x = nalgebra::Vector3::new(
                    (u * 2.3 + s).sin() + 0.3 * s,
                    (u * 1.7 + 0.5 + 0.7 * s).cos(),
                    6.0 + (u * 0.9 + 0.4 * s).sin(),
                );
                let (pa, pb) = crate::epipolar::tests::two_views(x);
                a.push(pa);
                b.push(pb);
            }
        }
        (Sequence::new(12, a, None).unwrap(), Sequence::new(12, b, None).unwrap())
    }

    /// The search's problem on two sequences, as `fit_affine_time` builds it.
    fn problem<'a>(a: &'a Sequence, b: &'a Sequence, weights: &'a [f64]) -> Problem<'a> {
        Problem {
            a,
            b,
            weights,
            model: CameraModel::Perspective,
            min_frames: 10.0,
        }
    }

    /// `Σ w·d²` and `Σ w` of the pairs of one timing under a fixed F.
    fn sums(problem: &Problem, f: &Matrix3<f64>, offset: f64) -> (f64, f64) {
        let (pairs, w, _) = problem.pairs(AffineTime { offset, rate: 1.0 }, 1);
        let e = pairs
            .iter()
            .zip(&w)
            .map(|(&(x, y), w)| w * sampson(f, x, y).powi(2))
            .sum();
        (e, w.iter().sum())
    }

    #[test]
    fn a_search_diagnosed_is_the_fit() {
        // B three frames behind A: the search alone finds the timing; the diagnostics are
        // left unset until asked for, and then equal the whole fit's.
        let (a, b) = views();
        let b = b.slice(3, b.len() - 1);
        let params = AffineParams::default();
        let search = search_affine_time(&a, &b, &params).unwrap();
        let light = search.fit().clone();
        assert!((light.time.offset + 3.0).abs() < 0.05 && (light.time.rate - 1.0).abs() < 1e-3);
        assert!(light.offset_se.is_nan() && light.rate_se.is_nan() && light.ambiguity_ratio.is_nan());
        let full = search.diagnose();
        assert_eq!(full, fit_affine_time(&a, &b, &params).unwrap());
        assert_eq!(
            (full.time, full.f, full.objective),
            (light.time, light.f, light.objective)
        );
        assert!(full.offset_se.is_finite() && full.rate_se.is_finite() && full.ambiguity_ratio >= 1.0);
    }

    #[test]
    fn the_objective_is_continuous_across_whole_frames() {
        let (a, mut b) = views();
        // A missing sample in B: the pairs that need it must fade out, not drop.
        let np = b.n_points();
        let mut coords = b.coords().to_vec();
        coords[20 * np + 3] = [f64::NAN; 2];
        coords[33 * np + 7] = [f64::NAN; 2];
        b = Sequence::new(np, coords, None).unwrap();
        let weights = vec![1.0; np];
        let problem = problem(&a, &b, &weights);
        // A geometry slightly off, so that every pair has a residual.
        let pairs: Vec<Pair> = (0..60)
            .flat_map(|i| (0..np).map(move |p| (i, p)))
            .filter_map(|(i, p)| {
                let (x, y) = (a.frame(i)[p], b.frame(i)[p]);
                y[0].is_finite().then_some((x, [y[0] + 0.7 * (p as f64).sin(), y[1]]))
            })
            .collect();
        let f = CameraModel::Perspective.fit(&pairs, &vec![1.0; pairs.len()]);
        for k in [-3.0, 0.0, 2.0, 5.0] {
            let eps = 1e-7;
            let (lo, hi) = (sums(&problem, &f, k - eps), sums(&problem, &f, k + eps));
            assert!((lo.1 - hi.1).abs() < 1e-4, "weight jumps at {k}: {} vs {}", lo.1, hi.1);
            assert!(
                (lo.0 - hi.0).abs() < 1e-4 * lo.0.max(1.0),
                "objective jumps at {k}: {} vs {}",
                lo.0,
                hi.0
            );
        }
    }

    #[test]
    fn the_wide_objective_orders_timings_the_robust_one_saturates_on() {
        // Truth 0, no noise, F refitted at each timing. At a noise scale small against the
        // residuals a timing error gives, the robust objective saturates: a timing 2 frames off
        // scores about as a timing 1 frame off. The wide one still tells them apart.
        let (a, b) = views();
        let weights = vec![1.0; a.n_points()];
        let problem = problem(&a, &b, &weights);
        let at = |o: f64, scale: f64| {
            problem
                .evaluate(AffineTime { offset: o, rate: 1.0 }, 1, scale, None)
                .unwrap()
        };
        let d1 = at(1.0, 1.0).d;
        let scale = crate::stats::median(&d1).unwrap() / 6.0;
        let (one, two) = (at(1.0, scale), at(2.0, scale));
        assert!(one.robust <= one.wide && two.robust <= two.wide);
        // (Measured: robust +6 %, wide +21 %.)
        let rise = |x: f64, y: f64| y / x - 1.0;
        let (r, w) = (rise(one.robust, two.robust), rise(one.wide, two.wide));
        assert!(
            w > 0.1 && w > 2.0 * r,
            "rise from 1 to 2 frames off: robust {r}, wide {w}"
        );
    }

    #[test]
    fn the_bracketed_search_finds_the_deeper_of_two_basins() {
        // A shallow basin near the start of the interval and a deep one near its end: golden
        // section's first probes favour the shallow one.
        let f = |x: f64| -(-(x + 1.0).powi(2) / 0.02).exp() - 2.0 * (-(x - 1.3).powi(2) / 0.01).exp();
        let (x, v) = bracketed(f, -1.5, 1.5, OFFSET_GRID_STEP, 30);
        assert!((x - 1.3).abs() < 1e-3, "{x}");
        // The reference: a fine scan.
        let best = (0..=30000)
            .map(|i| -1.5 + 3.0 * i as f64 / 30000.0)
            .map(f)
            .fold(f64::INFINITY, f64::min);
        assert!(v <= best + 1e-6, "{v} > {best}");
        let (g, _) = golden(f, -1.5, 1.5, 30);
        assert!(
            (g - 1.3).abs() > 0.1,
            "the case no longer needs the grid: golden alone found {g}"
        );
    }
}
