//! `viewsync bench`: wall time, cells per second and peak memory of each kernel at several
//! sizes, with the naive reference kernel run in the same invocation so speed-ups are ratios
//! measured side by side. Single-threaded: the DTW recursion is sequential, and the cost kernels
//! are not yet evaluated in parallel.
use crate::score::score_spanning_path;
use crate::LabError as AppError;
use serde::Serialize;
use std::time::Instant;
use viewsync_core::cost::{Euclidean, LocalCost};
use viewsync_core::dtw::{dtw, dtw_path_dependent, Alignment, DtwOptions, Ends, StepWeights, Window};
use viewsync_core::pyramid::{coarse_to_fine, level_lengths, resample_sequence};
use viewsync_core::rank::{AccumulatedRankCost, FastRankCost, RankCost};
use viewsync_synth::{synthesize, Source, SynthOptions};
use viewsync_types::PathRow;

/// One measurement.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// Kernel.
    pub kernel: String,
    /// Frames of A.
    pub frames_a: usize,
    /// Frames of B.
    pub frames_b: usize,
    /// Cells evaluated (window size summed over levels).
    pub cells: u64,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Cells per second.
    pub cells_per_second: f64,
    /// Peak resident memory of the process so far, MiB.
    pub peak_rss_mib: f64,
    /// % of A's frames within 1 frame of the truth.
    pub within_1: f64,
    /// Remarks (speed-up against the naive kernel, same path or not).
    pub note: String,
}

/// Peak resident set size of this process (Linux `VmHWM`), MiB; 0 where unknown.
pub fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// A generated case, prepared as `viewsync align` prepares it.
struct Case {
    p: viewsync_pipeline::prepare::Prepared,
    truth: viewsync_types::Mapping,
}

impl std::ops::Deref for Case {
    type Target = viewsync_pipeline::prepare::Prepared;
    fn deref(&self) -> &Self::Target {
        &self.p
    }
}

fn case(frames: usize) -> Result<Case, AppError> {
    let c = synthesize(&SynthOptions::new(Source::Curve { frames }, 1, 0.0))?;
    Ok(Case {
        p: viewsync_pipeline::prepare::prepare(&c.a, &c.b, Some(&c.anchors), true)?,
        truth: c.truth,
    })
}

fn within_1(al: &Alignment, truth: &viewsync_types::Mapping) -> f64 {
    let rows: Vec<PathRow> = al
        .path
        .iter()
        .map(|&(i, j)| PathRow {
            frame_a: i as i64,
            frame_b: j as i64,
            cost: 0.0,
        })
        .collect();
    score_spanning_path(&rows, truth).map_or(f64::NAN, |s| s.within_1)
}

fn measure(
    kernel: &str,
    c: &Case,
    cells: u64,
    run: impl Fn() -> Result<Alignment, AppError>,
) -> Result<(BenchRow, Alignment), AppError> {
    let t0 = Instant::now();
    let al = run()?;
    let mut secs = t0.elapsed().as_secs_f64();
    // Short runs are timed again (at least three times, and until REPEAT_BELOW_S has been
    // spent), best kept: a single 2 ms run is mostly noise.
    if secs < REPEAT_BELOW_S {
        let (mut spent, mut runs) = (secs, 1);
        while runs < 3 || (spent < REPEAT_BELOW_S && runs < MAX_REPEATS) {
            let t = Instant::now();
            run()?;
            let e = t.elapsed().as_secs_f64();
            secs = secs.min(e);
            spent += e;
            runs += 1;
        }
    }
    Ok((
        BenchRow {
            kernel: kernel.to_string(),
            frames_a: c.a.len(),
            frames_b: c.b.len(),
            cells,
            seconds: secs,
            cells_per_second: cells as f64 / secs.max(1e-9),
            peak_rss_mib: peak_rss_mib(),
            within_1: within_1(&al, &c.truth),
            note: String::new(),
        },
        al,
    ))
}

/// Runs shorter than this (seconds) are repeated and the best time kept.
const REPEAT_BELOW_S: f64 = 0.5;
/// At most this many repetitions of a short run.
const MAX_REPEATS: usize = 200;

/// The naive kernel is run only up to this many cells (≈ 4 s at 3.5 µs a cell).
pub const NAIVE_MAX_CELLS: u64 = 1_500_000;
/// The path-dependent (eq. 6) kernel is run up to this many cells.
pub const EQ6_MAX_CELLS: u64 = 300_000;
/// The top level of the benchmark's pyramid has at most this many frames.
pub const PYRAMID_TOP: usize = 400;

/// Runs the benchmark at each size (frames of A; B is 2/3–1.5× as long) and, if given, the
/// pyramid at `pyramid_size` frames.
pub fn run(
    sizes: &[usize],
    pyramid_size: Option<usize>,
    progress: &dyn Fn(&BenchRow),
) -> Result<Vec<BenchRow>, AppError> {
    let mut rows = Vec::new();
    let push = |r: BenchRow, rows: &mut Vec<BenchRow>| {
        progress(&r);
        rows.push(r);
    };
    for &n in sizes {
        let c = case(n)?;
        let (na, nb) = (c.a.len(), c.b.len());
        let cells = (na * nb) as u64;
        let full = DtwOptions::full(na, nb);
        let fast = FastRankCost::new(&c.a, &c.b, &c.anchors_a, &c.anchors_b)?;
        let (mut fr, fal) = measure("rank eq. 5, secular kernel", &c, cells, || Ok(dtw(&fast, &full)?))?;
        if cells <= NAIVE_MAX_CELLS {
            let naive = RankCost::new(&c.a, &c.b, &c.anchors_a, &c.anchors_b)?;
            let (mut nr, nal) = measure("rank eq. 5, naive eigensolver", &c, cells, || Ok(dtw(&naive, &full)?))?;
            nr.note = "reference".into();
            fr.note = format!(
                "{:.0}x the naive kernel; {} path",
                fr.cells_per_second / nr.cells_per_second,
                if nal.path == fal.path { "same" } else { "DIFFERENT" }
            );
            push(nr, &mut rows);
        }
        push(fr, &mut rows);
        let (mut pr, pal) = measure("rank eq. 5, secular kernel, parallel rows", &c, cells, || {
            Ok(viewsync_core::dtw::dtw_parallel(&fast, &full)?)
        })?;
        pr.note = format!(
            "{} threads; {} path",
            rayon::current_num_threads(),
            if pal.path == fal.path { "same" } else { "DIFFERENT" }
        );
        push(pr, &mut rows);
        let eu = Euclidean::new(&c.a_px, &c.b_px)?;
        let (r, eal) = measure("euclidean", &c, cells, || Ok(dtw(&eu, &full)?))?;
        push(r, &mut rows);
        let (mut r, lal) = measure("euclidean, linear memory (Hirschberg)", &c, cells, || {
            Ok(viewsync_core::dtw::dtw_linear_memory(&eu, full.weights)?)
        })?;
        r.note = format!(
            "used beyond {:.1e} cells; total {} the full matrix's",
            viewsync_core::dtw::MAX_BACKPOINTER_CELLS as f64,
            if (lal.total - eal.total).abs() <= 1e-9 * eal.total.abs().max(1.0) {
                "equals"
            } else {
                "DIFFERS from"
            }
        );
        push(r, &mut rows);
        if cells <= EQ6_MAX_CELLS {
            let acc = AccumulatedRankCost::new(&c.a, &c.b, &c.anchors_a, &c.anchors_b)?;
            let (mut nr, nal) = measure("rank eq. 6 (path-dependent), naive", &c, cells, || {
                Ok(dtw_path_dependent(&acc, &full)?)
            })?;
            nr.note = "reference: a 9×9 eigensolve per predecessor tried (up to 3 a cell)".into();
            let warm = viewsync_core::rank::WarmRankCost::new(acc.clone());
            let (mut r, wal) = measure("rank eq. 6, warm-started eigenbasis", &c, cells, || {
                Ok(dtw_path_dependent(&warm, &full)?)
            })?;
            r.note = format!(
                "{:.1}x the naive kernel; {} path",
                r.cells_per_second / nr.cells_per_second,
                if wal.path == nal.path { "same" } else { "DIFFERENT" }
            );
            push(nr, &mut rows);
            push(r, &mut rows);
        }
    }
    if let Some(n) = pyramid_size {
        let c = case(n)?;
        let (na, nb) = (c.a.len(), c.b.len());
        let mut levels = 1;
        while level_lengths(na.min(nb), levels).last().copied().unwrap_or(1) > PYRAMID_TOP {
            levels += 1;
        }
        let la = level_lengths(na, levels);
        let lb = level_lengths(nb, levels);
        let mut cells = 0u64;
        let t0 = Instant::now();
        let al = coarse_to_fine(na, nb, levels, 2, |level, window: Window, _| {
            cells += window.cells() as u64;
            let (a, b) = if level == 0 {
                (c.a.clone(), c.b.clone())
            } else {
                (resample_sequence(&c.a, la[level]), resample_sequence(&c.b, lb[level]))
            };
            let cost = FastRankCost::new(&a, &b, &c.anchors_a, &c.anchors_b)?;
            let _ = cost.shape();
            dtw(
                &cost,
                &DtwOptions {
                    window,
                    weights: StepWeights::default(),
                    ends: Ends::Fixed,
                },
            )
        })?;
        let secs = t0.elapsed().as_secs_f64();
        push(
            BenchRow {
                kernel: format!("rank eq. 5, secular kernel, {levels}-level pyramid, parallel rows"),
                frames_a: na,
                frames_b: nb,
                cells,
                seconds: secs,
                cells_per_second: cells as f64 / secs.max(1e-9),
                peak_rss_mib: peak_rss_mib(),
                within_1: within_1(&al, &c.truth),
                note: format!(
                    "radius 2; {} full-grid cells avoided",
                    (na as u64 * nb as u64).saturating_sub(cells)
                ),
            },
            &mut rows,
        );
    }
    Ok(rows)
}

/// The default method's rows: the seed (its B is 1.11× as long as A, as an hour of video
/// against 66 minutes), the noise (px) and the anchors of the one-point cases.
pub const DEFAULT_BENCH_SEED: u64 = 12;
/// See [`DEFAULT_BENCH_SEED`].
pub const DEFAULT_BENCH_NOISE_PX: f64 = 0.5;
/// The 18-joint rows' noise (px); no anchors.
pub const JOINTS_BENCH_NOISE_PX: f64 = 1.0;

/// `viewsync align` with its defaults, end to end from the tracks (on `par`), on generated
/// long recordings: one point with 8 anchors at each of `point_sizes` frames (a curve that goes
/// on, [`Source::LongCurve`]), and 18 joints without anchors at each of `joint_sizes` frames
/// (the clips of `motions` played in turn, [`viewsync_synth::long::chain`]). Accuracy is the
/// mapping's % of frames within one frame of the truth.
pub fn run_default(
    point_sizes: &[usize],
    joint_sizes: &[usize],
    motions: &[viewsync_types::Motion],
    par: viewsync_core::par::Par,
    progress: &dyn Fn(&BenchRow),
) -> Result<Vec<BenchRow>, AppError> {
    use viewsync_pipeline::{AlignOptions, Aligner};
    let aligner = Aligner::new(AlignOptions::default()).with_par(par);
    let mut rows = Vec::new();
    let mut one = |kernel: &str, c: viewsync_synth::SynthCase, anchors: bool| -> Result<(), AppError> {
        let t0 = Instant::now();
        let out = aligner.align(&c.a, &c.b, anchors.then_some(&c.anchors))?;
        let secs = t0.elapsed().as_secs_f64();
        let score = crate::score::score_mapping(&out.mapping, &c.truth)?;
        let levels = out.geometry.as_ref().map_or(0, |g| g.coarse_levels);
        let r = BenchRow {
            kernel: kernel.to_string(),
            frames_a: c.a.frames.len(),
            frames_b: c.b.frames.len(),
            cells: (c.a.frames.len() * c.b.frames.len()) as u64,
            seconds: secs,
            cells_per_second: (c.a.frames.len() * c.b.frames.len()) as f64 / secs.max(1e-9),
            peak_rss_mib: peak_rss_mib(),
            within_1: score.within_1,
            note: if levels > 0 {
                format!(
                    "coarse to fine, {levels} levels; time model {}",
                    out.time_model().name()
                )
            } else {
                format!("whole grid; time model {}", out.time_model().name())
            },
        };
        progress(&r);
        rows.push(r);
        Ok(())
    };
    for &n in joint_sizes {
        let motion = viewsync_synth::long::chain(motions, n)
            .ok_or_else(|| AppError::Input("the motion clips do not share their points".into()))?;
        let src = Source::Motion {
            motion,
            points: Vec::new(),
        };
        let c = synthesize(&SynthOptions::new(src, DEFAULT_BENCH_SEED, JOINTS_BENCH_NOISE_PX))?;
        one("align default, 18 joints, no anchors, 1 px", c, false)?;
    }
    for &n in point_sizes {
        let src = Source::LongCurve { frames: n };
        let c = synthesize(&SynthOptions::new(src, DEFAULT_BENCH_SEED, DEFAULT_BENCH_NOISE_PX))?;
        one("align default, 1 point, 8 anchors, 0.5 px", c, true)?;
    }
    Ok(rows)
}

/// The long-recording row's cameras: both at 30 fps, B's clock this much faster (200 ppm).
pub const LONG_EVENT_DRIFT: f64 = 2e-4;
/// The long-recording row's seed (its performance, cameras and cuts).
pub const LONG_EVENT_SEED: u64 = 30;
/// The long-recording row's truth: the affine offset within this many frames at both ends of
/// the overlap (the acceptance).
pub const LONG_EVENT_END_FRAMES: f64 = 0.25;

/// Two cameras of one event filmed for `frames` frames each (a performance of the clips of
/// `motions` that never repeats, [`viewsync_synth::long::performance`]; 18 joints, 1 px of
/// noise, no anchors, both at 30 fps with B's clock [`LONG_EVENT_DRIFT`] fast, B starting
/// later, A stopping earlier), aligned by `viewsync align`'s defaults end to end from the
/// tracks (on `par`). The note gives the time model and, for an affine answer, its error
/// against the truth at both ends of the true overlap (frames of B).
pub fn run_long_event(
    frames: usize,
    motions: &[viewsync_types::Motion],
    par: viewsync_core::par::Par,
) -> Result<BenchRow, AppError> {
    use viewsync_pipeline::{AlignOptions, Aligner};
    // Made longer, then both cut to `frames`: the cuts at the start of B and the end of A are
    // up to a quarter of the event.
    let full = frames + frames * 2 / 5;
    let motion = viewsync_synth::long::performance(motions, full, LONG_EVENT_SEED)
        .ok_or_else(|| AppError::Input("the motion clips do not share their points".into()))?;
    let src = Source::Motion {
        motion,
        points: Vec::new(),
    };
    let c = synthesize(&SynthOptions {
        affine: true,
        rate: Some(1.0 + LONG_EVENT_DRIFT),
        ..SynthOptions::new(src, LONG_EVENT_SEED, JOINTS_BENCH_NOISE_PX)
    })?;
    let (offset, rate) = c.affine.ok_or_else(|| AppError::Input("not an affine case".into()))?;
    if c.a.len() < frames || c.b.len() < frames {
        return Err(AppError::Input(format!(
            "the generated cameras have {} and {} frames, fewer than {frames}",
            c.a.len(),
            c.b.len()
        )));
    }
    let (a, b) = (c.a.frames_between(0, frames - 1), c.b.frames_between(0, frames - 1));
    let top = (frames - 1) as f64;
    let keep: Vec<usize> = (0..c.truth.frame_a.len())
        .filter(|&k| c.truth.frame_a[k] <= top as i64 && c.truth.frame_b[k] <= top)
        .collect();
    let truth = viewsync_types::Mapping {
        frame_a: keep.iter().map(|&k| c.truth.frame_a[k]).collect(),
        frame_b: keep.iter().map(|&k| c.truth.frame_b[k]).collect(),
    };
    let aligner = Aligner::new(AlignOptions::default()).with_par(par);
    let t0 = Instant::now();
    let out = aligner.align(&a, &b, None)?;
    let secs = t0.elapsed().as_secs_f64();
    let score = crate::score::score_mapping(&out.mapping, &truth)?;
    let model = out.time_model();
    let note = match (model, out.line) {
        (viewsync_core::epipolar::TimeModel::Affine, Some((o, r))) if !truth.frame_a.is_empty() => {
            let err = |i: i64| (o + r * i as f64) - (offset + rate * i as f64);
            let (first, last) = (truth.frame_a[0], truth.frame_a[truth.frame_a.len() - 1]);
            let (e0, e1) = (err(first), err(last));
            format!(
                "affine, offset {o:.3} rate {r:.6} (truth {offset:.3}, {rate:.6}): {e0:+.3} and {e1:+.3} frames at the overlap's ends ({} {LONG_EVENT_END_FRAMES}); confidence {:.3}",
                if e0.abs().max(e1.abs()) <= LONG_EVENT_END_FRAMES { "within" } else { "NOT within" },
                out.confidence()
            )
        }
        _ => format!("time model {} (not affine)", model.name()),
    };
    Ok(BenchRow {
        kernel: format!(
            "align default, 2 cameras of one event, 18 joints, 1 px, {:.0} ppm",
            LONG_EVENT_DRIFT * 1e6
        ),
        frames_a: a.len(),
        frames_b: b.len(),
        cells: 0,
        seconds: secs,
        cells_per_second: 0.0,
        peak_rss_mib: peak_rss_mib(),
        within_1: score.within_1,
        note,
    })
}

/// The table as Markdown.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from("| kernel | frames A × B | cells | wall (s) | cells/s | peak RSS (MiB) | ≤1 frame % | note |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        // Rows without cells or a truth (the applications) show a dash there.
        let or_dash = |v: f64, text: String| {
            if v.is_finite() && v > 0.0 {
                text
            } else {
                "–".to_string()
            }
        };
        s.push_str(&format!(
            "| {} | {} × {} | {} | {:.3} | {} | {:.0} | {} | {} |\n",
            r.kernel,
            r.frames_a,
            r.frames_b,
            or_dash(r.cells as f64, format!("{:.3e}", r.cells as f64)),
            r.seconds,
            or_dash(r.cells_per_second, format!("{:.3e}", r.cells_per_second)),
            r.peak_rss_mib,
            if r.within_1.is_finite() {
                format!("{:.1}", r.within_1)
            } else {
                "–".to_string()
            },
            r.note
        ));
    }
    s
}

/// Queries timed per library size in [`run_apps`] (one new viewpoint each of as many clips).
pub const RECOGNITION_BENCH_QUERIES: usize = 3;
/// Noise (px) of the recognition, sync and coach rows (as their `--evaluate` modes).
pub const APPS_BENCH_NOISE_PX: f64 = 2.0;

/// The applications as users run them, on `par`: `recognize` (one query against each of
/// `library_sizes` entries, the clips of `motions` seen from as many viewpoints as that takes;
/// coarse to fine beside the exhaustive search, whose top labels must be the same), `sync` of
/// `sync_views` views of the first clip (18 joints, no anchors), and `coach` on it with a pause.
pub fn run_apps(
    library_sizes: &[usize],
    sync_views: usize,
    motions: &[(String, viewsync_types::Motion)],
    par: viewsync_core::par::Par,
    progress: &dyn Fn(&BenchRow),
) -> Result<Vec<BenchRow>, AppError> {
    use viewsync_core::progress::Silent;
    use viewsync_pipeline::recognize::{rank_with, recognition_options, top_labels, Library, RankParams};
    use viewsync_pipeline::{AlignOptions, Aligner};
    let mut rows = Vec::new();
    let mut push = |r: BenchRow| {
        progress(&r);
        rows.push(r);
    };
    let row = |kernel: String, frames: (usize, usize), seconds: f64, note: String| BenchRow {
        kernel,
        frames_a: frames.0,
        frames_b: frames.1,
        cells: 0,
        seconds,
        cells_per_second: f64::NAN,
        peak_rss_mib: peak_rss_mib(),
        within_1: f64::NAN,
        note,
    };
    if motions.is_empty() {
        return Ok(rows);
    }
    let aligner = Aligner::new(recognition_options()).with_par(par);
    for &size in library_sizes {
        let views = size.div_ceil(motions.len()).max(1);
        let (lib, queries) = crate::recognize_eval::synthetic(motions, views, 1, APPS_BENCH_NOISE_PX)?;
        let picked: Vec<_> = (0..RECOGNITION_BENCH_QUERIES.min(queries.len()))
            .map(|k| &queries[k * queries.len() / RECOGNITION_BENCH_QUERIES.min(queries.len())])
            .collect();
        let t0 = Instant::now();
        let library = Library::new(lib);
        let prepare = t0.elapsed().as_secs_f64();
        let nq = picked.len().max(1) as f64;
        // The exhaustive reference first: its top labels are what the pruned ranking must give.
        let mut full_s = 0.0;
        let mut reference = Vec::new();
        for q in &picked {
            let t = Instant::now();
            let params = RankParams::default().with_prune(false);
            let full = rank_with(&q.track, &library, &aligner, &params, &Silent)?;
            full_s += t.elapsed().as_secs_f64();
            reference.push(full.ranked);
        }
        for top in [1, 3] {
            let (mut fast_s, mut same, mut right, mut aligned) = (0.0, 0, 0, 0);
            for (q, full) in picked.iter().zip(&reference) {
                let t = Instant::now();
                let params = RankParams::default().with_top(top);
                let fast = rank_with(&q.track, &library, &aligner, &params, &Silent)?;
                fast_s += t.elapsed().as_secs_f64();
                let tf = top_labels(&fast.ranked, library.entries(), top);
                same += usize::from(tf == top_labels(full, library.entries(), top));
                right += usize::from(tf.first().is_some_and(|(l, _)| l == &q.label));
                aligned += fast.ranked.len() + fast.skipped.len();
            }
            let how = if top == 1 {
                "coarse to fine"
            } else {
                "every entry in full (more than one label)"
            };
            push(row(
                format!("recognize --top {top}, 1 query, {} entries, {how}", library.len()),
                (library.len(), 1),
                fast_s / nq,
                format!(
                    "mean of {} queries; {:.0} of {} entries aligned in full per query; top-{top} labels and distances as exhaustive {same}/{}; top-1 right {right}/{}; library prepared once in {prepare:.2} s",
                    picked.len(),
                    aligned as f64 / nq,
                    library.len(),
                    picked.len(),
                    picked.len()
                ),
            ));
        }
        push(row(
            format!("recognize --exhaustive, 1 query, {} entries", library.len()),
            (library.len(), 1),
            full_s / nq,
            format!(
                "mean of {} queries; every entry aligned in full (the reference)",
                picked.len()
            ),
        ));
    }
    let (name, motion) = &motions[0];
    let source = || Source::Motion {
        motion: motion.clone(),
        points: Vec::new(),
    };
    let default = Aligner::new(AlignOptions::default()).with_par(par);
    if sync_views >= 2 {
        let mut tracks = Vec::new();
        for v in 0..sync_views {
            let case = synthesize(&SynthOptions::new(source(), 1000 + v as u64, APPS_BENCH_NOISE_PX))?;
            tracks.push((format!("view{v}"), if v == 0 { case.a } else { case.b }));
        }
        let t = Instant::now();
        let r = viewsync_pipeline::sync::sync(&tracks, 0, &std::collections::HashMap::new(), &default, &Silent)?;
        let secs = t.elapsed().as_secs_f64();
        let frames: usize = tracks.iter().map(|(_, t)| t.len()).sum();
        push(row(
            format!("sync, {sync_views} views of {name}, 18 joints, no anchors"),
            (frames, sync_views),
            secs,
            format!(
                "{} pairs; median triple consistency {:.2} frames",
                r.pairs.len(),
                r.median_consistency()
            ),
        ));
    }
    let case = synthesize(&SynthOptions {
        pause: true,
        ..SynthOptions::new(source(), 500, APPS_BENCH_NOISE_PX)
    })?;
    let t = Instant::now();
    let a = viewsync_pipeline::coach::coach(&case.a, &case.b, None, &default, 30.0)?;
    push(row(
        format!("coach, {name}, 18 joints, no anchors, a pause"),
        (case.a.len(), case.b.len()),
        t.elapsed().as_secs_f64(),
        format!("{} pauses found", a.report.pauses.len()),
    ));
    Ok(rows)
}
