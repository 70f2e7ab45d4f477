//! The affine search on long recordings, coarse to fine: the whole search on a pyramid's top,
//! then the timing refined on every level below it, piece by piece.
//!
//! ```text
//! level 0 = (A, B);  level k+1 = level k with each pair of frames averaged   (halve)
//! top:      the first level with at most LONG_AFFINE_TOP_FRAMES frames in all:
//!           search_affine_time there (every offset at every candidate rate, then fine)
//! level k:  the timing from k+1 (offset 2·o + (1 − r)/2, rate r); A's overlap cut into
//!           LONG_PIECES pieces, each piece's offset searched within LONG_PIECE_REACH frames;
//!           the line through the pieces' offsets (Theil–Sen) is level k's timing
//! level 0:  the same, and the fit's diagnostics on frames strided to LONG_FINE_MAX_PAIRS pairs
//! ```
//!
//! Two cameras of one event for half an hour drift apart by their clocks (200 ppm: 11 frames
//! at 30 fps): a line through the pieces sees it, each piece's offset resting on thousands of
//! frames. The top's search is the cost that grows with the length (every offset of it), the
//! levels below a few dozen evaluations each on bounded pairs.
use super::*;

/// The pyramid's top has at most this many frames of A and B together: its whole search (every
/// offset at every candidate rate) takes about a second there.
pub const LONG_AFFINE_TOP_FRAMES: usize = 3_000;
/// The largest share of a level's motion a halving may lose ([`detail_lost`]) and still be a
/// level of the affine search: its top needs the movements, not all their detail (30 fps
/// performances: 2 fps levels lose 19 % of the 4 fps level and time right; 1 fps levels lose
/// 35 % and go wrong on some, docs/eval.md).
pub const LONG_AFFINE_MAX_DETAIL: f64 = 0.25;
/// Pieces of A's overlap each level refines the timing on: the line through their offsets is
/// the level's timing (a clock drift shows as their slope).
pub const LONG_PIECES: usize = 8;
/// A piece's offset is searched this many frames (of its level) either side of the line from
/// the top: the top's line is within a frame or two of its own level, i.e. up to four of the
/// next.
pub const LONG_PIECE_REACH: f64 = 4.0;
/// Below the level under the top, the reach is this many times the level above's farthest
/// piece from its line (twice that in this level's frames), at least [`LONG_PIECE_MIN_REACH`].
const LONG_REACH_OF_DEPARTURE: f64 = 4.0;
/// The smallest reach (frames of the level): the offset's basin is a frame wide.
const LONG_PIECE_MIN_REACH: f64 = 1.0;
/// Grid step (frames) of a piece's offset search before golden section.
const LONG_PIECE_STEP: f64 = 0.25;
/// Golden-section steps of a piece's offset: its half-frame bracket to 2·10⁻³ frame.
const LONG_PIECE_ITERATIONS: usize = 12;
/// Point pairs per evaluation of one piece at most (its frames strided).
pub const LONG_PIECE_MAX_PAIRS: usize = 4_000;
/// Frames the points' cluster weights ([`cluster_weights`]) are measured on at most.
const LONG_WEIGHT_FRAMES: usize = 4_000;
/// Point pairs per evaluation on the whole overlap at most (level 0's fit and diagnostics).
pub const LONG_FINE_MAX_PAIRS: usize = 40_000;

/// The line through `(x, y)` points, Theil–Sen: the median of the pairwise slopes, the median
/// intercept. `(intercept at x = 0, slope)`; the slope 0 with fewer than two points.
fn theil_sen(points: &[(f64, f64)]) -> (f64, f64) {
    let mut slopes = Vec::new();
    for (i, p) in points.iter().enumerate() {
        for q in &points[i + 1..] {
            if (q.0 - p.0).abs() > 0.0 {
                slopes.push((q.1 - p.1) / (q.0 - p.0));
            }
        }
    }
    let slope = crate::stats::median(&slopes).unwrap_or(0.0);
    let icepts: Vec<f64> = points.iter().map(|p| p.1 - slope * p.0).collect();
    (crate::stats::median(&icepts).unwrap_or(0.0), slope)
}

/// A level of the pyramid's timing from the level above's: its frame `q` averages this
/// level's `2q` and `2q + 1`.
fn finer(t: AffineTime) -> AffineTime {
    AffineTime {
        offset: 2.0 * t.offset + 0.5 * (1.0 - t.rate),
        rate: t.rate,
    }
}

/// What one level's refinement found: the timing, the geometry, and each piece's offset from
/// that timing's line (frames of the level: `(A's middle frame of the piece, departure)`).
struct Refined {
    time: AffineTime,
    f: Matrix3<f64>,
    departures: Vec<(f64, f64)>,
}

/// The timing `time` refined on `problem` (one level): each piece's offset within `reach`
/// frames of the line, the line through them.
fn refine_level(problem: &Problem, time: AffineTime, f: Matrix3<f64>, scale: f64, reach: f64, par: Par) -> Refined {
    let (n, m) = (problem.a.len(), problem.b.len());
    let Some((first, last)) = time.overlap(n, m) else {
        return Refined {
            time,
            f,
            departures: Vec::new(),
        };
    };
    let len = last - first + 1;
    let pieces = LONG_PIECES.min(len / 64).max(1);
    let bounds: Vec<(usize, usize)> = (0..pieces)
        .map(|k| (first + k * len / pieces, first + (k + 1) * len / pieces - 1))
        .collect();
    let found: Vec<Option<(f64, f64)>> = par.install(|| {
        use rayon::prelude::*;
        bounds
            .par_iter()
            .map(|&(lo, hi)| {
                let a = problem.a.slice(lo, hi);
                let frames = hi + 1 - lo;
                let part = Problem {
                    a: &a,
                    min_frames: 0.8 * frames as f64,
                    stride: (frames * a.n_points()).div_ceil(LONG_PIECE_MAX_PAIRS).max(1),
                    ..*problem
                };
                // The piece's frame 0 is A's frame lo; F refitted from the last step's.
                let at = time.at(lo as f64);
                let start = AffineTime {
                    offset: at,
                    rate: time.rate,
                };
                let search = (LONG_PIECE_STEP, LONG_PIECE_ITERATIONS);
                let (o, j, _) = part.offset_search(start, reach, scale, f, |s| s.wide, search);
                j.is_finite().then(|| ((lo + hi) as f64 / 2.0, o - at))
            })
            .collect()
    });
    let shifts: Vec<(f64, f64)> = found.into_iter().flatten().collect();
    if shifts.is_empty() {
        return Refined {
            time,
            f,
            departures: Vec::new(),
        };
    }
    let (c0, slope) = theil_sen(&shifts);
    let time = AffineTime {
        offset: time.offset + c0,
        rate: time.rate + slope,
    };
    let departures = shifts.iter().map(|&(x, y)| (x, y - (c0 + slope * x))).collect();
    let f = problem
        .evaluate(time, problem.stride, scale, Some(f))
        .map_or(f, |s| s.f);
    Refined { time, f, departures }
}

/// The farthest piece's offset from its line (frames).
fn farthest(departures: &[(f64, f64)]) -> f64 {
    departures.iter().map(|d| d.1.abs()).fold(0.0, f64::max)
}

/// One level's problem: every evaluation on the whole overlap strided to
/// [`LONG_FINE_MAX_PAIRS`] pairs.
fn level_problem<'p>(x: &'p Sequence, y: &'p Sequence, weights: &'p [f64], params: &AffineParams) -> Problem<'p> {
    Problem {
        a: x,
        b: y,
        weights,
        model: params.model,
        min_frames: (params.min_overlap * x.len().min(y.len()) as f64).ceil().max(2.0),
        stride: (x.len() * x.n_points()).div_ceil(LONG_FINE_MAX_PAIRS).max(1),
    }
}

/// The noise scale of `problem`'s residuals at `time` (1.4826 · upper median), and the F there.
fn scale_at(problem: &Problem, time: AffineTime, f: Matrix3<f64>, fallback: f64) -> (f64, Matrix3<f64>) {
    let relaxed = Problem {
        min_frames: 0.0,
        ..*problem
    };
    match relaxed.evaluate(time, problem.stride, fallback, Some(f)) {
        Some(s) => (
            (1.4826 * crate::stats::upper_median(&s.d).unwrap_or(fallback)).max(MIN_SCALE_PX),
            s.f,
        ),
        None => (fallback, f),
    }
}

/// [`search_affine_time`] coarse to fine, for recordings with more than
/// [`LONG_AFFINE_TOP_FRAMES`] frames together (the same search below that): the search on the
/// top of a pyramid of halved sequences, the timing refined down every level ([`LONG_PIECES`]
/// pieces' offsets, the line through them), the diagnostics on strided frames. The fit's
/// [`AffineSearch::departures`] are level 0's pieces' offsets from its line.
pub fn search_affine_time_long<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    params: &AffineParams,
) -> Result<AffineSearch<'s>, CoreError> {
    search_affine_time_long_from(a, b, params, None)
}

/// Where a long search starts again ([`AffineSearch::long_start`]): its timing, geometry and
/// noise scale, and its top's candidates (for the ambiguity).
#[derive(Debug, Clone)]
pub struct LongStart {
    time: AffineTime,
    f: Matrix3<f64>,
    scale: f64,
    cands: Vec<AffineTime>,
    scored: Vec<Option<(f64, f64, Matrix3<f64>)>>,
    rate_doubt: f64,
    far_frames: f64,
}

/// [`search_affine_time_long`]; from `start`, only the last level's refinement, within a frame
/// of its timing (the tracks a little changed since: swapped labels repaired).
pub fn search_affine_time_long_from<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    params: &AffineParams,
    start: Option<&LongStart>,
) -> Result<AffineSearch<'s>, CoreError> {
    let (n, m) = (a.len(), b.len());
    if n < 2 || m < 2 {
        return Err(CoreError::EmptySequence(if n < 2 { "A" } else { "B" }));
    }
    let (wa, wb) = (
        cluster_weights_sampled(a, LONG_WEIGHT_FRAMES),
        cluster_weights_sampled(b, LONG_WEIGHT_FRAMES),
    );
    let weights: Vec<f64> = wa.iter().zip(&wb).map(|(x, y)| (x + y) / 2.0).collect();
    let start = match start {
        Some(s) => {
            let problem = level_problem(a, b, &weights, params);
            let mut r = refine_level(&problem, s.time, s.f, s.scale, LONG_PIECE_MIN_REACH, params.par);
            if farthest(&r.departures) > 0.5 * LONG_PIECE_MIN_REACH {
                r = refine_level(&problem, r.time, r.f, s.scale, LONG_PIECE_MIN_REACH, params.par);
            }
            LongStart {
                time: r.time,
                f: r.f,
                ..s.clone()
            }
            .finish(a, b, weights, params, r.departures)
        }
        None if n + m <= LONG_AFFINE_TOP_FRAMES => search_affine_time(a, b, params),
        None => pyramid(a, b, weights, params),
    }?;
    Ok(start)
}

impl LongStart {
    /// The search's fit at this timing on level 0, with its diagnostics' inputs.
    fn finish<'s>(
        self,
        a: &'s Sequence,
        b: &'s Sequence,
        weights: Vec<f64>,
        params: &AffineParams,
        departures: Vec<(f64, f64)>,
    ) -> Result<AffineSearch<'s>, CoreError> {
        let problem = level_problem(a, b, &weights, params);
        let (stride, min_frames, scale) = (problem.stride, problem.min_frames, self.scale);
        let fit = problem.fit_at(self.time, scale, self.f, self.rate_doubt)?;
        let f = fit.f;
        Ok(AffineSearch {
            a,
            b,
            weights,
            model: params.model,
            min_frames,
            cands: self.cands.clone(),
            scored: self.scored.clone(),
            scale,
            // The rate is the pieces' line's: measured, not a candidate held.
            free_wins: true,
            stride,
            far_frames: self.far_frames,
            departures,
            start: Some(LongStart { f, ..self }),
            fit,
        })
    }
}

/// The search down the pyramid (see the module's text).
fn pyramid<'s>(
    a: &'s Sequence,
    b: &'s Sequence,
    weights: Vec<f64>,
    params: &AffineParams,
) -> Result<AffineSearch<'s>, CoreError> {
    // Levels 1 … top (level 0 is a, b).
    let mut levels: Vec<(Sequence, Sequence)> = Vec::new();
    loop {
        let (x, y) = levels.last().map_or((a, b), |(x, y)| (x, y));
        if x.len() + y.len() <= LONG_AFFINE_TOP_FRAMES || x.len() < 8 || y.len() < 8 {
            break;
        }
        let next = (halve(x), halve(y));
        if detail_lost(x, &next.0).max(detail_lost(y, &next.1)) > LONG_AFFINE_MAX_DETAIL {
            break;
        }
        levels.push(next);
    }
    let k = levels.len();
    let (ta, tb) = levels.last().map_or((a, b), |(x, y)| (x, y));
    let top = search_affine_screened(ta, tb, params, Search::LongTop)?;
    let mut time = top.fit.time;
    let mut f = top.fit.f;
    let mut scale = top.scale;
    let mut departures = Vec::new();
    let mut reach = LONG_PIECE_REACH;
    for level in (0..k).rev() {
        let (x, y) = if level == 0 {
            (a, b)
        } else {
            (&levels[level - 1].0, &levels[level - 1].1)
        };
        time = finer(time);
        let problem = level_problem(x, y, &weights, params);
        (scale, f) = scale_at(&problem, time, f, scale);
        let r = refine_level(&problem, time, f, scale, reach, params.par);
        (time, f, departures) = (r.time, r.f, r.departures);
        // A second pass where the first moved a piece to its reach's edge.
        if farthest(&departures) > 0.5 * reach {
            let r = refine_level(&problem, time, f, scale, reach, params.par);
            (time, f, departures) = (r.time, r.f, r.departures);
        }
        reach = (2.0 * LONG_REACH_OF_DEPARTURE * farthest(&departures)).clamp(LONG_PIECE_MIN_REACH, LONG_PIECE_REACH);
    }
    // The top's candidates in level 0's frames, for the ambiguity.
    let lift = |t: AffineTime| (0..k).fold(t, |t, _| finer(t));
    LongStart {
        time,
        f,
        scale,
        cands: top.cands.iter().map(|&t| lift(t)).collect(),
        scored: top.scored,
        rate_doubt: top.fit.rate_doubt,
        far_frames: AMBIGUITY_FAR_FRAMES * (1usize << k) as f64,
    }
    .finish(a, b, weights, params, departures)
}
