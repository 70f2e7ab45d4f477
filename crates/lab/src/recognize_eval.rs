//! Recognition evaluated: leave-one-out over a library, and generated libraries seen from new
//! viewpoints. (A query that cannot be aligned with an entry counts that entry as infinitely far,
//! as the product's ranking reports it skipped.)
use crate::LabError as AppError;
use rayon::prelude::*;
use viewsync_pipeline::recognize::{distance, Entry};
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

/// Classifies each query by its nearest library label and tallies the confusion matrix.
pub fn evaluate(
    queries: &[Entry],
    library: &[Entry],
    aligner: &Aligner,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Confusion {
    let mut labels: Vec<String> = library.iter().chain(queries).map(|e| e.label.clone()).collect();
    labels.sort();
    labels.dedup();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let preds: Vec<(usize, Option<usize>)> = aligner.par().install(|| {
        queries
            .par_iter()
            .map(|q| {
                let ranked: Vec<(usize, f64)> = library
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| !(e.name == q.name && e.label == q.label))
                    .filter_map(|(k, e)| distance(&q.track, &e.track, aligner).ok().map(|v| (k, v)))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .into_iter()
                    .collect();
                progress(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    queries.len(),
                );
                let t = labels.iter().position(|l| l == &q.label).expect("label listed");
                (
                    t,
                    ranked
                        .first()
                        .and_then(|&(k, _)| labels.iter().position(|l| l == &library[k].label)),
                )
            })
            .collect()
    });
    let mut counts = vec![vec![0; labels.len()]; labels.len()];
    for (t, p) in preds {
        if let Some(p) = p {
            counts[t][p] += 1;
        }
    }
    Confusion { labels, counts }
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
