//! `viewsync recognize`: an action recognised against a labelled library (and its evaluations).
use crate::args::{InputArgs, Tuning};
use crate::progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_io::library::{csv_files, library_files, query_files};
use viewsync_lab::recognize_eval::{evaluate, synthetic, Confusion, Work};
use viewsync_pipeline::recognize::{rank_with, top_labels, Entry, Given, Library, RankParams, Ranking};
use viewsync_pipeline::Aligner;
use viewsync_report::plot;
use viewsync_types::Track;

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
    /// With --synthetic: new viewpoints per clip used as queries (default 2). Otherwise a folder
    /// of queries, each recognised against the library loaded once: DIR/*.csv, or
    /// DIR/<label>/*.csv to also measure the accuracy.
    #[arg(long, value_name = "N|DIR")]
    pub queries: Option<String>,
    /// Align every library entry in full (the reference the coarse-to-fine pruning is
    /// measured against; slower, same top labels).
    #[arg(long)]
    pub exhaustive: bool,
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

/// The share of pairs aligned in full, for the summary lines.
fn work_line(w: &Work) -> String {
    if w.full == w.pairs {
        format!("all {} query-entry pairs aligned in full", w.pairs)
    } else {
        format!(
            "{} of {} query-entry pairs aligned in full, the others pruned by the coarse level",
            w.full, w.pairs
        )
    }
}

/// Recognition's aligner: the options given, with recognition's defaults (a free warp, DTW's
/// path, three alternations from the uniform warp) where the default method's time model and
/// warp were not chosen.
fn recognition_aligner(args: &RecognizeArgs, threads: Option<usize>) -> Result<Aligner> {
    let aligner = args.tuning.aligner(args.method.as_deref(), threads)?;
    let given = Given {
        time: args.tuning.time.is_some(),
        warp: args.tuning.warp.is_some(),
        method: args.method.is_some(),
    };
    Ok(viewsync_pipeline::recognize::recognition_aligner(&aligner, given)?)
}

/// One query ranked, its skipped entries noted on standard error.
fn rank_query(
    q: &Track,
    name: &str,
    library: &Library,
    aligner: &Aligner,
    params: &RankParams,
    bar: &progress::Progress,
) -> Result<Ranking> {
    let ranking = rank_with(q, library, aligner, params, bar)?;
    for s in &ranking.skipped {
        eprintln!(
            "viewsync: note: {} skipped: {}",
            library.entries()[s.entry].name,
            crate::errors::pipeline_message(&s.error)
        );
    }
    if ranking.ranked.is_empty() {
        bail!("{name}: could not be aligned with any library sequence");
    }
    Ok(ranking)
}

/// `viewsync recognize`.
pub fn run(args: RecognizeArgs, threads: Option<usize>) -> Result<ExitCode> {
    let aligner = recognition_aligner(&args, threads)?;
    let label = aligner.options().label();
    let prune = !args.exhaustive;
    if let Some(p) = &args.plot {
        crate::args::refuse_outputs(&[(p, crate::args::Kind::Plot)], &[])?;
    }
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
        let per_clip = match args.queries.as_deref() {
            None => 2,
            Some(n) => n
                .parse::<usize>()
                .ok()
                .with_context(|| format!("--queries '{n}': with --synthetic, the number of new viewpoints per clip"))?,
        };
        let (lib, queries) = synthetic(&clips, args.views, per_clip, args.noise)?;
        let t0 = std::time::Instant::now();
        let (c, work) = evaluate(&queries, &Library::new(lib), &aligner, prune, &quiet)?;
        finish(&c, &format!("recognition ({label}): top-1 {:.1} %", c.accuracy()))?;
        outln!(
            "recognition ({label}): {} clips x {} library viewpoints, {} queries from new viewpoints, {} px: top-1 accuracy {:.1}% ({:.1} s; {})",
            clips.len(),
            args.views,
            queries.len(),
            args.noise,
            c.accuracy(),
            t0.elapsed().as_secs_f64(),
            work_line(&work)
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
        let track = args.input.load(&f, args.input.filled())?.track;
        library.push(Entry {
            label,
            name: f.display().to_string(),
            track,
        });
    }
    if library.is_empty() {
        bail!("{}: no sequences found (expected DIR/<label>/*.csv)", dir.display());
    }
    let library = Library::new(library);
    if args.evaluate {
        if library.len() < 2 {
            bail!(
                "{}: leave-one-out needs at least two sequences, found {}",
                dir.display(),
                library.len()
            );
        }
        let (c, work) = evaluate(library.entries(), &library, &aligner, prune, &quiet)?;
        finish(&c, &format!("leave-one-out ({label}): top-1 {:.1} %", c.accuracy()))?;
        outln!(
            "leave-one-out over {} sequences ({label}): top-1 accuracy {:.1}% ({})",
            library.len(),
            c.accuracy(),
            work_line(&work)
        );
        outln!("{}", c.table());
        return Ok(ExitCode::SUCCESS);
    }
    let top_k = args.top.max(1);
    let params = RankParams::default().with_top(top_k).with_prune(prune);
    if let Some(qdir) = &args.queries {
        if args.query.is_some() {
            bail!("--query and --queries: give one query, or a folder of them");
        }
        let qdir = PathBuf::from(qdir);
        let files = query_files(&qdir)?;
        if files.is_empty() {
            bail!(
                "{}: no queries found (expected DIR/*.csv or DIR/<label>/*.csv)",
                qdir.display()
            );
        }
        // Every query read before any work: a bad file stops the batch at once.
        let mut queries = Vec::new();
        for (l, f) in files {
            queries.push((
                l,
                f.display().to_string(),
                args.input.load(&f, args.input.filled())?.track,
            ));
        }
        let mut results = Vec::new();
        let (mut known, mut right) = (0, 0);
        for (l, name, q) in &queries {
            let ranking = rank_query(q, name, &library, &aligner, &params, &bar)?;
            let top = top_labels(&ranking.ranked, library.entries(), top_k);
            if let Some(l) = l {
                known += 1;
                right += usize::from(top.first().is_some_and(|(p, _)| p == l));
            }
            results.push((l.clone(), name.clone(), top));
        }
        bar.finish();
        if args.json {
            let v: Vec<_> = results
                .iter()
                .map(|(l, name, top)| {
                    serde_json::json!({
                        "query": name,
                        "label": l,
                        "top": top.iter().map(|(l, d)| serde_json::json!({"label": l, "distance": d})).collect::<Vec<_>>(),
                    })
                })
                .collect();
            outln!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            for (_, name, top) in &results {
                outln!("{name}");
                for (k, (l, d)) in top.iter().enumerate() {
                    outln!("  {} {l} {d:.6e}", k + 1);
                }
            }
            if known > 0 {
                outln!(
                    "top-1 accuracy {:.1}% ({right} of {known} queries with a label)",
                    100.0 * right as f64 / known as f64
                );
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let q = args
        .query
        .as_ref()
        .context("--query Q.csv is required (or --queries DIR, or --evaluate)")?;
    let query = args.input.load(q, args.input.filled())?.track;
    let ranking = rank_query(&query, &q.display().to_string(), &library, &aligner, &params, &bar)?;
    bar.finish();
    let top = top_labels(&ranking.ranked, library.entries(), top_k);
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
