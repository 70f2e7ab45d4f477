//! `viewsync recognize`: action recognition by view-invariant matching (the paper's sec. 3).
//!
//! A query is aligned with every library sequence; the distance is how well a single epipolar
//! geometry explains the whole alignment (`epipolar`: the mean truncated squared Sampson distance
//! of the matched point pairs, [`crate::align::Geometry::objective`]), or the mean local cost along
//! the path for the other methods. Means make sequences of different lengths comparable.
//! Different scenes share no static points, so the default works without anchors.
use crate::{Aligner, Error, Method};
use rayon::prelude::*;
use viewsync_core::progress::Progress;
use viewsync_types::Track;

/// A labelled library sequence.
#[derive(Debug, Clone)]
pub struct Entry {
    /// Action label.
    pub label: String,
    /// Where it came from (file name).
    pub name: String,
    /// The track.
    pub track: Track,
}

/// The distance between two sequences: how well one epipolar geometry explains the whole
/// alignment for `epipolar`, the mean local cost along the path for the other methods.
pub fn distance(query: &Track, item: &Track, aligner: &Aligner) -> Result<f64, Error> {
    let out = aligner.align(query, item, None)?;
    Ok(match (&out.geometry, &aligner.options().method) {
        (Some(g), Method::Epipolar(_)) => g.objective,
        _ => out.alignment.costs.iter().sum::<f64>() / out.alignment.costs.len().max(1) as f64,
    })
}

/// A library entry that could not be compared with the query, and why.
#[derive(Debug)]
pub struct Skipped {
    /// The entry's index in the library.
    pub entry: usize,
    /// Why it was skipped.
    pub error: Error,
}

/// The library ranked against a query.
#[derive(Debug)]
pub struct Ranking {
    /// `(entry index, distance)`, nearest first.
    pub ranked: Vec<(usize, f64)>,
    /// The entries that could not be aligned (e.g. no shared points), with the reason: reported,
    /// never dropped silently.
    pub skipped: Vec<Skipped>,
}

/// Library entries ranked by distance to the query (nearest first), in parallel with the
/// aligner's threads; `progress` counts entries and may cancel between them.
pub fn rank(query: &Track, library: &[Entry], aligner: &Aligner, progress: &dyn Progress) -> Result<Ranking, Error> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let one = |(k, e): (usize, &Entry)| -> Result<(usize, Result<f64, Error>), Error> {
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        let d = distance(query, &e.track, aligner);
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.set(n as u64, library.len() as u64);
        Ok((k, d))
    };
    let all: Vec<(usize, Result<f64, Error>)> = aligner
        .par()
        .install(|| library.par_iter().enumerate().map(one).collect::<Result<_, Error>>())?;
    let mut ranked = Vec::new();
    let mut skipped = Vec::new();
    for (k, d) in all {
        match d {
            Ok(v) => ranked.push((k, v)),
            Err(e) if e.is_cancelled() => return Err(Error::Cancelled),
            Err(error) => skipped.push(Skipped { entry: k, error }),
        }
    }
    ranked.sort_by(|x, y| x.1.total_cmp(&y.1));
    Ok(Ranking { ranked, skipped })
}

/// The best labels: each label's nearest entry, labels ordered by it.
pub fn top_labels(ranked: &[(usize, f64)], library: &[Entry], k: usize) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for &(i, d) in ranked {
        if !out.iter().any(|(l, _)| l == &library[i].label) {
            out.push((library[i].label.clone(), d));
        }
        if out.len() == k {
            break;
        }
    }
    out
}
