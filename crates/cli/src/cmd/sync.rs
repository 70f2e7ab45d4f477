//! `viewsync sync`: N recordings onto one timeline (and `sync --evaluate`).
use crate::args::{load_anchors, InputArgs, Tuning};
use crate::progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::path::{write_alignment, write_mapping};
use viewsync_io::sync::{write_consistency, write_to_reference, ConsistencyRow};
use viewsync_lab::sync_eval;
use viewsync_pipeline::sync::sync;
use viewsync_vision::render::MosaicSize;

/// Arguments of `viewsync sync`.
#[derive(Args)]
pub struct SyncArgs {
    /// Track files (any input format) or videos (their body keypoints are found first, as
    /// `viewsync pose` does, and the synchronized mosaic is rendered); names are the file stems.
    pub tracks: Vec<PathBuf>,
    /// The reference: a track's name or its 1-based position (default: the first).
    #[arg(long)]
    pub reference: Option<String>,
    /// Folder of anchors files `<a>__<b>.csv` for the pairs that have them.
    #[arg(long)]
    pub anchors_dir: Option<PathBuf>,
    /// Output folder: pairs/<a>__<b>.csv, to_reference.csv, consistency.csv, offsets.csv, sync.json.
    #[arg(short = 'o', long = "output", required_unless_present = "evaluate")]
    pub output: Option<PathBuf>,
    /// The videos of the tracks, in the same order (comma-separated): also writes the
    /// synchronized mosaic synced.mp4, strip.png, and from_reference/<name>.csv.
    #[arg(long, value_delimiter = ',', value_name = "VIDEO")]
    pub videos: Vec<PathBuf>,
    /// The synchronized mosaic's size: preview (each tile at most 720 px on its long side) or
    /// full (the reference's size, at most 1920 px wide).
    #[arg(long, default_value = "preview", value_name = "preview|full")]
    pub mosaic_size: MosaicSize,
    /// With videos: no mosaic and no strip (only the offsets and mappings are wanted).
    #[arg(long)]
    pub no_mosaic: bool,
    /// Also export every camera cut to the span all of them cover, on one constant frame grid:
    /// DIR/<name>.mp4 (videos, re-encoded), DIR/<name>.csv (its track on the grid, with
    /// `time`), DIR/<name>/ (OpenPose folders, files renamed to the common frames) and
    /// DIR/timeline.json. Frame k of every file is the same instant.
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
    /// The export's frame rate (default: the reference's).
    #[arg(long, value_name = "FPS", requires = "export")]
    pub export_fps: Option<f64>,
    /// Evaluate instead: one clip from 6 viewpoints (all joints, no anchors) per seed.
    #[arg(long, value_name = "MOTION.csv")]
    pub evaluate: Option<PathBuf>,
    /// Seeds for --evaluate.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Noise σ (px) for --evaluate.
    #[arg(long, default_value_t = 2.0)]
    pub noise: f64,
    /// Local cost (default: epipolar).
    #[arg(long)]
    pub method: Option<String>,
    #[command(flatten)]
    pub fps: crate::args::FpsArg,
    #[command(flatten)]
    pub tuning: Tuning,
    #[command(flatten)]
    pub input: InputArgs,
}

/// `viewsync sync`.
pub fn run(args: SyncArgs, threads: Option<usize>) -> Result<ExitCode> {
    let aligner = args.tuning.aligner(args.method.as_deref(), threads)?;
    if let Some(m) = &args.evaluate {
        let motion = viewsync_io::motion::load_motion(m)?;
        let res = sync_eval::evaluate(&motion, args.seeds, args.noise, 6, &aligner)?;
        let s = sync_eval::summarize(&res);
        outln!(
            "sync evaluation ({}, 6 views, {} seeds, {} px, {}): sequences mapped to the reference with >= 95% of frames within 1 frame: {}/{}; median {:.1}%, worst {:.1}%; median consistency error {:.3} frames (worst seed {:.3})",
            m.display(),
            args.seeds,
            args.noise,
            aligner.options().label(),
            s.sequences_ok,
            s.sequences,
            s.median_pct,
            s.worst_pct,
            s.median_consistency,
            s.worst_consistency
        );
        return Ok(ExitCode::SUCCESS);
    }
    if args.tracks.len() < 2 {
        bail!("sync needs at least two track files (or --evaluate MOTION.csv)");
    }
    let output = args.output.clone().context("-o OUT_DIR is required")?;
    if !args.videos.is_empty() && args.videos.len() != args.tracks.len() {
        bail!(
            "--videos gives {} videos for {} tracks: one per track, in the same order",
            args.videos.len(),
            args.tracks.len()
        );
    }
    let mut names: Vec<String> = Vec::new();
    for p in &args.tracks {
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| p.display().to_string());
        if names.contains(&name) {
            bail!("{}: two tracks are named '{name}' (names are file stems)", p.display());
        }
        names.push(name);
    }
    // Several people in a camera: the same one in every camera, by the geometry.
    let loaded = args.input.load_same_person(
        &args.tracks,
        &names,
        args.input.gaps_for(&aligner.options().method),
        aligner.par(),
    )?;
    let mut tracks: Vec<(String, viewsync_types::Track)> = names.into_iter().zip(loaded).collect();
    let reference = match &args.reference {
        None => 0,
        Some(r) => match tracks.iter().position(|(n, _)| n == r) {
            Some(k) => k,
            None => match r.parse::<usize>() {
                Ok(k) if k >= 1 && k <= tracks.len() => k - 1,
                _ => bail!(
                    "--reference {r}: no track of that name, and not a position 1..={}",
                    tracks.len()
                ),
            },
        },
    };
    // Every file this run writes, checked before the work: none may replace an input.
    let videos: Vec<PathBuf> = if args.videos.is_empty() && args.tracks.iter().all(|p| crate::args::is_video(p)) {
        args.tracks.clone()
    } else {
        args.videos.clone()
    };
    // Frame rates: `--fps`, else the videos' own (given with `--videos` for track files).
    let paths: Vec<&std::path::Path> = args.tracks.iter().map(|p| p.as_path()).collect();
    args.fps
        .apply(&mut tracks.iter_mut().map(|(_, t)| t).collect::<Vec<_>>(), &paths)?;
    if args.fps.fps.is_empty() && !args.videos.is_empty() {
        for ((_, t), v) in tracks.iter_mut().zip(&args.videos) {
            let info = viewsync_io::video::probe(v)?;
            if t.fps.is_none() && info.fps_known {
                t.fps = Some(info.fps);
            }
        }
    }
    let mut files: Vec<PathBuf> = ["to_reference.csv", "consistency.csv", "offsets.csv", "sync.json"]
        .iter()
        .map(PathBuf::from)
        .collect();
    for a in 0..tracks.len() {
        for b in a + 1..tracks.len() {
            files.push(PathBuf::from("pairs").join(format!("{}__{}.csv", tracks[a].0, tracks[b].0)));
        }
        if !videos.is_empty() {
            files.push(PathBuf::from("from_reference").join(format!("{}.csv", tracks[a].0)));
        }
    }
    if !videos.is_empty() && !args.no_mosaic {
        files.extend(["synced.mp4", "strip.png"].iter().map(PathBuf::from));
    }
    if !videos.is_empty() {
        files.extend(["player.html", "player.json"].iter().map(PathBuf::from));
    }
    if let Some(dir) = &args.anchors_dir {
        if !dir.is_dir() {
            bail!("{}: no such folder (--anchors-dir)", dir.display());
        }
    }
    // Each pair's anchors file, looked for once: `DIR/<a>__<b>.csv` when it exists.
    let anchor_files: Vec<((usize, usize), PathBuf)> = match &args.anchors_dir {
        Some(dir) => (0..tracks.len())
            .flat_map(|a| (a + 1..tracks.len()).map(move |b| (a, b)))
            .map(|(a, b)| ((a, b), dir.join(format!("{}__{}.csv", tracks[a].0, tracks[b].0))))
            .filter(|(_, p)| p.exists())
            .collect(),
        None => Vec::new(),
    };
    let inputs: Vec<&std::path::Path> = args
        .tracks
        .iter()
        .chain(&args.videos)
        .map(|p| p.as_path())
        .chain(anchor_files.iter().map(|(_, p)| p.as_path()))
        .collect();
    crate::args::refuse_output_dir(&output, &files, &inputs)?;
    // The export's files, checked as well: an input folder or files it would replace refused.
    let sources: Vec<super::export::Source> = (0..tracks.len())
        .map(|s| {
            if let Some(v) = videos.get(s) {
                super::export::Source::Video(v.clone())
            } else if args.tracks[s].is_dir() {
                super::export::Source::OpenPose(args.tracks[s].clone())
            } else {
                super::export::Source::Track
            }
        })
        .collect();
    if let Some(dir) = &args.export {
        if let Some(f) = args.export_fps {
            if !(f.is_finite() && f > 0.0) {
                bail!("--export-fps {f}: not a positive frame rate");
            }
        }
        if std::fs::canonicalize(dir)
            .ok()
            .is_some_and(|d| std::fs::canonicalize(&output).ok() == Some(d))
            || dir == &output
        {
            bail!(
                "{}: --export is also -o: give the export a folder of its own",
                dir.display()
            );
        }
        let names: Vec<String> = tracks.iter().map(|(n, _)| n.clone()).collect();
        let export_files = super::export::files(&names, &sources);
        // Input folders too (OpenPose folders are among the tracks; the anchors' folder).
        let mut export_inputs = inputs.clone();
        export_inputs.extend(args.anchors_dir.as_deref());
        crate::args::refuse_output_dir(dir, &export_files, &export_inputs)?;
        if let Some(f) = export_files.iter().map(|f| dir.join(f)).find(|f| f.exists()) {
            bail!(
                "{}: exists: the export would overwrite it (give --export a new or empty folder)",
                f.display()
            );
        }
        for (n, src) in names.iter().zip(&sources) {
            let sub = dir.join(n);
            if matches!(src, super::export::Source::OpenPose(_))
                && std::fs::read_dir(&sub).is_ok_and(|mut e| e.next().is_some())
            {
                bail!(
                    "{}: exists and is not empty: the export would write its files into it",
                    sub.display()
                );
            }
        }
        if !videos.is_empty() {
            viewsync_io::video::require_ffmpeg(&dir.join(format!("{}.mp4", names[0])))?;
        }
    }
    let mut anchors = HashMap::new();
    for (pair, p) in &anchor_files {
        anchors.insert(*pair, load_anchors(p, aligner.options().camera)?);
    }
    let bar = progress::Progress::new(None);
    let r = sync(&tracks, reference, &anchors, &aligner, &bar)?;
    bar.finish();
    // Every output is written into a staging folder and moved into OUT only when all are: a
    // mosaic that fails (a video shorter than its track) leaves no offsets behind.
    let staged = viewsync_io::atomic::Staged::new(&output)?;
    let final_dir = output.clone();
    let output = staged.path().to_path_buf();
    let written = (|| -> Result<()> {
        std::fs::create_dir_all(output.join("pairs"))
            .with_context(|| format!("{}: cannot create folder", final_dir.display()))?;
        for (a, b, out) in &r.pairs {
            write_alignment(
                &output
                    .join("pairs")
                    .join(format!("{}__{}.csv", r.names[*a], r.names[*b])),
                &out.rows,
            )?;
        }
        let rows: Vec<(&str, i64, f64)> = r
            .to_reference
            .iter()
            .map(|(s, f, t)| (r.names[*s].as_str(), *f, *t))
            .collect();
        write_to_reference(&output.join("to_reference.csv"), &rows)?;
        let triples: Vec<ConsistencyRow> = r
            .consistency
            .iter()
            .map(|t| ConsistencyRow {
                names: t.names.clone(),
                frames: t.frames,
                median_error: t.median_error,
                mean_error: t.mean_error,
                max_error: t.max_error,
            })
            .collect();
        write_consistency(&output.join("consistency.csv"), &triples)?;
        // The whole result by name, as Python's `SyncResult.to_dict()` gives it.
        let summary = serde_json::to_string_pretty(&r.summary()).context("sync.json")?;
        viewsync_io::atomic::write_bytes(&output.join("sync.json"), summary.as_bytes())?;
        if let Some(o) = &r.offsets {
            let mut order: Vec<usize> = vec![r.reference];
            order.extend((0..r.names.len()).filter(|&s| s != r.reference && !r.is_misfit(s)));
            // With frame times (or rates) everywhere: `offset_seconds` after `rate` (FORMATS.md).
            let timed = order.iter().all(|&s| o.sequences[s].seconds.is_some());
            let mut text = String::from(if timed {
                "name,offset_frames,rate,offset_seconds,confidence\n"
            } else {
                "name,offset_frames,rate,confidence\n"
            });
            for s in order {
                let q = o.sequences[s];
                let secs = q
                    .seconds
                    .filter(|_| timed)
                    .map_or(String::new(), |(os, _)| format!("{os:.6},"));
                text.push_str(&format!(
                    "{},{:.4},{:.6},{secs}{:.3}\n",
                    r.names[s], q.offset, q.rate, q.confidence
                ));
            }
            viewsync_io::atomic::write_bytes(&output.join("offsets.csv"), text.as_bytes())?;
            for (a, b, e) in &o.pair_residuals {
                outln!(
                    "pair {} vs {}: residual against the joint solution {e:.3} frames",
                    r.names[*a],
                    r.names[*b]
                );
            }
        }
        // Videos given for the tracks are the videos of the mosaic, and of the player.
        if !videos.is_empty() {
            let mosaic = (!args.no_mosaic).then_some(args.mosaic_size);
            render_videos(&videos, &tracks, &r, &output, &final_dir, mosaic)?;
            super::player::write(&output, &super::player::data(&tracks, &videos, &r, &final_dir)?)?;
        }
        Ok(())
    })();
    // The export, staged beside its folder: written whole or not at all.
    let exported = match (&written, &args.export) {
        (Ok(()), Some(dir)) => {
            let st = viewsync_io::atomic::Staged::new(dir)?;
            let workers = threads.unwrap_or(0);
            let workers = if workers == 0 {
                std::thread::available_parallelism().map_or(1, |n| n.get())
            } else {
                workers
            };
            match super::export::write(st.path(), &tracks, &sources, &r, args.export_fps, workers) {
                Ok((_, line)) => Some((st, line)),
                Err(e) => {
                    let text = crate::errors::render(&e);
                    let tmp = st.path().display().to_string();
                    bail!("{}", text.replace(&tmp, &dir.display().to_string()));
                }
            }
        }
        _ => None,
    };
    // A message about a file being written names it where it was going to be, not the staging
    // folder (which is gone).
    if let Err(e) = written {
        let text = crate::errors::render(&e);
        let (tmp, out) = (output.display().to_string(), final_dir.display().to_string());
        if text.contains(&tmp) {
            bail!("{}", text.replace(&tmp, &out));
        }
        return Err(e);
    }
    staged.commit()?;
    if let Some((st, line)) = exported {
        st.commit()?;
        outln!(
            "{line}; wrote {}",
            args.export.as_ref().expect("export asked").display()
        );
    }
    let output = final_dir;
    outln!(
        "synced {} tracks onto '{}': {} pairs, {} consistency triples, median consistency error {:.3} frames; wrote {}",
        r.names.len() - r.misfits.len(),
        r.names[r.reference],
        r.pairs.len(),
        r.consistency.len(),
        r.median_consistency(),
        output.display()
    );
    if r.misfits.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    // Cameras that contradict the others: named, left out of the offsets, the mappings and
    // the mosaic, and the exit code says so (FORMATS.md, "Sync offsets").
    for m in &r.misfits {
        outln!(
            "inconsistent: '{}' does not fit the others: {} of its {} triples disagree by more than {} frames (median {:.1} frames), its pairs' mean confidence {:.2}; left out of offsets.csv, to_reference.csv, from_reference/ and the mosaic",
            r.names[m.sequence],
            m.inconsistent_triples,
            m.triples,
            viewsync_pipeline::sync::INCONSISTENT_FRAMES,
            m.median_error,
            m.confidence
        );
    }
    if r.reference != reference {
        outln!(
            "inconsistent: the reference '{}' does not fit; the timeline is on '{}'",
            r.names[reference],
            r.names[r.reference]
        );
    }
    Ok(ExitCode::from(INCONSISTENT_EXIT))
}

/// `sync`'s exit code when some cameras are inconsistent with the others (FORMATS.md).
pub const INCONSISTENT_EXIT: u8 = 3;

/// Each video's time at every reference frame (`from_reference/<name>.csv`), and the
/// synchronized mosaic of that size unless `mosaic` is `None`.
fn render_videos(
    paths: &[PathBuf],
    tracks: &[(String, viewsync_types::Track)],
    r: &viewsync_pipeline::sync::SyncResult,
    output: &std::path::Path,
    final_dir: &std::path::Path,
    mosaic: Option<MosaicSize>,
) -> Result<()> {
    use viewsync_vision::render::{render, RenderOptions, VideoInput};
    let dir = output.join("from_reference");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
    let reference = r.reference;
    let ref_frames = &tracks[reference].1.frames;
    let mut videos = Vec::new();
    for (s, (name, track)) in tracks.iter().enumerate() {
        if s == reference || r.is_misfit(s) {
            continue;
        }
        let p = dir.join(format!("{name}.csv"));
        write_mapping(&p, &r.from_reference(s, ref_frames))?;
        videos.push(VideoInput {
            video: paths[s].clone(),
            path: p,
            track: Some(track.clone()),
        });
    }
    let Some(mosaic_size) = mosaic else {
        return Ok(());
    };
    let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} mosaic frames {elapsed} (eta {eta})"));
    let summary = render(
        &RenderOptions {
            reference: paths[reference].clone(),
            reference_track: Some(tracks[reference].1.clone()),
            videos,
            output: Some(output.join("synced.mp4")),
            strip: Some((6, output.join("strip.png"))),
            mosaic_size,
        },
        &|done, total| bar.set(done as usize, total as usize),
    )?;
    bar.finish();
    outln!(
        "wrote {}: {} frames of {}×{}, and strip.png",
        final_dir.join("synced.mp4").display(),
        summary.frames,
        summary.size.0,
        summary.size.1
    );
    Ok(())
}
