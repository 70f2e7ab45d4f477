//! `viewsync`: view-invariant temporal alignment of videos and tracked points.
//!
//! A thin layer: parse the command line, call the application crate, print. Every error is
//! reported on one line with exit code 2.
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_app::align::{align, AlignOptions, Method, DEFAULT_PYRAMID_RADIUS};
use viewsync_app::eval::{self, EvalConfig, Suite};
use viewsync_app::plot;
use viewsync_app::score::{errors, score_mapping, score_path};
use viewsync_app::synth::{synthesize, NoiseUnits, Source, SynthOptions, CURVE_FRAMES, DEFAULT_ANCHORS};
use viewsync_core::cost::CostMatrix;
use viewsync_core::dtw::StepWeights;
use viewsync_core::geometry::CameraModel;
use viewsync_io::anchors::{load_anchors_for, write_anchors};
use viewsync_io::path::{
    load_alignment, load_ground_truth, load_mapping, write_alignment, write_ground_truth, write_mapping,
};
use viewsync_io::pose::{load_any, PoseFormat, PoseOptions};
use viewsync_io::track::{write_track, TrackOptions, DEFAULT_MAX_GAP};

mod demo;
mod progress;
mod video;

#[derive(Parser)]
#[command(
    name = "viewsync",
    version,
    about = "View-invariant alignment of video sequences (Rao et al., ICCV 2003, and beyond)"
)]
struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Align track B to track A and write the warping path.
    Align(AlignArgs),
    /// Generate a two-view case with known ground truth.
    Synth(SynthArgs),
    /// Score an alignment against ground truth (JSON on stdout).
    Score(ScoreArgs),
    /// Evaluate methods × noise × seeds on generated cases and print the table.
    Eval(EvalArgs),
    /// Synthesise a case from bundled data, align it, write plots and scores.
    Demo(DemoArgs),
    /// Time each kernel at several sizes, beside the naive reference (one thread).
    Bench(BenchArgs),
    /// Synchronise N tracks onto one reference timeline (all pairs, consistency check).
    Sync(SyncArgs),
    /// Recognise an action by view-invariant matching against a labelled library.
    Recognize(RecognizeArgs),
    /// Compare a trainee with a master: pauses, tempo, movements that differ (report.json/html).
    Coach(CoachArgs),
    /// Convert pose-estimator output (OpenPose folder, COCO JSON, DeepLabCut CSV) to a track CSV.
    Convert(ConvertArgs),
    /// Track points through a video with mean shift (writes a track CSV with confidence).
    Track(video::TrackArgs),
    /// Render synchronized videos side by side (mosaic MP4) and a key-frame strip.
    Render(video::RenderArgs),
}

#[derive(Args)]
struct InputArgs {
    /// Input format: track, openpose, coco, dlc (default: detected from the path).
    #[arg(long)]
    format: Option<String>,
    /// Which person of a multi-person pose file (0 = first listed).
    #[arg(long, default_value_t = 0)]
    person: usize,
    /// Longest run of missing values per point that is interpolated.
    #[arg(long, default_value_t = DEFAULT_MAX_GAP)]
    max_gap: usize,
}

impl InputArgs {
    fn load(&self, path: &Path) -> Result<viewsync_io::track::LoadedTrack> {
        let format = match &self.format {
            None => None,
            Some(f) => Some(
                PoseFormat::parse(f)
                    .with_context(|| format!("unknown --format '{f}': use track, openpose, coco or dlc"))?,
            ),
        };
        let opts = PoseOptions {
            person: self.person,
            track: TrackOptions { max_gap: self.max_gap },
            ..PoseOptions::default()
        };
        Ok(load_any(path, format, &opts)?)
    }
}

#[derive(Args)]
struct CoachArgs {
    /// The master's track.
    #[arg(long, required_unless_present = "evaluate")]
    master: Option<PathBuf>,
    /// The trainee's track.
    #[arg(long, required_unless_present = "evaluate")]
    trainee: Option<PathBuf>,
    /// Static correspondences between the two views, if any.
    #[arg(long)]
    anchors: Option<PathBuf>,
    /// Output folder: report.json, report.html.
    #[arg(short = 'o', long = "output", required_unless_present = "evaluate")]
    output: Option<PathBuf>,
    /// Frame rate, for durations in the findings.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Evaluate instead on cases made from this motion clip (injected pause and deviation).
    #[arg(long, value_name = "MOTION.csv")]
    evaluate: Option<PathBuf>,
    /// Seeds for --evaluate.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Noise σ (px) for --evaluate.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// The point --evaluate moves differently.
    #[arg(long, default_value = "left_wrist")]
    point: String,
    #[command(flatten)]
    input: InputArgs,
}

#[derive(Args)]
struct RecognizeArgs {
    /// Library folder laid out as DIR/<label>/*.csv (or other track formats).
    #[arg(long)]
    library: Option<PathBuf>,
    /// The sequence to recognise.
    #[arg(long)]
    query: Option<PathBuf>,
    /// How many labels to print.
    #[arg(long, default_value_t = 3)]
    top: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Leave-one-out over the library: accuracy and confusion matrix.
    #[arg(long)]
    evaluate: bool,
    /// Evaluate on a synthetic library made from the clips in this folder (each seen from
    /// --views viewpoints, queried from --queries new ones).
    #[arg(long, value_name = "MOTIONS_DIR")]
    synthetic: Option<PathBuf>,
    /// Viewpoints per clip in the synthetic library.
    #[arg(long, default_value_t = 6)]
    views: usize,
    /// New viewpoints per clip used as queries.
    #[arg(long, default_value_t = 2)]
    queries: usize,
    /// Noise σ (px) of the synthetic library.
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Local cost (default: epipolar, anchor-free).
    #[arg(long)]
    method: Option<String>,
    /// With --evaluate or --synthetic: also draw the confusion matrix (.png or .svg).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    tuning: Tuning,
    #[command(flatten)]
    input: InputArgs,
}

#[derive(Args)]
struct SyncArgs {
    /// Track files (any input format); names are the file stems.
    tracks: Vec<PathBuf>,
    /// The reference: a track's name or its 1-based position (default: the first).
    #[arg(long)]
    reference: Option<String>,
    /// Folder of anchors files `<a>__<b>.csv` for the pairs that have them.
    #[arg(long)]
    anchors_dir: Option<PathBuf>,
    /// Output folder: pairs/<a>__<b>.csv, to_reference.csv, consistency.csv.
    #[arg(short = 'o', long = "output", required_unless_present = "evaluate")]
    output: Option<PathBuf>,
    /// The videos of the tracks, in the same order (comma-separated): also writes the
    /// synchronized mosaic synced.mp4, strip.png, and from_reference/<name>.csv.
    #[arg(long, value_delimiter = ',', value_name = "VIDEO")]
    videos: Vec<PathBuf>,
    /// Evaluate instead: one clip from 6 viewpoints (all joints, no anchors) per seed.
    #[arg(long, value_name = "MOTION.csv")]
    evaluate: Option<PathBuf>,
    /// Seeds for --evaluate.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Noise σ (px) for --evaluate.
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Local cost (default: epipolar).
    #[arg(long)]
    method: Option<String>,
    #[command(flatten)]
    tuning: Tuning,
    #[command(flatten)]
    input: InputArgs,
}

#[derive(Args)]
struct BenchArgs {
    /// Frames of A for the full-grid kernels.
    #[arg(long, value_delimiter = ',', default_value = "300,1000,3000,10000")]
    sizes: Vec<usize>,
    /// Frames of A for the pyramid run (0 = skip).
    #[arg(long, default_value_t = 100_000)]
    pyramid: usize,
    /// Also write the rows as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Args)]
struct ConvertArgs {
    /// OpenPose JSON folder, COCO keypoint JSON, DeepLabCut CSV (or a track CSV).
    input: PathBuf,
    #[command(flatten)]
    input_args: InputArgs,
    /// Output track CSV.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
}

#[derive(Args)]
struct AlignArgs {
    /// Track of view A (the reference): track CSV, OpenPose folder, COCO JSON or DeepLabCut CSV.
    a: PathBuf,
    /// Track of view B (same choices).
    b: PathBuf,
    /// Static correspondences between the views (xa,ya,xb,yb; at least 8).
    #[arg(long)]
    anchors: Option<PathBuf>,
    /// Local cost: epipolar (the default, the best measured), rank (the paper's), euclidean,
    /// fmatrix, linear.
    #[arg(long)]
    method: Option<String>,
    /// Output alignment CSV (frame_a,frame_b,cost).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Also write the per-frame mapping A → B (frame_a,frame_b).
    #[arg(long)]
    mapping: Option<PathBuf>,
    /// Also draw the cost matrix with the path (.png or .svg).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Ground truth to draw on the plot.
    #[arg(long)]
    truth: Option<PathBuf>,
    #[command(flatten)]
    tuning: Tuning,
    #[command(flatten)]
    input: InputArgs,
}

#[derive(Args, Clone)]
struct Tuning {
    /// Eq. 6: accumulate the rows of the pairs matched on the path (rank).
    #[arg(long)]
    accumulate: bool,
    /// Temporal pyramid levels (sec. 2.3); 1 = none.
    #[arg(long, default_value_t = 1)]
    pyramid: usize,
    /// Frames around the propagated path searched at each finer pyramid level.
    #[arg(long, default_value_t = DEFAULT_PYRAMID_RADIUS)]
    pyramid_radius: usize,
    /// Seed eq. 6 at each finer level with the coarser level's matches (sec. 2.3 step 3).
    #[arg(long)]
    pyramid_seed: bool,
    /// Use pixel coordinates as they are (the paper, literally); default is Hartley normalisation.
    #[arg(long)]
    no_normalize: bool,
    /// Sakoe–Chiba band: search only within R frames of B of the straight diagonal.
    #[arg(long, value_name = "R")]
    band: Option<f64>,
    /// Step weights diagonal,a_step,b_step (a_step: A advances while B waits).
    #[arg(long, value_name = "D,A,B", default_value = "1,1,1")]
    weights: String,
    /// Additive penalty on each non-diagonal step (rank, euclidean, fmatrix).
    #[arg(long, default_value_t = 0.0)]
    penalty: f64,
    /// Partial overlap: the shorter track is an excerpt of the longer (open begin and end); the
    /// summary reports where it starts and ends.
    #[arg(long)]
    subsequence: bool,
    /// Camera model: perspective, or affine for distant or zoomed cameras (rank test on rows
    /// [x', y', x, y, 1]; 4 anchors suffice).
    #[arg(long, default_value = "perspective")]
    camera: String,
    /// Moving camera: subtract this static point's track from the other points of each view
    /// (the point must be tracked in both).
    #[arg(long, value_name = "POINT")]
    stabilize: Option<String>,
    /// Temporal prior of epipolar: penalty K·c² per non-diagonal step, c the noise scale.
    #[arg(long, value_name = "K", default_value_t = viewsync_core::epipolar::DEFAULT_PENALTY)]
    prior: f64,
    /// Epipolar on noisy tracks: `smooth` finds the warp under a prior on changes of
    /// tempo (the default, measured better), `dtw` keeps the DTW path.
    #[arg(long, default_value = "smooth", value_name = "smooth|dtw")]
    warp: String,
}

impl Tuning {
    fn options(&self, method: Option<&str>) -> Result<AlignOptions> {
        let method = match method {
            None => AlignOptions::default().method,
            Some(m) => Method::parse(m)
                .with_context(|| format!("unknown --method '{m}': use epipolar, rank, euclidean, fmatrix or linear"))?,
        };
        if !(self.prior.is_finite() && self.prior >= 0.0) {
            bail!("--prior must be a finite number >= 0, got {}", self.prior);
        }
        let w: Vec<f64> = self
            .weights
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .ok()
            .filter(|v: &Vec<f64>| v.len() == 3)
            .with_context(|| format!("--weights must be three numbers D,A,B, got '{}'", self.weights))?;
        Ok(AlignOptions {
            method,
            normalize: !self.no_normalize,
            accumulate: self.accumulate,
            pyramid: self.pyramid,
            pyramid_radius: self.pyramid_radius,
            pyramid_seed: self.pyramid_seed,
            band: self.band,
            weights: StepWeights {
                diagonal: w[0],
                a_step: w[1],
                b_step: w[2],
                penalty: self.penalty,
            },
            prior: self.prior,
            subsequence: self.subsequence,
            stabilize: self.stabilize.clone(),
            camera: match self.camera.as_str() {
                "perspective" => CameraModel::Perspective,
                "affine" => CameraModel::Affine,
                c => bail!("unknown --camera '{c}': use perspective or affine"),
            },
            smooth_warp: match self.warp.as_str() {
                "smooth" => true,
                "dtw" => false,
                w => bail!("unknown --warp '{w}': use smooth or dtw"),
            },
        })
    }
}

#[derive(Args)]
struct SynthArgs {
    /// 3-D motion CSV (frame,point,X,Y,Z); without it, the paper's sinusoidal curve.
    #[arg(long)]
    motion: Option<PathBuf>,
    /// Points of the motion to keep, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    points: Vec<String>,
    /// Frames of A for the curve.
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
    /// Output folder (A.csv, B.csv, anchors.csv, gt.csv).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
}

#[derive(Args)]
struct ScoreArgs {
    /// Alignment CSV (or, with --mapping, a sub-frame mapping CSV).
    path: PathBuf,
    /// Ground truth CSV (frame_a,frame_b_true).
    truth: PathBuf,
    /// The first file is a mapping (frame_a,frame_b), not a path.
    #[arg(long)]
    mapping: bool,
    /// Write the error histogram (the paper's Fig. 2), .png or .svg.
    #[arg(long)]
    histogram: Option<PathBuf>,
}

#[derive(Args)]
struct EvalArgs {
    /// Case families: curve, mocap-joint (one joint, anchors), joints5 (head, wrists, ankles,
    /// anchors), joints18-noanchors (all 18 joints, no anchors).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "curve,mocap-joint,joints5,joints18-noanchors,excerpt,glitches"
    )]
    suite: Vec<String>,
    /// Noise levels (px, or normalised units with --paper).
    #[arg(long, value_delimiter = ',')]
    noise: Option<Vec<f64>>,
    /// Seeds per cell.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Method labels, e.g. rank, rank+eq6, rank+eq6+pyr3seed, rank+raw, euclidean, fmatrix, linear.
    #[arg(long, value_delimiter = ',')]
    methods: Option<Vec<String>>,
    /// Folder with the motion clips (as shared/data/motions).
    #[arg(long, default_value = "data/motions")]
    motions: PathBuf,
    /// Reproduce the paper's Table 1 / Fig. 2: the curve, σ = 0 and 1e-5 in normalised units,
    /// the rank and F-matrix methods, with error histograms.
    #[arg(long)]
    paper: bool,
    /// Also write every case's scores as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Noise-free anchors for the aligners (tracks stay noisy): the ceiling with exact geometry.
    #[arg(long)]
    exact_anchors: bool,
}

#[derive(Args)]
struct DemoArgs {
    /// Output folder.
    #[arg(short = 'o', long = "output", default_value = "demo-out")]
    output: PathBuf,
    /// Random seed of the generated case.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("viewsync: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("--threads")?;
    }
    match cli.command {
        Command::Align(a) => cmd_align(a),
        Command::Synth(s) => cmd_synth(s),
        Command::Score(s) => cmd_score(s),
        Command::Eval(e) => cmd_eval(e),
        Command::Demo(d) => demo::run(&d.output, d.seed),
        Command::Sync(a) => cmd_sync(a),
        Command::Recognize(a) => cmd_recognize(a),
        Command::Coach(a) => cmd_coach(a),
        Command::Bench(b) => {
            let rows = viewsync_app::bench::run(&b.sizes, (b.pyramid > 0).then_some(b.pyramid), &|r| {
                eprintln!(
                    "viewsync: bench: {} {}x{}: {:.3} s",
                    r.kernel, r.frames_a, r.frames_b, r.seconds
                )
            })?;
            println!("{}", viewsync_app::bench::table(&rows));
            bench_video()?;
            if let Some(j) = &b.json {
                viewsync_io::atomic::write_bytes(j, serde_json::to_string_pretty(&rows)?.as_bytes())?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Track(a) => video::cmd_track(a),
        Command::Render(a) => video::cmd_render(a),
        Command::Convert(c) => {
            let l = c.input_args.load(&c.input)?;
            note_filled(&c.input, &l.filled);
            write_track(&c.output, &l.track)?;
            println!(
                "wrote {}: frames={} points={} ({})",
                c.output.display(),
                l.track.len(),
                l.track.points.len(),
                l.track.points.join(",")
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `viewsync bench`'s video row: H.264 decoding + mean-shift tracking of 5 markers at 640×480.
fn bench_video() -> Result<()> {
    let motion = viewsync_io::motion::parse_motion(demo::CLIP.as_bytes(), "bundled dance_a.csv")?;
    let case = synthesize(&SynthOptions::new(
        Source::Motion {
            motion,
            points: video::VIDEO_POINTS.map(String::from).to_vec(),
        },
        1,
        0.0,
    ))?;
    let dir = tempfile::tempdir().context("temporary folder")?;
    match viewsync_app::video_eval::bench_tracking(&case, dir.path(), 3) {
        Ok(views) => {
            for (k, (frames, fps)) in views.iter().enumerate() {
                println!(
                    "video: decode (ffmpeg, H.264 640×480) + mean-shift tracking of 5 markers, view {}: {frames} frames, {fps:.0} frames/s (best of 3, {} threads)",
                    ["A", "B"][k],
                    rayon::current_num_threads()
                );
            }
            Ok(())
        }
        Err(e) if e.to_string().contains("is ffmpeg installed") => {
            println!("video: skipped ({e})");
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}

fn note_filled(file: &Path, filled: &[viewsync_io::track::FilledGap]) {
    for g in filled {
        eprintln!(
            "viewsync: note: {}: interpolated point '{}' over missing frames {}..={}",
            file.display(),
            g.point,
            g.first_frame,
            g.last_frame
        );
    }
}

fn cmd_align(args: AlignArgs) -> Result<ExitCode> {
    let opts = args.tuning.options(args.method.as_deref())?;
    let la = args.input.load(&args.a)?;
    let lb = args.input.load(&args.b)?;
    note_filled(&args.a, &la.filled);
    note_filled(&args.b, &lb.filled);
    let anchors = args
        .anchors
        .as_deref()
        .map(|p| load_anchors_for(p, opts.camera))
        .transpose()?;
    let truth = args.truth.as_deref().map(load_ground_truth).transpose()?;
    let out = align(&la.track, &lb.track, anchors.as_ref(), &opts)
        .map_err(|e| anyhow::anyhow!("{}, {}: {e}", args.a.display(), args.b.display()))?;
    // Everything is computed before anything is written.
    write_alignment(&args.output, &out.rows)?;
    if let Some(m) = &args.mapping {
        write_mapping(m, &out.mapping)?;
    }
    if let Some(p) = &args.plot {
        draw_alignment_plot(p, &la.track, &lb.track, anchors.as_ref(), &out, truth.as_ref())?;
    }
    println!("{}", out.summary());
    Ok(ExitCode::SUCCESS)
}

/// The cost matrix behind the plot: the method's own path-independent cost (eq. 5 for rank,
/// also when the path was found with eq. 6; for epipolar the final F's segment cost on the
/// cleaned tracks).
pub(crate) fn draw_alignment_plot(
    file: &Path,
    a: &viewsync_io::track::Track,
    b: &viewsync_io::track::Track,
    anchors: Option<&viewsync_io::anchors::Anchors>,
    out: &viewsync_app::align::AlignOutput,
    truth: Option<&viewsync_io::path::Mapping>,
) -> Result<()> {
    use viewsync_core::cost::{Euclidean, SampsonCost};
    let o = &out.options;
    let (a, b, anchors) = viewsync_app::align::preprocess(a, b, anchors, o)?;
    let (a, b, anchors) = (&a, &b, anchors.as_ref());
    let prep = viewsync_app::align::prepare(a, b, anchors, o.normalize)?;
    let (n, m) = out.shape;
    if n * m > 25_000_000 {
        bail!(
            "{}: the plot needs the full {n}x{m} cost matrix; too large",
            file.display()
        );
    }
    let costs = match o.method {
        Method::Euclidean => CostMatrix::from_cost(&Euclidean::new(&prep.a_px, &prep.b_px)?),
        Method::Fmatrix => {
            let an = anchors.context("fmatrix needs anchors")?;
            let pairs: Vec<_> = an.a.iter().copied().zip(an.b.iter().copied()).collect();
            let f = o.camera.from_anchors(&pairs)?;
            CostMatrix::from_cost(&SampsonCost::new(&prep.a_px, &prep.b_px, f)?)
        }
        Method::Rank | Method::Linear => {
            let c = viewsync_app::align::rank_cost(&prep.a, &prep.b, &prep.anchors_a, &prep.anchors_b, o.camera)?;
            CostMatrix::from_cost(&&*c)
        }
        Method::Epipolar => {
            let g = out.geometry.as_ref().context("epipolar output without geometry")?;
            // The cost the path was found with: on the cleaned tracks, with the final F.
            let tau = viewsync_core::epipolar::TAU_SCALES * g.cell_scale_px;
            let inputs = viewsync_app::align::epipolar_inputs(&prep);
            CostMatrix::from_cost(&viewsync_core::cost::SegmentEpipolar::new(
                &inputs.a, &inputs.b, &g.f, tau,
            )?)
        }
    };
    let truth_b: Option<Vec<f64>> = truth.map(|t| t.frame_b.iter().map(|v| v - b.frames[0] as f64).collect());
    plot::heatmap(
        file,
        &plot::Heatmap {
            title: format!("{} cost, warping path ({} x {} frames)", o.label(), n, m),
            costs: &costs.data,
            n,
            m,
            path: &out.alignment.path,
            truth: truth_b.as_deref(),
        },
    )?;
    Ok(())
}

fn cmd_synth(args: SynthArgs) -> Result<ExitCode> {
    let source = match &args.motion {
        Some(p) => {
            let motion = viewsync_io::motion::load_motion(p)?;
            let mut points = args.points.clone();
            if args.video
                && points.is_empty()
                && video::VIDEO_POINTS.iter().all(|v| motion.points.iter().any(|q| q == v))
            {
                points = video::VIDEO_POINTS.map(String::from).to_vec();
            }
            Source::Motion { motion, points }
        }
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
    })?;
    if args.video && case.scene.points > viewsync_app::scene::PALETTE.len() {
        bail!(
            "--video shows at most {} markers, the case has {} points: choose some with --points",
            viewsync_app::scene::PALETTE.len(),
            case.scene.points
        );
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
    println!(
        "wrote {}/{{A,B,anchors,gt}}.csv: frames_a={} frames_b={} points={} view_angle={:.1}deg noise_px={:.3},{:.3}",
        args.output.display(),
        case.a.len(),
        case.b.len(),
        case.a.points.len(),
        case.view_angle_deg,
        case.noise_px.0,
        case.noise_px.1
    );
    if args.video {
        let written = video::write_synth_videos(&case, &args.output, args.video_frames)?;
        println!(
            "wrote {} ({} and {} frames, {} fps)",
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            case.a.len(),
            case.b.len(),
            viewsync_app::video_eval::VIDEO_FPS,
        );
        for (view, name) in [(0, "A"), (1, "B")] {
            let (start, points) = viewsync_app::video_eval::start_points(&case, view);
            let pts: Vec<String> = points
                .iter()
                .map(|(p, c)| format!("--point {p}={:.2},{:.2}", c[0], c[1]))
                .collect();
            println!("track {name} with: --start {start} {}", pts.join(" "));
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

fn cmd_score(args: ScoreArgs) -> Result<ExitCode> {
    let truth = load_ground_truth(&args.truth)?;
    let (score, est) = if args.mapping {
        let m = load_mapping(&args.path)?;
        (score_mapping(&m, &truth), m)
    } else {
        let rows = load_alignment(&args.path)?;
        (score_path(&rows, &truth), viewsync_app::align::mapping_from_rows(&rows))
    };
    let score = score.map_err(|e| anyhow::anyhow!("{}: {e}", args.path.display()))?;
    if let Some(h) = &args.histogram {
        let e = errors(&est, &truth)?;
        plot::histogram(h, &format!("alignment error histogram ({} frames)", e.len()), &e)?;
    }
    println!("{}", serde_json::to_string_pretty(&score)?);
    Ok(ExitCode::SUCCESS)
}

fn cmd_eval(args: EvalArgs) -> Result<ExitCode> {
    let suites: Vec<Suite> = args
        .suite
        .iter()
        .map(|s| {
            Suite::parse(s).with_context(|| {
                format!(
                    "unknown --suite '{s}': use curve, mocap-joint, joints5, joints18-noanchors, excerpt or glitches"
                )
            })
        })
        .collect::<Result<_>>()?;
    let cfg = if args.paper {
        EvalConfig {
            suites: vec![Suite::Curve],
            noises: args.noise.unwrap_or_else(|| vec![0.0, 1e-5]),
            noise_units: NoiseUnits::Normalized,
            seeds: args.seeds,
            methods: args.methods.unwrap_or_else(|| {
                ["rank+raw", "rank", "rank+eq6+pyr3seed", "fmatrix"]
                    .map(String::from)
                    .to_vec()
            }),
            motions_dir: args.motions,
            exact_anchors: args.exact_anchors,
        }
    } else {
        EvalConfig {
            suites,
            noises: args.noise.unwrap_or_else(|| vec![0.0, 0.5, 1.0, 2.0, 4.0]),
            noise_units: NoiseUnits::Pixels,
            seeds: args.seeds,
            methods: args
                .methods
                .unwrap_or_else(|| eval::DEFAULT_METHODS.map(String::from).to_vec()),
            motions_dir: args.motions,
            exact_anchors: args.exact_anchors,
        }
    };
    let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} cases {elapsed}"));
    let progress = |k: usize, total: usize| bar.set(k, total);
    let t0 = std::time::Instant::now();
    let results = eval::run(&cfg, &progress)?;
    bar.finish();
    let rows = eval::summarize(&cfg, &results);
    println!("{}", eval::table(&rows, cfg.noise_units));
    if args.paper {
        println!("Error histograms over all seeds (frames of A per integer error, the paper's Fig. 2):\n");
        println!("{}", eval::error_histograms(&cfg, &results));
    }
    for r in results.iter().filter(|r| r.score.is_err()).take(5) {
        eprintln!(
            "viewsync: note: {} seed {} σ={} {}: {}",
            r.case,
            r.seed,
            r.noise,
            r.method,
            r.score.as_ref().err().map_or("", |s| s)
        );
    }
    eprintln!(
        "viewsync: eval: {} cases × {} methods in {:.1} s",
        results.len() / cfg.methods.len().max(1),
        cfg.methods.len(),
        t0.elapsed().as_secs_f64()
    );
    if let Some(j) = &args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "rows": rows, "cases": results }))?;
        viewsync_io::atomic::write_bytes(j, text.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_sync(args: SyncArgs) -> Result<ExitCode> {
    let opts = args.tuning.options(args.method.as_deref())?;
    if let Some(m) = &args.evaluate {
        let motion = viewsync_io::motion::load_motion(m)?;
        let res = viewsync_app::sync::evaluate(&motion, args.seeds, args.noise, 6, &opts)?;
        let mut all: Vec<f64> = res.iter().flat_map(|r| r.0.clone()).collect();
        all.sort_by(f64::total_cmp);
        let mut cons: Vec<f64> = res.iter().map(|r| r.1).collect();
        cons.sort_by(f64::total_cmp);
        let worst = all.first().copied().unwrap_or(f64::NAN);
        let sequences_ok = all.iter().filter(|&&v| v >= 95.0).count();
        println!(
            "sync evaluation ({}, 6 views, {} seeds, {} px, {}): sequences mapped to the reference with >= 95% of frames within 1 frame: {}/{}; median {:.1}%, worst {:.1}%; median consistency error {:.3} frames (worst seed {:.3})",
            m.display(),
            args.seeds,
            args.noise,
            opts.label(),
            sequences_ok,
            all.len(),
            all[all.len() / 2],
            worst,
            cons[cons.len() / 2],
            cons.last().copied().unwrap_or(f64::NAN)
        );
        return Ok(ExitCode::SUCCESS);
    }
    if args.tracks.len() < 2 {
        bail!("sync needs at least two track files (or --evaluate MOTION.csv)");
    }
    let mut tracks = Vec::new();
    for p in &args.tracks {
        let l = args.input.load(p)?;
        note_filled(p, &l.filled);
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| p.display().to_string());
        if tracks.iter().any(|(n, _): &(String, _)| n == &name) {
            bail!("{}: two tracks are named '{name}' (names are file stems)", p.display());
        }
        tracks.push((name, l.track));
    }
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
    let mut anchors = std::collections::HashMap::new();
    if let Some(dir) = &args.anchors_dir {
        for a in 0..tracks.len() {
            for b in a + 1..tracks.len() {
                let p = dir.join(format!("{}__{}.csv", tracks[a].0, tracks[b].0));
                if p.exists() {
                    anchors.insert((a, b), load_anchors_for(&p, opts.camera)?);
                }
            }
        }
    }
    let bar = progress::Progress::new(None);
    let progress = |k: usize, total: usize| bar.set(k, total);
    if !args.videos.is_empty() && args.videos.len() != tracks.len() {
        bail!(
            "--videos gives {} videos for {} tracks: one per track, in the same order",
            args.videos.len(),
            tracks.len()
        );
    }
    let r = viewsync_app::sync::sync(&tracks, reference, &anchors, &opts, &progress)?;
    let output = args.output.context("-o OUT_DIR is required")?;
    bar.finish();
    std::fs::create_dir_all(output.join("pairs"))
        .with_context(|| format!("{}: cannot create folder", output.display()))?;
    for (a, b, out) in &r.pairs {
        write_alignment(
            &output
                .join("pairs")
                .join(format!("{}__{}.csv", r.names[*a], r.names[*b])),
            &out.rows,
        )?;
    }
    let mut text = String::from("sequence,frame,reference_frame\n");
    for (s, f, t) in &r.to_reference {
        text.push_str(&format!("{},{f},{t:.4}\n", r.names[*s]));
    }
    viewsync_io::atomic::write_bytes(&output.join("to_reference.csv"), text.as_bytes())?;
    let mut text = String::from("a,b,c,frames,median_error,mean_error,max_error\n");
    for t in &r.consistency {
        text.push_str(&format!(
            "{},{},{},{},{:.4},{:.4},{:.4}\n",
            t.names[0], t.names[1], t.names[2], t.frames, t.median_error, t.mean_error, t.max_error
        ));
    }
    viewsync_io::atomic::write_bytes(&output.join("consistency.csv"), text.as_bytes())?;
    if !args.videos.is_empty() {
        // Hand over to render: each video's time at every reference frame.
        let dir = output.join("from_reference");
        std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
        let ref_frames = &tracks[reference].1.frames;
        let mut videos = Vec::new();
        for (s, (name, track)) in tracks.iter().enumerate() {
            if s == reference {
                continue;
            }
            let p = dir.join(format!("{name}.csv"));
            write_mapping(&p, &r.from_reference(s, ref_frames))?;
            videos.push(viewsync_app::render::VideoInput {
                video: args.videos[s].clone(),
                path: p,
                track: Some(track.clone()),
            });
        }
        let summary = viewsync_app::render::render(
            &viewsync_app::render::RenderOptions {
                reference: args.videos[reference].clone(),
                reference_track: Some(tracks[reference].1.clone()),
                videos,
                output: Some(output.join("synced.mp4")),
                strip: Some((6, output.join("strip.png"))),
            },
            &|_, _| {},
        )?;
        println!(
            "wrote {}: {} frames of {}×{}, and strip.png",
            output.join("synced.mp4").display(),
            summary.frames,
            summary.size.0,
            summary.size.1
        );
    }
    let mut med: Vec<f64> = r.consistency.iter().map(|t| t.median_error).collect();
    med.sort_by(f64::total_cmp);
    println!(
        "synced {} tracks onto '{}': {} pairs, {} consistency triples, median consistency error {:.3} frames; wrote {}",
        r.names.len(),
        r.names[r.reference],
        r.pairs.len(),
        r.consistency.len(),
        med.get(med.len() / 2).copied().unwrap_or(0.0),
        output.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_recognize(args: RecognizeArgs) -> Result<ExitCode> {
    use viewsync_app::recognize::{evaluate, rank, synthetic, top_labels, Entry};
    let opts = args.tuning.options(args.method.as_deref())?;
    let bar = progress::Progress::new(None);
    let quiet = |k: usize, total: usize| bar.set(k, total);
    let finish = |c: &viewsync_app::recognize::Confusion, title: &str| -> Result<()> {
        bar.finish();
        if let Some(p) = &args.plot {
            plot::confusion(p, title, &c.labels, &c.counts)?;
            println!("wrote {}", p.display());
        }
        Ok(())
    };
    if let Some(dir) = &args.synthetic {
        let mut clips = Vec::new();
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("{}: cannot read folder", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        names.sort();
        for p in names {
            let label = p
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            clips.push((label, viewsync_io::motion::load_motion(&p)?));
        }
        let (lib, queries) = synthetic(&clips, args.views, args.queries, args.noise)?;
        let t0 = std::time::Instant::now();
        let c = evaluate(&queries, &lib, &opts, &quiet);
        finish(
            &c,
            &format!("recognition ({}): top-1 {:.1} %", opts.label(), c.accuracy()),
        )?;
        println!(
            "recognition ({}): {} clips x {} library viewpoints, {} queries from new viewpoints, {} px: top-1 accuracy {:.1}% ({:.0} s)",
            opts.label(),
            clips.len(),
            args.views,
            queries.len(),
            args.noise,
            c.accuracy(),
            t0.elapsed().as_secs_f64()
        );
        println!("{}", c.table());
        return Ok(ExitCode::SUCCESS);
    }
    let dir = args
        .library
        .as_ref()
        .context("--library DIR is required (or --synthetic MOTIONS_DIR)")?;
    let mut library = Vec::new();
    let mut labels: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the library folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    labels.sort();
    for l in labels {
        let label = l
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let mut files: Vec<PathBuf> = std::fs::read_dir(&l)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        files.sort();
        for f in files {
            if f.is_dir() || f.extension().is_some_and(|x| x == "csv" || x == "json") {
                let t = args.input.load(&f)?.track;
                library.push(Entry {
                    label: label.clone(),
                    name: f.display().to_string(),
                    track: t,
                });
            }
        }
    }
    if library.is_empty() {
        bail!("{}: no sequences found (expected DIR/<label>/*.csv)", dir.display());
    }
    if args.evaluate {
        let c = evaluate(&library, &library, &opts, &quiet);
        finish(
            &c,
            &format!("leave-one-out ({}): top-1 {:.1} %", opts.label(), c.accuracy()),
        )?;
        println!(
            "leave-one-out over {} sequences ({}): top-1 accuracy {:.1}%",
            library.len(),
            opts.label(),
            c.accuracy()
        );
        println!("{}", c.table());
        return Ok(ExitCode::SUCCESS);
    }
    let q = args
        .query
        .as_ref()
        .context("--query Q.csv is required (or --evaluate)")?;
    let query = args.input.load(q)?.track;
    let ranked = rank(&query, &library, &opts);
    if ranked.is_empty() {
        bail!("{}: could not be aligned with any library sequence", q.display());
    }
    let top = top_labels(&ranked, &library, args.top.max(1));
    if args.json {
        let v: Vec<_> = top
            .iter()
            .map(|(l, d)| serde_json::json!({"label": l, "distance": d}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for (k, (l, d)) in top.iter().enumerate() {
            println!("{} {l} {d:.6e}", k + 1);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_coach(args: CoachArgs) -> Result<ExitCode> {
    if let Some(m) = &args.evaluate {
        let motion = viewsync_io::motion::load_motion(m)?;
        let cases = viewsync_app::coach::evaluate(&motion, args.seeds, args.noise, &args.point)?;
        let n = cases.len().max(1) as f64;
        let pct = |f: &dyn Fn(&viewsync_app::coach::EvalCase) -> bool| {
            100.0 * cases.iter().filter(|c| f(c)).count() as f64 / n
        };
        let mut ious: Vec<f64> = cases.iter().map(|c| c.deviation_iou).collect();
        ious.sort_by(f64::total_cmp);
        println!(
            "| seed | pause (true) | pauses found | deviation (true) | deviations found | IoU | false deviations |"
        );
        println!("|---|---|---|---|---|---|---|");
        for c in &cases {
            let seg = |v: &[(i64, i64)]| v.iter().map(|(a, b)| format!("{a}–{b}")).collect::<Vec<_>>().join(", ");
            println!(
                "| {} | {}–{} | {} | {}–{} | {} | {:.2} (peak {:.2}) | {} |",
                c.seed,
                c.pause.0 .0,
                c.pause.0 .1,
                seg(&c.pause.1),
                c.deviation.0 .0,
                c.deviation.0 .1,
                c.deviation
                    .1
                    .iter()
                    .map(|(a, b, p)| format!("{a}–{b} {p}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                c.deviation_iou,
                c.peak_level,
                c.false_deviations
            );
        }
        println!(
            "coach evaluation ({}, {} seeds, {} px, altered point {}): pause found within ±3 frames {:.0}%; deviation IoU >= 0.5 {:.0}% (median IoU {:.2}); altered point ranked first {:.0}%; unaltered trainees with a deviation reported {:.0}%",
            m.display(),
            cases.len(),
            args.noise,
            args.point,
            pct(&|c| c.pause_found),
            pct(&|c| c.deviation_iou >= 0.5),
            ious[ious.len() / 2],
            pct(&|c| c.point_first),
            pct(&|c| c.false_deviations > 0)
        );
        return Ok(ExitCode::SUCCESS);
    }
    let (mp, tp, out) = (
        args.master.as_ref().context("--master")?,
        args.trainee.as_ref().context("--trainee")?,
        args.output.as_ref().context("-o OUT_DIR")?,
    );
    let master = args.input.load(mp)?.track;
    let trainee = args.input.load(tp)?.track;
    let anchors = args
        .anchors
        .as_deref()
        .map(|p| load_anchors_for(p, CameraModel::Perspective))
        .transpose()?;
    let a = viewsync_app::coach::coach(&master, &trainee, anchors.as_ref(), &AlignOptions::default(), args.fps)?;
    let html = viewsync_app::coach::html(&a, &mp.display().to_string(), &tp.display().to_string())?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create folder", out.display()))?;
    viewsync_io::atomic::write_bytes(
        &out.join("report.json"),
        serde_json::to_string_pretty(&a.report)?.as_bytes(),
    )?;
    viewsync_io::atomic::write_bytes(&out.join("report.html"), html.as_bytes())?;
    for f in &a.report.findings {
        println!("{f}");
    }
    println!("wrote {}/report.json and report.html", out.display());
    Ok(ExitCode::SUCCESS)
}
