//! The video pipeline measured end to end on generated cases (`viewsync track --evaluate`):
//! synthesize a two-view case, render both views as H.264 videos, decode and track every marker
//! with mean shift, align the tracks, and score the tracker against the true projected
//! positions and the alignment against the true time warp.
use crate::align::{align, AlignOptions};
use crate::scene::{background, render_frame, MARKER_RADIUS_PX};
use crate::score::score_path;
use crate::synth::{synthesize, SynthCase, SynthOptions};
use crate::tracker::{MultiTracker, TrackerOptions};
use crate::AppError;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use viewsync_io::track::Track;
use viewsync_io::video::{VideoReader, VideoWriter};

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

/// Renders view `view` of `case` to `path`.
pub fn write_view(case: &SynthCase, view: usize, path: &Path) -> Result<(), AppError> {
    let bg = background(&case.scene, view);
    let frames = case.scene.clean[view].len() / case.scene.points.max(1);
    let mut w = VideoWriter::create(path, bg.width(), bg.height(), VIDEO_FPS)?;
    for f in 0..frames {
        w.write(&render_frame(&case.scene, view, f, &bg)?)?;
    }
    w.finish()?;
    Ok(())
}

/// A tracked video.
#[derive(Debug, Clone)]
pub struct TrackedVideo {
    /// The track: every frame of the video, missing where a target was lost.
    pub track: Track,
    /// Frames decoded.
    pub frames: usize,
    /// Frames in which each point was lost.
    pub lost: Vec<usize>,
    /// Wall time of decoding and tracking, seconds.
    pub seconds: f64,
}

/// Frames before `--start` are kept in memory to be tracked backwards: at most this many
/// (about 0.9 GB at 640×480).
pub const MAX_BACKWARD_FRAMES: usize = 1000;

/// Tracks `points` (positions on frame `start`) through the whole video: forwards from `start`
/// to the end, and backwards from `start` to frame 0 (so the start can be a frame where every
/// target is clearly visible). `progress(frames_done)`.
pub fn track_video(
    path: &Path,
    start: usize,
    points: &[(String, [f64; 2])],
    opts: &TrackerOptions,
    progress: &dyn Fn(usize),
) -> Result<TrackedVideo, AppError> {
    let t0 = Instant::now();
    let name = path.display().to_string();
    if start > MAX_BACKWARD_FRAMES {
        return Err(AppError::Input(format!(
            "{name}: --start {start}: frames before the start are tracked backwards from memory, at most {MAX_BACKWARD_FRAMES}; cut the video first"
        )));
    }
    let mut reader = VideoReader::open(path)?;
    let info = reader.info().clone();
    let mut before = Vec::with_capacity(start);
    let mut frame = image::RgbImage::new(info.width, info.height);
    loop {
        if !reader.read_into(&mut frame)? {
            return Err(AppError::Input(format!(
                "{name}: --start {start} is past the video's last frame ({})",
                reader.position() as i64 - 1
            )));
        }
        if reader.position() > start {
            break;
        }
        before.push(frame.clone());
    }
    let first = frame.clone();
    let mut fwd =
        MultiTracker::new(&first, start as i64, points, opts).map_err(|e| AppError::Input(format!("{name}: {e}")))?;
    let np = points.len();
    let mut lost = vec![0; np];
    let count = |obs: &[crate::tracker::Observation], lost: &mut Vec<usize>| {
        for (k, o) in obs.iter().enumerate() {
            lost[k] += o.position.is_none() as usize;
        }
    };
    while reader.read_into(&mut frame)? {
        let obs = fwd.step(&frame);
        count(&obs, &mut lost);
        progress(reader.position());
    }
    let forward = fwd.into_track();
    let track = if before.is_empty() {
        forward
    } else {
        let mut back = MultiTracker::new(&first, start as i64, points, opts)?;
        for f in before.iter().rev() {
            let obs = back.step(f);
            count(&obs, &mut lost);
        }
        let back = back.into_track();
        // `back` holds frames start, start−1, …, 0 in that order (numbered upwards): reverse.
        let rows = back.len();
        let mut coords = Vec::with_capacity((rows - 1 + forward.len()) * np);
        let mut conf = Vec::with_capacity(coords.capacity());
        let bc = back.confidence.as_deref().unwrap_or(&[]);
        for r in (1..rows).rev() {
            coords.extend_from_slice(&back.coords[r * np..(r + 1) * np]);
            conf.extend_from_slice(&bc[r * np..(r + 1) * np]);
        }
        coords.extend_from_slice(&forward.coords);
        conf.extend_from_slice(forward.confidence.as_deref().unwrap_or(&[]));
        Track {
            frames: (0..(rows - 1 + forward.len()) as i64).collect(),
            points: forward.points,
            coords,
            confidence: Some(conf),
        }
    };
    Ok(TrackedVideo {
        frames: track.len(),
        track,
        lost,
        seconds: t0.elapsed().as_secs_f64(),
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

/// Tracker errors (px) of `track` against the noise-free positions `clean` (frame-major).
fn tracker_errors(track: &Track, clean: &[[f64; 2]]) -> (Vec<f64>, usize) {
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

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Runs one case in `dir` (which receives A.mp4 and B.mp4).
pub fn run_case(opts: &SynthOptions, dir: &Path, align_opts: &AlignOptions) -> Result<VideoCaseResult, AppError> {
    let case = synthesize(opts)?;
    let np = case.scene.points;
    let tracker = TrackerOptions::default();
    let mut tracks = Vec::new();
    let mut all_errs = Vec::new();
    let mut lost = 0;
    let mut frames_tracked = 0;
    let mut secs = 0.0;
    for (view, name) in [(0, "A.mp4"), (1, "B.mp4")] {
        let path = dir.join(name);
        write_view(&case, view, &path)?;
        // Start where no other marker is inside a target's kernel.
        let gap = tracker.radius + MARKER_RADIUS_PX.1;
        let start = clear_frame(&case.scene.clean[view], np, gap);
        let starts: Vec<(String, [f64; 2])> = (0..np)
            .map(|p| (case.a.points[p].clone(), case.scene.clean[view][start * np + p]))
            .collect();
        let tv = track_video(&path, start, &starts, &tracker, &|_| {})?;
        let track = tv.track;
        secs += tv.seconds;
        frames_tracked += tv.frames;
        let (errs, l) = tracker_errors(&track, &case.scene.clean[view]);
        all_errs.extend(errs);
        lost += l;
        tracks.push(track);
    }
    let out = align(&tracks[0], &tracks[1], Some(&case.anchors), align_opts)?;
    let score = score_path(&out.rows, &case.truth)?;
    let total = (case.scene.clean[0].len() + case.scene.clean[1].len()) as f64;
    Ok(VideoCaseResult {
        seed: opts.seed,
        frames: (case.a.len(), case.b.len()),
        tracker_median_px: quantile(&mut all_errs.clone(), 0.5),
        tracker_p95_px: quantile(&mut all_errs, 0.95),
        lost_pct: 100.0 * lost as f64 / total,
        within_1: score.within_1,
        track_fps: frames_tracked as f64 / secs.max(1e-9),
    })
}

/// Decoding + tracking speed on a rendered H.264 case (for `viewsync bench`): `case` rendered
/// into `dir`, each view tracked `repeats` times; the best frames/s per view, and the frames.
pub fn bench_tracking(case: &SynthCase, dir: &Path, repeats: usize) -> Result<Vec<(usize, f64)>, AppError> {
    let np = case.scene.points;
    let tracker = TrackerOptions::default();
    let mut out = Vec::new();
    for (view, name) in [(0, "A.mp4"), (1, "B.mp4")] {
        let path = dir.join(name);
        write_view(case, view, &path)?;
        let starts: Vec<(String, [f64; 2])> = (0..np)
            .map(|p| (case.a.points[p].clone(), case.scene.clean[view][p]))
            .collect();
        let mut best = 0.0f64;
        let mut frames = 0;
        for _ in 0..repeats.max(1) {
            let tv = track_video(&path, 0, &starts, &tracker, &|_| {})?;
            frames = tv.frames;
            best = best.max(tv.frames as f64 / tv.seconds.max(1e-9));
        }
        out.push((frames, best));
    }
    Ok(out)
}
