//! `viewsync score`: an alignment against ground truth (JSON on stdout).
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::path::{load_alignment, load_ground_truth, load_mapping};
use viewsync_lab::score::{errors, score_mapping, score_path};
use viewsync_report::plot;

#[derive(Args)]
pub struct ScoreArgs {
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

pub fn run(args: ScoreArgs) -> Result<ExitCode> {
    if let Some(h) = &args.histogram {
        crate::args::refuse_outputs(&[(h, crate::args::Kind::Plot)], &[&args.path, &args.truth])?;
    }
    let truth = load_ground_truth(&args.truth)?;
    let (score, est) = if args.mapping {
        let m = load_mapping(&args.path)?;
        (score_mapping(&m, &truth), m)
    } else {
        let rows = load_alignment(&args.path)?;
        (score_path(&rows, &truth), viewsync_types::Mapping::from_rows(&rows))
    };
    let score = score.map_err(|e| anyhow::anyhow!("{}: {e}", args.path.display()))?;
    if let Some(h) = &args.histogram {
        let e = errors(&est, &truth)?;
        plot::histogram(h, &format!("alignment error histogram ({} frames)", e.len()), &e)?;
    }
    outln!("{}", serde_json::to_string_pretty(&score)?);
    Ok(ExitCode::SUCCESS)
}
