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
//! noise scales (and [`DEVIATION_MIN_PX`]); a deviation spans the frames around such a peak
//! that stay above [`HYSTERESIS`] of the threshold. A single epipolar geometry explains every
//! point that moves as the master's does, so a residual well above the noise is a different
//! movement — except one along the epipolar line, which no two-view residual can see.
use crate::align::{align, AlignOptions, AlignOutput};
use crate::AppError;
use serde::Serialize;
use viewsync_core::geometry::sampson;
use viewsync_core::seq::Sequence;
use viewsync_io::anchors::Anchors;
use viewsync_io::track::Track;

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
/// …and at least this many pixels.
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
    /// Per point: mean residual (px) over the whole trainee sequence.
    pub per_point: Vec<(String, f64)>,
    /// The robust residual scale (px) the threshold is built on.
    pub noise_px: f64,
    /// Frame rate used for durations in the findings.
    pub fps: f64,
}

/// Everything needed to draw the report.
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

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Compares the trainee with the master.
pub fn coach(
    master: &Track,
    trainee: &Track,
    anchors: Option<&Anchors>,
    opts: &AlignOptions,
    fps: f64,
) -> Result<Analysis, AppError> {
    let out = align(master, trainee, anchors, opts)?;
    let g = out
        .geometry
        .as_ref()
        .ok_or_else(|| AppError::Input("coach needs the epipolar method (the default)".into()))?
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
    let resid_at = |p: usize, j: usize, t: f64| -> f64 {
        let a = mseqs[p].interpolate(0, t - master_frame0);
        let b = tseqs[p].frame(j)[0];
        if a[0].is_finite() && b[0].is_finite() {
            sampson(&g.f, a, b)
        } else {
            f64::NAN
        }
    };
    // The master time each trainee frame is compared at: the path's time (sharp at pauses) and
    // the sub-frame mapping's (smooth, not quantised) bracket it; take the time in between that
    // the whole body fits best (truncated, so the one point that moves differently does not pick
    // its own time).
    let tau = TIME_FIT_TRUNCATION_SCALES * g.scale_px.max(0.1);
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
        .map(|(n, r)| (n.clone(), median(r.clone())))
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
            noise_px,
            fps,
        },
        alignment: out,
        master_time,
        ratio,
        deviation_level: level,
    })
}

/// A deviation found: first and last trainee frame, the first-ranked point.
pub type FoundDeviation = (i64, i64, String);

/// One evaluated case of [`evaluate`].
#[derive(Debug, Clone, Serialize)]
pub struct EvalCase {
    /// Seed.
    pub seed: u64,
    /// The injected pause was found within ±3 frames at both ends.
    pub pause_found: bool,
    /// IoU of the best reported deviation with the injected one.
    pub deviation_iou: f64,
    /// Peak of the deviation level (1 = the threshold) inside the injected deviation.
    pub peak_level: f64,
    /// The altered point was ranked first.
    pub point_first: bool,
    /// Deviations reported for the same trainee without the alteration (should be 0).
    pub false_deviations: usize,
    /// The injected pause (trainee frames, inclusive) and the pauses found.
    pub pause: ((i64, i64), Vec<(i64, i64)>),
    /// The injected deviation (trainee frames, inclusive) and the deviations found, with their
    /// first-ranked point.
    pub deviation: ((i64, i64), Vec<FoundDeviation>),
}

/// The coach evaluation: per seed, a trainee made from the master (all points) seen from
/// another viewpoint, time-warped with an injected pause, σ = `noise` px, and one point moved
/// differently for `DEV_FRAMES` frames; and the same trainee unaltered.
pub fn evaluate(
    motion: &viewsync_io::motion::Motion,
    seeds: u64,
    noise: f64,
    point: &str,
) -> Result<Vec<EvalCase>, AppError> {
    use crate::synth::{synthesize, Source, SynthOptions};
    const DEV_FRAMES: usize = 20;
    let mut out = Vec::new();
    for seed in 0..seeds {
        let base = SynthOptions {
            pause: true,
            ..SynthOptions::new(
                Source::Motion {
                    motion: motion.clone(),
                    points: Vec::new(),
                },
                500 + seed,
                noise,
            )
        };
        let plain = synthesize(&base)?;
        let (p0, p1) = plain
            .pause_frames
            .ok_or_else(|| AppError::Input("the case has no pause (clip too short)".into()))?;
        let n_b = plain.b.len();
        // The deviation sits away from the pause, in whichever half has room.
        let dev_start = if p0 > DEV_FRAMES + 10 {
            (p0 - DEV_FRAMES) / 2
        } else {
            (p1 + n_b - DEV_FRAMES) / 2
        };
        if n_b < DEV_FRAMES + 2 {
            return Err(AppError::Input(format!(
                "the clip is too short for a {DEV_FRAMES}-frame deviation"
            )));
        }
        let dev_start = dev_start.min(n_b - DEV_FRAMES - 1);
        let altered = synthesize(&SynthOptions {
            deviation: Some((point.to_string(), dev_start, DEV_FRAMES)),
            ..base
        })?;
        let opts = AlignOptions::default();
        let a = coach(&altered.a, &altered.b, None, &opts, 30.0)?;
        let pause_found = a
            .report
            .pauses
            .iter()
            .any(|s| (s.start - p0 as i64).abs() <= 3 && (s.end - p1 as i64).abs() <= 3);
        let (g0, g1) = (dev_start as i64, (dev_start + DEV_FRAMES - 1) as i64);
        let best = a
            .report
            .deviations
            .iter()
            .map(|d| {
                let inter = (d.end.min(g1) - d.start.max(g0) + 1).max(0) as f64;
                let uni = (d.end.max(g1) - d.start.min(g0) + 1) as f64;
                (inter / uni, d)
            })
            .max_by(|x, y| x.0.total_cmp(&y.0));
        let clean = coach(&plain.a, &plain.b, None, &opts, 30.0)?;
        out.push(EvalCase {
            seed,
            pause_found,
            deviation_iou: best.map_or(0.0, |b| b.0),
            peak_level: a.deviation_level[g0 as usize..=g1 as usize]
                .iter()
                .copied()
                .fold(0.0, f64::max),
            point_first: best.is_some_and(|b| b.1.points.first().is_some_and(|p| p == point)),
            false_deviations: clean.report.deviations.len(),
            pause: (
                (p0 as i64, p1 as i64),
                a.report.pauses.iter().map(|p| (p.start, p.end)).collect(),
            ),
            deviation: (
                (g0, g1),
                a.report
                    .deviations
                    .iter()
                    .map(|d| (d.start, d.end, d.points.first().cloned().unwrap_or_default()))
                    .collect(),
            ),
        });
    }
    Ok(out)
}

fn svg_err(e: impl std::fmt::Display) -> AppError {
    AppError::Plot {
        file: "report.html".into(),
        message: e.to_string(),
    }
}

/// The self-contained HTML report: findings, the warping path (Fig. 10), speed and difference
/// along the trainee's frames (Fig. 11), and the per-point breakdown; plots are inline SVG.
pub fn html(a: &Analysis, master: &str, trainee: &str) -> Result<String, AppError> {
    use plotters::prelude::*;
    crate::plot::ensure_font();
    let n = a.master_time.len();
    let mut path_svg = String::new();
    {
        let root = SVGBackend::with_string(&mut path_svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(svg_err)?;
        let mmax = a.master_time.iter().copied().fold(1.0, f64::max);
        let mut ch = ChartBuilder::on(&root)
            .caption("warping path: master time of each trainee frame", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..n as f64, 0f64..mmax)
            .map_err(svg_err)?;
        ch.configure_mesh()
            .x_desc("trainee frame")
            .y_desc("master frame")
            .draw()
            .map_err(svg_err)?;
        for p in &a.report.pauses {
            ch.draw_series(std::iter::once(Rectangle::new(
                [(p.start as f64, 0.0), (p.end as f64, mmax)],
                RGBColor(255, 200, 120).mix(0.5).filled(),
            )))
            .map_err(svg_err)?;
        }
        ch.draw_series(LineSeries::new(
            a.master_time.iter().enumerate().map(|(j, &m)| (j as f64, m)),
            RED.stroke_width(2),
        ))
        .map_err(svg_err)?;
        root.present().map_err(svg_err)?;
    }
    let mut diff_svg = String::new();
    {
        let root = SVGBackend::with_string(&mut diff_svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(svg_err)?;
        let top = a.deviation_level.iter().copied().fold(2.0, f64::max).min(10.0);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                "difference (1 = threshold) and speed ratio along the trainee",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..n as f64, 0f64..top)
            .map_err(svg_err)?;
        ch.configure_mesh().x_desc("trainee frame").draw().map_err(svg_err)?;
        ch.draw_series(LineSeries::new(
            a.deviation_level
                .iter()
                .enumerate()
                .map(|(j, &v)| (j as f64, v.min(top))),
            BLUE.stroke_width(2),
        ))
        .map_err(svg_err)?
        .label("difference")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        ch.draw_series(LineSeries::new(
            a.ratio.iter().enumerate().map(|(j, &v)| (j as f64, v.clamp(0.0, top))),
            GREEN.stroke_width(2),
        ))
        .map_err(svg_err)?
        .label("speed ratio")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN.stroke_width(2)));
        ch.draw_series(LineSeries::new([(0.0, 1.0), (n as f64, 1.0)], BLACK.mix(0.4)))
            .map_err(svg_err)?;
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(svg_err)?;
        root.present().map_err(svg_err)?;
    }
    let esc = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let findings: String = a
        .report
        .findings
        .iter()
        .map(|f| format!("<li>{}</li>", esc(f)))
        .collect();
    let mut pts = a.report.per_point.clone();
    pts.sort_by(|x, y| y.1.total_cmp(&x.1));
    let rows: String = pts
        .iter()
        .map(|(p, v)| format!("<tr><td>{}</td><td>{v:.2}</td></tr>", esc(p)))
        .collect();
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>viewsync coaching report</title>\
<style>body{{font-family:sans-serif;max-width:1350px;margin:2em auto}}.plots{{display:flex;gap:1em;flex-wrap:wrap}}td,th{{padding:2px 10px;text-align:left}}</style></head>\
<body><h1>Coaching report</h1><p>Master: <code>{}</code><br>Trainee: <code>{}</code></p><h2>Findings</h2><ul>{findings}</ul>\
<div class=\"plots\"><div>{path_svg}</div><div>{diff_svg}</div></div>\
<h2>Per point</h2><p>Median distance (px) of each trainee point to the master's epipolar line; residual scale {:.2} px.</p>\
<table><tr><th>point</th><th>median residual (px)</th></tr>{rows}</table></body></html>\n",
        esc(master),
        esc(trainee),
        a.report.noise_px
    ))
}
