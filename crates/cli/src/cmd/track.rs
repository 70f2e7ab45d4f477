//! `viewsync track`: points followed through a video with mean shift, and `track --evaluate`.
use crate::progress::Progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::track::write_track;
use viewsync_vision::tracker::{stabilized, track_video, TrackerOptions, DEFAULT_LOST_BELOW, DEFAULT_RADIUS};

#[derive(Args)]
pub struct TrackArgs {
    /// The video file (any format ffmpeg reads) or a folder of PNG/JPEG frames.
    #[arg(required_unless_present = "evaluate")]
    pub video: Option<PathBuf>,
    /// A point to track, as NAME=X,Y in pixels on the start frame (repeat for several).
    #[arg(long = "point", value_name = "NAME=X,Y", required_unless_present = "evaluate")]
    pub points: Vec<String>,
    /// Kernel radius in pixels (a bit more than the target's radius); by default each target's
    /// own size on the start frame sets it (1.4 × its radius + 3 px, 6–40 px).
    #[arg(long)]
    pub radius: Option<f64>,
    /// The frame (0-based) the points are given on; tracking runs from it to the end and back to
    /// frame 0, so choose a frame where every target is clearly visible.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Similarity (Bhattacharyya coefficient) below which a target counts as lost.
    #[arg(long, default_value_t = DEFAULT_LOST_BELOW)]
    pub lost_below: f64,
    /// Subtract this static point's motion from the others (a moving camera); it is not written.
    #[arg(long, value_name = "NAME")]
    pub stabilize: Option<String>,
    /// Output track CSV (frame,point,x,y,confidence); with --evaluate, a folder that keeps each
    /// case's videos, tracks, anchors, ground truth and alignment (OUT/<clip>_<seed>/).
    #[arg(short = 'o', long = "output", required_unless_present = "evaluate")]
    pub output: Option<PathBuf>,
    /// Measure the whole video pipeline instead: render cases of these motion clips (comma-
    /// separated CSVs) as H.264 videos, track, align, score.
    #[arg(long, value_name = "MOTION.csv", value_delimiter = ',')]
    pub evaluate: Vec<PathBuf>,
    /// With --evaluate: cases per clip.
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    /// With --evaluate: noise σ (px) of the hand-picked anchors.
    #[arg(long, default_value_t = 1.0)]
    pub anchor_noise: f64,
}

fn parse_point(s: &str) -> Result<(String, [f64; 2])> {
    let err = || format!("--point '{s}': expected NAME=X,Y (e.g. hand=312.5,201)");
    let (name, xy) = s.split_once('=').with_context(err)?;
    let (x, y) = xy.split_once(',').with_context(err)?;
    let name = name.trim();
    if name.is_empty() || name.contains(',') {
        bail!("{}", err());
    }
    let x: f64 = x
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .with_context(err)?;
    let y: f64 = y
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .with_context(err)?;
    Ok((name.to_string(), [x, y]))
}

pub fn run(args: TrackArgs) -> Result<ExitCode> {
    if !args.evaluate.is_empty() {
        return evaluate(&args);
    }
    let (Some(video), Some(output)) = (&args.video, &args.output) else {
        bail!("give VIDEO, --point and -o (or --evaluate)");
    };
    crate::args::refuse_outputs(&[(output, crate::args::Kind::Data)], &[video])?;
    let points: Vec<(String, [f64; 2])> = args.points.iter().map(|p| parse_point(p)).collect::<Result<_>>()?;
    let opts = TrackerOptions {
        radius: args.radius.unwrap_or(DEFAULT_RADIUS),
        auto_radius: args.radius.is_none(),
        lost_below: args.lost_below,
    };
    let frames = viewsync_io::video::probe(video)?.frames.unwrap_or(0);
    let progress = Progress::new(None);
    let tv = track_video(video, args.start, &points, &opts, &|k| progress.set(k, frames.max(k)))?;
    progress.finish();
    let (n, secs, lost) = (tv.frames, tv.seconds, tv.lost);
    let mut track = tv.track;
    viewsync_vision::pose::attach_times(video, &mut track)?;
    if let Some(s) = &args.stabilize {
        track = stabilized(&track, s)?;
    }
    write_track(output, &track)?;
    let lost_note: Vec<String> = points
        .iter()
        .zip(&lost)
        .filter(|(_, &l)| l > 0)
        .map(|((p, _), l)| format!("{p} lost in {l} frames"))
        .collect();
    outln!(
        "wrote {}: frames 0–{} ({n}{}), points {}; {:.0} frames/s{}",
        output.display(),
        n - 1,
        if args.start > 0 {
            format!(", tracked both ways from frame {}", args.start)
        } else {
            String::new()
        },
        track.points.join(","),
        n as f64 / secs.max(1e-9),
        if lost_note.is_empty() {
            String::new()
        } else {
            format!("; {} (written as missing)", lost_note.join(", "))
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// `viewsync track --evaluate`: the tracker and the end-to-end alignment on rendered videos.
fn evaluate(args: &TrackArgs) -> Result<ExitCode> {
    use viewsync_lab::video_eval::run_case;
    use viewsync_synth::{Source, SynthOptions};
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    // With -o, each case's files stay in OUT/<clip>_<seed>/ (to rerun a case by hand).
    let temp = tempfile::tempdir().context("temporary folder")?;
    outln!("| clip | seed | frames A/B | tracker median px | p95 px | lost % | ≤1 frame % | decode+track fps |");
    outln!("|---|---|---|---|---|---|---|---|");
    let (mut med, mut within, mut fps, mut all) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for clip in &args.evaluate {
        let motion = viewsync_io::motion::load_motion(clip)?;
        let points: Vec<String> = if super::synth::VIDEO_POINTS
            .iter()
            .all(|v| motion.points.iter().any(|q| q == v))
        {
            super::synth::VIDEO_POINTS.map(String::from).to_vec()
        } else {
            motion.points.iter().take(5).cloned().collect()
        };
        for seed in 0..args.seeds {
            let opts = SynthOptions::new(
                Source::Motion {
                    motion: motion.clone(),
                    points: points.clone(),
                },
                seed,
                args.anchor_noise,
            );
            let stem = clip.file_stem().unwrap_or_default().to_string_lossy();
            let dir = match &args.output {
                Some(out) => out.join(format!("{stem}_{seed}")),
                None => temp.path().join(format!("{stem}_{seed}")),
            };
            std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
            let r = run_case(&opts, &dir, &viewsync_pipeline::AlignOptions::default())?;
            outln!(
                "| {} | {seed} | {}/{} | {:.2} | {:.2} | {:.1} | {:.1} | {:.0} |",
                stem,
                r.frames.0,
                r.frames.1,
                r.tracker_median_px,
                r.tracker_p95_px,
                r.lost_pct,
                r.within_1,
                r.track_fps
            );
            med.push(r.tracker_median_px);
            within.push(r.within_1);
            fps.push(r.track_fps);
            all.push(r);
        }
    }
    let median = |v: &mut Vec<f64>| viewsync_core::stats::upper_median(v).unwrap_or(f64::NAN);
    outln!(
        "\nmedian over {} cases: tracker error {:.2} px, aligned within 1 frame {:.1} %, decode+track {:.0} frames/s (640×480, {} points, H.264)",
        all.len(),
        median(&mut med),
        median(&mut within),
        median(&mut fps),
        super::synth::VIDEO_POINTS.len()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_syntax() {
        assert_eq!(parse_point("hand=3.5,4").unwrap(), ("hand".into(), [3.5, 4.0]));
        assert!(parse_point("hand=3.5").is_err());
        assert!(parse_point("=1,2").is_err());
        assert!(parse_point("a=1,nan").is_err());
    }
}
