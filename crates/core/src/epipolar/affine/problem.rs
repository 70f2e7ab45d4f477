//! The affine search's problem: candidate rates, the scored timings, the points' weights.
use super::*;

/// Rate 1, the nominal rate from the lengths, and every ratio of [`COMMON_FPS`], unsorted.
fn ratios(n: usize, m: usize) -> Vec<f64> {
    let mut r = vec![1.0];
    if n > 1 && m > 1 {
        r.push((m - 1) as f64 / (n - 1) as f64);
    }
    for a in COMMON_FPS {
        for b in COMMON_FPS {
            r.push(b / a);
        }
    }
    r
}

/// The candidate rates of the coarse search.
pub(super) fn candidate_rates(n: usize, m: usize, given: &[f64]) -> Vec<f64> {
    if !given.is_empty() {
        return given.to_vec();
    }
    let mut r = ratios(n, m);
    // Rates within 1 % of 1 (29.97 against 30) are 1 here: the free rate of the fine search
    // finds such drifts when the data ask for it.
    r.retain(|x| x.is_finite() && *x >= 1.0 / MAX_RATE && *x <= MAX_RATE && (*x == 1.0 || (x - 1.0).abs() > 0.01));
    r.sort_by(f64::total_cmp);
    r.dedup();
    // Rates closer than 0.2 % are one candidate.
    r.dedup_by(|x, y| (*x / *y - 1.0).abs() < 0.002 && *x != 1.0);
    r
}

/// The candidate rates of a long input's top ([`search_affine_time_long`]): every ratio of
/// [`COMMON_FPS`] (29.97 against 30 too), merged only where two are closer than
/// [`LONG_RATE_MERGE_FRAMES`] frames over the shorter sequence: at the top a rate 0.1 % off
/// drifts by frames of its own level over the overlap, and no offset then fits.
pub(super) fn candidate_rates_long(n: usize, m: usize, given: &[f64]) -> Vec<f64> {
    if !given.is_empty() {
        return given.to_vec();
    }
    let mut r = ratios(n, m);
    r.retain(|x| x.is_finite() && *x >= 1.0 / MAX_RATE && *x <= MAX_RATE);
    r.sort_by(f64::total_cmp);
    let merge = LONG_RATE_MERGE_FRAMES / n.min(m).max(1) as f64;
    r.dedup_by(|x, y| (*x / *y - 1.0).abs() < merge && *x != 1.0);
    r
}

/// Two candidate rates of a long input's top are one when they part by less than this many
/// frames over the shorter sequence.
pub(super) const LONG_RATE_MERGE_FRAMES: f64 = 0.25;

/// Weight of B's point `p` at time `t` given B's missing samples: 0 within 1 frame of one
/// (interpolation undefined), rising linearly to 1 at 2 frames, so that a pair enters and
/// leaves the objective smoothly as the timing moves.
pub(super) fn missing_fade(b: &Sequence, p: usize, t: f64) -> f64 {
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
#[derive(Clone, Copy)]
pub(super) struct Problem<'a> {
    pub(super) a: &'a Sequence,
    pub(super) b: &'a Sequence,
    /// Each point's weight ([`cluster_weights`], A's and B's averaged).
    pub(super) weights: &'a [f64],
    pub(super) model: CameraModel,
    /// Frames of A a candidate's overlap must have.
    pub(super) min_frames: f64,
    /// A's frames strided by this wherever every frame is meant (1; more on a long input, to
    /// keep the pairs of one evaluation bounded).
    pub(super) stride: usize,
}

/// One candidate timing's scores.
pub(super) struct Scored {
    /// Mean squared distance truncated at [`AFFINE_TAU_SCALES`] noise scales: the choice of the
    /// frame rate.
    pub(super) robust: f64,
    /// Mean squared distance truncated at [`WIDE_TAU_SCALES`] noise scales: the offset.
    pub(super) wide: f64,
    /// The fitted geometry.
    pub(super) f: Matrix3<f64>,
    /// Each pair's Sampson distance under `f`.
    pub(super) d: Vec<f64>,
}

impl Problem<'_> {
    /// Point pairs of the time map (A's frames strided by `stride`), their weights and the frames
    /// of A they cover.
    pub(super) fn pairs(&self, time: AffineTime, stride: usize) -> (Vec<Pair>, Vec<f64>, usize) {
        let all: Vec<usize> = (0..self.a.n_points()).collect();
        self.pairs_of(time, stride, &all)
    }

    /// [`Problem::pairs`] of the points `points` only.
    pub(super) fn pairs_of(&self, time: AffineTime, stride: usize, points: &[usize]) -> (Vec<Pair>, Vec<f64>, usize) {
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
            for &p in points {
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
    pub(super) fn evaluate(
        &self,
        time: AffineTime,
        stride: usize,
        scale: f64,
        init: Option<Matrix3<f64>>,
    ) -> Option<Scored> {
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

    /// A cheap score of one candidate (a long input's screen) on the points `points`: the mean
    /// squared Sampson distance
    /// truncated at [`AFFINE_TAU_SCALES`] under the weighted linear fit of F
    /// ([`fit_fundamental_fast`](crate::geometry::fit_fundamental_fast)), no reweighting
    /// (infinite where the candidate has too few pairs or frames).
    pub(super) fn screen(&self, time: AffineTime, stride: usize, points: &[usize], scale: f64) -> f64 {
        let (pairs, prior, frames) = self.pairs_of(time, stride, points);
        let wsum: f64 = prior.iter().sum();
        if pairs.len() < 2 * self.model.min_points() || wsum <= 0.0 || (frames as f64) < self.min_frames {
            return f64::INFINITY;
        }
        let f = match self.model {
            CameraModel::Perspective => crate::geometry::fit_fundamental_fast(&pairs, &prior),
            CameraModel::Affine => self.model.fit(&pairs, &prior),
        };
        let tau2 = (AFFINE_TAU_SCALES * scale).powi(2);
        let j = pairs
            .iter()
            .zip(&prior)
            .map(|(&(x, y), w)| w * sampson(&f, x, y).powi(2).min(tau2))
            .sum::<f64>()
            / wsum;
        if j.is_finite() {
            j
        } else {
            f64::INFINITY
        }
    }

    /// The best offset at `time`'s rate within `reach` frames of its offset under objective
    /// `pick` ([`bracketed`]: a grid, then golden section; every frame used (strided by `stride`), F refitted from the
    /// previous step's): the offset, its objective (infinite when no candidate fits) and the
    /// last F.
    pub(super) fn offset_at_rate(
        &self,
        time: AffineTime,
        reach: f64,
        scale: f64,
        f: Matrix3<f64>,
        pick: fn(&Scored) -> f64,
    ) -> (f64, f64, Matrix3<f64>) {
        self.offset_search(
            time,
            reach,
            scale,
            f,
            pick,
            (OFFSET_GRID_STEP, OFFSET_SEARCH_ITERATIONS),
        )
    }

    /// [`Problem::offset_at_rate`] with the grid's step (frames) and the golden-section steps
    /// given.
    pub(super) fn offset_search(
        &self,
        time: AffineTime,
        reach: f64,
        scale: f64,
        f: Matrix3<f64>,
        pick: fn(&Scored) -> f64,
        (step, iterations): (f64, usize),
    ) -> (f64, f64, Matrix3<f64>) {
        let mut fc = f;
        let (o, j) = bracketed(
            |o| {
                let t = AffineTime {
                    offset: o,
                    rate: time.rate,
                };
                match self.evaluate(t, self.stride, scale, Some(fc)) {
                    Some(sc) => {
                        fc = sc.f;
                        pick(&sc)
                    }
                    None => f64::INFINITY,
                }
            },
            time.offset - reach,
            time.offset + reach,
            step,
            iterations,
        );
        (o, j, fc)
    }
}

/// Grid step (frames) of the offset searches before golden section: real footage's objective
/// has several minima within ±1.5 frames, and golden section alone settled in whichever basin
/// its first two probes favoured (docs/eval.md).
pub(super) const OFFSET_GRID_STEP: f64 = 0.25;
/// Golden-section steps of [`Problem::offset_at_rate`]: its half-frame bracket to 3·10⁻⁵ frame
/// (the rate's choice and the half-overlap offsets need no more).
pub(super) const OFFSET_SEARCH_ITERATIONS: usize = 20;
/// Golden-section steps of the final offset: its half-frame bracket to 3·10⁻⁷ frame, below any
/// digit reported.
pub(super) const FINE_OFFSET_ITERATIONS: usize = 30;

/// The kernel radius of [`cluster_weights`], as a fraction of the sequence's spread: a face's
/// eyes, ears and nose lie within it, a skeleton's hips and root mostly not (docs/eval.md).
pub const CLUSTER_OF_SPREAD: f64 = 0.15;
/// Fewer samples than this leave two points' jitter uncorrelated in [`cluster_weights`].
pub(super) const MIN_CORRELATION_SAMPLES: usize = 10;

/// Each point's frame-to-frame jitter: its coordinates' residuals from a 7-frame cubic
/// Savitzky–Golay fit, x and y of frame `i` at `2i` and `2i + 1` (`NaN` where undefined).
pub(super) fn jitter(s: &Sequence) -> Vec<Vec<f64>> {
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
pub(super) fn correlation(x: &[f64], y: &[f64]) -> f64 {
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
    cluster_weights_on(s, &[(0, s.len().saturating_sub(1))])
}

/// [`cluster_weights`] measured on `max_frames` frames at most: that many in
/// [`SAMPLED_STRETCHES`] stretches spread over the sequence (a long input: a few minutes show
/// how close two points are and how their errors move together as well as an hour does).
pub(super) fn cluster_weights_sampled(s: &Sequence, max_frames: usize) -> Vec<f64> {
    let n = s.len();
    if n <= max_frames {
        return cluster_weights(s);
    }
    let len = (max_frames / SAMPLED_STRETCHES).max(16);
    let ranges: Vec<(usize, usize)> = (0..SAMPLED_STRETCHES)
        .map(|k| {
            let lo = k * (n - len) / (SAMPLED_STRETCHES - 1).max(1);
            (lo, lo + len - 1)
        })
        .collect();
    cluster_weights_on(s, &ranges)
}

/// Stretches [`cluster_weights_sampled`] measures on.
pub(super) const SAMPLED_STRETCHES: usize = 8;

/// [`cluster_weights`] over the frames `lo..=hi` of each range (the spread over all frames).
fn cluster_weights_on(s: &Sequence, ranges: &[(usize, usize)]) -> Vec<f64> {
    let np = s.n_points();
    let r = CLUSTER_OF_SPREAD * rms_spread(s);
    if r.is_nan() || r <= 0.0 || np < 2 || s.is_empty() {
        return vec![1.0; np];
    }
    // Mean closeness of every two points over the frames where both are seen.
    let mut near = vec![0.0; np * np];
    let mut seen = vec![0.0; np * np];
    for &(lo, hi) in ranges {
        for f in lo..=hi {
            let fr = s.frame(f);
            // Each pair once (the closeness is symmetric, the same value to the bit), a point
            // with itself never (it is not counted).
            for p in 0..np {
                for q in p + 1..np {
                    if fr[p][0].is_finite() && fr[q][0].is_finite() {
                        let c = (-((fr[p][0] - fr[q][0]).hypot(fr[p][1] - fr[q][1]) / r).powi(2)).exp();
                        near[p * np + q] += c;
                        near[q * np + p] += c;
                        seen[p * np + q] += 1.0;
                        seen[q * np + p] += 1.0;
                    }
                }
            }
        }
    }
    // Each range's jitter, one after the other.
    let jit: Vec<Vec<f64>> = match ranges {
        [(0, hi)] if hi + 1 == s.len() => jitter(s),
        _ => {
            let parts: Vec<Vec<Vec<f64>>> = ranges.iter().map(|&(lo, hi)| jitter(&s.slice(lo, hi))).collect();
            (0..np)
                .map(|p| parts.iter().flat_map(|j| j[p].iter().copied()).collect())
                .collect()
        }
    };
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
pub(super) fn rms_spread(s: &Sequence) -> f64 {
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
