//! `viewsync recognize`: an action recognised against a labelled library (and its evaluations).
use crate::args::{InputArgs, Tuning};
use crate::progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::library::{csv_files, library_files};
use viewsync_lab::recognize_eval::{evaluate, synthetic, Confusion};
use viewsync_pipeline::recognize::{rank, top_labels, Entry};
use viewsync_report::plot;

/// Arguments of `viewsync recognize`.
#[derive(Args)]
pub struct RecognizeArgs {
    /// Library folder laid out as DIR/<label>/*.csv (or other track formats).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// The sequence to recognise.
    #[arg(long)]
    pub query: Option<PathBuf>,
    /// How many labels to print.
    #[arg(long, default_value_t = 3)]
    pub top: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Leave-one-out over the library: accuracy and confusion matrix.
    #[arg(long)]
    pub evaluate: bool,
    /// Evaluate on a synthetic library made from the clips in this folder (each seen from
    /// --views viewpoints, queried from --queries new ones).
    #[arg(long, value_name = "MOTIONS_DIR")]
    pub synthetic: Option<PathBuf>,
    /// Viewpoints per clip in the synthetic library.
    #[arg(long, default_value_t = 6)]
    pub views: usize,
    /// New viewpoints per clip used as queries.
    #[arg(long, default_value_t = 2)]
    pub queries: usize,
    /// Noise σ (px) of the synthetic library.
    #[arg(long, default_value_t = 2.0)]
    pub noise: f64,
    /// Local cost (default: epipolar, anchor-free).
    #[arg(long)]
    pub method: Option<String>,
    /// With --evaluate or --synthetic: also draw the confusion matrix (.png or .svg).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub tuning: Tuning,
    #[command(flatten)]
    pub input: InputArgs,
}

/// `viewsync recognize`.
pub fn run(args: RecognizeArgs, threads: Option<usize>) -> Result<ExitCode> {
    let aligner = args.tuning.aligner(args.method.as_deref(), threads)?;
    let label = aligner.options().label();
    let bar = progress::Progress::new(None);
    let quiet = |k: usize, total: usize| bar.set(k, total);
    let finish = |c: &Confusion, title: &str| -> Result<()> {
        bar.finish();
        if let Some(p) = &args.plot {
            plot::confusion(p, title, &c.labels, &c.counts)?;
            outln!("wrote {}", p.display());
        }
        Ok(())
    };
    if let Some(dir) = &args.synthetic {
        let mut clips = Vec::new();
        for (name, p) in csv_files(dir)? {
            clips.push((name, viewsync_io::motion::load_motion(&p)?));
        }
        if clips.is_empty() {
            bail!("{}: no motion clips (*.csv) found", dir.display());
        }
        let (lib, queries) = synthetic(&clips, args.views, args.queries, args.noise)?;
        let t0 = std::time::Instant::now();
        let c = evaluate(&queries, &lib, &aligner, &quiet);
        finish(&c, &format!("recognition ({label}): top-1 {:.1} %", c.accuracy()))?;
        outln!(
            "recognition ({label}): {} clips x {} library viewpoints, {} queries from new viewpoints, {} px: top-1 accuracy {:.1}% ({:.0} s)",
            clips.len(),
            args.views,
            queries.len(),
            args.noise,
            c.accuracy(),
            t0.elapsed().as_secs_f64()
        );
        outln!("{}", c.table());
        return Ok(ExitCode::SUCCESS);
    }
    let dir = args
        .library
        .as_ref()
        .context("--library DIR is required (or --synthetic MOTIONS_DIR)")?;
    let mut library = Vec::new();
    for (label, f) in library_files(dir)? {
        let track = args.input.load(&f)?.track;
        library.push(Entry {
            label,
            name: f.display().to_string(),
            track,
        });
    }
    if library.is_empty() {
        bail!("{}: no sequences found (expected DIR/<label>/*.csv)", dir.display());
    }
    if args.evaluate {
        let c = evaluate(&library, &library, &aligner, &quiet);
        finish(&c, &format!("leave-one-out ({label}): top-1 {:.1} %", c.accuracy()))?;
        outln!(
            "leave-one-out over {} sequences ({label}): top-1 accuracy {:.1}%",
            library.len(),
            c.accuracy()
        );
        outln!("{}", c.table());
        return Ok(ExitCode::SUCCESS);
    }
    let q = args
        .query
        .as_ref()
        .context("--query Q.csv is required (or --evaluate)")?;
    let query = args.input.load(q)?.track;
    let ranking = rank(&query, &library, &aligner, &bar)?;
    bar.finish();
    for s in &ranking.skipped {
        eprintln!(
            "viewsync: note: {} skipped: {}",
            library[s.entry].name,
            crate::errors::pipeline_message(&s.error)
        );
    }
    if ranking.ranked.is_empty() {
        bail!("{}: could not be aligned with any library sequence", q.display());
    }
    let top = top_labels(&ranking.ranked, &library, args.top.max(1));
    if args.json {
        let v: Vec<_> = top
            .iter()
            .map(|(l, d)| serde_json::json!({"label": l, "distance": d}))
            .collect();
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for (k, (l, d)) in top.iter().enumerate() {
            outln!("{} {l} {d:.6e}", k + 1);
        }
    }
    Ok(ExitCode::SUCCESS)
}
