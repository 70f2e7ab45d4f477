//! `sync` evaluated on generated views of one clip.
use crate::LabError as AppError;
use std::collections::HashMap;
use viewsync_pipeline::sync::{invert, sync};
use viewsync_pipeline::{Aligner, Silent};
use viewsync_synth::{synthesize, Source, SynthOptions};
use viewsync_types::Motion;

/// The `sync` evaluation: per seed, one clip seen by 6 cameras (the first sequence at the clip's
/// own pace, the others time-warped), all 18 joints, no anchors, σ px noise; each sequence mapped
/// onto the first. Returns, per seed, the % of frames within 1 frame of the truth for each
/// non-reference sequence and the median consistency error over all triples.
pub fn evaluate(
    motion: &Motion,
    seeds: u64,
    noise: f64,
    views: usize,
    aligner: &Aligner,
) -> Result<Vec<(Vec<f64>, f64)>, AppError> {
    if seeds == 0 {
        return Err(AppError::options("seeds", "must be at least 1"));
    }
    if views < 3 {
        return Err(AppError::options(
            "views",
            format!("at least 3 views are needed for a consistency check, got {views}"),
        ));
    }
    let mut out = Vec::new();
    for seed in 0..seeds {
        let mut tracks = Vec::new();
        let mut truth: Vec<Vec<f64>> = Vec::new();
        for v in 0..views {
            let source = Source::Motion {
                motion: motion.clone(),
                points: Vec::new(),
            };
            let case = synthesize(&SynthOptions::new(source, seed * 1000 + v as u64, noise))?;
            if v == 0 {
                truth.push(case.a.frames.iter().map(|&f| f as f64).collect());
                tracks.push((format!("view{v}"), case.a));
            } else {
                // Motion time of each frame of B: the ground truth (motion frame → B time) inverted.
                let t = invert(&case.truth, &case.b.frames);
                truth.push(t);
                tracks.push((format!("view{v}"), case.b));
            }
        }
        let r = sync(&tracks, 0, &HashMap::new(), aligner, &Silent)?;
        let mut per_seq = Vec::new();
        for s in 1..views {
            let est: Vec<f64> = r.to_reference.iter().filter(|x| x.0 == s).map(|x| x.2).collect();
            let ok = est
                .iter()
                .zip(&truth[s])
                .filter(|(e, t)| (*e - *t).abs() <= 1.0)
                .count();
            per_seq.push(100.0 * ok as f64 / est.len().max(1) as f64);
        }
        out.push((per_seq, r.median_consistency()));
    }
    Ok(out)
}

/// The figures `sync --evaluate` prints.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Sequences mapped with ≥ 95 % of frames within 1 frame.
    pub sequences_ok: usize,
    /// Sequences mapped (views − 1 per seed).
    pub sequences: usize,
    /// Median % within 1 frame over sequences.
    pub median_pct: f64,
    /// Worst % within 1 frame.
    pub worst_pct: f64,
    /// Median over seeds of the median consistency error (frames).
    pub median_consistency: f64,
    /// Worst seed's median consistency error.
    pub worst_consistency: f64,
}

/// Summarises [`evaluate`]'s per-seed results.
pub fn summarize(res: &[(Vec<f64>, f64)]) -> Summary {
    use viewsync_core::stats::upper_median;
    let all: Vec<f64> = res.iter().flat_map(|r| r.0.clone()).collect();
    let cons: Vec<f64> = res.iter().map(|r| r.1).collect();
    Summary {
        sequences_ok: all.iter().filter(|&&v| v >= 95.0).count(),
        sequences: all.len(),
        median_pct: upper_median(&all).unwrap_or(f64::NAN),
        worst_pct: all.iter().copied().fold(f64::NAN, f64::min),
        median_consistency: upper_median(&cons).unwrap_or(f64::NAN),
        worst_consistency: cons.iter().copied().fold(f64::NAN, f64::max),
    }
}
