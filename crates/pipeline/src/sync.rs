//! `viewsync sync`: N sequences onto one timeline (the paper's sec. 3.3: six dance recordings,
//! 15 pairwise computations).
//!
//! Every pair is aligned once (in parallel); each sequence is then mapped onto the reference's
//! timeline through its pair with the reference (the sub-frame mapping, inverted when the
//! reference is the pair's second track), and every triple `a, b, c` is checked for consistency:
//! `a → b → c` composed against `a → c`, in frames of `c`.
use crate::{AlignOutput, Aligner, Error};
use rayon::prelude::*;
use std::collections::HashMap;
use viewsync_core::progress::Progress;
use viewsync_core::stats::upper_median;
use viewsync_types::{Anchors, Mapping, Track};

/// One consistency check.
#[derive(Debug, Clone, PartialEq)]
pub struct Triple {
    /// Sequence names.
    pub names: [String; 3],
    /// Frames of `a` compared.
    pub frames: usize,
    /// Median |(a→b→c)(i) − (a→c)(i)|, frames of `c`.
    pub median_error: f64,
    /// Mean of the same.
    pub mean_error: f64,
    /// Largest.
    pub max_error: f64,
}

/// The result of a sync.
#[derive(Debug, Clone)]
pub struct SyncResult {
    /// Sequence names, in input order.
    pub names: Vec<String>,
    /// The reference's index.
    pub reference: usize,
    /// `(a, b, alignment)` for every pair `a < b`.
    pub pairs: Vec<(usize, usize, AlignOutput)>,
    /// `(sequence, frame, reference time)` for every frame of every sequence.
    pub to_reference: Vec<(usize, i64, f64)>,
    /// Every triple `a < b < c`.
    pub consistency: Vec<Triple>,
}

impl SyncResult {
    /// The median over triples of their median consistency error (frames); 0 with no triple.
    pub fn median_consistency(&self) -> f64 {
        let v: Vec<f64> = self.consistency.iter().map(|t| t.median_error).collect();
        upper_median(&v).unwrap_or(0.0)
    }
}

impl SyncResult {
    /// For each frame of the reference (`ref_frames`), the time in sequence `s`: the inverse of
    /// `s`'s mapping onto the reference, as a sub-frame mapping (reference = A).
    pub fn from_reference(&self, s: usize, ref_frames: &[i64]) -> Mapping {
        let rows: Vec<&(usize, i64, f64)> = self.to_reference.iter().filter(|r| r.0 == s).collect();
        let m = Mapping {
            frame_a: rows.iter().map(|r| r.1).collect(),
            frame_b: rows.iter().map(|r| r.2).collect(),
        };
        Mapping {
            frame_a: ref_frames.to_vec(),
            frame_b: invert(&m, ref_frames),
        }
    }
}

/// Linear interpolation of a non-decreasing table `x → y` at `t` (clamped to its ends).
fn interp(x: &[f64], y: &[f64], t: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let k = x.partition_point(|&v| v < t);
    if k == 0 {
        return y[0];
    }
    if k >= x.len() {
        return y[x.len() - 1];
    }
    let (x0, x1) = (x[k - 1], x[k]);
    let u = if x1 > x0 { (t - x0) / (x1 - x0) } else { 0.0 };
    y[k - 1] + u * (y[k] - y[k - 1])
}

/// The mapping of `m` (frames of its A → times of its B) inverted, evaluated at B's frames.
pub fn invert(m: &Mapping, b_frames: &[i64]) -> Vec<f64> {
    let fa: Vec<f64> = m.frame_a.iter().map(|&v| v as f64).collect();
    // Ties (A waiting) would make the inverse ambiguous: nudge them apart by rounding-size steps.
    let mut fb = m.frame_b.clone();
    for k in 1..fb.len() {
        if fb[k] <= fb[k - 1] {
            fb[k] = fb[k - 1] + 1e-9;
        }
    }
    b_frames.iter().map(|&j| interp(&fb, &fa, j as f64)).collect()
}

/// Aligns every pair (in parallel, with the aligner's threads) and maps everything onto
/// `reference` (an index into `tracks`). `anchors` holds the anchors of the pairs `(a, b)`,
/// `a < b`, that have them. `progress` counts pairs and may cancel between them.
pub fn sync(
    tracks: &[(String, Track)],
    reference: usize,
    anchors: &HashMap<(usize, usize), Anchors>,
    aligner: &Aligner,
    progress: &dyn Progress,
) -> Result<SyncResult, Error> {
    let n = tracks.len();
    if n < 2 {
        return Err(Error::TooFew(format!("sync needs at least two tracks, got {n}")));
    }
    if reference >= n {
        return Err(Error::options(
            "reference",
            format!("{} is out of range (1..={n})", reference + 1),
        ));
    }
    aligner.options().validate()?;
    let jobs: Vec<(usize, usize)> = (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b))).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let run = |&(a, b): &(usize, usize)| -> Result<(usize, usize, AlignOutput), Error> {
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        let out = aligner
            .align_with(&tracks[a].1, &tracks[b].1, anchors.get(&(a, b)), progress)
            .map_err(|e| match e {
                Error::Cancelled => Error::Cancelled,
                e => Error::Pair {
                    a: tracks[a].0.clone(),
                    b: tracks[b].0.clone(),
                    source: Box::new(e),
                },
            })?;
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.set(k as u64, jobs.len() as u64);
        Ok((a, b, out))
    };
    let pairs: Vec<(usize, usize, AlignOutput)> = aligner
        .par()
        .install(|| jobs.par_iter().map(run).collect::<Result<_, Error>>())?;
    let index: HashMap<(usize, usize), usize> = pairs.iter().enumerate().map(|(k, p)| ((p.0, p.1), k)).collect();
    // x → y for every ordered pair: times of y at every frame of x.
    let map = |x: usize, y: usize| -> Vec<f64> {
        if x < y {
            pairs[index[&(x, y)]].2.mapping.frame_b.clone()
        } else {
            invert(&pairs[index[&(y, x)]].2.mapping, &tracks[x].1.frames)
        }
    };
    let mut to_reference = Vec::new();
    for (s, (_, t)) in tracks.iter().enumerate() {
        let times: Vec<f64> = if s == reference {
            t.frames.iter().map(|&f| f as f64).collect()
        } else {
            map(s, reference)
        };
        to_reference.extend(t.frames.iter().zip(times).map(|(&f, r)| (s, f, r)));
    }
    let mut consistency = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let ab = map(a, b);
                let bc = map(b, c);
                let ac = map(a, c);
                let bf: Vec<f64> = tracks[b].1.frames.iter().map(|&v| v as f64).collect();
                let e: Vec<f64> = ab
                    .iter()
                    .zip(&ac)
                    .map(|(&t, &direct)| (interp(&bf, &bc, t) - direct).abs())
                    .collect();
                let k = e.len();
                consistency.push(Triple {
                    names: [tracks[a].0.clone(), tracks[b].0.clone(), tracks[c].0.clone()],
                    frames: k,
                    median_error: upper_median(&e).unwrap_or(0.0),
                    mean_error: e.iter().sum::<f64>() / k.max(1) as f64,
                    max_error: e.iter().copied().fold(0.0, f64::max),
                });
            }
        }
    }
    Ok(SyncResult {
        names: tracks.iter().map(|t| t.0.clone()).collect(),
        reference,
        pairs,
        to_reference,
        consistency,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_and_interpolation() {
        let m = Mapping {
            frame_a: vec![0, 1, 2, 3],
            frame_b: vec![0.0, 2.0, 4.0, 6.0],
        };
        let inv = invert(&m, &[0, 1, 2, 3, 4, 5, 6]);
        assert_eq!(inv, vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
        assert_eq!(interp(&[0.0, 1.0], &[10.0, 20.0], 0.25), 12.5);
    }
}
