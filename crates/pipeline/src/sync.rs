//! `viewsync sync`: N sequences onto one timeline (the paper's sec. 3.3: six dance recordings,
//! 15 pairwise computations).
//!
//! Every pair is aligned once (in parallel); each sequence is then mapped onto the reference's
//! timeline through its pair with the reference (the sub-frame mapping, inverted when the
//! reference is the pair's second track), and every triple `a, b, c` is checked for consistency:
//! `a → b → c` composed against `a → c`, in frames of `c`.
use crate::{AlignOutput, Aligner, Error, TimeModel};
use rayon::prelude::*;
use std::collections::HashMap;
use viewsync_core::progress::Progress;
use viewsync_core::stats::upper_median;
use viewsync_types::{Anchors, Mapping, Track};

/// One consistency check.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Triple {
    /// Sequence names.
    pub names: [String; 3],
    /// The sequences' indices (input order).
    pub indices: [usize; 3],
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
#[non_exhaustive]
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
    /// The joint offsets and rates, when every pair was related affinely.
    pub offsets: Option<Offsets>,
    /// The sequences that do not fit the others (see [`Misfit`]); empty when every triple is
    /// consistent. `reference`, `to_reference` and `offsets` then hold only the others.
    pub misfits: Vec<Misfit>,
}

/// A sync's result as every front end prints it (`OUT/sync.json` of `viewsync sync`, the
/// Python `SyncResult`): the sequences by name.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct Summary {
    /// Sequence names, in input order.
    pub names: Vec<String>,
    /// The reference's index.
    pub reference: usize,
    /// The sequences left out of the timeline (they do not fit the others).
    pub inconsistent: Vec<String>,
    /// `(name, frame, reference frame)` for every frame of every sequence on the timeline.
    pub to_reference: Vec<(String, i64, f64)>,
    /// Every triple's consistency.
    pub consistency: Vec<TripleSummary>,
    /// The median over triples of their median error (0 with fewer than three sequences).
    pub median_consistency: f64,
    /// Per sequence its offset, rate and confidence, when every pair is affine.
    pub offsets: Option<Vec<OffsetSummary>>,
}

/// One triple of a [`Summary`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct TripleSummary {
    /// The sequences' names.
    pub names: [String; 3],
    /// Frames compared.
    pub frames: usize,
    /// See [`Triple`].
    pub median_error: f64,
    /// See [`Triple`].
    pub mean_error: f64,
    /// See [`Triple`].
    pub max_error: f64,
}

/// One sequence's offset in a [`Summary`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct OffsetSummary {
    /// The sequence's name.
    pub name: String,
    /// Offset, reference frames.
    pub offset_frames: f64,
    /// Reference frames per frame of the sequence.
    pub rate: f64,
    /// See [`SeqOffset::confidence`].
    pub confidence: f64,
    /// `reference_time = offset_seconds + rate_seconds · time`, where every sequence has frame
    /// times or a frame rate.
    #[serde(default)]
    pub offset_seconds: Option<f64>,
    /// See `offset_seconds`.
    #[serde(default)]
    pub rate_seconds: Option<f64>,
}

impl Timeline {
    /// The timeline by name (`names` in input order).
    pub fn summary(&self, names: &[String]) -> Summary {
        Summary {
            names: names.to_vec(),
            reference: self.reference,
            inconsistent: self.misfits.iter().map(|m| names[m.sequence].clone()).collect(),
            to_reference: self
                .to_reference
                .iter()
                .map(|(s, f, r)| (names[*s].clone(), *f, *r))
                .collect(),
            consistency: self
                .consistency
                .iter()
                .map(|x| TripleSummary {
                    names: x.names.clone(),
                    frames: x.frames,
                    median_error: x.median_error,
                    mean_error: x.mean_error,
                    max_error: x.max_error,
                })
                .collect(),
            median_consistency: upper_median(&self.consistency.iter().map(|x| x.median_error).collect::<Vec<_>>())
                .unwrap_or(0.0),
            offsets: self.offsets.as_ref().map(|o| {
                o.sequences
                    .iter()
                    .enumerate()
                    .map(|(s, q)| OffsetSummary {
                        name: names[s].clone(),
                        offset_frames: q.offset,
                        rate: q.rate,
                        confidence: q.confidence,
                        offset_seconds: q.seconds.map(|x| x.0),
                        rate_seconds: q.seconds.map(|x| x.1),
                    })
                    .collect()
            }),
        }
    }
}

impl SyncResult {
    /// The result by name, as the front ends print it.
    pub fn summary(&self) -> Summary {
        self.timeline().summary(&self.names)
    }

    /// The timeline part of the result (what [`timeline`] gives from the pairs' timings).
    pub fn timeline(&self) -> Timeline {
        Timeline {
            to_reference: self.to_reference.clone(),
            consistency: self.consistency.clone(),
            offsets: self.offsets.clone(),
            misfits: self.misfits.clone(),
            reference: self.reference,
        }
    }
}

/// A triple whose median consistency error exceeds this (frames of its last sequence) is
/// inconsistent: cameras of one event agree within a frame; a camera that films another
/// performance, or another person, is tens of frames off.
pub const INCONSISTENT_FRAMES: f64 = 2.0;

/// A sequence left out of the timeline because its pairs contradict the others'.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Misfit {
    /// The sequence (input order).
    pub sequence: usize,
    /// Its triples, among the sequences still in when it was left out, that are inconsistent.
    pub inconsistent_triples: usize,
    /// Its triples among those sequences.
    pub triples: usize,
    /// The median of those triples' median errors, frames.
    pub median_error: f64,
    /// The mean confidence of its pairs with those sequences.
    pub confidence: f64,
}

/// The sequences to leave out so that every remaining triple is consistent: while some triple
/// is inconsistent ([`INCONSISTENT_FRAMES`]), the sequence in most inconsistent triples (then
/// the larger median error, then the lower mean pair confidence) is left out.
fn find_misfits(n: usize, consistency: &[Triple], pairs: &[(usize, usize, PairTiming)]) -> Vec<Misfit> {
    let mut alive = vec![true; n];
    let mut out = Vec::new();
    loop {
        let live: Vec<&Triple> = consistency
            .iter()
            .filter(|t| t.indices.iter().all(|&i| alive[i]))
            .collect();
        if !live.iter().any(|t| t.median_error > INCONSISTENT_FRAMES) {
            return out;
        }
        let score = |s: usize| {
            let mine: Vec<f64> = live
                .iter()
                .filter(|t| t.indices.contains(&s))
                .map(|t| t.median_error)
                .collect();
            let bad = mine.iter().filter(|&&e| e > INCONSISTENT_FRAMES).count();
            let conf: Vec<f64> = pairs
                .iter()
                .filter(|(a, b, _)| (*a == s || *b == s) && alive[*a] && alive[*b])
                .map(|p| p.2.confidence)
                .collect();
            let conf = conf.iter().sum::<f64>() / conf.len().max(1) as f64;
            Misfit {
                sequence: s,
                inconsistent_triples: bad,
                triples: mine.len(),
                median_error: upper_median(&mine).unwrap_or(0.0),
                confidence: conf,
            }
        };
        let worst = (0..n)
            .filter(|&s| alive[s])
            .map(score)
            .max_by(|x, y| {
                x.inconsistent_triples
                    .cmp(&y.inconsistent_triples)
                    .then(x.median_error.total_cmp(&y.median_error))
                    .then(y.confidence.total_cmp(&x.confidence))
            })
            .expect("a live triple has live sequences");
        alive[worst.sequence] = false;
        out.push(worst);
    }
}

/// One sequence on the reference's timeline: `reference_frame = offset + rate · frame`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SeqOffset {
    /// Offset, reference frames.
    pub offset: f64,
    /// Reference frames per frame of the sequence.
    pub rate: f64,
    /// Mean confidence of the pairs that involve the sequence (1 for the reference).
    pub confidence: f64,
    /// `reference_time = offset_s + rate_s · time` in seconds, where every sequence has frame
    /// times or a frame rate.
    pub seconds: Option<(f64, f64)>,
}

/// A sequence's frames against its clock (see [`crate::timing`]): the clock of every frame, and
/// whether it is the frame numbers themselves.
struct Clock {
    frames: Vec<f64>,
    clock: Vec<f64>,
    regular: bool,
}

impl Clock {
    fn of(t: &Track) -> Self {
        let frames: Vec<f64> = t.frames.iter().map(|&f| f as f64).collect();
        let regular = t.is_regular();
        let clock = if regular {
            frames.clone()
        } else {
            crate::timing::clock(t, t.time_base())
        };
        Self { frames, clock, regular }
    }

    /// The clock at (fractional) frame `f`.
    fn at_frame(&self, f: f64) -> f64 {
        if self.regular {
            f
        } else {
            crate::timing::lerp(&self.frames, &self.clock, f)
        }
    }

    /// The (fractional) frame at clock `c`.
    fn frame_at(&self, c: f64) -> f64 {
        if self.regular {
            c
        } else {
            crate::timing::lerp(&self.clock, &self.frames, c)
        }
    }
}

/// The joint solution over the graph of pairs.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Offsets {
    /// Per sequence, in input order.
    pub sequences: Vec<SeqOffset>,
    /// Per pair `(a, b)`: how far the pair's own line is from the joint solution, frames of the
    /// reference: the larger of `|(O_a + R_a·f) − (O_b + R_b·(o_ab + r_ab·f))|` at the first and
    /// the last frame `f` of A the pair's mapping covers (its offset and its rate both count).
    pub pair_residuals: Vec<(usize, usize, f64)>,
}

/// Pairs whose residual exceeds this (reference frames) are down-weighted: a real pair's offset
/// is known to about half a frame.
const OFFSET_HUBER_FRAMES: f64 = 0.5;
/// Iterations of each weighting (Huber, then Cauchy) of the reweighted solution.
const OFFSET_IRLS: usize = 10;

/// One pair's line `frame_b = o + r · frame_a` in the joint solution.
struct PairLine {
    a: usize,
    b: usize,
    o: f64,
    r: f64,
    /// The pair's confidence (floored: no pair is ignored outright).
    confidence: f64,
    /// A's first and last frame of the pair's overlap.
    ends: [f64; 2],
}

impl PairLine {
    /// The pair's line against the joint solution (`off`, `log_r` per sequence), reference
    /// frames: the larger difference at the two ends of its overlap.
    fn residual(&self, off: &[f64], log_r: &[f64]) -> f64 {
        let (ra, rb) = (log_r[self.a].exp(), log_r[self.b].exp());
        self.ends
            .iter()
            .map(|&f| ((off[self.a] + ra * f) - (off[self.b] + rb * (self.o + self.r * f))).abs())
            .fold(0.0, f64::max)
    }
}

/// Solves `reference_frame = O_s + R_s · frame_s` for every sequence from the pairs'
/// `frame_b = o + r · frame_a`: `ln R_a − ln R_b = ln r` and `O_a − O_b = R_b · o` by
/// weighted least squares, the reference fixed at (0, 1). A pair weighs its confidence times a
/// robust weight of its residual (its line against the joint one at the ends of its overlap, so
/// that a wrong rate counts as much as a wrong offset): Huber first, then Cauchy from the Huber
/// solution, under which a pair several frames off counts for almost nothing (a Huber weight
/// still let one pair with 48 fps for 50 pull every rate by 0.7 % on real footage).
fn solve_offsets(n: usize, reference: usize, pairs: &[(usize, usize, PairTiming)], clocks: &[Clock]) -> Offsets {
    let lines: Vec<PairLine> = pairs
        .iter()
        .filter_map(|(a, b, out)| {
            let fa = &out.mapping.frame_a;
            out.line.map(|(o, r)| PairLine {
                a: *a,
                b: *b,
                o,
                r,
                confidence: out.confidence.max(0.05),
                ends: [fa.first(), fa.last()].map(|f| f.map_or(0.0, |&f| clocks[*a].at_frame(f as f64))),
            })
        })
        .collect();
    // Solves x_a − x_b = y over the graph (x_ref = 0) with weights, by normal equations.
    let solve = |ys: &[f64], ws: &[f64]| -> Vec<f64> {
        let idx: Vec<usize> = (0..n).filter(|&s| s != reference).collect();
        let k = idx.len();
        let pos = |s: usize| idx.iter().position(|&q| q == s);
        let mut h = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut g = nalgebra::DVector::<f64>::zeros(k);
        for ((&PairLine { a, b, .. }, y), w) in lines.iter().zip(ys).zip(ws) {
            for (s, sign) in [(a, 1.0), (b, -1.0)] {
                if let Some(i) = pos(s) {
                    g[i] += w * sign * y;
                    for (t, sign2) in [(a, 1.0), (b, -1.0)] {
                        if let Some(j) = pos(t) {
                            h[(i, j)] += w * sign * sign2;
                        }
                    }
                }
            }
        }
        for i in 0..k {
            h[(i, i)] += 1e-9;
        }
        let x = h.lu().solve(&g).unwrap_or_else(|| nalgebra::DVector::zeros(k));
        let mut out = vec![0.0; n];
        for (i, &s) in idx.iter().enumerate() {
            out[s] = x[i];
        }
        out
    };
    let base_w: Vec<f64> = lines.iter().map(|l| l.confidence).collect();
    let mut w = base_w.clone();
    let (mut log_r, mut off) = (vec![0.0; n], vec![0.0; n]);
    for it in 0..2 * OFFSET_IRLS {
        let yr: Vec<f64> = lines.iter().map(|l| l.r.max(1e-9).ln()).collect();
        log_r = solve(&yr, &w);
        let yo: Vec<f64> = lines.iter().map(|l| log_r[l.b].exp() * l.o).collect();
        off = solve(&yo, &w);
        for (k, l) in lines.iter().enumerate() {
            let e = l.residual(&off, &log_r);
            w[k] = base_w[k]
                * if it >= OFFSET_IRLS {
                    1.0 / (1.0 + (e / OFFSET_HUBER_FRAMES).powi(2))
                } else if e > OFFSET_HUBER_FRAMES {
                    OFFSET_HUBER_FRAMES / e
                } else {
                    1.0
                };
        }
    }
    // reference_frame = O_s + R_s·f_s with the pair relation f_b = o + r f_a: O_a = O_b + R_b o.
    // The unknowns above are (O, ln R) with O_a − O_b = R_b o: consistent with x_a − x_b = y.
    let sequences = (0..n)
        .map(|s| {
            let conf: Vec<f64> = lines
                .iter()
                .filter(|l| l.a == s || l.b == s)
                .map(|l| l.confidence)
                .collect();
            SeqOffset {
                offset: off[s],
                rate: log_r[s].exp(),
                confidence: if s == reference {
                    1.0
                } else {
                    conf.iter().sum::<f64>() / conf.len().max(1) as f64
                },
                seconds: None,
            }
        })
        .collect();
    let pair_residuals = lines.iter().map(|l| (l.a, l.b, l.residual(&off, &log_r))).collect();
    Offsets {
        sequences,
        pair_residuals,
    }
}

impl SyncResult {
    /// True when sequence `s` was left out of the timeline ([`Misfit`]).
    pub fn is_misfit(&self, s: usize) -> bool {
        self.misfits.iter().any(|m| m.sequence == s)
    }

    /// The median over triples of their median consistency error (frames), the triples with a
    /// misfit left out; 0 with no triple.
    pub fn median_consistency(&self) -> f64 {
        let v: Vec<f64> = self
            .consistency
            .iter()
            .filter(|t| !t.indices.iter().any(|&i| self.is_misfit(i)))
            .map(|t| t.median_error)
            .collect();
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
    // Names label the outputs (pairs/<a>__<b>.csv): two alike would write over each other.
    for (k, (name, _)) in tracks.iter().enumerate() {
        if tracks[..k].iter().any(|(other, _)| other == name) {
            return Err(Error::options(
                "names",
                format!("two tracks are named '{name}': each needs its own name"),
            ));
        }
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
    let timings: Vec<(usize, usize, PairTiming)> = pairs.iter().map(|(a, b, o)| (*a, *b, PairTiming::of(o))).collect();
    let t = timeline(tracks, reference, &timings)?;
    Ok(SyncResult {
        names: tracks.iter().map(|t| t.0.clone()).collect(),
        reference: t.reference,
        pairs,
        to_reference: t.to_reference,
        consistency: t.consistency,
        offsets: t.offsets,
        misfits: t.misfits,
    })
}

/// What the timeline needs of one pair's alignment (A = the pair's first sequence).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PairTiming {
    /// Affine or warp.
    pub time_model: TimeModel,
    /// `frame_b = o + r · frame_a` (the affine fit, or the line through a warp's mapping).
    pub line: Option<(f64, f64)>,
    /// The alignment's confidence (weights the joint offsets).
    pub confidence: f64,
    /// Frames of A → times of B.
    pub mapping: Mapping,
}

impl PairTiming {
    /// A pair's timing given by its parts (an alignment made elsewhere, e.g. on a cluster).
    pub fn new(time_model: TimeModel, line: Option<(f64, f64)>, confidence: f64, mapping: Mapping) -> Self {
        Self {
            time_model,
            line,
            confidence,
            mapping,
        }
    }

    /// The timing of an alignment.
    pub fn of(out: &AlignOutput) -> Self {
        Self {
            time_model: out.time_model(),
            line: out.line,
            confidence: out.confidence(),
            mapping: out.mapping.clone(),
        }
    }
}

/// Every sequence on the reference's timeline, and the consistency of the triples.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Timeline {
    /// `(sequence, frame, reference frame)` for every frame of every sequence.
    pub to_reference: Vec<(usize, i64, f64)>,
    /// Every triple's consistency.
    pub consistency: Vec<Triple>,
    /// The joint offsets and rates, when every pair is affine (a misfit's offset and rate are
    /// `NaN`, its confidence 0).
    pub offsets: Option<Offsets>,
    /// The sequences left out (see [`Misfit`]).
    pub misfits: Vec<Misfit>,
    /// The reference the timeline is on: the one asked for, or, when it is a misfit, the first
    /// sequence that is not.
    pub reference: usize,
}

/// The timeline from every pair's timing (`pairs` holds each `(a, b)`, `a < b`, once): what
/// [`sync`] does after aligning the pairs, for pairs aligned elsewhere (one task per pair on a
/// cluster). Sequences whose pairs contradict the others' are left out ([`Misfit`]): the
/// timeline is then that of the others (every triple is still reported).
pub fn timeline(
    tracks: &[(String, Track)],
    reference: usize,
    pairs: &[(usize, usize, PairTiming)],
) -> Result<Timeline, Error> {
    let full = timeline_of(tracks, reference, pairs, true)?;
    let n = tracks.len();
    let misfits = find_misfits(n, &full.consistency, pairs);
    if misfits.is_empty() {
        return Ok(full);
    }
    let kept: Vec<usize> = (0..n).filter(|s| !misfits.iter().any(|m| m.sequence == *s)).collect();
    let at = |s: usize| kept.iter().position(|&k| k == s);
    let new_reference = if at(reference).is_some() { reference } else { kept[0] };
    let sub_tracks: Vec<(String, Track)> = kept.iter().map(|&s| tracks[s].clone()).collect();
    let sub_pairs: Vec<(usize, usize, PairTiming)> = pairs
        .iter()
        .filter_map(|(a, b, t)| Some((at(*a)?, at(*b)?, t.clone())))
        .collect();
    // The others' triples are among the full set's: not computed again.
    let sub = timeline_of(&sub_tracks, at(new_reference).expect("kept"), &sub_pairs, false)?;
    let offsets = sub.offsets.map(|o| {
        let missing = SeqOffset {
            offset: f64::NAN,
            rate: f64::NAN,
            confidence: 0.0,
            seconds: None,
        };
        let mut sequences = vec![missing; n];
        for (k, q) in o.sequences.into_iter().enumerate() {
            sequences[kept[k]] = q;
        }
        Offsets {
            sequences,
            pair_residuals: o
                .pair_residuals
                .into_iter()
                .map(|(a, b, e)| (kept[a], kept[b], e))
                .collect(),
        }
    });
    Ok(Timeline {
        to_reference: sub.to_reference.into_iter().map(|(s, f, t)| (kept[s], f, t)).collect(),
        consistency: full.consistency,
        offsets,
        misfits,
        reference: new_reference,
    })
}

/// [`timeline`] over every sequence given, none left out; the triples' consistency only when
/// `triples`.
fn timeline_of(
    tracks: &[(String, Track)],
    reference: usize,
    pairs: &[(usize, usize, PairTiming)],
    triples: bool,
) -> Result<Timeline, Error> {
    let n = tracks.len();
    if reference >= n {
        return Err(Error::options(
            "reference",
            format!("{} is out of range (1..={n})", reference + 1),
        ));
    }
    for a in 0..n {
        for b in a + 1..n {
            if !pairs.iter().any(|p| (p.0, p.1) == (a, b)) {
                return Err(Error::TooFew(format!(
                    "the timing of pair {} vs {} is missing",
                    tracks[a].0, tracks[b].0
                )));
            }
        }
    }
    let index: HashMap<(usize, usize), usize> = pairs.iter().enumerate().map(|(k, p)| ((p.0, p.1), k)).collect();
    // x → y for every ordered pair: times of y at every frame of x.
    // Every frame of x: an affine pair's line (extended over the whole track), or the mapping
    // interpolated (clamped at the overlap's ends).
    // Lines are in clocks (the frame numbers of a regular track).
    let clocks: Vec<Clock> = tracks.iter().map(|(_, t)| Clock::of(t)).collect();
    let map = |x: usize, y: usize| -> Vec<f64> {
        let fx: Vec<f64> = tracks[x].1.frames.iter().map(|&f| f as f64).collect();
        let cx = &clocks[x].clock;
        let (lo, hi) = (x.min(y), x.max(y));
        let out = &pairs[index[&(lo, hi)]].2;
        let to_y = |c: f64| clocks[y].frame_at(c);
        match (out.time_model, out.line) {
            (TimeModel::Affine, Some((o, r))) if x < y => cx.iter().map(|f| to_y(o + r * f)).collect(),
            (TimeModel::Affine, Some((o, r))) => cx.iter().map(|f| to_y((f - o) / r)).collect(),
            _ if x < y => {
                let ma: Vec<f64> = out.mapping.frame_a.iter().map(|&v| v as f64).collect();
                fx.iter().map(|&f| interp(&ma, &out.mapping.frame_b, f)).collect()
            }
            _ => invert(&out.mapping, &tracks[x].1.frames),
        }
    };
    // Cameras that film one event: every pair affine → one joint solution of offsets and
    // rates, robust to a bad pair; each sequence is then mapped through it.
    let all_affine = pairs
        .iter()
        .all(|p| p.2.time_model == TimeModel::Affine && p.2.line.is_some());
    let mut offsets = all_affine.then(|| solve_offsets(n, reference, pairs, &clocks));
    // In seconds where every sequence has a time base.
    let bases: Option<Vec<viewsync_types::TimeBase>> = tracks.iter().map(|(_, t)| t.time_base()).collect();
    if let (Some(o), Some(bases)) = (offsets.as_mut(), bases) {
        for (s, q) in o.sequences.iter_mut().enumerate() {
            q.seconds = Some(crate::timing::seconds_line(
                (q.offset, q.rate),
                bases[s],
                bases[reference],
            ));
        }
    }
    let mut to_reference = Vec::new();
    for (s, (_, t)) in tracks.iter().enumerate() {
        let times: Vec<f64> = if s == reference {
            t.frames.iter().map(|&f| f as f64).collect()
        } else if let Some(o) = &offsets {
            clocks[s]
                .clock
                .iter()
                .map(|&c| clocks[reference].frame_at(o.sequences[s].offset + o.sequences[s].rate * c))
                .collect()
        } else {
            map(s, reference)
        };
        to_reference.extend(t.frames.iter().zip(times).map(|(&f, r)| (s, f, r)));
    }
    let mut consistency = Vec::new();
    for a in (0..n).filter(|_| triples) {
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
                    indices: [a, b, c],
                    frames: k,
                    median_error: upper_median(&e).unwrap_or(0.0),
                    mean_error: e.iter().sum::<f64>() / k.max(1) as f64,
                    max_error: e.iter().copied().fold(0.0, f64::max),
                });
            }
        }
    }
    Ok(Timeline {
        to_reference,
        consistency,
        offsets,
        misfits: Vec::new(),
        reference,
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

    type Timings = Vec<(usize, usize, PairTiming)>;

    /// Four cameras on one timeline, `reference_frame = O + R·frame` (the last one at 50 fps
    /// against 60), each pair's line exact but `bad`'s, whose rate is 4 % off with the middle
    /// of its overlap right (48 fps taken for 50, as on the real footage).
    fn four_cameras(bad: Option<(usize, usize)>) -> (Vec<(String, Track)>, Timings) {
        const O: [f64; 4] = [0.0, 3.0, -5.0, 10.0];
        const R: [f64; 4] = [1.0, 1.0, 1.0, 1.2];
        let frames: Vec<i64> = (0..100).collect();
        let track = Track::new(frames.clone(), vec!["p".into()], vec![[0.0, 0.0]; 100], None).unwrap();
        let tracks = (0..4).map(|s| (format!("cam{s}"), track.clone())).collect();
        let mut pairs = Vec::new();
        for a in 0..4 {
            for b in a + 1..4 {
                // f_b = o + r·f_a from O_a + R_a·f_a = O_b + R_b·f_b.
                let (mut o, mut r) = ((O[a] - O[b]) / R[b], R[a] / R[b]);
                if bad == Some((a, b)) {
                    let mid = o + r * 50.0;
                    r *= 0.96;
                    o = mid - r * 50.0;
                }
                let frame_b = frames.iter().map(|&f| o + r * f as f64).collect();
                let confidence = if bad == Some((a, b)) { 0.78 } else { 0.95 };
                pairs.push((
                    a,
                    b,
                    PairTiming {
                        time_model: TimeModel::Affine,
                        line: Some((o, r)),
                        confidence,
                        mapping: Mapping {
                            frame_a: frames.clone(),
                            frame_b,
                        },
                    },
                ));
            }
        }
        (tracks, pairs)
    }

    #[test]
    fn the_joint_solution_recovers_consistent_pairs_exactly() {
        let (tracks, pairs) = four_cameras(None);
        let o = timeline(&tracks, 0, &pairs).unwrap().offsets.unwrap();
        for (s, (want_o, want_r)) in [(0.0, 1.0), (3.0, 1.0), (-5.0, 1.0), (10.0, 1.2)]
            .into_iter()
            .enumerate()
        {
            assert!(
                (o.sequences[s].offset - want_o).abs() < 1e-6,
                "{s}: {:?}",
                o.sequences[s]
            );
            assert!((o.sequences[s].rate - want_r).abs() < 1e-9, "{s}: {:?}", o.sequences[s]);
        }
        assert!(o.pair_residuals.iter().all(|r| r.2 < 1e-6), "{:?}", o.pair_residuals);
    }

    #[test]
    fn a_pair_with_the_wrong_rate_does_not_pull_the_others() {
        // The bad line crosses the truth in the middle of its overlap and is 2 frames off at
        // either end: a Huber weight alone still let it pull every rate by 0.4 %.
        let (tracks, pairs) = four_cameras(Some((2, 3)));
        let o = timeline(&tracks, 0, &pairs).unwrap().offsets.unwrap();
        for (s, want_r) in [1.0, 1.0, 1.0, 1.2].into_iter().enumerate() {
            let r = o.sequences[s].rate;
            assert!(
                (r / want_r - 1.0).abs() < 0.002,
                "sequence {s}: rate {r}, truth {want_r}"
            );
        }
        let worst = o.pair_residuals.iter().max_by(|x, y| x.2.total_cmp(&y.2)).unwrap();
        assert_eq!((worst.0, worst.1), (2, 3), "{:?}", o.pair_residuals);
        assert!(worst.2 > 1.0, "{:?}", o.pair_residuals);
    }
}
