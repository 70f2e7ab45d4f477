//! The kept fit's diagnostics: the rate's reach, the offset's standard error and wander.
use super::*;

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
pub(super) const FREE_RATE_INSIDE: f64 = 0.9;

/// Another candidate frame rate must beat rate 1 by this many times the BIC's `ln N`.
pub(super) const CANDIDATE_BIC_FACTOR: f64 = 1.0;

/// Rates other than 1 refined on every frame before the choice of the rate.
pub(super) const RATE_FINALISTS: usize = 3;

/// A free rate must beat the candidate rate by this many times the BIC's `ln N` per parameter.
pub(super) const RATE_BIC_FACTOR: f64 = 2.0;

/// Overlaps shorter than this many frames of A have no halves to compare.
pub(super) const MIN_HALF_FRAMES: usize = 10;
/// Each half's offset is searched this many frames either side of the whole overlap's.
pub(super) const HALF_SEARCH: f64 = 1.5;

/// Half the difference between the offsets fitted on the first and on the second half of the
/// overlap (A's frames), at the fitted rate, F refitted from the whole fit's: a one-sample
/// estimate of the offset's error from causes that change along the recording (0 when the
/// overlap is too short to halve or a half does not fit).
pub(super) fn half_wander(
    problem: &Problem,
    (first, last): (usize, usize),
    time: AffineTime,
    f: Matrix3<f64>,
    scale: f64,
) -> f64 {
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

/// Fits the affine time map and the geometry. `a`, `b` in pixels, points paired by index.
///
impl AffineSearch<'_> {
    /// The fit, its diagnostics ([`AffineFit::offset_se`], [`AffineFit::rate_se`],
    /// [`AffineFit::ambiguity_ratio`]) not yet computed: `NaN`.
    pub fn fit(&self) -> &AffineFit {
        &self.fit
    }

    /// On a long input ([`search_affine_time_long`]): each piece of A's overlap the timing was
    /// refined on, as `(A's middle frame of the piece, its offset from the fit's line in frames
    /// of B)`; empty otherwise. Pieces far from the line say the timing is not a line.
    pub fn departures(&self) -> &[(f64, f64)] {
        &self.departures
    }

    /// A long input's search ([`search_affine_time_long`]), to refine again on tracks changed
    /// a little (a repair of swapped labels) without searching again; `None` otherwise.
    pub fn long_start(&self) -> Option<LongStart> {
        self.start.clone()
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
            stride: self.stride,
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
        let n_eff = ((overlap.1 - overlap.0 + 1) as f64 / CORRELATED_FRAMES.max(self.stride as f64)).max(1.0);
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
        // Ambiguity: the best coarse candidate at least `far_frames` (3) frames of B away from the optimum, on the
        // coarse (strided) objective and again refined on every frame at the fine noise scale
        // against the optimum; ambiguous only when both say so. The strided objective alone put
        // right timings of short real overlaps at confidences below 0.1 (a far candidate within
        // 1 %, clearly worse refined: docs/eval.md, "An ambiguity refined").
        let far_from = |t: &AffineTime| (t.at(n as f64 / 2.0) - time.at(n as f64 / 2.0)).abs() >= self.far_frames;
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
