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
use crate::optim::{bracketed, nelder_mead};

mod problem;
pub use problem::cluster_weights;
pub use problem::CLUSTER_OF_SPREAD;
use problem::*;
mod diagnose;
use diagnose::*;
mod coarse;
pub use coarse::{
    search_affine_time_long, search_affine_time_long_from, LongStart, LONG_AFFINE_MAX_DETAIL, LONG_AFFINE_TOP_FRAMES,
    LONG_FINE_MAX_PAIRS, LONG_PIECES, LONG_PIECE_MAX_PAIRS, LONG_PIECE_REACH,
};
pub use diagnose::{FREE_RATE_REACH, MAX_DRIFT};
#[cfg(test)]
mod tests;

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
        if n == 0 || !(self.rate > 0.0 && self.rate.is_finite() && self.offset.is_finite()) {
            return self.overlap_scanned(n, m);
        }
        // B's time rises with A's frame (a float's rounding keeps it non-decreasing): the frames
        // inside are one run, found from the line's own ends and stepped to the exact edge.
        let last_frame = (n - 1) as f64;
        let mut first = ((-1e-9 - self.offset) / self.rate).ceil().clamp(0.0, last_frame) as usize;
        while first > 0 && self.at((first - 1) as f64) >= -1e-9 {
            first -= 1;
        }
        while first < n && self.at(first as f64) < -1e-9 {
            first += 1;
        }
        if first == n || !inside(first) {
            return None;
        }
        let mut last = ((top - self.offset) / self.rate)
            .floor()
            .clamp(first as f64, last_frame) as usize;
        while last + 1 < n && self.at((last + 1) as f64) <= top {
            last += 1;
        }
        while last > first && self.at(last as f64) > top {
            last -= 1;
        }
        Some((first, last))
    }

    /// [`AffineTime::overlap`] frame by frame: the plain reference.
    pub fn overlap_scanned(&self, n: usize, m: usize) -> Option<(usize, usize)> {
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
pub(crate) const MAX_RATE: f64 = 2.5;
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
/// Candidate timings at least this many frames of B from the optimum are another answer (the
/// ambiguity ratio's).
const AMBIGUITY_FAR_FRAMES: f64 = 3.0;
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
    /// From this many frames in all (both sequences), the coarse search scores every candidate
    /// cheaply first and only each rate's best local minima robustly ([`SCREEN_FROM_FRAMES`];
    /// `usize::MAX`: every candidate robustly, the reference).
    pub screen_from: usize,
}

/// Frames in all from which the coarse search is screened: beyond, the same fits as scoring
/// every candidate (16 generated cases of 300–2500 frames a view, docs/eval.md) in a third of
/// the time; below, on the demo's 100-frame real tracks, a cut case or two lost.
pub const SCREEN_FROM_FRAMES: usize = 600;

impl Default for AffineParams {
    fn default() -> Self {
        Self {
            min_overlap: DEFAULT_MIN_OVERLAP,
            model: CameraModel::Perspective,
            rates: Vec::new(),
            par: Par::Seq,
            screen_from: SCREEN_FROM_FRAMES,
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
    /// A's frames strided by this in the diagnostics' evaluations ([`Problem::stride`]).
    stride: usize,
    /// Candidates at least this many frames of B from the optimum are "far" (the ambiguity).
    far_frames: f64,
    /// A long input's pieces: `(A's frame, offset from the fit's line in frames of B)`.
    departures: Vec<(f64, f64)>,
    /// A long input's search, to start again from ([`search_affine_time_long_from`]).
    start: Option<LongStart>,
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
            match problem.evaluate(t, problem.stride, scale, Some(*f_init)) {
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

impl Problem<'_> {
    /// The fit at `time` (F refitted from `f` on A's frames strided by `stride`; the minimum
    /// overlap relaxed where the timing was accepted on strided frames), its diagnostics not
    /// yet computed.
    pub(super) fn fit_at(
        &self,
        time: AffineTime,
        scale: f64,
        f: Matrix3<f64>,
        rate_doubt: f64,
    ) -> Result<AffineFit, CoreError> {
        let relaxed = Problem {
            min_frames: 0.0,
            ..*self
        };
        let Scored { wide: j, f, d, .. } = self
            .evaluate(time, self.stride, scale, Some(f))
            .or_else(|| relaxed.evaluate(time, self.stride, scale, Some(f)))
            .ok_or(CoreError::InvalidOption("degenerate timing".into()))?;
        let (n, m) = (self.a.len(), self.b.len());
        let overlap = time.overlap(n, m).unwrap_or((0, n - 1));
        let inliers = d.iter().filter(|&&x| x <= 3.0 * scale).count();
        Ok(AffineFit {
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
        })
    }
}

/// The affine fit's search: the coarse search over integer offsets and candidate rates
/// (screened from [`AffineParams::screen_from`] frames in all), the choice of the rate, and the
/// fine search of `(offset, rate)`; see [`AffineSearch`].
pub fn search_affine_time<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    params: &AffineParams,
) -> Result<AffineSearch<'s>, CoreError> {
    let screen = a.len().saturating_add(b.len()) >= params.screen_from;
    search_affine_screened(a, b, params, if screen { Search::Screened } else { Search::Whole })
}

/// How [`search_affine_screened`] scores the coarse candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Search {
    /// Every candidate robustly.
    Whole,
    /// Every candidate cheaply, each rate's best local minima robustly; the rest as `Whole`.
    Screened,
    /// A long input's top: screened, every common frame-rate ratio, evaluations strided to a
    /// bound on the pairs, no fine search (the levels below refine the timing).
    LongTop,
}

/// Point pairs per candidate of the cheap screen ([`Problem::screen`]: inputs from
/// [`AffineParams::screen_from`] frames, a long input's top).
const SCREEN_MAX_PAIRS: usize = 200;
/// Point pairs per evaluation on all frames of a long input's top at most (its frames strided).
const SCREEN_TOP_MAX_PAIRS: usize = 10_000;
/// The screen scores every this many offsets (the basin of a blurred top is wider than a frame).
const SCREEN_OFFSET_STEP: i64 = 1;
/// Points the screen scores on (the most moving): its pairs then cover many frames.
const SCREEN_POINTS: usize = 6;
/// Offsets per candidate rate the screen keeps for the robust scoring: its best local minima.
const SCREEN_KEEP: usize = 6;
/// Neighbouring offsets (each side, screened or not) a kept offset's cheap score must not
/// exceed.
const SCREEN_MINIMUM_REACH: usize = 4;

/// The candidates `scores` keeps: per rate (runs of `cands` with one rate), the
/// [`SCREEN_KEEP`] lowest local minima.
fn screened(cands: &[AffineTime], scores: &[f64]) -> Vec<usize> {
    let mut keep = Vec::new();
    let mut lo = 0;
    while lo < cands.len() {
        let hi = lo + cands[lo..].iter().take_while(|t| t.rate == cands[lo].rate).count();
        let mut minima: Vec<usize> = (lo..hi)
            .filter(|&i| scores[i].is_finite())
            .filter(|&i| {
                let (a, b) = (
                    i.saturating_sub(SCREEN_MINIMUM_REACH).max(lo),
                    (i + SCREEN_MINIMUM_REACH).min(hi - 1),
                );
                (a..=b).all(|k| scores[k] >= scores[i] || !scores[k].is_finite())
            })
            .collect();
        minima.sort_by(|&x, &y| scores[x].total_cmp(&scores[y]));
        keep.extend(minima.into_iter().take(SCREEN_KEEP));
        lo = hi;
    }
    keep.sort_unstable();
    keep
}

/// [`search_affine_time`]; with `screen`, every candidate of the coarse search is scored
/// cheaply first ([`Problem::screen`]) and only each rate's best local minima robustly (a long
/// input's top: tens of thousands of candidates).
pub(super) fn search_affine_screened<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    params: &AffineParams,
    mode: Search,
) -> Result<AffineSearch<'s>, CoreError> {
    let (screen, top) = (mode != Search::Whole, mode == Search::LongTop);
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
        // A long input's top: every evaluation on all frames strided to a bound on the pairs.
        stride: if top {
            (n * a.n_points()).div_ceil(SCREEN_TOP_MAX_PAIRS).max(1)
        } else {
            1
        },
    };
    // Coarse: every integer offset at every candidate rate with enough overlap.
    let mut cands: Vec<AffineTime> = Vec::new();
    let rates = if top {
        candidate_rates_long(n, m, &params.rates)
    } else {
        candidate_rates(n, m, &params.rates)
    };
    for r in rates {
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
    if screen {
        // The most moving points, on many frames: an F fitted to few frames fits any timing.
        let points = crate::epipolar::long::most_moving_points_seen(a, b, SCREEN_POINTS);
        let screen_stride = (n * points.len()).div_ceil(SCREEN_MAX_PAIRS).max(1);
        // Every other offset screened (the basin is wider than a frame); each kept minimum
        // scored with its neighbours.
        let cheap: Vec<f64> = params.par.install(|| {
            use rayon::prelude::*;
            cands
                .par_iter()
                .enumerate()
                .map(|(_, &t)| {
                    if (t.offset as i64).rem_euclid(SCREEN_OFFSET_STEP) == 0 {
                        problem.screen(t, screen_stride, &points, coarse_scale)
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        });
        let kept = screened(&cands, &cheap);
        // Nothing the screen could score (too few pairs on its points): every candidate, robustly.
        let kept = if kept.is_empty() {
            (0..cands.len()).collect()
        } else {
            kept
        };
        let all = &cands;
        let mut near: Vec<usize> = kept
            .iter()
            .flat_map(|&i| {
                let reach = (SCREEN_OFFSET_STEP - 1) as usize;
                (i.saturating_sub(reach)..=(i + reach).min(all.len() - 1)).filter(move |&k| all[k].rate == all[i].rate)
            })
            .collect();
        near.sort_unstable();
        near.dedup();
        cands = near.into_iter().map(|i| cands[i]).collect();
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
    // The timing chosen on strided frames may cover a frame or two short of the minimum
    // overlap on every frame (a rate far from 1 at the overlap's edge: looped real footage,
    // where every repeat fits): it was accepted, so it is scored without the minimum.
    let relaxed = Problem {
        min_frames: 0.0,
        ..problem
    };
    let d0 = problem
        .evaluate(t0, 1, coarse_scale, Some(f0))
        .or_else(|| relaxed.evaluate(t0, 1, coarse_scale, Some(f0)))
        .ok_or(CoreError::InvalidOption("degenerate timing".into()))?
        .d;
    let scale = (1.4826 * crate::stats::upper_median(&d0).unwrap_or(coarse_scale)).max(MIN_SCALE_PX);
    let mut f_cur = f0;
    let objective = |x: [f64; 2], f_init: &mut Matrix3<f64>| fine_objective(&problem, scale, x, f_init);
    let reach = FREE_RATE_REACH;
    let rate_step = reach.min(2.0 * MAX_DRIFT) * t0.rate / 2.0;
    let drift_ok = |r: f64| (r / t0.rate - 1.0).abs() <= reach;
    let mut f_fixed = f_cur;
    // A long input's top: the levels below refine the timing (each within a few of its frames).
    let (o_fixed, j_fixed) = if top {
        (t0.offset, objective([t0.offset, t0.rate], &mut f_fixed))
    } else {
        bracketed(
            |o| objective([o, t0.rate], &mut f_fixed),
            t0.offset - FINE_OFFSET_REACH,
            t0.offset + FINE_OFFSET_REACH,
            OFFSET_GRID_STEP,
            FINE_OFFSET_ITERATIONS,
        )
    };
    let (x, j_free) = if top {
        ([o_fixed, t0.rate], f64::INFINITY)
    } else {
        nelder_mead(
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
        )
    };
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
    let fit = problem.fit_at(time, scale, f_cur, rate_doubt)?;
    let stride = problem.stride;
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
        stride,
        far_frames: AMBIGUITY_FAR_FRAMES,
        departures: Vec::new(),
        start: None,
        fit,
    })
}
