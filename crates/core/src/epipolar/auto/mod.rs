//! The default method whole: the time model `auto` chooses (an affine fit, or a free warp
//! when it explains the data clearly better), label swaps repaired under it, the confidence and
//! the warnings, behind one entry point, [`align_default`].
//!
//! The choice is typed: [`TimeChoice`] says what was asked for or what `auto` compared (the
//! residual scales, the [`Verdict`]); [`Warning`] says why a result may be untrustworthy, with
//! its evidence as numbers; refusals are [`CoreError`]'s kinds (no overlap, too few points, a
//! track without a scale). Front ends turn them into words with `Display` and decide on the
//! values.
//!
//! ```
//! use viewsync_core::epipolar::{align_default, DefaultParams, TimeModel};
//! use viewsync_core::seq::Sequence;
//! # fn main() -> Result<(), viewsync_core::CoreError> {
//! // Six points of a turning body, seen by two cameras; B runs 4 frames behind A.
//! let view = |shift: f64, tilt: f64| -> Sequence {
//!     let mut xy = Vec::new();
//!     for f in 0..80 {
//!         let t = (f as f64 - shift) * 0.08;
//!         for p in 0..6 {
//!             let (u, z) = (p as f64, 5.0 + (p as f64 * 0.7).sin());
//!             let (x, y) = ((u * 1.3 + t).sin() * 2.0 + 0.4 * t, (u * 0.9 + 2.0 * t).cos());
//!             let xr = x * tilt.cos() + z * tilt.sin();
//!             let zr = -x * tilt.sin() + z * tilt.cos() + 4.0;
//!             xy.push([300.0 * xr / zr + 320.0, 300.0 * y / zr + 240.0]);
//!         }
//!     }
//!     Sequence::new(6, xy, None).unwrap()
//! };
//! let (a, b) = (view(0.0, 0.0), view(4.0, 0.5));
//! let points: Vec<String> = (0..6).map(|p| format!("p{p}")).collect();
//! let out = align_default(&a, &b, &[], &[], &points, &DefaultParams::default())?;
//! let time = out.geometry.time.expect("several points: a time model");
//! assert_eq!(time.model, TimeModel::Affine);
//! assert!((time.offset - 4.0).abs() < 0.5, "{}", time.offset);
//! # Ok(())
//! # }
//! ```
use super::*;
use crate::geometry::CameraModel;
use crate::units::{distance_to_units, f_to_units, ViewUnits};

mod choice;
pub use choice::*;
mod output;
use output::*;
pub use output::{COPLANAR_CONFIDENCE, FEW_FRAMES, LOW_CONFIDENCE};
mod overlap;
use overlap::*;
mod warning;
pub use warning::Warning;

/// The default method's own parameters: DTW on a robust sub-frame epipolar cost with the
/// geometry re-estimated from the path, a temporal prior, a smooth warp and sub-frame timing;
/// works without anchors when frames have several points.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Epipolar {
    /// The temporal prior `κ`: penalty `κ c²` per non-diagonal step (`c` the noise scale).
    pub prior: f64,
    /// The warp on noisy tracks.
    pub warp: Warp,
    /// A Sakoe–Chiba band (frames of B) around the straight diagonal.
    pub band: Option<f64>,
    /// The time model.
    pub time: TimeModel,
    /// The shortest overlap accepted, as a fraction of the shorter track (affine time).
    pub min_overlap: f64,
    /// Alternations of path and geometry at most (the `+iterN` label; [`MAX_ITERATIONS`] by
    /// default).
    pub iterations: usize,
    /// Starting warps tried without anchors (the `+startsN` label; the first N of
    /// [`START_SLOPES`], all by default).
    pub starts: usize,
}

impl Default for Epipolar {
    fn default() -> Self {
        Self {
            prior: DEFAULT_PENALTY,
            warp: Warp::Smooth,
            band: None,
            time: TimeModel::Auto,
            min_overlap: DEFAULT_MIN_OVERLAP,
            iterations: MAX_ITERATIONS,
            starts: START_SLOPES.len(),
        }
    }
}

/// What [`align_default`] is run with: the method's parameters and the problem's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct DefaultParams {
    /// The method's own parameters.
    pub method: Epipolar,
    /// The shorter sequence is an excerpt of the longer (open ends, no time model).
    pub subsequence: bool,
    /// The camera model.
    pub camera: CameraModel,
    /// B frames per A frame from the tracks' frame rates, when both are known: the affine
    /// search's one candidate rate.
    pub rate: Option<f64>,
    /// Threads (the result does not depend on them).
    pub par: Par,
    /// The continuity repair of label swaps compares a point with where it was last seen only
    /// when that was at most this many frames before (`None`: however long ago). Tracks
    /// resampled from frame times set it: a run of dropped frames is a hole the motion crossed.
    pub continuity_gap: Option<usize>,
}

/// What [`align_default`] found.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct DefaultOutput {
    /// The path in frame indices, with its local costs.
    pub alignment: Alignment,
    /// The geometry, the time model, the confidence and the warnings.
    pub geometry: Geometry,
    /// Per frame of A, its sub-frame time in B (`NaN` outside the overlap).
    pub times: Vec<f64>,
}

/// What the default method estimated besides the path.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The fundamental matrix in the tracks' coordinates, `ãᵀ F b̃ = 0` (a in A, b in B), unit
    /// Frobenius norm.
    pub f: Matrix3<f64>,
    /// Fraction of the path's point pairs within 3 noise scales of their epipolar lines.
    pub inlier_ratio: f64,
    /// Estimated noise scale, in the tracks' units (pixels for tracks in pixels; the geometric
    /// mean of the two views' units).
    pub scale_px: f64,
    /// Scale of the DTW cost (residuals at integer frames), in the tracks' units.
    pub cell_scale_px: f64,
    /// Alternations until the path stopped changing.
    pub iterations: usize,
    /// Overall confidence in 0..1, meant to rise with the share of frames timed within 1 frame
    /// (docs/eval.md, "Reliability"). An affine fit: the probability that its line is within
    /// 1 frame (its standard error, widened by a consistent warp's departure from the line),
    /// times its unambiguity and inlier ratio. A free warp: the inlier ratio times
    /// `exp(−r / r₀)`, `r` the frames' median timing standard error times the residual scale
    /// against the view's spread, discounted when the residuals are large against the tracks'
    /// own noise.
    pub confidence: f64,
    /// Mean truncated (at 6 px) squared Sampson distance of the path's point pairs and the
    /// anchors under F: how well one epipolar geometry explains the whole alignment, comparable
    /// between alignments (recognition ranks by it).
    pub objective: f64,
    /// The time model used, when one was chosen (several points, no excerpt).
    pub time: Option<TimeFit>,
    /// Frames of B whose left/right labels were swapped back.
    pub repaired: usize,
    /// Why the result may be untrustworthy (overlap short, timing ambiguous, …).
    pub warnings: Vec<Warning>,
    /// Levels of halved tracks the first path came from on a long input (0: the whole grid
    /// was aligned; see [`coarse_to_fine_path`]).
    pub coarse_levels: usize,
    /// The geometry in the working pixels the method ran in (`None` only inside the method).
    pub working: Option<Working>,
    /// Per frame of A, the standard error (frames of B) of its time from that frame's points
    /// alone ([`timing_information`]): infinite where no point moves
    /// across its epipolar line, `NaN` outside the overlap.
    pub timing_se: Vec<f64>,
}

/// The geometry in working pixels ([`crate::units`]): what the path was found with.
#[derive(Debug, Clone, PartialEq)]
pub struct Working {
    /// A's and B's units: working pixels are `(x − center) · scale`.
    pub units: [ViewUnits; 2],
    /// F between working pixels, `ãᵀ F b̃ = 0`.
    pub f: Matrix3<f64>,
    /// The DTW cost's scale, working pixels.
    pub cell_scale_px: f64,
}

/// How B's time was modelled.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeFit {
    /// `Affine` or `Warp` (what was used).
    pub model: TimeModel,
    /// Affine: B's index at A's index 0 (`NaN` for a warp).
    pub offset: f64,
    /// Affine: B frames per A frame.
    pub rate: f64,
    /// Affine: standard error of the offset, frames.
    pub offset_se: f64,
    /// Why this model.
    pub choice: TimeChoice,
}

/// The default method: B's frames timed against A's.
///
/// `a` and `b` hold the points both tracks share, paired by index, in the tracks' own units;
/// `anchors_a`/`anchors_b` are optional correspondences (empty for none); `points` are the
/// points' names (left/right pairs are repaired as groups, see [`swap_groups`]).
///
/// With several points (or the affine model asked for) B's time is first fitted as an affine
/// function of A's with open ends; `auto` then runs the free warp on the overlap and keeps it
/// only when it explains the data clearly better ([`AUTO_WARP_MARGIN`]). Left/right label swaps
/// of B are repaired against A under the chosen timing, and the chosen model refitted.
///
/// The method runs in working pixels ([`crate::units`]): each view's median point at the
/// origin and its spread scaled to [`WORKING_SPREAD_PX`](crate::units::WORKING_SPREAD_PX), so
/// that its pixel scales hold for coordinates in any units. F and the noise scales are given
/// back in the tracks' units.
pub fn align_default(
    a: &Sequence,
    b: &Sequence,
    anchors_a: &[[f64; 2]],
    anchors_b: &[[f64; 2]],
    points: &[String],
    params: &DefaultParams,
) -> Result<DefaultOutput, CoreError> {
    let units = |track: &'static str, s: &Sequence, an: &[[f64; 2]]| {
        ViewUnits::of(s, an).map_err(|source| CoreError::Units { track, source })
    };
    let (ua, ub) = (units("A", a, anchors_a)?, units("B", b, anchors_b)?);
    let (a_w, b_w) = (ua.apply(a), ub.apply(b));
    let anchors: Vec<([f64; 2], [f64; 2])> = anchors_a
        .iter()
        .zip(anchors_b)
        .map(|(&p, &q)| (ua.to_working(p), ub.to_working(q)))
        .collect();
    let to_units = distance_to_units(1.0, &ua, &ub);
    let (alignment, mut g, times) = run_working(&a_w, &b_w, &anchors, points, params, to_units)?;
    g.working = Some(Working {
        units: [ua, ub],
        f: g.f,
        cell_scale_px: g.cell_scale_px,
    });
    g.f = f_to_units(&g.f, &ua, &ub);
    g.scale_px *= to_units;
    g.cell_scale_px *= to_units;
    if !anchors_a.is_empty() && params.camera == CameraModel::Perspective {
        coplanar_anchors(anchors_a, anchors_b, &mut g);
    }
    few_frames(&times, &mut g);
    Ok(DefaultOutput {
        alignment,
        geometry: g,
        times,
    })
}

impl Geometry {
    /// The warnings, and a low confidence ([`LOW_CONFIDENCE`]) said when no specific cause was
    /// found.
    pub fn all_warnings(&self) -> Vec<Warning> {
        let mut w = self.warnings.clone();
        if self.confidence < LOW_CONFIDENCE && w.is_empty() {
            w.push(Warning::LowConfidence {
                confidence: self.confidence,
            });
        }
        w
    }
}

/// [`align_default`] in working pixels; `to_units` converts a working distance to the tracks'
/// units (for the reasons given).
fn run_working(
    a_w: &Sequence,
    b_w: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    points: &[String],
    p: &DefaultParams,
    to_units: f64,
) -> Result<(Alignment, Geometry, Vec<f64>), CoreError> {
    let (e, rate, par) = (&p.method, p.rate, p.par);
    let (n, m) = (a_w.len(), b_w.len());
    // The tracks' own frame-to-frame noise: the swap repair's jump threshold, and what a free
    // warp's residuals are held against in its confidence.
    let noise = match par {
        Par::Seq => [track_noise(a_w), track_noise(b_w)],
        Par::Rayon(_) => par
            .install(|| rayon::join(|| track_noise(a_w), || track_noise(b_w)))
            .into(),
    };
    let params = EpipolarParams {
        penalty: e.prior,
        band: e.band,
        ends: if p.subsequence {
            Ends::excerpt(n, m)
        } else {
            Ends::Fixed
        },
        model: p.camera,
        smooth_warp: e.warp == Warp::Smooth,
        max_iterations: e.iterations,
        starts: e.starts,
        par,
    };
    // Long recordings: the affine search coarse to fine (the whole search tries every offset at
    // every candidate rate, minutes beyond this length).
    let long = n + m > AUTO_AFFINE_MAX_FRAMES;
    let timed = !p.subsequence
        && e.time != TimeModel::Warp
        && e.band.is_none()
        && (e.time == TimeModel::Affine || points.len() >= MIN_POINTS_ANCHOR_FREE);
    if !timed {
        let (_, r) = align_epipolar(a_w, b_w, anchors, &params)?;
        let asked = (e.time == TimeModel::Warp).then_some(TimeFit {
            model: TimeModel::Warp,
            offset: f64::NAN,
            rate: f64::NAN,
            offset_se: f64::NAN,
            choice: TimeChoice::WarpAsked,
        });
        return Ok(warp_output((a_w, b_w), r, asked, 0, Vec::new(), noise, None));
    }
    let groups = swap_groups(points);
    let aparams = AffineParams {
        min_overlap: e.min_overlap,
        model: p.camera,
        // Frame rates that both tracks know leave one candidate rate: their ratio (the fine
        // search still frees it within a clock drift).
        rates: rate.into_iter().collect(),
        par,
        ..AffineParams::default()
    };
    // Swaps within each track first (continuity), so the search sees the right labels.
    let jump = |noise: f64| SWAP_JUMP_SCALES * noise.max(SWAP_MIN_JUMP_PX);
    let (a_px, fixed_a) = repair_swaps_continuity(a_w, &groups, jump(noise[0]), p.continuity_gap);
    let (mut b_px, fixed_b) = repair_swaps_continuity(b_w, &groups, jump(noise[1]), p.continuity_gap);
    let continuity = fixed_a.len() + fixed_b.len();
    let mut repaired = Vec::new();
    // A long input's first round, where the second starts from.
    let mut long_start = None;
    // Two rounds: fit, repair under the fit, refit (a second repair rarely finds more).
    for round in 0..2 {
        let inputs = epipolar_inputs_with(&a_px, &b_px, par);
        // The fit's diagnostics (standard errors, ambiguity) wait until it is kept: a first
        // round that repairs, or a warp chosen instead, discards it.
        let search = if long {
            search_affine_time_long_from(&inputs.a, &inputs.b, &aparams, long_start.as_ref())?
        } else {
            search_affine_time(&inputs.a, &inputs.b, &aparams)?
        };
        let fit = search.fit().clone();
        // A long input's pieces: the farthest one's offset from the line.
        let departure = search.departures().iter().map(|d| d.1.abs()).fold(0.0, f64::max);
        // auto: the free warp over both whole tracks (full overlap, today's default) and, when
        // the affine overlap is partial, over that overlap. A partial overlap is accepted only
        // when the full-overlap warp explains the data clearly worse than the affine fit; then
        // affine against the warp on the overlap, by the same margin.
        let (warp, why) = if e.time == TimeModel::Auto && long {
            // Long: no free warp over every frame to compare with (it costs more than the
            // search); the pieces' offsets are the evidence. Far from their line, the warp.
            if departure > AUTO_WARP_FRAMES {
                let (_, rf) = align_epipolar(&a_px, &b_px, anchors, &params)?;
                let tf = rf.times.clone();
                (Some((rf, tf)), Some(Verdict::WarpDeparts))
            } else {
                (None, None)
            }
        } else if e.time == TimeModel::Auto {
            let (_, rf) = align_epipolar(&a_px, &b_px, anchors, &params)?;
            let tf = rf.times.clone();
            // A warp whose residuals are within the tracks' own noise fits the motion, not the
            // points' systematic errors: a smaller margin is then evidence of a change of tempo.
            let clearly = |worse: f64, better: f64| {
                let margin = if consistency_ratio(better, noise) <= AUTO_INCONSISTENT {
                    AUTO_WARP_MARGIN_CONSISTENT
                } else {
                    AUTO_WARP_MARGIN
                };
                worse > (1.0 + margin) * better
            };
            // Residuals far above the tracks' own noise are systematic errors of the points,
            // which a free warp over the whole tracks partly fits, ends forced to match
            // included: there its fit is no evidence against the affine fit's partial overlap,
            // unless it fits far better than systematic errors explain (AUTO_SYSTEMATIC_MAX):
            // then the affine overlap is the line's, not the data's (a generated non-linear
            // warp, rate 1.43, fitted by a line at rate 1 over a third of the frames, issue 33).
            let partial_evident = rf.scale_px > (1.0 + AUTO_PARTIAL_MARGIN) * fit.scale_px
                || (consistency_ratio(rf.scale_px, noise) > AUTO_INCONSISTENT
                    && fit.scale_px <= AUTO_SYSTEMATIC_MAX * rf.scale_px);
            // A warp whose residuals are far above the tracks' own noise fits the points'
            // systematic errors: fitting better (by less than AUTO_SYSTEMATIC_MAX) is evidence
            // of a change of tempo only when it also leaves the line by more than
            // AUTO_WARP_FRAMES or its rate by AUTO_WARP_RATE (real cameras of one event: a warp
            // 30 % better within a frame or two of the right line, issue 33).
            let tempo = |scale: f64, times: &[f64]| {
                consistency_ratio(scale, noise) <= AUTO_INCONSISTENT
                    || fit.scale_px > AUTO_SYSTEMATIC_MAX * scale
                    || crate::stats::median(&departures(&fit, times)).is_some_and(|d| d > AUTO_WARP_FRAMES)
                    || times_rate(times).is_some_and(|r| (r / fit.time.rate - 1.0).abs() > AUTO_WARP_RATE)
            };
            if span(&fit, n, m) == (0, n - 1, 0, m - 1) || !partial_evident {
                let partial = span(&fit, n, m) != (0, n - 1, 0, m - 1);
                let why = if partial {
                    Some(Verdict::FullOverlapKept)
                } else if clearly(fit.scale_px, rf.scale_px) && tempo(rf.scale_px, &tf) {
                    Some(Verdict::WarpClearlyBetter)
                } else if departs(&fit, &tf, rf.scale_px) {
                    Some(Verdict::WarpDeparts)
                } else {
                    None
                };
                (Some((rf, tf)), why)
            } else {
                let crop = warp_on_overlap(&a_px, &b_px, anchors, &params, &fit)?;
                let why = if clearly(fit.scale_px, crop.0.scale_px) && tempo(crop.0.scale_px, &crop.1) {
                    Some(Verdict::WarpClearlyBetter)
                } else if departs(&fit, &crop.1, crop.0.scale_px) {
                    Some(Verdict::WarpDeparts)
                } else {
                    None
                };
                // The warp chosen (on the affine overlap, as the decision) then covers the
                // overlap it finds itself, where that fits about as well and plausibly: the
                // affine overlap is the line's, and a warp that departs from the line has its
                // own ends.
                let affine = span(&fit, n, m);
                let crop = match (why, overlap_shape(affine, n, m)) {
                    (Some(_), Some(shape)) => match warp_own_overlap(&a_px, &b_px, anchors, &params, affine, shape) {
                        Ok(own)
                            if own.0.scale_px <= (1.0 + OWN_OVERLAP_MARGIN) * crop.0.scale_px
                                && plausible_own(&own.1, &fit, e.min_overlap * n.min(m) as f64) =>
                        {
                            own
                        }
                        _ => crop,
                    },
                    _ => crop,
                };
                (Some(crop), why)
            }
        } else {
            (None, None)
        };
        let use_warp = why.is_some();
        let pieces = search.departures().len();
        let choice = match &warp {
            None if long && e.time == TimeModel::Auto => TimeChoice::Long {
                frames: n + m,
                pieces,
                departure,
            },
            None => TimeChoice::AffineAsked { rate_given: rate },
            Some(_) if long => TimeChoice::LongNotLine {
                frames: n + m,
                departure,
            },
            Some((r, _)) => TimeChoice::Compared {
                affine_scale: fit.scale_px * to_units,
                warp_scale: r.scale_px * to_units,
                verdict: why.unwrap_or(Verdict::AffineFits),
                rate_given: rate,
            },
        };
        // B's frame j → A's time, under the chosen model, for the repair.
        let times_warp = warp.as_ref().map(|(r, t)| (r.f, t.clone(), r.scale_px));
        let (f, a_time_of_b, scale): (Matrix3<f64>, TimeOfB, f64) = match (&times_warp, use_warp) {
            (Some((f, times, sc)), true) => {
                let t = times.clone();
                (*f, Box::new(move |j| invert_times(&t, j as f64)), *sc)
            }
            _ => {
                let tm = fit.time;
                (
                    fit.f,
                    Box::new(move |j| Some((j as f64 - tm.offset) / tm.rate)),
                    fit.scale_px,
                )
            }
        };
        if round == 0 && !groups.is_empty() && !use_warp {
            let (fixed, changed) = repair_swaps(&inputs.a, &b_px, &f, &*a_time_of_b, &groups, scale);
            if !changed.is_empty() {
                b_px = fixed;
                repaired = changed;
                long_start = search.long_start();
                continue;
            }
        }
        let mut warnings = Vec::new();
        // The overlap of the answer given: the affine fit's, or the warp's (both whole tracks,
        // or the crop it was run on), never the rejected fit's.
        let overlap_a = match (&warp, use_warp) {
            (Some((_, t)), true) => {
                let inside: Vec<usize> = (0..n).filter(|&i| t.get(i).is_some_and(|x| x.is_finite())).collect();
                inside.first().zip(inside.last()).map_or(0, |(a, b)| b - a + 1)
            }
            _ => fit.overlap.1 - fit.overlap.0 + 1,
        };
        let short = overlap_a as f64 / n.min(m) as f64;
        if short < SHORT_OVERLAP {
            warnings.push(Warning::OverlapShort { fraction: short });
        }
        if use_warp {
            if long {
                warnings.push(Warning::NotAffine {
                    strays_frames: departure,
                });
            }
            let (r, _) = warp.expect("warp chosen");
            let time = TimeFit {
                model: TimeModel::Warp,
                offset: f64::NAN,
                rate: f64::NAN,
                offset_se: f64::NAN,
                choice,
            };
            // Kept only for straying from the line: its margin over the line's residual scale.
            let strayed = matches!(why, Some(Verdict::WarpDeparts)).then(|| fit.scale_px / r.scale_px - 1.0);
            return Ok(warp_output(
                (&a_px, &b_px),
                r,
                Some(time),
                continuity + repaired.len(),
                warnings,
                noise,
                strayed,
            ));
        }
        // A warp that fits the motion (residuals within the tracks' noise) and strays from the
        // line says the line may be wrong by about as much: its deviation joins the error. Only
        // where both views observe: across a hole in either the warp is free to wander.
        let strays = warp
            .as_ref()
            .filter(|(r, _)| consistency_ratio(r.scale_px, noise) <= AUTO_INCONSISTENT)
            .map_or(0.0, |(_, t)| {
                rms_departure(&fit, &observed_times(&fit, t, &a_px, &b_px))
            });
        let diagnosed = search.diagnose();
        return affine_output(
            &a_px,
            &b_px,
            &diagnosed,
            strays,
            choice,
            continuity + repaired.len(),
            warnings,
        );
    }
    unreachable!("the second round always returns")
}
