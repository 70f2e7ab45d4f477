//! `viewsync sync`: N sequences onto one timeline (the paper's sec. 3.3: six dance recordings,
//! 15 pairwise computations).
//!
//! Every pair is aligned once (in parallel); each sequence is then mapped onto the reference's
//! timeline through its pair with the reference (the sub-frame mapping, inverted when the
//! reference is the pair's second track), and every triple `a, b, c` is checked for consistency:
//! `a → b → c` composed against `a → c`, in frames of `c`.
use crate::align::{align, AlignOptions, AlignOutput};
use crate::AppError;
use rayon::prelude::*;
use std::collections::HashMap;
use viewsync_io::anchors::Anchors;
use viewsync_io::path::Mapping;
use viewsync_io::track::Track;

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

/// Aligns every pair and maps everything onto `reference`.
pub fn sync(
    tracks: &[(String, Track)],
    reference: usize,
    anchors: &HashMap<(usize, usize), Anchors>,
    opts: &AlignOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SyncResult, AppError> {
    let n = tracks.len();
    if n < 2 {
        return Err(AppError::Input("sync needs at least two tracks".into()));
    }
    if reference >= n {
        return Err(AppError::Input(format!(
            "--reference {} is out of range (1..={n})",
            reference + 1
        )));
    }
    let jobs: Vec<(usize, usize)> = (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b))).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let pairs: Vec<(usize, usize, AlignOutput)> = jobs
        .par_iter()
        .map(|&(a, b)| {
            let out = align(&tracks[a].1, &tracks[b].1, anchors.get(&(a, b)), opts)
                .map_err(|e| AppError::Input(format!("{} vs {}: {e}", tracks[a].0, tracks[b].0)))?;
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, jobs.len());
            Ok((a, b, out))
        })
        .collect::<Result<_, AppError>>()?;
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
                let mut e: Vec<f64> = ab
                    .iter()
                    .zip(&ac)
                    .map(|(&t, &direct)| (interp(&bf, &bc, t) - direct).abs())
                    .collect();
                e.sort_by(f64::total_cmp);
                let k = e.len();
                consistency.push(Triple {
                    names: [tracks[a].0.clone(), tracks[b].0.clone(), tracks[c].0.clone()],
                    frames: k,
                    median_error: if k > 0 { e[k / 2] } else { 0.0 },
                    mean_error: e.iter().sum::<f64>() / k.max(1) as f64,
                    max_error: e.last().copied().unwrap_or(0.0),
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

/// The `sync` evaluation: per seed, one clip seen by 6 cameras (the first sequence at the clip's
/// own pace, the others time-warped), all 18 joints, no anchors, σ px noise; each sequence mapped
/// onto the first. Returns, per seed, the % of frames within 1 frame of the truth for each
/// non-reference sequence and the median consistency error over all triples.
pub fn evaluate(
    motion: &viewsync_io::motion::Motion,
    seeds: u64,
    noise: f64,
    views: usize,
    opts: &AlignOptions,
) -> Result<Vec<(Vec<f64>, f64)>, AppError> {
    use crate::synth::{synthesize, Source, SynthOptions};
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
        let r = sync(&tracks, 0, &HashMap::new(), opts, &|_, _| {})?;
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
        let mut med: Vec<f64> = r.consistency.iter().map(|t| t.median_error).collect();
        med.sort_by(f64::total_cmp);
        out.push((per_seq, med.get(med.len() / 2).copied().unwrap_or(0.0)));
    }
    Ok(out)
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
