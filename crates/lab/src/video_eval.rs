//! The video pipeline measured end to end on generated cases (`viewsync track --evaluate`):
//! synthesize a two-view case, render both views as H.264 videos, decode and track every marker
//! with mean shift, align the tracks, and score the tracker against the true projected
//! positions and the alignment against the true time warp.
use crate::score::score_path;
use crate::LabError as AppError;
use serde::Serialize;
use std::path::{Path, PathBuf};
use viewsync_io::anchors::write_anchors;
use viewsync_io::path::{write_alignment, write_ground_truth};
use viewsync_io::track::write_track;
use viewsync_io::video::VideoWriter;
use viewsync_pipeline::{align, AlignOptions};
use viewsync_synth::scene::{background, render_frame, MARKER_RADIUS_PX};
use viewsync_synth::{synthesize, SynthCase, SynthOptions};
use viewsync_types::Track;
use viewsync_vision::tracker::{track_video, TrackedVideo, TrackerOptions, DEFAULT_RADIUS};

/// Frame rate of the rendered videos.
pub const VIDEO_FPS: f64 = 30.0;

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct VideoCaseResult {
    /// Seed of the case.
    pub seed: u64,
    /// Frames of A and B.
    pub frames: (usize, usize),
    /// Median tracker error over both views (px), tracked values only.
    pub tracker_median_px: f64,
    /// 95th percentile of the tracker error (px).
    pub tracker_p95_px: f64,
    /// % of (frame, point) values the tracker reported lost.
    pub lost_pct: f64,
    /// % of A's frames aligned within 1 frame of the truth.
    pub within_1: f64,
    /// Decoding + tracking speed (frames/s, both videos).
    pub track_fps: f64,
}

/// Renders view `view` of `case` to `path` (a video file, or a frame folder);
/// `progress(frames_done, frames)`.
pub fn write_view(case: &SynthCase, view: usize, path: &Path, progress: &dyn Fn(usize, usize)) -> Result<(), AppError> {
    let track = if view == 0 { &case.a } else { &case.b };
    if let (Some(times), false) = (&track.times, viewsync_io::video::wants_folder(path)) {
        return write_timed_view(case, view, path, times, progress);
    }
    let bg = background(&case.scene, view);
    let frames = case.scene.clean[view].len() / case.scene.points.max(1);
    // An affine case's cameras at their own rates; the others at one.
    let fps = case.fps.map_or(VIDEO_FPS, |(a, b)| if view == 0 { a } else { b });
    let mut w = VideoWriter::create(path, bg.width(), bg.height(), fps)?;
    for f in 0..frames {
        w.write(&render_frame(&case.scene, view, f, &bg)?)?;
        progress(f + 1, frames);
    }
    w.finish()?;
    Ok(())
}

/// Where a user would start tracking view `view`: the first frame where no other marker is
/// inside a target's kernel, and the noise-free positions of the points there.
pub fn start_points(case: &SynthCase, view: usize) -> (usize, Vec<(String, [f64; 2])>) {
    let np = case.scene.points;
    let start = clear_frame(&case.scene.clean[view], np, DEFAULT_RADIUS + MARKER_RADIUS_PX.1);
    let points = (0..np)
        .map(|p| (case.a.points[p].clone(), case.scene.clean[view][start * np + p]))
        .collect();
    (start, points)
}

/// A timed case's view as a variable-frame-rate MP4: every frame at its capture time (from 0).
/// The frames go in as PNGs and ffmpeg's `setpts` gives each its time from a sum of
/// `tᵢ·eq(N,i)` terms, kept to 1/90000 s (the concat demuxer rounds images to 1/25 s).
fn write_timed_view(
    case: &SynthCase,
    view: usize,
    path: &Path,
    times: &[f64],
    progress: &dyn Fn(usize, usize),
) -> Result<(), AppError> {
    let name = path.display().to_string();
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = tempfile::tempdir_in(parent).map_err(|e| viewsync_io::IoError::io(parent, e))?;
    let bg = background(&case.scene, view);
    let n = times.len();
    let mut expr = Vec::with_capacity(n);
    for f in 0..n {
        let png = tmp.path().join(format!("f{f:06}.png"));
        viewsync_io::video::write_image(&png, &render_frame(&case.scene, view, f, &bg)?)?;
        expr.push(format!("{:.6}*eq(N\\,{f})", times[f] - times[0]));
        progress(f + 1, n);
    }
    let out = std::process::Command::new("ffmpeg")
        .args(["-nostdin", "-loglevel", "error", "-y", "-framerate", "90000", "-i"])
        .arg(tmp.path().join("f%06d.png"))
        .arg("-vf")
        .arg(format!("pad=ceil(iw/2)*2:ceil(ih/2)*2,setpts=({})/TB", expr.join("+")))
        .args([
            "-fps_mode",
            "passthrough",
            "-enc_time_base:v",
            "1/90000",
            "-video_track_timescale",
            "90000",
        ])
        .args(["-c:v", "libx264", "-preset", "veryfast", "-pix_fmt", "yuv420p"])
        .arg(path)
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| viewsync_io::IoError::io(path, e))?;
    if !out.status.success() {
        return Err(viewsync_io::IoError::file(
            &name,
            format!(
                "ffmpeg failed to write the timed video: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        )
        .into());
    }
    Ok(())
}

/// Both views of a case, rendered and tracked.
#[derive(Debug, Clone)]
pub struct TrackedCase {
    /// The rendered videos of A and B.
    pub videos: [PathBuf; 2],
    /// The tracks of A and B.
    pub tracked: [TrackedVideo; 2],
    /// Tracker errors (px) against the noise-free positions, tracked values of both views.
    pub errors: Vec<f64>,
    /// (frame, point) values the tracker lost, both views.
    pub lost: usize,
}

/// Renders both views of `case` into `dir` (A.mp4, B.mp4) and tracks them from
/// [`start_points`].
pub fn track_case(case: &SynthCase, dir: &Path) -> Result<TrackedCase, AppError> {
    let videos = [dir.join("A.mp4"), dir.join("B.mp4")];
    let mut errors = Vec::new();
    let mut lost = 0;
    let mut tracked = Vec::with_capacity(2);
    for (view, path) in videos.iter().enumerate() {
        write_view(case, view, path, &|_, _| {})?;
        let (start, points) = start_points(case, view);
        let tv = track_video(path, start, &points, &TrackerOptions::default(), &|_| {})?;
        let (e, l) = tracker_errors(&tv.track, &case.scene.clean[view]);
        errors.extend(e);
        lost += l;
        tracked.push(tv);
    }
    let tracked: [TrackedVideo; 2] = tracked.try_into().expect("two views");
    Ok(TrackedCase {
        videos,
        tracked,
        errors,
        lost,
    })
}

/// The first frame where no two of the noise-free positions are closer than `gap` px: where a
/// user would click the start points (every marker clearly visible).
pub fn clear_frame(clean: &[[f64; 2]], points: usize, gap: f64) -> usize {
    let frames = clean.len() / points.max(1);
    (0..frames)
        .find(|&f| {
            let row = &clean[f * points..(f + 1) * points];
            (0..points).all(|i| (i + 1..points).all(|j| (row[i][0] - row[j][0]).hypot(row[i][1] - row[j][1]) >= gap))
        })
        .unwrap_or(0)
}

/// Tracker errors (px) of `track` against the noise-free positions `clean` (frame-major), and
/// the number of values it lost.
pub fn tracker_errors(track: &Track, clean: &[[f64; 2]]) -> (Vec<f64>, usize) {
    let mut errs = Vec::new();
    let mut lost = 0;
    for (e, c) in track.coords.iter().zip(clean) {
        if e[0].is_finite() {
            errs.push((e[0] - c[0]).hypot(e[1] - c[1]));
        } else {
            lost += 1;
        }
    }
    (errs, lost)
}

/// The `q`-quantile of `v` (sorted in place); NaN when empty.
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    viewsync_core::stats::quantile(v, q).unwrap_or(f64::NAN)
}

/// Runs one case in `dir`, which receives what a user would rerun it from: the videos (A.mp4,
/// B.mp4), the tracks (A.csv, B.csv), the anchors, the ground truth (gt.csv) and the alignment
/// (path.csv). A path that does not span the truth's frames is scored as the wrong answer it is
/// (the frames it lacks against its nearest ones), not refused.
pub fn run_case(opts: &SynthOptions, dir: &Path, align_opts: &AlignOptions) -> Result<VideoCaseResult, AppError> {
    let case = synthesize(opts)?;
    let tc = track_case(&case, dir)?;
    let [ta, tb] = &tc.tracked;
    write_track(&dir.join("A.csv"), &ta.track)?;
    write_track(&dir.join("B.csv"), &tb.track)?;
    write_anchors(&dir.join("anchors.csv"), &case.anchors)?;
    write_ground_truth(&dir.join("gt.csv"), &case.truth)?;
    let out = align(&ta.track, &tb.track, Some(&case.anchors), align_opts)?;
    write_alignment(&dir.join("path.csv"), &out.rows)?;
    let score = score_path(&out.rows, &case.truth)?;
    let total = (case.scene.clean[0].len() + case.scene.clean[1].len()) as f64;
    let mut errs = tc.errors;
    Ok(VideoCaseResult {
        seed: opts.seed,
        frames: (case.a.len(), case.b.len()),
        tracker_median_px: quantile(&mut errs, 0.5),
        tracker_p95_px: quantile(&mut errs, 0.95),
        lost_pct: 100.0 * tc.lost as f64 / total,
        within_1: score.within_1,
        track_fps: (ta.frames + tb.frames) as f64 / (ta.seconds + tb.seconds).max(1e-9),
    })
}

/// Decoding + tracking speed on a rendered H.264 case (for `viewsync bench`): `case` rendered
/// into `dir`, each view tracked `repeats` times; the best frames/s per view, and the frames.
pub fn bench_tracking(case: &SynthCase, dir: &Path, repeats: usize) -> Result<Vec<(usize, f64)>, AppError> {
    let tracker = TrackerOptions::default();
    let mut out = Vec::new();
    for (view, name) in [(0, "A.mp4"), (1, "B.mp4")] {
        let path = dir.join(name);
        write_view(case, view, &path, &|_, _| {})?;
        let (start, starts) = start_points(case, view);
        let mut best = 0.0f64;
        let mut frames = 0;
        for _ in 0..repeats.max(1) {
            let tv = track_video(&path, start, &starts, &tracker, &|_| {})?;
            frames = tv.frames;
            best = best.max(tv.frames as f64 / tv.seconds.max(1e-9));
        }
        out.push((frames, best));
    }
    Ok(out)
}
