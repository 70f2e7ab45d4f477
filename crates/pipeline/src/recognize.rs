//! `viewsync recognize`: action recognition by view-invariant matching (the paper's sec. 3).
//!
//! A query is aligned with every library sequence; the distance is how well a single epipolar
//! geometry explains the whole alignment (`epipolar`: the mean truncated squared Sampson distance
//! of the matched point pairs, [`crate::align::Geometry::objective`]), or the mean local cost along
//! the path for the other methods. Means make sequences of different lengths comparable.
//! Different scenes share no static points, so the default works without anchors.
//!
//! Recognition compares performances, not cameras filming one event: its default is the
//! free warp over whole sequences with DTW's path ([`recognition_options`]). A library is
//! ranked coarse to fine ([`rank_with`]): every entry at half the frame rate first, then in
//! full only the entries that can still change the top labels.
use crate::options::{TimeModel, Warp};
use crate::{AlignOptions, Aligner, Error, Method};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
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

/// Alternations of path and geometry in recognition: the nearest entry is already clear
/// after three (the same top-1 as twelve on the recognition eval, in half the time;
/// docs/eval.md).
pub const RECOGNITION_ITERATIONS: usize = 3;

/// Starting warps in recognition: the uniform one only (the same top-1 and margins as three
/// on the recognition eval, in a third of the time; docs/eval.md).
pub const RECOGNITION_STARTS: usize = 1;

/// The default options of recognition (`epipolar+time:warp+dtw+iter3+starts1`): the default
/// method with a free warp (different performances, whole sequences), DTW's path (the smooth
/// warp refines timing, which a distance does not need), [`RECOGNITION_ITERATIONS`] and
/// [`RECOGNITION_STARTS`].
pub fn recognition_options() -> AlignOptions {
    with_recognition_defaults(AlignOptions::default(), Given::default())
}

/// Which of recognition's defaults a caller chose itself (those are kept as given).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Given {
    /// The time model.
    pub time: bool,
    /// The warp (DTW's path or the smooth warp).
    pub warp: bool,
    /// The method label (which may carry its own `+iterN` and `+startsN`).
    pub method: bool,
}

/// `o` with recognition's defaults where the caller gave none (the one place they are set):
/// for the epipolar method, a free warp, DTW's path, [`RECOGNITION_ITERATIONS`] and
/// [`RECOGNITION_STARTS`]. Other methods are left as they are.
pub fn with_recognition_defaults(mut o: AlignOptions, given: Given) -> AlignOptions {
    if let Method::Epipolar(e) = &mut o.method {
        if !given.time {
            e.time = TimeModel::Warp;
        }
        if !given.warp {
            e.warp = Warp::Dtw;
        }
        if !given.method {
            e.iterations = RECOGNITION_ITERATIONS;
            e.starts = RECOGNITION_STARTS;
        }
    }
    o
}

/// `base` with recognition's defaults where the caller gave none ([`with_recognition_defaults`]),
/// on the same threads: what the command line and the Python package both recognise with.
pub fn recognition_aligner(base: &Aligner, given: Given) -> Result<Aligner, Error> {
    Aligner::builder()
        .options(with_recognition_defaults(base.options().clone(), given))
        .par(base.par())
        .build()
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
#[non_exhaustive]
pub struct Skipped {
    /// The entry's index in the library.
    pub entry: usize,
    /// Why it was skipped.
    pub error: Error,
}

/// The library ranked against a query.
#[derive(Debug)]
#[non_exhaustive]
pub struct Ranking {
    /// `(entry index, distance)`, nearest first.
    pub ranked: Vec<(usize, f64)>,
    /// The entries that could not be aligned (e.g. no shared points), with the reason: reported,
    /// never dropped silently.
    pub skipped: Vec<Skipped>,
    /// `(entry index, coarse distance)` of the entries not aligned in full because they could
    /// not change the top labels (see [`rank_with`]), nearest first; empty when exhaustive.
    pub pruned: Vec<(usize, f64)>,
}

/// Library entries ranked by distance to the query (nearest first), every entry aligned in
/// full (the exhaustive reference of [`rank_with`], on the same points), in parallel with the
/// aligner's threads; `progress` counts entries and may cancel between them.
pub fn rank(query: &Track, library: &[Entry], aligner: &Aligner, progress: &dyn Progress) -> Result<Ranking, Error> {
    let params = RankParams::default().with_prune(false);
    rank_with(query, &Library::new(library.to_vec()), aligner, &params, progress)
}

/// Entries aligned in full so far, counted for the progress report.
struct Counter<'a> {
    progress: &'a dyn Progress,
    done: AtomicUsize,
    total: u64,
}

impl<'a> Counter<'a> {
    fn new(progress: &'a dyn Progress, total: usize) -> Self {
        Self {
            progress,
            done: AtomicUsize::new(0),
            total: total as u64,
        }
    }
}

/// `candidates` aligned in full in parallel, their distances added to `ranked` (or `skipped`).
fn align_in_full(
    query: &Track,
    entries: &[Entry],
    candidates: &[usize],
    aligner: &Aligner,
    counter: &Counter<'_>,
    ranked: &mut Vec<(usize, f64)>,
    skipped: &mut Vec<Skipped>,
) -> Result<(), Error> {
    let one = |&k: &usize| -> Result<(usize, Result<f64, Error>), Error> {
        if counter.progress.cancelled() {
            return Err(Error::Cancelled);
        }
        let d = distance(query, &entries[k].track, aligner);
        let n = counter.done.fetch_add(1, Ordering::Relaxed) + 1;
        counter.progress.set(n as u64, counter.total);
        Ok((k, d))
    };
    let all: Vec<(usize, Result<f64, Error>)> = aligner
        .par()
        .install(|| candidates.par_iter().map(one).collect::<Result<_, Error>>())?;
    for (k, d) in all {
        match d {
            Ok(v) => ranked.push((k, v)),
            Err(e) if e.is_cancelled() => return Err(Error::Cancelled),
            Err(error) => skipped.push(Skipped { entry: k, error }),
        }
    }
    Ok(())
}

/// The query restricted to its `k` most moving points (all when `k` is 0 or not fewer than its
/// points): the library's entries are then matched on the same points, by name.
pub fn moving_query(query: &Track, k: usize) -> Track {
    let np = query.points.len();
    if k == 0 || np <= k {
        return query.clone();
    }
    match viewsync_core::seq::Sequence::new(np, query.coords.clone(), None) {
        Some(s) => query.select_points(&viewsync_core::epipolar::most_moving_points(&s, k)),
        None => query.clone(),
    }
}

/// Tracks shorter than this are not halved for the coarse level (they are aligned in full
/// whatever the bound): halving fewer frames leaves too little motion per movement.
pub const COARSE_MIN_FRAMES: usize = 20;

/// The measured bound between the levels: a halved alignment's distance is at most this many
/// times the full one (largest ratio 2.69 over the recognition eval's 864 pairs of at least
/// [`COARSE_MIN_FRAMES`] frames; docs/eval.md). An entry whose coarse distance is
/// `PRUNE_RATIO` times what it must beat cannot win and is not aligned in full.
pub const PRUNE_RATIO: f64 = 3.0;

/// Each pair of frames averaged (a point missing in one frame takes the other's value); `None`
/// below [`COARSE_MIN_FRAMES`]. Frames are renumbered 0, 1, …: the coarse level only ranks.
pub fn coarse_track(t: &Track) -> Option<Track> {
    let (n, p) = (t.len(), t.points.len());
    if n < COARSE_MIN_FRAMES {
        return None;
    }
    let half = n.div_ceil(2);
    let mut coords = Vec::with_capacity(half * p);
    let mut conf = t.confidence.as_ref().map(|_| Vec::with_capacity(half * p));
    for k in 0..half {
        let (f0, f1) = (2 * k, (2 * k + 1).min(n - 1));
        for q in 0..p {
            let (x0, x1) = (t.at(f0, q), t.at(f1, q));
            let ok = |x: [f64; 2]| x[0].is_finite() && x[1].is_finite();
            let (c, take) = match (ok(x0), ok(x1)) {
                (true, true) => ([0.5 * (x0[0] + x1[0]), 0.5 * (x0[1] + x1[1])], None),
                (true, false) => (x0, Some(f0)),
                (false, true) => (x1, Some(f1)),
                (false, false) => ([f64::NAN; 2], Some(f0)),
            };
            coords.push(c);
            if let (Some(out), Some(src)) = (conf.as_mut(), t.confidence.as_ref()) {
                out.push(match take {
                    None => 0.5 * (src[f0 * p + q] + src[f1 * p + q]),
                    Some(f) => src[f * p + q],
                });
            }
        }
    }
    Track::new((0..half as i64).collect(), t.points.clone(), coords, conf).ok()
}

/// A library made ready for many queries: what depends on an entry alone (its coarse level)
/// is computed once.
#[derive(Debug, Clone)]
pub struct Library {
    entries: Vec<Entry>,
    coarse: Vec<Option<Track>>,
}

impl Library {
    /// The entries, their coarse levels computed.
    pub fn new(entries: Vec<Entry>) -> Self {
        let coarse = entries.iter().map(|e| coarse_track(&e.track)).collect();
        Self { entries, coarse }
    }

    /// The entries, in the order given.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True without entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// How a library is ranked against a query.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct RankParams {
    /// Labels that must come out as the exhaustive search's (their order and distances).
    pub top: usize,
    /// Prune with the coarse level ([`PRUNE_RATIO`]) when one label is asked for; `false`
    /// aligns every entry in full. With `top` above 1 every entry is aligned in full whatever
    /// this says: the labels after the first are other actions, whose distances lie within the
    /// bound of one another, so the coarse level pruned a fifth of the entries and cost more
    /// than it saved (measured with `viewsync bench`, docs/eval.md).
    pub prune: bool,
    /// An entry left out (leave-one-out evaluation).
    pub exclude: Option<usize>,
    /// Match on the query's this many most moving points only ([`moving_query`]; 0, the
    /// default: all of them. Six measured worse: a 24-frame entry of another action explained
    /// a 148-frame query better than its own).
    pub points: usize,
}

impl RankParams {
    /// [`RankParams::top`] set.
    pub fn with_top(mut self, top: usize) -> Self {
        self.top = top;
        self
    }

    /// [`RankParams::prune`] set.
    pub fn with_prune(mut self, prune: bool) -> Self {
        self.prune = prune;
        self
    }

    /// [`RankParams::exclude`] set.
    pub fn with_exclude(mut self, exclude: Option<usize>) -> Self {
        self.exclude = exclude;
        self
    }

    /// [`RankParams::points`] set.
    pub fn with_points(mut self, points: usize) -> Self {
        self.points = points;
        self
    }
}

impl Default for RankParams {
    fn default() -> Self {
        Self {
            top: 3,
            prune: true,
            exclude: None,
            points: 0,
        }
    }
}

/// The library ranked against a query: every entry aligned in full when `params.prune` is off
/// (the reference) or more than one label is asked for, otherwise coarse to fine.
///
/// Coarse to fine: every entry is first aligned at half the frame rate ([`coarse_track`]), and
/// entries are then aligned in full in that order, in batches of the aligner's threads, while
/// they can still change the answer. An entry of label `L` with coarse distance `c` can matter
/// only when its full distance could be below both `L`'s nearest so far and the `top`-th
/// label's; taking `c / PRUNE_RATIO` as the least its full distance can be, it is aligned in
/// full only when `c < PRUNE_RATIO · min(d_L, d_top)` (with `top` = 1, `d_top` is the nearest
/// entry's). The top labels and their distances are
/// then the exhaustive search's; [`Ranking::ranked`] holds the entries aligned in full and
/// [`Ranking::pruned`] the others with their coarse distances.
pub fn rank_with(
    query: &Track,
    library: &Library,
    aligner: &Aligner,
    params: &RankParams,
    progress: &dyn Progress,
) -> Result<Ranking, Error> {
    let entries = library.entries();
    let query = &moving_query(query, params.points);
    let candidates: Vec<usize> = (0..entries.len()).filter(|&k| Some(k) != params.exclude).collect();
    let counter = Counter::new(progress, candidates.len());
    let mut ranked = Vec::new();
    let mut skipped = Vec::new();
    let mut pruned = Vec::new();
    if !params.prune || params.top > 1 {
        align_in_full(
            query,
            entries,
            &candidates,
            aligner,
            &counter,
            &mut ranked,
            &mut skipped,
        )?;
    } else {
        let qc = coarse_track(query);
        // Coarse distances; −∞ (never pruned) where a level is missing or its alignment fails.
        let mut order: Vec<(usize, f64)> = aligner.par().install(|| {
            candidates
                .par_iter()
                .map(|&k| {
                    let c = match (&qc, &library.coarse[k]) {
                        (Some(q), Some(e)) if !progress.cancelled() => distance(q, e, aligner).ok(),
                        _ => None,
                    };
                    (k, c.filter(|v| v.is_finite()).unwrap_or(f64::NEG_INFINITY))
                })
                .collect()
        });
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        order.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
        let batch = aligner.par().threads();
        let mut next = 0;
        while next < order.len() {
            // What an entry must beat: its label's nearest so far, and the top-th label's.
            let mut best: HashMap<&str, f64> = HashMap::new();
            for &(k, d) in &ranked {
                let e = best.entry(entries[k].label.as_str()).or_insert(f64::INFINITY);
                *e = e.min(d);
            }
            let mut by_label: Vec<f64> = best.values().copied().collect();
            by_label.sort_by(f64::total_cmp);
            let d_top = by_label.get(params.top.max(1) - 1).copied().unwrap_or(f64::INFINITY);
            if order[next].1 >= PRUNE_RATIO * d_top {
                break;
            }
            let mut chosen = Vec::new();
            while next < order.len() && chosen.len() < batch {
                let (k, c) = order[next];
                next += 1;
                let d_l = best.get(entries[k].label.as_str()).copied().unwrap_or(f64::INFINITY);
                if c < PRUNE_RATIO * d_l.min(d_top) {
                    chosen.push(k);
                } else {
                    pruned.push((k, c));
                }
            }
            align_in_full(query, entries, &chosen, aligner, &counter, &mut ranked, &mut skipped)?;
        }
        pruned.extend_from_slice(&order[next..]);
        pruned.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
        progress.set(counter.total, counter.total);
    }
    ranked.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
    skipped.sort_by_key(|s| s.entry);
    Ok(Ranking {
        ranked,
        skipped,
        pruned,
    })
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
