//! `viewsync coach`: a trainee compared with a master (and `coach --evaluate`).
use crate::args::{load_anchors, InputArgs};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_lab::coach_eval;
use viewsync_pipeline::coach::coach;
use viewsync_pipeline::{AlignOptions, Aligner, CameraModel};

/// Arguments of `viewsync coach`.
#[derive(Args)]
pub struct CoachArgs {
    /// The master's track.
    #[arg(long, required_unless_present = "evaluate")]
    pub master: Option<PathBuf>,
    /// The trainee's track.
    #[arg(long, required_unless_present = "evaluate")]
    pub trainee: Option<PathBuf>,
    /// Static correspondences between the two views, if any.
    #[arg(long)]
    pub anchors: Option<PathBuf>,
    /// Output folder: report.json, report.html.
    #[arg(short = 'o', long = "output", required_unless_present = "evaluate")]
    pub output: Option<PathBuf>,
    /// Frame rate, for durations in the findings.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Evaluate instead on cases made from this motion clip (injected pause and deviation).
    #[arg(long, value_name = "MOTION.csv")]
    pub evaluate: Option<PathBuf>,
    /// Seeds for --evaluate.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Noise σ (px) for --evaluate.
    #[arg(long, default_value_t = 1.0)]
    pub noise: f64,
    /// The point --evaluate moves differently.
    #[arg(long, default_value = "left_wrist")]
    pub point: String,
    #[command(flatten)]
    pub input: InputArgs,
}

/// `viewsync coach`.
pub fn run(args: CoachArgs, threads: Option<usize>) -> Result<ExitCode> {
    let aligner = Aligner::new(AlignOptions::default()).with_par(crate::args::par(threads));
    if let Some(m) = &args.evaluate {
        let motion = viewsync_io::motion::load_motion(m)?;
        let cases = coach_eval::evaluate(&motion, args.seeds, args.noise, &args.point, aligner.par())?;
        let s = coach_eval::summarize(&cases);
        outln!("| seed | pause (true) | pauses found | deviation (true) | deviations found | IoU | false deviations |");
        outln!("|---|---|---|---|---|---|---|");
        for c in &cases {
            let seg = |v: &[(i64, i64)]| v.iter().map(|(a, b)| format!("{a}–{b}")).collect::<Vec<_>>().join(", ");
            outln!(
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
        outln!(
            "coach evaluation ({}, {} seeds, {} px, altered point {}): pause found within ±3 frames {:.0}%; deviation IoU >= 0.5 {:.0}% (median IoU {:.2}); altered point ranked first {:.0}%; unaltered trainees with a deviation reported {:.0}%",
            m.display(),
            cases.len(),
            args.noise,
            args.point,
            s.pause_found_pct,
            s.deviation_found_pct,
            s.median_iou,
            s.point_first_pct,
            s.false_alarm_pct
        );
        return Ok(ExitCode::SUCCESS);
    }
    let (mp, tp, out) = (
        args.master.as_ref().context("--master")?,
        args.trainee.as_ref().context("--trainee")?,
        args.output.as_ref().context("-o OUT_DIR")?,
    );
    let inputs: Vec<&std::path::Path> = [Some(mp.as_path()), Some(tp.as_path()), args.anchors.as_deref()]
        .into_iter()
        .flatten()
        .collect();
    let files: Vec<PathBuf> = ["report.json", "report.html"].iter().map(PathBuf::from).collect();
    crate::args::refuse_output_dir(out, &files, &inputs)?;
    let master = args.input.load(mp, args.input.filled())?.track;
    let trainee = args.input.load(tp, args.input.filled())?.track;
    let anchors = args
        .anchors
        .as_deref()
        .map(|p| load_anchors(p, CameraModel::Perspective))
        .transpose()?;
    let a = coach(&master, &trainee, anchors.as_ref(), &aligner, args.fps)?;
    let html = viewsync_report::coach::html(&a, &mp.display().to_string(), &tp.display().to_string())?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create folder", out.display()))?;
    viewsync_io::atomic::write_bytes(
        &out.join("report.json"),
        serde_json::to_string_pretty(&a.report)?.as_bytes(),
    )?;
    viewsync_io::atomic::write_bytes(&out.join("report.html"), html.as_bytes())?;
    for f in &a.report.findings {
        outln!("{f}");
    }
    outln!("wrote {}/report.json and report.html", out.display());
    Ok(ExitCode::SUCCESS)
}
