//! `viewsync render`: synchronized videos side by side, and a key-frame strip.
use crate::progress::Progress;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_io::track::{load_track, TrackOptions};
use viewsync_vision::render::{render, MosaicSize, RenderOptions, VideoInput};

#[derive(Args)]
pub struct RenderArgs {
    /// The reference video (or frame folder).
    #[arg(long)]
    pub reference: PathBuf,
    /// Track of the reference, drawn over it.
    #[arg(long)]
    pub reference_track: Option<PathBuf>,
    /// Another video with its alignment to the reference (reference = A), and optionally its
    /// track to draw: VIDEO:PATH.csv[:TRACK.csv]. Repeat for several.
    #[arg(long = "video", value_name = "VIDEO:PATH.csv[:TRACK.csv]", required = true)]
    pub videos: Vec<String>,
    /// Key frames in the strip.
    #[arg(long, default_value_t = 6)]
    pub keyframes: usize,
    /// Write a strip of --keyframes synchronized key frames (PNG).
    #[arg(long)]
    pub strip: Option<PathBuf>,
    /// The synchronized mosaic: an .mp4 (H.264) or a folder of PNG frames.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// The mosaic's size: preview (each tile at most 720 px on its long side) or full (the
    /// reference's size, at most 1920 px wide).
    #[arg(long, default_value = "preview", value_name = "preview|full")]
    pub mosaic_size: MosaicSize,
}

fn overlay_track(p: &Path) -> Result<viewsync_types::Track> {
    // Drawn as tracked: missing stays missing.
    Ok(load_track(p, &TrackOptions::fill(0))
        .or_else(|_| load_track(p, &TrackOptions::default()))?
        .track)
}

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let mut videos = Vec::new();
    for v in &args.videos {
        let parts: Vec<&str> = v.split(':').collect();
        let (video, path, track) = match parts.as_slice() {
            [v, p] => (v, p, None),
            [v, p, t] => (v, p, Some(t)),
            _ => bail!("--video '{v}': expected VIDEO:PATH.csv or VIDEO:PATH.csv:TRACK.csv"),
        };
        videos.push(VideoInput {
            video: PathBuf::from(video),
            path: PathBuf::from(path),
            track: track.map(|t| overlay_track(Path::new(t))).transpose()?,
        });
    }
    // No output may replace an input, a special file or the other output. The mosaic may be a
    // folder of frames: then only that it is no input and no symbolic link.
    let mut inputs: Vec<&Path> = vec![args.reference.as_path()];
    inputs.extend(args.reference_track.as_deref());
    for v in &videos {
        inputs.push(v.video.as_path());
        inputs.push(v.path.as_path());
    }
    let track_files: Vec<PathBuf> = args
        .videos
        .iter()
        .filter_map(|v| v.split(':').nth(2).map(PathBuf::from))
        .collect();
    inputs.extend(track_files.iter().map(|p| p.as_path()));
    // The strip's extension (.png, .jpg) is checked by `render` before any frame is decoded.
    use crate::args::Kind;
    let mut files: Vec<(&Path, Kind)> = args.strip.as_deref().map(|p| (p, Kind::Data)).into_iter().collect();
    match &args.output {
        Some(o) if o.extension().is_some_and(|e| e.eq_ignore_ascii_case("mp4")) => files.push((o, Kind::Data)),
        Some(o) => crate::args::refuse_output_dir(o, &[], &inputs)?,
        None => {}
    }
    crate::args::refuse_outputs(&files, &inputs)?;
    let opts = RenderOptions {
        reference: args.reference.clone(),
        reference_track: args.reference_track.as_deref().map(overlay_track).transpose()?,
        videos,
        output: args.output.clone(),
        strip: args.strip.clone().map(|s| (args.keyframes, s)),
        mosaic_size: args.mosaic_size,
    };
    let progress = Progress::new(Some("{bar:40} {pos}/{len} mosaic frames {elapsed} (eta {eta})"));
    let summary = render(&opts, &|done, total| progress.set(done as usize, total as usize))?;
    progress.finish();
    if let Some(o) = &args.output {
        outln!(
            "wrote {}: {} frames of {}×{} (reference frames {}–{})",
            o.display(),
            summary.frames,
            summary.size.0,
            summary.size.1,
            summary.reference_frames.0,
            summary.reference_frames.1
        );
    }
    if let Some(s) = &args.strip {
        outln!(
            "wrote {}: key frames {}",
            s.display(),
            summary
                .keyframes
                .iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}
