//! `viewsync bench`: kernels timed beside their naive references, and the video row.
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_synth::{synthesize, Source, SynthOptions};

/// Arguments of `viewsync bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Frames of A for the full-grid kernels.
    #[arg(long, value_delimiter = ',', default_value = "300,1000,3000,10000")]
    pub sizes: Vec<usize>,
    /// Frames of A for the pyramid run (0 = skip).
    #[arg(long, default_value_t = 100_000)]
    pub pyramid: usize,
    /// Frames of A for `align`'s default method on one point with anchors (empty = skip).
    #[arg(long, value_delimiter = ',', default_value = "1000,10000,100000")]
    pub default_sizes: Vec<usize>,
    /// Frames of A for `align`'s default method on 18 joints without anchors (empty = skip).
    #[arg(long, value_delimiter = ',', default_value = "1000,30000")]
    pub joints_sizes: Vec<usize>,
    /// Library sizes of the recognition rows (one query against each; empty = skip).
    #[arg(long, value_delimiter = ',', default_value = "72,720")]
    pub recognize_sizes: Vec<usize>,
    /// Views of the `sync` row (0 = skip).
    #[arg(long, default_value_t = 6)]
    pub sync_views: usize,
    /// Skip the applications' rows (recognize, sync, coach).
    #[arg(long)]
    pub no_apps: bool,
    /// Skip the video rows (decoding and tracking a rendered clip; pose on the demo's camera).
    #[arg(long)]
    pub no_video: bool,
    /// Folder with the motion clips the 18-joint rows play in turn (as shared/data/motions).
    #[arg(long, default_value = "data/motions")]
    pub motions: PathBuf,
    /// Frames of each camera of the long-recording row (`align`'s defaults on two cameras of one
    /// event, 200 ppm apart: 54000 is 30 minutes at 30 fps; 0 = skip).
    #[arg(long, default_value_t = 54_000)]
    pub long_event: usize,
    /// Only the long-recording row.
    #[arg(long)]
    pub only_long_event: bool,
    /// Also write the rows as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `viewsync bench`.
pub fn run(b: BenchArgs, threads: Option<usize>) -> Result<ExitCode> {
    if let Some(j) = &b.json {
        crate::args::refuse_outputs(&[(j, crate::args::Kind::Data)], &[&b.motions])?;
    }
    if b.only_long_event {
        let rows = vec![long_event_row(&b, threads)?];
        outln!("{}", viewsync_lab::bench::table(&rows));
        if let Some(j) = &b.json {
            viewsync_io::atomic::write_bytes(j, serde_json::to_string_pretty(&rows)?.as_bytes())?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let rows = viewsync_lab::bench::run(&b.sizes, (b.pyramid > 0).then_some(b.pyramid), &|r| {
        eprintln!(
            "viewsync: bench: {} {}x{}: {:.3} s",
            r.kernel, r.frames_a, r.frames_b, r.seconds
        )
    })?;
    outln!("{}", viewsync_lab::bench::table(&rows));
    let apps = !b.no_apps;
    let motions: Vec<_> = if b.joints_sizes.iter().any(|&n| n > 0) {
        viewsync_lab::eval::load_clips(&b.motions)?
            .into_iter()
            .map(|(_, m)| m)
            .collect()
    } else {
        Vec::new()
    };
    // The applications' rows: every clip of the folder (12 actions in data/motions), as
    // `recognize --synthetic` reads them.
    let mut clips = Vec::new();
    if apps {
        for (name, p) in viewsync_io::library::csv_files(&b.motions)? {
            clips.push((name, viewsync_io::motion::load_motion(&p)?));
        }
    }
    let sizes = |v: &[usize]| v.iter().copied().filter(|&n| n > 0).collect::<Vec<_>>();
    let default_rows = viewsync_lab::bench::run_default(
        &sizes(&b.default_sizes),
        &sizes(&b.joints_sizes),
        &motions,
        crate::args::par(threads),
        &|r| {
            eprintln!(
                "viewsync: bench: {} {}x{}: {:.3} s",
                r.kernel, r.frames_a, r.frames_b, r.seconds
            )
        },
    )?;
    let mut default_rows = default_rows;
    if b.long_event > 0 {
        default_rows.push(long_event_row(&b, threads)?);
    }
    if !default_rows.is_empty() {
        outln!("\n{}", viewsync_lab::bench::table(&default_rows));
    }
    let app_rows = if apps {
        viewsync_lab::bench::run_apps(
            &sizes(&b.recognize_sizes),
            b.sync_views,
            &clips,
            crate::args::par(threads),
            &|r| eprintln!("viewsync: bench: {}: {:.3} s", r.kernel, r.seconds),
        )?
    } else {
        Vec::new()
    };
    if !app_rows.is_empty() {
        outln!("\n{}", viewsync_lab::bench::table(&app_rows));
    }
    let rows: Vec<_> = rows.into_iter().chain(default_rows).chain(app_rows).collect();
    if !b.no_video {
        bench_video(viewsync_core::par::available_cores())?;
        bench_pose()?;
    }
    if let Some(j) = &b.json {
        viewsync_io::atomic::write_bytes(j, serde_json::to_string_pretty(&rows)?.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The long-recording row ([`viewsync_lab::bench::run_long_event`]), said on stderr when done.
fn long_event_row(b: &BenchArgs, threads: Option<usize>) -> Result<viewsync_lab::bench::BenchRow> {
    let motions: Vec<_> = viewsync_lab::eval::load_clips(&b.motions)?
        .into_iter()
        .map(|(_, m)| m)
        .collect();
    let r = viewsync_lab::bench::run_long_event(b.long_event, &motions, crate::args::par(threads))?;
    eprintln!(
        "viewsync: bench: {} {}x{}: {:.3} s",
        r.kernel, r.frames_a, r.frames_b, r.seconds
    );
    Ok(r)
}

/// `viewsync bench`'s pose rows: `viewsync pose` on the demo's cam01 (1080×1920, 100 frames)
/// and on the same clip turned to 1920×1080, end to end and the tracking alone.
fn bench_pose() -> Result<()> {
    let Some(src) = super::demo::real_footage() else {
        outln!("pose: skipped (data/real/pose2sim_demo/ not found)");
        return Ok(());
    };
    let clip = src.join("cam01.mp4");
    let dir = tempfile::tempdir().context("temporary folder")?;
    let landscape = dir.path().join("cam01_1920x1080.mp4");
    let turned = std::process::Command::new("ffmpeg")
        .args(["-nostdin", "-loglevel", "error", "-y", "-i"])
        .arg(&clip)
        .args([
            "-vf",
            "transpose=1",
            "-c:v",
            "libx264",
            "-crf",
            "18",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(&landscape)
        .status();
    let mut clips = vec![clip];
    if turned.is_ok_and(|s| s.success()) {
        clips.push(landscape);
    }
    for c in clips {
        // A cache of its own, empty: the first run computes, the second reads it back.
        let cache = tempfile::tempdir().context("temporary folder")?;
        let params = viewsync_vision::pose::PoseParams {
            cache: viewsync_vision::pose::CacheUse::Dir(cache.path().to_path_buf()),
            ..Default::default()
        };
        match viewsync_vision::pose::estimate(&c, &params, &viewsync_pipeline::Silent) {
            Ok(o) => {
                let total = o.discover_seconds + o.track_seconds;
                let st = &o.stages;
                outln!(
                    "pose (MediaPipe Pose full, the only model the wheel holds; {}×{}, {} frames, {} people found): {:.1} frames/s end to end ({total:.1} s: {:.1} s to start and find the people on the key frames (decoding {:.1} s, searching {:.1} s, summed over threads), {:.1} s following them: landmark model {:.1} s, decoding {:.1} s, conversion and crops {:.1} s, summed over threads)",
                    o.size.0,
                    o.size.1,
                    o.frames,
                    o.people.len(),
                    o.frames as f64 / total,
                    o.discover_seconds,
                    st.discover_decode,
                    st.discover_model,
                    o.track_seconds,
                    st.model,
                    st.decode,
                    st.prepare
                );
                let t = std::time::Instant::now();
                let again = viewsync_vision::pose::estimate(&c, &params, &viewsync_pipeline::Silent)?;
                let hit = t.elapsed().as_secs_f64();
                let how = if again.cache == viewsync_vision::pose::CacheStatus::Hit {
                    "read from the cache (the video hashed, the entry checked)".to_string()
                } else {
                    format!("NOT read from the cache: {:?}", again.cache)
                };
                outln!(
                    "pose again, {how}: {hit:.3} s, {:.0}× faster than computing",
                    total / hit.max(1e-6)
                );
            }
            Err(e) => outln!("pose: skipped ({e})"),
        }
    }
    bench_four(&src)
}

/// The bench's rows on the demo's four cameras: posed side by side as `sync` poses them (two
/// at a time, a core each), and the preview mosaic of the four.
fn bench_four(src: &std::path::Path) -> Result<()> {
    use viewsync_vision::pose::{estimate, CacheUse, PoseParams};
    let videos: Vec<PathBuf> = (1..=4).map(|k| src.join(format!("cam0{k}.mp4"))).collect();
    let params = PoseParams {
        cache: CacheUse::Off,
        workers: 1,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let results = crate::args::side_by_side(videos.len(), 2, |i| {
        estimate(&videos[i], &params, &viewsync_pipeline::Silent).map(|o| o.frames)
    });
    let secs = t.elapsed().as_secs_f64();
    match results.into_iter().collect::<Result<Vec<usize>, _>>() {
        Ok(frames) => {
            let n: usize = frames.iter().sum();
            outln!(
                "pose of the demo's four cameras side by side (two at a time, as sync poses them): {n} frames in {secs:.1} s, {:.1} frames/s",
                n as f64 / secs
            );
        }
        Err(e) => outln!("pose of four cameras: skipped ({e})"),
    }
    // The mosaic of the four at the preview size, each shown at its own frame (the demo is
    // synchronous): decoding, drawing and encoding.
    let dir = tempfile::tempdir().context("temporary folder")?;
    let ident = dir.path().join("same.csv");
    let frames = viewsync_io::video::probe(&videos[0])?.frames.unwrap_or(0);
    let mut csv = String::from("frame_a,frame_b\n");
    for k in 0..frames {
        csv.push_str(&format!("{k},{k}\n"));
    }
    std::fs::write(&ident, csv).context("temporary file")?;
    use viewsync_vision::render::{render, MosaicSize, RenderOptions, VideoInput};
    for size in [MosaicSize::Preview, MosaicSize::Full] {
        let out = dir.path().join("mosaic.mp4");
        let t = std::time::Instant::now();
        let r = render(
            &RenderOptions {
                reference: videos[0].clone(),
                reference_track: None,
                videos: videos[1..]
                    .iter()
                    .map(|v| VideoInput {
                        video: v.clone(),
                        path: ident.clone(),
                        track: None,
                    })
                    .collect(),
                output: Some(out),
                strip: None,
                mosaic_size: size,
            },
            &|_, _| {},
        );
        let secs = t.elapsed().as_secs_f64();
        match r {
            Ok(r) => outln!(
                "mosaic of the demo's four cameras ({size:?}: {}×{}, H.264): {} frames in {secs:.1} s, {:.1} frames/s",
                r.size.0,
                r.size.1,
                r.frames,
                r.frames as f64 / secs
            ),
            Err(e) => outln!("mosaic: skipped ({e})"),
        }
    }
    Ok(())
}

/// `viewsync bench`'s video row: H.264 decoding + mean-shift tracking of 5 markers at 640×480.
fn bench_video(threads: usize) -> Result<()> {
    let motion = viewsync_io::motion::parse_motion(super::demo::CLIP.as_bytes(), "bundled dance_a.csv")?;
    let case = synthesize(&SynthOptions::new(
        Source::Motion {
            motion,
            points: super::synth::VIDEO_POINTS.map(String::from).to_vec(),
        },
        1,
        0.0,
    ))?;
    let dir = tempfile::tempdir().context("temporary folder")?;
    match viewsync_lab::video_eval::bench_tracking(&case, dir.path(), 3) {
        Ok(views) => {
            for (k, (frames, fps)) in views.iter().enumerate() {
                outln!(
                    "video: decode (ffmpeg, H.264 640×480) + mean-shift tracking of 5 markers, view {}: {frames} frames, {fps:.0} frames/s (best of 3, {} threads)",
                    ["A", "B"][k],
                    threads
                );
            }
            Ok(())
        }
        Err(e) => {
            let e = anyhow::Error::from(e);
            if crate::errors::is_tool_missing(&e) {
                outln!("video: skipped ({})", crate::errors::render(&e));
                Ok(())
            } else {
                Err(e)
            }
        }
    }
}
