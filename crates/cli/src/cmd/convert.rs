//! `viewsync convert`: pose-estimator output to a track CSV.
use crate::args::InputArgs;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::track::write_track;

#[derive(Args)]
pub struct ConvertArgs {
    /// OpenPose JSON folder, COCO keypoint JSON, DeepLabCut CSV (or a track CSV).
    pub input: PathBuf,
    #[command(flatten)]
    pub input_args: InputArgs,
    /// Output track CSV.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

pub fn run(c: ConvertArgs) -> Result<ExitCode> {
    crate::args::refuse_outputs(&[(&c.output, crate::args::Kind::Data)], &[&c.input])?;
    let l = c.input_args.load(&c.input, c.input_args.filled())?;
    write_track(&c.output, &l.track)?;
    outln!(
        "wrote {}: frames={} points={} ({})",
        c.output.display(),
        l.track.len(),
        l.track.points.len(),
        l.track.points.join(",")
    );
    Ok(ExitCode::SUCCESS)
}
