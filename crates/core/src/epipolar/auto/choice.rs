//! The time model: what was asked for, and `auto`'s evidence for the one it chose, as typed
//! values ([`TimeChoice`], [`Verdict`]); the rules' thresholds and the measures they compare.
use super::*;
use std::fmt;

/// How B's time depends on A's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeModel {
    /// Chosen by the evidence: `affine` unless a free warp explains the data clearly better.
    #[default]
    Auto,
    /// `t_b = offset + rate · t_a`: cameras filming one event (a constant offset, and a rate for
    /// other frame rates or clock drift), with open ends (partial overlap).
    Affine,
    /// A free monotone warp (different performances: the paper's case).
    Warp,
}

// `--time`, `time=`, labels and reports.
viewsync_types::choice_names!(
    TimeModel,
    "time model",
    "auto, affine or warp",
    [
        ("auto", TimeModel::Auto),
        ("affine", TimeModel::Affine),
        ("warp", TimeModel::Warp)
    ]
);

/// How the default method finds its warp on noisy tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Warp {
    /// A smooth warp under a prior on changes of tempo (measured better).
    #[default]
    Smooth,
    /// DTW's path as it is (the `+dtw` label).
    Dtw,
}

// `--warp`.
viewsync_types::choice_names!(
    Warp,
    "warp",
    "smooth or dtw",
    [("smooth", Warp::Smooth), ("dtw", Warp::Dtw)]
);

/// `auto`'s verdict between the affine fit and a free warp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Verdict {
    /// The affine line stands: a free warp does not explain the data better.
    AffineFits,
    /// The affine overlap is partial, but a warp over both whole tracks fits better
    /// ([`AUTO_PARTIAL_MARGIN`]): the warp over the full overlap.
    FullOverlapKept,
    /// The warp explains the data clearly better ([`AUTO_WARP_MARGIN`]).
    WarpClearlyBetter,
    /// The warp strays from the line by more than [`AUTO_WARP_FRAMES`]: a change of tempo.
    WarpDeparts,
}

impl Verdict {
    /// True when the warp is the answer.
    pub fn uses_warp(self) -> bool {
        self != Verdict::AffineFits
    }

    fn words(self) -> &'static str {
        match self {
            Verdict::AffineFits => "a free warp does not explain the data better",
            Verdict::FullOverlapKept => "the affine overlap is partial, but a warp over both whole tracks fits better by more than 3 %: the full overlap is kept",
            Verdict::WarpClearlyBetter => "the warp explains the data clearly better",
            Verdict::WarpDeparts => "the warp strays from the line by more than 3 frames: a change of tempo",
        }
    }
}

/// Why the time model used was used.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum TimeChoice {
    /// The affine model was asked for.
    AffineAsked {
        /// The rate from the tracks' frame rates, when both are known.
        rate_given: Option<f64>,
    },
    /// The warp was asked for.
    WarpAsked,
    /// `auto` on more frames than it searches the affine model on whole
    /// ([`AUTO_AFFINE_MAX_FRAMES`]): the affine search coarse to fine, its timing the line
    /// through pieces of the overlap, kept since every piece lies within [`AUTO_WARP_FRAMES`]
    /// of it.
    Long {
        /// A's and B's frames together.
        frames: usize,
        /// Pieces of the overlap.
        pieces: usize,
        /// The farthest piece's offset from the line, frames of B.
        departure: f64,
    },
    /// `auto` on a long input whose pieces' offsets stray from their line by more than
    /// [`AUTO_WARP_FRAMES`]: the timing is not a line, so the free warp over the full overlap.
    LongNotLine {
        /// A's and B's frames together.
        frames: usize,
        /// The farthest piece's offset from the line, frames of B.
        departure: f64,
    },
    /// `auto` compared the affine fit with a free warp.
    Compared {
        /// The affine fit's residual scale, in the tracks' units.
        affine_scale: f64,
        /// The free warp's, in the tracks' units.
        warp_scale: f64,
        /// What the comparison decided.
        verdict: Verdict,
        /// The rate from the tracks' frame rates, when both are known.
        rate_given: Option<f64>,
    },
}

impl fmt::Display for TimeChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rate_given = match *self {
            TimeChoice::AffineAsked { rate_given } => {
                f.write_str("affine asked for")?;
                rate_given
            }
            TimeChoice::WarpAsked => return f.write_str("warp asked for"),
            TimeChoice::Long {
                frames,
                pieces,
                departure,
            } => {
                write!(
                    f,
                    "{frames} frames in all: the affine search coarse to fine, its {pieces} pieces within {departure:.2} frames of the line"
                )?;
                None
            }
            TimeChoice::LongNotLine { frames, departure } => {
                return write!(
                    f,
                    "{frames} frames in all: the affine search's pieces stray {departure:.1} frames from its line, so the free warp over the full overlap"
                )
            }
            TimeChoice::Compared {
                affine_scale,
                warp_scale,
                verdict,
                rate_given,
            } => {
                write!(
                    f,
                    "residual scale {affine_scale:.3} affine vs {warp_scale:.3} free warp, in the tracks' units ({})",
                    verdict.words()
                )?;
                rate_given
            }
        };
        match rate_given {
            Some(r) => write!(f, "; the affine rate from the frame rates given, {r:.5}"),
            None => Ok(()),
        }
    }
}

/// A free warp's confidence halves when its residual scale is this many times the tracks' own
/// noise: generated cases sit at 0.4–0.6, real pose tracks whose warps are wrong at 2–5
/// (docs/eval.md, "Units").
pub(super) const CONSISTENCY_HALF: f64 = 1.5;

/// The residual scale against the tracks' own frame-to-frame noise (A's and B's, their RMS).
pub(super) fn consistency_ratio(scale: f64, [na, nb]: [f64; 2]) -> f64 {
    use crate::epipolar::MIN_NOISE_PX;
    let noise = ((na * na + nb * nb) / 2.0).sqrt();
    scale
        / if noise.is_finite() {
            noise.max(MIN_NOISE_PX)
        } else {
            MIN_NOISE_PX
        }
}

/// `auto` searches the affine time model whole only when A and B have at most this many frames
/// together (about 3 minutes of each at 30 fps), coarse to fine beyond
/// ([`search_affine_time_long`]): the whole search tries every offset at every candidate rate,
/// 470 s at 30,000 + 22,000 frames (docs/eval.md).
pub const AUTO_AFFINE_MAX_FRAMES: usize = 12_000;

/// A warp that fits at least as well as the affine line and strays from it by more than this
/// (median over A's frames, frames of B) is a real change of tempo, not noise: real cameras'
/// warps wander a frame or two around the line, different performances many frames.
pub const AUTO_WARP_FRAMES: f64 = 3.0;

/// How far (frames of B) a warp's times lie from the affine line, on the frames the warp times.
pub(super) fn departures(fit: &AffineFit, warp_times: &[f64]) -> Vec<f64> {
    warp_times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, t)| (t - fit.time.at(i as f64)).abs())
        .collect()
}

/// A warp's times where they can be compared with the line: `NaN` at a frame of A without a
/// value, and where some frame of B between the line's time and the warp's, or next to either,
/// has none (a run B did not observe, or dropped: the warp crosses it unconstrained, and which
/// of the two is right there is not observed).
pub(super) fn observed_times(fit: &AffineFit, times: &[f64], a: &Sequence, b: &Sequence) -> Vec<f64> {
    let seen = |s: &Sequence, f: usize| s.frame(f).iter().any(|p| p[0].is_finite());
    let seen_b: Vec<bool> = (0..b.len()).map(|j| seen(b, j)).collect();
    let last = b.len().saturating_sub(1) as f64;
    times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let line = fit.time.at(i as f64);
            let ok = t.is_finite() && line.is_finite() && i < a.len() && seen(a, i) && {
                // No frame unseen between the two times, nor next to either: a path that
                // touches a hole is pulled into it (it costs nothing there).
                let lo = (t.min(line) - 1.0).clamp(0.0, last).floor() as usize;
                let hi = (t.max(line) + 1.0).clamp(0.0, last).ceil() as usize;
                seen_b[lo..=hi].iter().all(|&s| s)
            };
            if ok {
                t
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The RMS of [`departures`] (0 when the warp times no frame).
pub(super) fn rms_departure(fit: &AffineFit, warp_times: &[f64]) -> f64 {
    let dev = departures(fit, warp_times);
    if dev.is_empty() {
        0.0
    } else {
        (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt()
    }
}

/// True when a warp with residual scale `warp_scale` and times `warp_times` is a different
/// tempo rather than the affine fit plus noise (see [`AUTO_WARP_FRAMES`]).
pub(super) fn departs(fit: &AffineFit, warp_times: &[f64], warp_scale: f64) -> bool {
    warp_scale <= fit.scale_px
        && crate::stats::median(&departures(fit, warp_times)).is_some_and(|d| d > AUTO_WARP_FRAMES)
}

/// A line whose residual scale is more than this many times a warp's is not the right line
/// with the points' systematic errors (those cost the line 1.3 times the warp's on real
/// footage): a generated warp's telephoto case, noise-free, 7.5 times.
pub const AUTO_SYSTEMATIC_MAX: f64 = 2.0;

/// A warp whose line's rate differs from the affine fit's by more than this fraction says the
/// affine fit's rate candidate may be wrong (a 50 fps camera timed at rate 1: 17 %), whatever
/// its residuals; cameras of one event timed right sit within a few % (real late start: 4.5 %).
pub const AUTO_WARP_RATE: f64 = 0.10;

/// The slope of the least-squares line through a per-A-frame time table (`NaN` = untimed).
pub(super) fn times_rate(times: &[f64]) -> Option<f64> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, &t)| (i as f64, t))
        .unzip();
    crate::stats::line_fit(&xs, &ys).map(|(_, rate)| rate)
}

/// B's frame → A's (fractional) time, `None` outside the overlap.
pub(super) type TimeOfB = Box<dyn Fn(usize) -> Option<f64>>;

/// B's fractional frame `j` mapped back to A through a per-A-frame time table (monotone, `NaN`
/// outside the overlap).
pub(super) fn invert_times(times: &[f64], j: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, &t)| (t, i as f64))
        .collect();
    if pts.len() < 2 || j < pts[0].0 || j > pts[pts.len() - 1].0 {
        return None;
    }
    let k = pts.partition_point(|p| p.0 <= j).clamp(1, pts.len() - 1);
    let ((t0, i0), (t1, i1)) = (pts[k - 1], pts[k]);
    Some(if t1 > t0 {
        i0 + (j - t0) / (t1 - t0) * (i1 - i0)
    } else {
        i0
    })
}

/// `auto` keeps the free warp only when the affine fit's residual scale exceeds the warp's by
/// this fraction: a warp always fits noise a little better, a real change of tempo far better.
pub const AUTO_WARP_MARGIN: f64 = 0.25;
/// [`AUTO_WARP_MARGIN`] when the warp's residuals are consistent with the tracks' own noise
/// (at most 1.5 times it, `AUTO_INCONSISTENT`): generated affine cases reach 1.07 (1 and 2 px),
/// non-linear ones that kept the line 1.06–1.25 (docs/eval.md).
pub const AUTO_WARP_MARGIN_CONSISTENT: f64 = 0.10;
/// The continuity repair looks only at frames whose points jump by more than this many noise
/// scales on average: a label swap moves points by a limb's width, noise and single glitches
/// by much less.
pub(super) const SWAP_JUMP_SCALES: f64 = 8.0;
/// ... and by at least this many pixels.
pub(super) const SWAP_MIN_JUMP_PX: f64 = 1.0;
/// A partial overlap is accepted unless the warp over both whole tracks fits better than the
/// affine fit on the overlap by more than this fraction (a negative margin): frames forced to
/// match outside a true overlap make the whole-track warp worse, but its freedom fits noise a
/// little better (1.3 % on a short generated affine clip that the old +5 % rule lost).
pub const AUTO_PARTIAL_MARGIN: f64 = -0.03;
/// A warp whose residual scale is above this many times the tracks' own noise (generated cases
/// 0.4–0.6, real pose tracks 2–5) does not decide the overlap: see `run_working`.
pub(super) const AUTO_INCONSISTENT: f64 = CONSISTENCY_HALF;
/// The warp on the overlap it finds itself is kept unless its residual scale exceeds the warp's
/// on the affine overlap by more than this fraction: the longer span's ends fit a little worse
/// even when they are right (+0.2–9 % on generated excerpts whose ends it found within a frame,
/// docs/eval.md), a wrong one far worse (30×).
pub(super) const OWN_OVERLAP_MARGIN: f64 = 0.15;
/// ... and unless its line's rate leaves the affine fit's by more than this fraction (a demo
/// camera starting late: an excerpt search that matched B to a few frames of A, rate 4.4, at
/// a residual scale within the margin).
pub(super) const OWN_OVERLAP_RATE: f64 = 0.25;

/// The warp on its own overlap (`times`: A's frames in B, `NaN` outside) spans at least
/// `min_frames` of A at a rate within [`OWN_OVERLAP_RATE`] of the affine fit's.
pub(super) fn plausible_own(times: &[f64], fit: &AffineFit, min_frames: f64) -> bool {
    let inside = times.iter().filter(|t| t.is_finite()).count();
    inside as f64 >= min_frames.max(2.0)
        && times_rate(times).is_some_and(|r| (r / fit.time.rate - 1.0).abs() <= OWN_OVERLAP_RATE)
}

/// An overlap shorter than this fraction of the shorter track gets a warning.
pub(super) const SHORT_OVERLAP: f64 = 0.5;
/// A rate doubt ([`AffineFit::rate_doubt`]) above this is said in a warning.
pub(super) const RATE_DOUBT_WARN: f64 = 0.2;

/// The confidence falls to 0 when another timing (≥ 3 frames away) fits within this fraction
/// of the best.
pub(super) const AMBIGUITY_MARGIN: f64 = 0.3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_read_as_the_reports_have_always_said_them() {
        let c = TimeChoice::Compared {
            affine_scale: 1.23456,
            warp_scale: 0.5,
            verdict: Verdict::WarpDeparts,
            rate_given: Some(50.0 / 60.0),
        };
        assert_eq!(
            c.to_string(),
            "residual scale 1.235 affine vs 0.500 free warp, in the tracks' units (the warp strays from the line by more than 3 frames: a change of tempo); the affine rate from the frame rates given, 0.83333"
        );
        assert_eq!(
            TimeChoice::AffineAsked { rate_given: None }.to_string(),
            "affine asked for"
        );
        assert_eq!(TimeChoice::WarpAsked.to_string(), "warp asked for");
        assert_eq!(
            TimeChoice::Long {
                frames: 108_000,
                pieces: 8,
                departure: 0.0123
            }
            .to_string(),
            "108000 frames in all: the affine search coarse to fine, its 8 pieces within 0.01 frames of the line"
        );
        assert_eq!(
            TimeChoice::LongNotLine {
                frames: 108_000,
                departure: 7.25
            }
            .to_string(),
            "108000 frames in all: the affine search's pieces stray 7.2 frames from its line, so the free warp over the full overlap"
        );
        assert!(!Verdict::AffineFits.uses_warp());
        assert!(Verdict::FullOverlapKept.uses_warp() && Verdict::WarpClearlyBetter.uses_warp());
    }

    #[test]
    fn warnings_carry_their_evidence_and_read_as_before() {
        assert_eq!(
            Warning::OverlapShort { fraction: 0.414 }.to_string(),
            "overlap short: 41 % of the shorter track"
        );
        assert_eq!(
            Warning::FewFrames { timed: 5 }.to_string(),
            "few frames: 5 frames are timed (at least 20 give a timing to rely on)"
        );
        assert_eq!(
            Warning::Ambiguous { margin: 0.12 }.to_string(),
            "timing ambiguous: another offset fits within 12 % as well (too little or too repetitive motion)"
        );
        assert!(
            matches!(Warning::NotAffine { strays_frames: 2.0 }, Warning::NotAffine { strays_frames } if strays_frames == 2.0)
        );
    }

    #[test]
    fn time_models_parse_and_print_by_name() {
        for t in [TimeModel::Auto, TimeModel::Affine, TimeModel::Warp] {
            assert_eq!(t.to_string().parse::<TimeModel>(), Ok(t));
        }
        for w in [Warp::Smooth, Warp::Dtw] {
            assert_eq!(w.to_string().parse::<Warp>(), Ok(w));
        }
        assert!("sometimes".parse::<TimeModel>().is_err());
    }
}
