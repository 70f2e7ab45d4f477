//! `viewsync coach`: where a trainee differs from a master (the paper's sec. 3.4, Figs. 10–11).
//!
//! The trainee is aligned to the master (view-invariantly). From the warping path: for every
//! trainee frame `j`, the master time `m(j)` and the speed ratio `r(j) = dm/dj` over
//! ±[`SPEED_RADIUS`] frames: the trainee *pauses* where `r < PAUSE_RATIO` (each paused run then
//! grown while the master does not advance from one trainee frame to the next, which puts its
//! ends where the master starts moving again); the tempo comes from the sub-frame mapping: the
//! trainee is *slower* where its ratio is below `SLOWER_RATIO`, *faster* above `FASTER_RATIO`.
//! From the geometry: every trainee point's distance to the epipolar line of the master's point
//! at the master time that the whole body fits best (searched between the path's time and the
//! mapping's, residuals truncated so that one deviating point cannot choose it); a point
//! *deviates* where its residual, smoothed over 5 frames, exceeds [`DEVIATION_SCALES`] robust
//! noise scales (and [`DEVIATION_MIN_PX`], in working pixels); a deviation spans the frames around such a peak
//! that stay above [`HYSTERESIS`] of the threshold. A single epipolar geometry explains every
//! point that moves as the master's does, so a residual well above the noise is a different
//! movement — except one along the epipolar line, which no two-view residual can see.
use crate::{AlignOutput, Aligner, Error};
use serde::Serialize;
use viewsync_core::geometry::sampson;
use viewsync_core::seq::Sequence;
use viewsync_core::stats::upper_median;
use viewsync_core::units::distance_to_units;
use viewsync_types::{Anchors, Track};

/// Half-width (frames) of the central difference that finds pauses on the path: wide enough
/// that the one master step a 0.05× pause takes every ~20 frames does not break it.
pub const SPEED_RADIUS: usize = 3;
/// Half-width (frames) of the central difference of the sub-frame mapping for the tempo.
pub const TEMPO_RADIUS: usize = 3;
/// Below this speed ratio the trainee pauses.
pub const PAUSE_RATIO: f64 = 0.25;
/// Below this the trainee is slower.
pub const SLOWER_RATIO: f64 = 0.8;
/// Above this the trainee is faster.
pub const FASTER_RATIO: f64 = 1.25;
/// Segments shorter than this (frames) are not reported.
pub const MIN_SEGMENT: usize = 5;
/// A residual this many robust scales above the median is a deviation (10: measured with
/// `viewsync coach --evaluate`, 6 and 8 flagged unaltered trainees twice as often).
pub const DEVIATION_SCALES: f64 = 10.0;
/// …and at least this many working pixels ([`viewsync_core::units`]).
pub const DEVIATION_MIN_PX: f64 = 4.0;
/// The time each trainee frame is compared at is searched in steps of this (master frames)…
const TIME_FIT_STEP: f64 = 0.1;
/// …from this much before the earlier of the path's and the mapping's times to this much after
/// the later.
const TIME_FIT_MARGIN: f64 = 0.5;
/// Residuals are truncated at this many geometry noise scales in that search.
const TIME_FIT_TRUNCATION_SCALES: f64 = 3.0;
/// A deviation extends over the frames around its peak whose level stays above this fraction
/// of the threshold.
pub const HYSTERESIS: f64 = 0.5;

/// A speed segment (trainee frames, inclusive).
#[derive(Debug, Clone, Serialize, PartialEq)]
#[non_exhaustive]
pub struct SpeedSegment {
    /// First trainee frame.
    pub start: i64,
    /// Last trainee frame.
    pub end: i64,
    /// Mean speed ratio (master frames per trainee frame); absent for pauses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
}

/// A deviation segment.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[non_exhaustive]
pub struct Deviation {
    /// First trainee frame.
    pub start: i64,
    /// Last trainee frame.
    pub end: i64,
    /// Peak residual over the noise scale.
    pub score: f64,
    /// Points by mean residual in the segment, most different first (those above threshold).
    pub points: Vec<String>,
}

/// The report (`report.json`).
#[derive(Debug, Clone, Serialize)]
#[non_exhaustive]
pub struct Report {
    /// Trainee pauses.
    pub pauses: Vec<SpeedSegment>,
    /// Trainee slower than the master.
    pub slower: Vec<SpeedSegment>,
    /// Trainee faster.
    pub faster: Vec<SpeedSegment>,
    /// Movements that differ.
    pub deviations: Vec<Deviation>,
    /// Plain-language findings.
    pub findings: Vec<String>,
    /// Per point: median residual over the whole trainee sequence, in the tracks' units (px for
    /// tracks in pixels).
    pub per_point: Vec<(String, f64)>,
    /// The robust residual scale the threshold is built on, in the tracks' units.
    pub noise_px: f64,
    /// Frame rate used for durations in the findings.
    pub fps: f64,
}

/// Everything needed to draw the report.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Analysis {
    /// The report.
    pub report: Report,
    /// The alignment (master = A, trainee = B).
    pub alignment: AlignOutput,
    /// Per trainee frame: master time.
    pub master_time: Vec<f64>,
    /// Per trainee frame: speed ratio.
    pub ratio: Vec<f64>,
    /// Per trainee frame: the largest smoothed point residual over the threshold (1 = threshold).
    pub deviation_level: Vec<f64>,
}

fn segments(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < flags.len() {
        if !flags[k] {
            k += 1;
            continue;
        }
        let s = k;
        while k < flags.len() && flags[k] {
            k += 1;
        }
        if k - s >= MIN_SEGMENT {
            out.push((s, k - 1));
        }
    }
    out
}

/// The upper median of the finite values, 0 when there are none (no residual, no deviation).
fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    upper_median(&v).unwrap_or(0.0)
}

/// The fewest frames of either performance a comparison accepts: a pause, a tempo change or a
/// deviation needs a few frames on both sides to be seen (a 2-frame master "paused for 3.3 s").
pub const MIN_COACH_FRAMES: usize = 10;

/// Compares the trainee with the master (`fps` for durations in the findings).
pub fn coach(
    master: &Track,
    trainee: &Track,
    anchors: Option<&Anchors>,
    aligner: &Aligner,
    fps: f64,
) -> Result<Analysis, Error> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::options("fps", format!("must be a positive number, got {fps}")));
    }
    for (who, t) in [("master", master), ("trainee", trainee)] {
        if t.len() < MIN_COACH_FRAMES {
            return Err(Error::TooFew(format!(
                "the {who} has {} frame(s): a comparison needs at least {MIN_COACH_FRAMES} of each (fewer show no pause, tempo or movement)",
                t.len()
            )));
        }
    }
    let out = aligner.align(master, trainee, anchors)?;
    let g = out
        .geometry
        .as_ref()
        .ok_or_else(|| Error::Unsupported("coaching needs the epipolar method (the default)".into()))?
        .clone();
    let n_t = trainee.len();
    // Master time of each trainee frame: the mean master frame of the path's cells in its column.
    // The path, not the smoothed sub-frame mapping: a pause is a run of one master frame against
    // many trainee frames, which the mapping's smoothness prior would spread out.
    let mut sum = vec![0.0; n_t];
    let mut cnt = vec![0.0; n_t];
    for &(i, j) in &out.alignment.path {
        sum[j] += master.frames[i] as f64;
        cnt[j] += 1.0;
    }
    let master_time: Vec<f64> = sum
        .iter()
        .zip(&cnt)
        .map(|(s, c): (&f64, &f64)| s / c.max(1.0))
        .collect();
    let speed = |mt: &[f64], radius: usize| -> Vec<f64> {
        (0..n_t)
            .map(|j| {
                let lo = j.saturating_sub(radius);
                let hi = (j + radius).min(n_t - 1);
                let dt = (trainee.frames[hi] - trainee.frames[lo]) as f64;
                if dt > 0.0 {
                    (mt[hi] - mt[lo]) / dt
                } else {
                    1.0
                }
            })
            .collect()
    };
    // Pauses from the path (sharp); tempo from the sub-frame mapping, whose speed is not
    // quantised to the path's half-frame steps.
    let pause_ratio = speed(&master_time, SPEED_RADIUS);
    let smooth_time = crate::sync::invert(&out.mapping, &trainee.frames);
    let ratio = speed(&smooth_time, TEMPO_RADIUS);
    let seg_out = |flags: Vec<bool>, with_ratio: bool| -> Vec<SpeedSegment> {
        segments(&flags)
            .into_iter()
            .map(|(s, e)| SpeedSegment {
                start: trainee.frames[s],
                end: trainee.frames[e],
                ratio: with_ratio.then(|| ratio[s..=e].iter().sum::<f64>() / (e - s + 1) as f64),
            })
            .collect()
    };
    let mut paused: Vec<bool> = pause_ratio.iter().map(|&r| r < PAUSE_RATIO).collect();
    // A slow pause still advances the master by a frame now and then: the path's single step
    // inside it must not split it, and its ends are where the master starts moving again.
    // Grow each paused run while the master does not advance from one trainee frame to the next.
    for _ in 0..n_t {
        let mut changed = false;
        for j in 0..n_t {
            if paused[j] {
                continue;
            }
            let left = j > 0 && paused[j - 1] && master_time[j] - master_time[j - 1] < 0.5;
            let right = j + 1 < n_t && paused[j + 1] && master_time[j + 1] - master_time[j] < 0.5;
            if left || right {
                paused[j] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let pauses = seg_out(paused.clone(), false);
    let slower = seg_out(
        ratio
            .iter()
            .zip(&paused)
            .map(|(&r, &p)| !p && r < SLOWER_RATIO)
            .collect(),
        true,
    );
    let faster = seg_out(ratio.iter().map(|&r| r > FASTER_RATIO).collect(), true);
    // Residuals: trainee point j vs the master's point interpolated at m(j), under F.
    let names: Vec<String> = master
        .points
        .iter()
        .filter(|p| trainee.point_index(p).is_some())
        .cloned()
        .collect();
    let seq = |t: &Track, name: &str| -> Sequence {
        let p = t.point_index(name).expect("shared point");
        Sequence::single_point(&(0..t.len()).map(|f| t.at(f, p)).collect::<Vec<_>>())
    };
    let master_frame0 = master.frames[0] as f64;
    let (mseqs, tseqs): (Vec<Sequence>, Vec<Sequence>) =
        names.iter().map(|n| (seq(master, n), seq(trainee, n))).unzip();
    // Residuals in working pixels (the units taken out, as the alignment ran), so that the
    // floors below hold in any units; reported in the tracks' units.
    let w = g
        .working
        .clone()
        .ok_or_else(|| Error::Unsupported("an epipolar alignment without its working units".into()))?;
    let [ua, ub] = w.units;
    let to_units = distance_to_units(1.0, &ua, &ub);
    let resid_at = |p: usize, j: usize, t: f64| -> f64 {
        let a = mseqs[p].interpolate(0, t - master_frame0);
        let b = tseqs[p].frame(j)[0];
        if a[0].is_finite() && b[0].is_finite() {
            sampson(&w.f, ua.to_working(a), ub.to_working(b))
        } else {
            f64::NAN
        }
    };
    // The master time each trainee frame is compared at: the path's time (sharp at pauses) and
    // the sub-frame mapping's (smooth, not quantised) bracket it; take the time in between that
    // the whole body fits best (truncated, so the one point that moves differently does not pick
    // its own time).
    let tau = TIME_FIT_TRUNCATION_SCALES * (g.scale_px / to_units).max(0.1);
    let fit_time: Vec<f64> = (0..n_t)
        .map(|j| {
            let (lo, hi) = (
                master_time[j].min(smooth_time[j]) - TIME_FIT_MARGIN,
                master_time[j].max(smooth_time[j]) + TIME_FIT_MARGIN,
            );
            let steps = ((hi - lo) / TIME_FIT_STEP).ceil() as usize;
            (0..=steps)
                .map(|k| lo + k as f64 * TIME_FIT_STEP)
                .map(|t| {
                    let e: f64 = (0..names.len())
                        .map(|p| resid_at(p, j, t))
                        .filter(|d| d.is_finite())
                        .map(|d| (d * d).min(tau * tau))
                        .sum();
                    (t, e)
                })
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map_or(master_time[j], |b| b.0)
        })
        .collect();
    let resid: Vec<Vec<f64>> = (0..names.len())
        .map(|p| (0..n_t).map(|j| resid_at(p, j, fit_time[j])).collect())
        .collect();
    // Smoothed over 5 frames (a median: one glitch is not a deviation).
    let smooth: Vec<Vec<f64>> = resid
        .iter()
        .map(|r| {
            (0..n_t)
                .map(|j| median(r[j.saturating_sub(2)..(j + 3).min(n_t)].to_vec()))
                .collect()
        })
        .collect();
    let all: Vec<f64> = smooth.iter().flatten().copied().collect();
    let med = median(all.clone());
    let mad = 1.4826 * median(all.iter().map(|x| (x - med).abs()).collect());
    let noise_px = mad.max(0.1);
    let thr = (med + DEVIATION_SCALES * noise_px).max(DEVIATION_MIN_PX);
    let level: Vec<f64> = (0..n_t)
        .map(|j| {
            smooth
                .iter()
                .map(|r| r[j])
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max)
                / thr
        })
        .collect();
    // Hysteresis: a deviation is a run above HYSTERESIS of the threshold that reaches the
    // threshold somewhere (its ramps belong to it, noise peaks that never reach it do not).
    let deviations: Vec<Deviation> = segments(&level.iter().map(|&l| l > HYSTERESIS).collect::<Vec<_>>())
        .into_iter()
        .filter(|&(s, e)| level[s..=e].iter().any(|&l| l > 1.0))
        .map(|(s, e)| {
            let mut pts: Vec<(String, f64)> = names
                .iter()
                .zip(&smooth)
                .map(|(n, r)| {
                    (
                        n.clone(),
                        r[s..=e].iter().filter(|v| v.is_finite()).sum::<f64>() / (e - s + 1) as f64,
                    )
                })
                .collect();
            pts.sort_by(|x, y| y.1.total_cmp(&x.1));
            let above: Vec<String> = pts.iter().filter(|p| p.1 > thr).map(|p| p.0.clone()).collect();
            Deviation {
                start: trainee.frames[s],
                end: trainee.frames[e],
                score: level[s..=e].iter().copied().fold(0.0, f64::max) * thr / noise_px,
                points: if above.is_empty() {
                    vec![pts[0].0.clone()]
                } else {
                    above
                },
            }
        })
        .collect();
    let per_point: Vec<(String, f64)> = names
        .iter()
        .zip(&resid)
        .map(|(n, r)| (n.clone(), median(r.clone()) * to_units))
        .collect();
    let secs = |s: i64, e: i64| (e - s + 1) as f64 / fps;
    let mut findings = Vec::new();
    for p in &pauses {
        findings.push(format!(
            "paused for {:.1} s at frames {}–{}",
            secs(p.start, p.end),
            p.start,
            p.end
        ));
    }
    for p in &slower {
        findings.push(format!(
            "slower than the master ({:.0}% of its speed) at frames {}–{}",
            100.0 * p.ratio.unwrap_or(1.0),
            p.start,
            p.end
        ));
    }
    for p in &faster {
        findings.push(format!(
            "faster than the master ({:.1}×) at frames {}–{}",
            p.ratio.unwrap_or(1.0),
            p.start,
            p.end
        ));
    }
    for d in &deviations {
        findings.push(format!(
            "{} differs most in frames {}–{}",
            d.points[0].replace('_', " "),
            d.start,
            d.end
        ));
    }
    if findings.is_empty() {
        findings.push("no pause, tempo change or different movement found".into());
    }
    Ok(Analysis {
        report: Report {
            pauses,
            slower,
            faster,
            deviations,
            findings,
            per_point,
            noise_px: noise_px * to_units,
            fps,
        },
        alignment: out,
        master_time,
        ratio,
        deviation_level: level,
    })
}
