//! Recognition evaluated: leave-one-out over a library, and generated libraries seen from new
//! viewpoints. (A query that cannot be aligned with an entry counts that entry as infinitely far,
//! as the product's ranking reports it skipped.)
use crate::LabError as AppError;
use rayon::prelude::*;
use viewsync_core::progress::Silent;
use viewsync_pipeline::recognize::{rank_with, Entry, Library, RankParams};
use viewsync_pipeline::Aligner;
use viewsync_synth::{synthesize, Source, SynthOptions};
use viewsync_types::Motion;

/// A confusion matrix over labels: `counts[true][predicted]`.
#[derive(Debug, Clone)]
pub struct Confusion {
    /// Labels, sorted.
    pub labels: Vec<String>,
    /// Counts.
    pub counts: Vec<Vec<usize>>,
}

impl Confusion {
    /// Top-1 accuracy, %.
    pub fn accuracy(&self) -> f64 {
        let total: usize = self.counts.iter().flatten().sum();
        let right: usize = (0..self.labels.len()).map(|i| self.counts[i][i]).sum();
        100.0 * right as f64 / total.max(1) as f64
    }

    /// The matrix as text.
    pub fn table(&self) -> String {
        // Wide enough for the header "true \ predicted" (16 characters) over "<label> <index> ".
        let w = self.labels.iter().map(|l| l.len()).max().unwrap_or(5).max(13);
        let mut s = format!("{:>width$} |", "true \\ predicted", width = w + 3);
        for (k, _) in self.labels.iter().enumerate() {
            s.push_str(&format!(" {k:>3}"));
        }
        s.push('\n');
        for (i, l) in self.labels.iter().enumerate() {
            s.push_str(&format!("{l:>w$} {i:>2} |"));
            for c in &self.counts[i] {
                s.push_str(&format!(" {c:>3}"));
            }
            s.push('\n');
        }
        s
    }
}

/// What an evaluation cost: library entries aligned in full, of all the query × entry pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Work {
    /// Pairs aligned in full.
    pub full: usize,
    /// Pairs compared (aligned in full, or pruned by the coarse level).
    pub pairs: usize,
}

/// Classifies each query by its nearest library label and tallies the confusion matrix. A query
/// that is itself in the library (same name and label) is left out of it (leave-one-out).
/// `prune` ranks coarse to fine ([`rank_with`]); off, every entry is aligned in full.
pub fn evaluate(
    queries: &[Entry],
    library: &Library,
    aligner: &Aligner,
    prune: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Confusion, Work), AppError> {
    let mut labels: Vec<String> = library
        .entries()
        .iter()
        .chain(queries)
        .map(|e| e.label.clone())
        .collect();
    labels.sort();
    labels.dedup();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let preds: Vec<(usize, Option<usize>, Work)> = aligner.par().install(|| {
        queries
            .par_iter()
            .map(|q| {
                let exclude = library
                    .entries()
                    .iter()
                    .position(|e| e.name == q.name && e.label == q.label);
                let params = RankParams::default()
                    .with_top(1)
                    .with_prune(prune)
                    .with_exclude(exclude);
                let r = rank_with(&q.track, library, aligner, &params, &Silent)?;
                progress(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    queries.len(),
                );
                let t = labels.iter().position(|l| l == &q.label).expect("label listed");
                let p = r
                    .ranked
                    .first()
                    .and_then(|&(k, _)| labels.iter().position(|l| l == &library.entries()[k].label));
                let work = Work {
                    full: r.ranked.len() + r.skipped.len(),
                    pairs: r.ranked.len() + r.skipped.len() + r.pruned.len(),
                };
                Ok((t, p, work))
            })
            .collect::<Result<_, AppError>>()
    })?;
    let mut counts = vec![vec![0; labels.len()]; labels.len()];
    let mut work = Work::default();
    for (t, p, w) in preds {
        if let Some(p) = p {
            counts[t][p] += 1;
        }
        work.full += w.full;
        work.pairs += w.pairs;
    }
    Ok((Confusion { labels, counts }, work))
}

/// A synthetic library and held-out queries: every clip seen from `views` random viewpoints
/// (time-warped, all joints, σ px), and `queries` more viewpoints of each as queries.
pub fn synthetic(
    clips: &[(String, Motion)],
    views: usize,
    queries: usize,
    noise: f64,
) -> Result<(Vec<Entry>, Vec<Entry>), AppError> {
    if views == 0 {
        return Err(AppError::options("views", "must be at least 1"));
    }
    if queries == 0 {
        return Err(AppError::options("queries", "must be at least 1"));
    }
    if clips.is_empty() {
        return Err(AppError::options("clips", "no motion clip to make a library from"));
    }
    let mut lib = Vec::new();
    let mut qs = Vec::new();
    for (c, (name, motion)) in clips.iter().enumerate() {
        for v in 0..views + queries {
            let source = Source::Motion {
                motion: motion.clone(),
                points: Vec::new(),
            };
            let case = synthesize(&SynthOptions::new(source, 7_000 + (c * 100 + v) as u64, noise))?;
            let e = Entry {
                label: name.clone(),
                name: format!("{name}_view{v}"),
                track: case.b,
            };
            if v < views {
                lib.push(e);
            } else {
                qs.push(e);
            }
        }
    }
    Ok((lib, qs))
}
