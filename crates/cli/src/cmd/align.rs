//! `viewsync align`: B aligned to A; the path, the mapping, a plot.
use crate::args::{load_anchors, InputArgs, Tuning};
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_io::path::{load_ground_truth, write_alignment, write_mapping};
use viewsync_pipeline::{cost_matrix, AlignOutput};
use viewsync_report::plot;
use viewsync_types::{Anchors, Mapping, Track};

/// Arguments of `viewsync align`.
#[derive(Args)]
pub struct AlignArgs {
    /// Track of view A (the reference): track CSV, OpenPose folder, COCO JSON or DeepLabCut CSV.
    pub a: PathBuf,
    /// Track of view B (same choices).
    pub b: PathBuf,
    /// Static correspondences between the views (xa,ya,xb,yb; at least 8).
    #[arg(long)]
    pub anchors: Option<PathBuf>,
    /// Local cost: epipolar (the default, the best measured), rank (the paper's), euclidean,
    /// fmatrix, linear; or a label such as rank+eq6+pyr3seed (as in `viewsync eval`).
    #[arg(long)]
    pub method: Option<String>,
    /// Output alignment CSV (frame_a,frame_b,cost).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also write the per-frame mapping A → B (frame_a,frame_b).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Also draw the cost matrix with the path (.png or .svg).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the alignment report (JSON: time model, offset and rate, overlap, confidence,
    /// F, inlier ratio, noise, frames repaired, warnings).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Ground truth to draw on the plot.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    #[command(flatten)]
    pub fps: crate::args::FpsArg,
    #[command(flatten)]
    pub tuning: Tuning,
    #[command(flatten)]
    pub input: InputArgs,
}

/// `viewsync align`.
pub fn run(args: AlignArgs, threads: Option<usize>) -> Result<ExitCode> {
    // No output may replace an input, a special file, or another output.
    let inputs: Vec<&std::path::Path> = [
        Some(args.a.as_path()),
        Some(args.b.as_path()),
        args.anchors.as_deref(),
        args.truth.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    use crate::args::Kind;
    let outputs: Vec<(&std::path::Path, Kind)> = [
        Some((args.output.as_path(), Kind::Data)),
        args.mapping.as_deref().map(|p| (p, Kind::Data)),
        args.plot.as_deref().map(|p| (p, Kind::Plot)),
        args.report.as_deref().map(|p| (p, Kind::Data)),
    ]
    .into_iter()
    .flatten()
    .collect();
    crate::args::refuse_outputs(&outputs, &inputs)?;
    let aligner = args.tuning.aligner(args.method.as_deref(), threads)?;
    // Several people in an input: the same one on both sides, by the geometry.
    let stem = |p: &std::path::Path| {
        p.file_stem()
            .map_or("track".into(), |s| s.to_string_lossy().into_owned())
    };
    let mut names = vec![stem(&args.a), stem(&args.b)];
    if names[0] == names[1] {
        names = vec!["a".into(), "b".into()];
    }
    let mut tracks = args.input.load_same_person(
        &[args.a.clone(), args.b.clone()],
        &names,
        args.input.gaps_for(&aligner.options().method),
        aligner.par(),
    )?;
    let mut lb_track = tracks.pop().expect("two tracks");
    let mut la_track = tracks.pop().expect("two tracks");
    args.fps
        .apply(&mut [&mut la_track, &mut lb_track], &[&args.a, &args.b])?;
    let anchors = args
        .anchors
        .as_deref()
        .map(|p| load_anchors(p, aligner.options().camera))
        .transpose()?;
    let truth = args.truth.as_deref().map(load_ground_truth).transpose()?;
    let out = aligner
        .align(&la_track, &lb_track, anchors.as_ref())
        .with_context(|| format!("{}, {}", args.a.display(), args.b.display()))?;
    // Everything is computed before anything is written.
    write_alignment(&args.output, &out.rows)?;
    if let Some(m) = &args.mapping {
        write_mapping(m, &out.mapping)?;
    }
    if let Some(p) = &args.plot {
        draw_alignment_plot(p, &la_track, &lb_track, anchors.as_ref(), &out, truth.as_ref())?;
    }
    if let Some(r) = &args.report {
        viewsync_io::atomic::write_bytes(r, serde_json::to_string_pretty(&out.report())?.as_bytes())?;
    }
    outln!("{}", out.summary());
    for w in out.warnings() {
        outln!("warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Draws the cost matrix behind `out` (the method's own cost) with its path and the truth.
pub fn draw_alignment_plot(
    file: &Path,
    a: &Track,
    b: &Track,
    anchors: Option<&Anchors>,
    out: &AlignOutput,
    truth: Option<&Mapping>,
) -> Result<()> {
    let costs = cost_matrix(a, b, anchors, out).with_context(|| file.display().to_string())?;
    let (n, m) = out.shape;
    let truth_b: Option<Vec<f64>> = truth.map(|t| t.frame_b.iter().map(|v| v - b.frames[0] as f64).collect());
    plot::heatmap(
        file,
        &plot::Heatmap {
            title: format!("{} cost, warping path ({} x {} frames)", out.options.label(), n, m),
            costs: &costs.data,
            n,
            m,
            path: &out.alignment.path,
            truth: truth_b.as_deref(),
        },
    )?;
    Ok(())
}
