//! `viewsync synth`: a two-view case with known truth (and its videos).
use crate::progress::Progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_io::anchors::write_anchors;
use viewsync_io::path::write_ground_truth;
use viewsync_io::track::write_track;
use viewsync_lab::video_eval::write_view;
use viewsync_synth::{synthesize, NoiseUnits, Source, SynthCase, SynthOptions, CURVE_FRAMES, DEFAULT_ANCHORS};

/// Points a synthetic video shows by default: what a coach would mark.
pub const VIDEO_POINTS: [&str; 5] = ["head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"];

/// Arguments of `viewsync synth`.
#[derive(Args)]
pub struct SynthArgs {
    /// 3-D motion CSV (frame,point,X,Y,Z); without it, the paper's sinusoidal curve.
    #[arg(long)]
    motion: Option<PathBuf>,
    /// Points of the motion to keep, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    points: Vec<String>,
    /// Frames of A for the curve, or for a --long recording.
    #[arg(long, default_value_t = CURVE_FRAMES)]
    frames: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Gaussian noise σ on tracks and anchors.
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Units of --noise: px or normalized (Hartley units, the paper's σ = 1e-5).
    #[arg(long, default_value = "px")]
    noise_units: String,
    /// Number of static anchor points.
    #[arg(long, default_value_t = DEFAULT_ANCHORS)]
    anchors_count: usize,
    /// Insert a near-pause in B.
    #[arg(long)]
    pause: bool,
    /// Make B an excerpt showing this fraction (0..1) of A's duration; gt.csv then lists only
    /// the frames of A that B shows.
    #[arg(long, value_name = "FRACTION")]
    excerpt: Option<f64>,
    /// Multiply focal lengths and distances by this (≥ 1): nearly affine cameras.
    #[arg(long, default_value_t = 1.0)]
    telephoto: f64,
    /// Fraction of tracked values left missing (tracker dropouts).
    #[arg(long, default_value_t = 0.0)]
    dropout: f64,
    /// Fraction of tracked values replaced by gross errors 20–60 px off (tracker glitches).
    #[arg(long, default_value_t = 0.0)]
    outliers: f64,
    /// Also render both views as H.264 videos A.mp4 and B.mp4 (a tiled floor, one coloured
    /// marker per point; default points for a motion: head, wrists, ankles).
    #[arg(long)]
    video: bool,
    /// With --video: PNG frame folders A_frames/ and B_frames/ instead of MP4 (no ffmpeg).
    #[arg(long, requires = "video")]
    video_frames: bool,
    /// A long recording of --frames frames: more frames are more motion. Without --motion, a
    /// curve that goes on at the paper's speed per frame (instead of the paper's curve sampled
    /// more finely); with --motion (a clip, or a folder of clips), a performance that never repeats:
    /// random pieces of the clips at random speeds and headings, blended.
    #[arg(long)]
    long: bool,
    /// Cameras filming one event: B's frames an affine function of A's (the ratio of two of
    /// 24, 25, 30, 50 and 60 fps within 0.8–1.25, times a clock drift of up to 0.01 %), the recordings overlapping partially (B starts later, A stops
    /// earlier); gt.csv lists the frames of A inside the overlap.
    #[arg(long, conflicts_with_all = ["pause", "excerpt"])]
    affine: bool,
    /// With --affine: B's rate drawn continuously in 0.8–1.25 (a phone's real average rate, a
    /// slowed clip) instead of a ratio of common frame rates.
    #[arg(long, requires = "affine")]
    continuous_rate: bool,
    /// With --affine: B frames per A frame exactly this (30 fps cameras: 1.0002 is a clock drift
    /// of 200 ppm) instead of a drawn rate.
    #[arg(long, requires = "affine", conflicts_with = "continuous_rate")]
    rate: Option<f64>,
    /// With --affine: A films at a variable frame rate, each interval between its frames
    /// (1 ± FRACTION) / fps at random (0.2: ±20 %). Both tracks then have a `time` column.
    #[arg(long, requires = "affine", value_name = "FRACTION", default_value_t = 0.0)]
    jitter: f64,
    /// With --affine: this fraction of B's frames dropped at random (a webcam's); B's frames
    /// numbered as the file holds them, its `time` column saying when each was taken.
    #[arg(long, requires = "affine", value_name = "FRACTION", default_value_t = 0.0)]
    drops: f64,
    /// With --affine: a run of this many consecutive B frames dropped, besides.
    #[arg(long, requires = "affine", value_name = "FRAMES", default_value_t = 0)]
    drop_run: usize,
    /// Output folder (A.csv, B.csv, anchors.csv, gt.csv).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
}

pub fn run(args: SynthArgs) -> Result<ExitCode> {
    let source = match &args.motion {
        Some(p) if args.long => {
            // A performance from the clips: a folder's (in name order) or one clip.
            let files: Vec<PathBuf> = if p.is_dir() {
                viewsync_io::library::csv_files(p)?
                    .into_iter()
                    .map(|(_, f)| f)
                    .collect()
            } else {
                vec![p.clone()]
            };
            let clips = files
                .iter()
                .map(|f| viewsync_io::motion::load_motion(f))
                .collect::<Result<Vec<_>, _>>()?;
            let motion = viewsync_synth::long::performance(&clips, args.frames, args.seed)
                .ok_or_else(|| anyhow::anyhow!("{}: no motion clips with the same points to play", p.display()))?;
            Source::Motion {
                motion,
                points: args.points.clone(),
            }
        }
        Some(p) => {
            let motion = viewsync_io::motion::load_motion(p)?;
            let mut points = args.points.clone();
            if args.video && points.is_empty() && VIDEO_POINTS.iter().all(|v| motion.points.iter().any(|q| q == v)) {
                points = VIDEO_POINTS.map(String::from).to_vec();
            }
            Source::Motion { motion, points }
        }
        None if args.long => Source::LongCurve { frames: args.frames },
        None => Source::Curve { frames: args.frames },
    };
    let noise_units = parse_units(&args.noise_units)?;
    let case = synthesize(&SynthOptions {
        source,
        seed: args.seed,
        noise: args.noise,
        noise_units,
        anchors: args.anchors_count,
        pause: args.pause,
        excerpt: args.excerpt,
        glitches: (args.dropout, args.outliers),
        focal_scale: args.telephoto,
        deviation: None,
        affine: args.affine,
        continuous_rate: args.continuous_rate,
        rate: args.rate,
        timing: viewsync_synth::Timing {
            jitter: args.jitter,
            drops: args.drops,
            drop_run: args.drop_run,
        },
    })?;
    if args.video && case.scene.points > viewsync_synth::scene::PALETTE.len() {
        bail!(
            "--video shows at most {} markers, the case has {} points: choose some with --points",
            viewsync_synth::scene::PALETTE.len(),
            case.scene.points
        );
    }
    if args.video && args.video_frames && case.seconds.is_some() {
        bail!("--video-frames keeps no frame times: --jitter, --drops and --drop-run need MP4 videos");
    }
    if args.video && !args.video_frames {
        viewsync_io::video::require_ffmpeg(&args.output.join("A.mp4"))?;
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create folder", args.output.display()))?;
    write_track(&args.output.join("A.csv"), &case.a)?;
    write_track(&args.output.join("B.csv"), &case.b)?;
    write_anchors(&args.output.join("anchors.csv"), &case.anchors)?;
    write_ground_truth(&args.output.join("gt.csv"), &case.truth)?;
    outln!(
        "wrote {}/{{A,B,anchors,gt}}.csv: frames_a={} frames_b={} points={} view_angle={:.1}deg noise_px={:.3},{:.3}",
        args.output.display(),
        case.a.len(),
        case.b.len(),
        case.a.points.len(),
        case.view_angle_deg,
        case.noise_px.0,
        case.noise_px.1
    );
    if let (Some((o, r)), Some((fa, fb))) = (case.affine, case.fps) {
        outln!("cameras at {fa} and {fb} fps: frame_b = {o:.6} + {r:.8} · frame_a");
    }
    if let Some((os, rs)) = case.seconds {
        outln!(
            "frame times: time_b = {os:.6} + {rs:.8} · time_a (seconds; gt.csv in B's frames as B.csv numbers them)"
        );
    }
    if args.video {
        let written = write_synth_videos(&case, &args.output, args.video_frames)?;
        outln!(
            "wrote {} ({} and {} frames, {} fps)",
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            case.a.len(),
            case.b.len(),
            case.fps
                .map_or(format!("{}", viewsync_lab::video_eval::VIDEO_FPS), |(a, b)| format!(
                    "{a} and {b}"
                )),
        );
        for (view, name) in [(0, "A"), (1, "B")] {
            let (start, points) = viewsync_lab::video_eval::start_points(&case, view);
            let pts: Vec<String> = points
                .iter()
                .map(|(p, c)| format!("--point {p}={:.2},{:.2}", c[0], c[1]))
                .collect();
            outln!("track {name} with: --start {start} {}", pts.join(" "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_units(s: &str) -> Result<NoiseUnits> {
    Ok(match s {
        "px" | "pixels" => NoiseUnits::Pixels,
        "normalized" | "normalised" | "norm" => NoiseUnits::Normalized,
        _ => bail!("--noise-units must be px or normalized, got '{s}'"),
    })
}

/// Renders both views of `case` into `dir`: A.mp4 and B.mp4, or with `folders` the PNG frame
/// folders A_frames/ and B_frames/. Returns the written paths.
pub fn write_synth_videos(case: &SynthCase, dir: &Path, folders: bool) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for (view, name) in [(0, "A"), (1, "B")] {
        let path = if folders {
            dir.join(format!("{name}_frames"))
        } else {
            dir.join(format!("{name}.mp4"))
        };
        if folders && path.exists() {
            std::fs::remove_dir_all(&path).with_context(|| format!("{}: cannot replace", path.display()))?;
        }
        let progress = Progress::new(None);
        write_view(case, view, &path, &|done, total| progress.set(done, total))?;
        progress.finish();
        out.push(path);
    }
    Ok(out)
}
