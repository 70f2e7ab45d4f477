//! Who is who across cameras: when a camera sees several people, the same person is followed
//! in every camera, chosen by the geometry.
//!
//! Two views of one person satisfy one epipolar geometry and one time line; two different
//! people do not. A single pair of tracks cannot always tell: a second person doing the same
//! movement somewhere else is, to one camera pair, the same person seen by another camera. But
//! the people of one camera pair share the pair's geometry: matched right, every person of A
//! and their counterpart in B fit **one** F and one time line; matched wrong, they need two.
//! So each camera's candidates are matched to the hub camera's (the one that sees the most
//! people) by aligning them jointly — every matched person's points side by side in one track —
//! and the matching whose joint alignment fits best is kept ([`identify`]). The performer is
//! then the identity that moves most relative to its own body size ([`motion`]), in the median
//! over the cameras that see it; [`performer_tracks`] gives each camera's track of it, and
//! [`timing_tracks`] every person matched in several cameras side by side: all of them are
//! filmed under the cameras' geometry on their clocks, so all of them time the cameras.
use crate::align::{AlignOutput, Aligner};
use crate::error::Error;
use crate::Progress;
use rayon::prelude::*;
use viewsync_types::Track;

/// A runner-up matching whose joint fit score ([`MatchingScore::score`]) is within this fraction
/// of the best's makes the choice close (said in a warning).
pub const CLOSE_MARGIN: f64 = 0.15;
/// At most this many candidates per camera take part in the matching (the ones that move most):
/// the matchings grow factorially.
pub const MAX_CANDIDATES: usize = 4;
/// A frame's body height is the extent of its points; frames with fewer points than this say
/// nothing of the person's motion.
const MIN_MOTION_POINTS: usize = 3;

/// One camera's people: its name and a track per candidate (same point names, frames on the
/// camera's own numbering).
#[derive(Debug, Clone)]
pub struct Candidates {
    /// The camera's name.
    pub name: String,
    /// One track per person found.
    pub people: Vec<Track>,
}

/// How well one matching of a camera's candidates to the hub's fits.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct MatchingScore {
    /// For each of the camera's candidates, the hub candidate (identity) it is matched to.
    pub matching: Vec<Option<usize>>,
    /// The mean over the people matched of their median epipolar distance under the joint
    /// alignment (the tracks' units): lower fits better.
    pub score: f64,
    /// Each matched person's median epipolar distance (slot order: the hub's identities
    /// matched); infinite where there is no evidence (no frames in common, or tracks one
    /// homography of each other but not the same view: [`PLANAR_FRACTION`]).
    pub slots: Vec<f64>,
    /// The joint alignment's residual scale (the tracks' units).
    pub residual: f64,
    /// The joint alignment's inlier ratio.
    pub inlier_ratio: f64,
    /// The joint alignment's confidence.
    pub confidence: f64,
}

/// What [`identify`] decided for one camera.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CameraChoice {
    /// The candidate followed: the performer in this camera (or, when none of its people is
    /// matched to the performer, its own most moving one: [`CameraChoice::unmatched`]).
    pub chosen: Option<usize>,
    /// None of the camera's people is matched to the performer.
    pub unmatched: bool,
    /// Candidate `k` → identity (an index among the hub's candidates).
    pub identity: Vec<Option<usize>>,
    /// The kept matching's fit (`None` for the hub, and where there was nothing to choose).
    pub best: Option<MatchingScore>,
    /// The best of the other matchings, when there was one.
    pub runner_up: Option<MatchingScore>,
    /// The choice was asked for (an override), not found.
    pub forced: bool,
}

impl CameraChoice {
    /// A camera whose identities needed no matching (the hub, or one person against one).
    fn given(identity: Vec<Option<usize>>) -> Self {
        Self {
            chosen: None,
            identity,
            best: None,
            runner_up: None,
            forced: false,
            unmatched: false,
        }
    }

    /// The runner-up fits nearly as well as the kept matching ([`CLOSE_MARGIN`]).
    pub fn is_close(&self) -> bool {
        match (&self.best, &self.runner_up) {
            (Some(b), Some(r)) => r.score <= (1.0 + CLOSE_MARGIN) * b.score,
            _ => false,
        }
    }
}

/// Who is who across the cameras, from [`identify`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Identities {
    /// The camera whose candidates name the identities (the one that sees the most people).
    pub hub: usize,
    /// The identity followed: the one that moves most, or the one an override names.
    pub performer: usize,
    /// Each identity's motion ([`motion`]), the median over the cameras that see it.
    pub motion: Vec<f64>,
    /// Per camera, in the input order.
    pub cameras: Vec<CameraChoice>,
}

/// Motion is measured over this many frames against one frame: movement grows with the lag,
/// an estimator's jitter does not (a jittery half-person at the edge of the demo's cam01 moved
/// as much as the performer frame by frame).
pub const MOTION_LAG: usize = 5;

/// How much a person moves relative to their own body size: over the clip, the sum of their
/// limbs' speed about the body's centre, in body heights (the extent of the points) per frame,
/// with the estimator's jitter taken out. Per frame `f`, `d(k)` is the median displacement of
/// the points (about the centre, the median point) from `f` to `f + k`, over the height; a
/// jitter of σ adds `2σ²` to `d(k)²` whatever the lag, a speed `v` adds `(v·k)²`, so
/// `v = √((d(L)² − d(1)²) / (L² − 1))` with `L` = [`MOTION_LAG`]. A bystander's jitter and
/// gestures add little (a small person's jitter is large for their size: the demo's cam02
/// bystander "moved" three times the performer frame by frame over ten frames), and so does
/// being carried along (walking by); dancing, lifting, jumping add a lot. Frames the person is
/// not seen add nothing.
pub fn motion(track: &Track) -> f64 {
    let lag = MOTION_LAG;
    let disp = |f: usize, g: usize| displacement(track, f, g);
    let mut total = 0.0;
    for f in 0..track.len().saturating_sub(lag) {
        if track.frames[f + lag] != track.frames[f] + lag as i64 {
            continue;
        }
        let (Some(d1), Some(dl)) = (disp(f, f + 1), disp(f, f + lag)) else {
            continue;
        };
        let l2 = (lag * lag) as f64;
        total += ((dl * dl - d1 * d1).max(0.0) / (l2 - 1.0)).sqrt();
    }
    total
}

/// An upper bound of [`motion`] from a probe: a track of every `stride`-th frame only (frames
/// `k` with `k % stride == 0`). Each frame's speed `v` is at most `d(s) / s` (the jitter only adds
/// to `d(s)`), so the sum over the clip is about `stride × Σ d(s) / s = Σ d(s)` over the probe's
/// rows: a bystander's jitter counts in full (the bound of the demo's still bystanders is 1.6–3
/// times their motion), a performer's motion hardly more than it is.
pub fn motion_bound(track: &Track, stride: usize) -> f64 {
    let s = stride.max(1) as i64;
    (0..track.len().saturating_sub(1))
        .filter(|&f| track.frames[f + 1] == track.frames[f] + s)
        .filter_map(|f| displacement(track, f, f + 1))
        .sum()
}

/// The median displacement of the points about the centre (the median point) from row `f` to
/// row `g` of `track`, over row `f`'s height (the extent of its points); `None` with fewer than
/// [`MIN_MOTION_POINTS`] points seen on both.
fn displacement(track: &Track, f: usize, g: usize) -> Option<f64> {
    let np = track.points.len();
    let (now, later) = (&track.coords[f * np..(f + 1) * np], &track.coords[g * np..(g + 1) * np]);
    let both: Vec<([f64; 2], [f64; 2])> = now
        .iter()
        .zip(later)
        .filter(|(p, q)| p[0].is_finite() && q[0].is_finite() && p[1].is_finite() && q[1].is_finite())
        .map(|(p, q)| (*p, *q))
        .collect();
    if both.len() < MIN_MOTION_POINTS {
        return None;
    }
    let (lo, hi) = both
        .iter()
        .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), (p, _)| {
            ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
        });
    let height = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if height <= 0.0 {
        return None;
    }
    // The centre of each frame: the median point, coordinate by coordinate.
    let med = |v: Vec<f64>| viewsync_core::stats::median(&v).unwrap_or(0.0);
    let c0 = [
        med(both.iter().map(|b| b.0[0]).collect()),
        med(both.iter().map(|b| b.0[1]).collect()),
    ];
    let c1 = [
        med(both.iter().map(|b| b.1[0]).collect()),
        med(both.iter().map(|b| b.1[1]).collect()),
    ];
    let d: Vec<f64> = both
        .iter()
        .map(|(p, q)| ((q[0] - c1[0]) - (p[0] - c0[0])).hypot((q[1] - c1[1]) - (p[1] - c0[1])) / height)
        .collect();
    viewsync_core::stats::median(&d)
}

/// The people of one camera side by side in one track: person `slots[s]`'s points named
/// `<point>@<s>`, on the union of their frames (a person not seen at a frame: missing).
/// Empty slots (`None`) are left out.
pub fn joint_track(people: &[Track], slots: &[Option<usize>]) -> Result<Track, Error> {
    let used: Vec<(usize, &Track)> = slots
        .iter()
        .enumerate()
        .filter_map(|(s, k)| k.map(|k| (s, &people[k])))
        .collect();
    let mut frames: Vec<i64> = used.iter().flat_map(|(_, t)| t.frames.iter().copied()).collect();
    frames.sort_unstable();
    frames.dedup();
    let names: Vec<String> = used
        .iter()
        .flat_map(|(s, t)| t.points.iter().map(move |p| format!("{p}@{s}")))
        .collect();
    let np = names.len();
    let mut coords = vec![[f64::NAN; 2]; frames.len() * np];
    let mut offset = 0;
    for (_, t) in &used {
        let tp = t.points.len();
        for (f, &frame) in t.frames.iter().enumerate() {
            let row = frames.binary_search(&frame).expect("a frame of the union");
            for p in 0..tp {
                coords[row * np + offset + p] = t.coords[f * tp + p];
            }
        }
        offset += tp;
    }
    let fps = used.iter().find_map(|(_, t)| t.fps);
    // One video's people: a frame's time is the same in each track that has it.
    let times: Option<Vec<f64>> = frames
        .iter()
        .map(|f| {
            used.iter().find_map(|(_, t)| {
                let k = t.frames.binary_search(f).ok()?;
                t.times.as_ref().map(|ts| ts[k])
            })
        })
        .collect();
    let mut track = Track::new(frames, names, coords, None)?;
    track.fps = fps;
    if let Some(times) = times {
        track = track.with_times(times)?;
    }
    Ok(track)
}

/// Every one-to-one matching of `n` candidates to `m` identities that matches as many as it
/// can (`min(n, m)`): candidate `k` → `Some(identity)` or `None`.
fn matchings(n: usize, m: usize) -> Vec<Vec<Option<usize>>> {
    fn go(
        k: usize,
        n: usize,
        m: usize,
        left: usize,
        cur: &mut Vec<Option<usize>>,
        used: &mut Vec<bool>,
        out: &mut Vec<Vec<Option<usize>>>,
    ) {
        if k == n {
            if left == 0 {
                out.push(cur.clone());
            }
            return;
        }
        // Leave this candidate out only when the others can still fill the matching.
        if n - k > left {
            cur.push(None);
            go(k + 1, n, m, left, cur, used, out);
            cur.pop();
        }
        if left > 0 {
            for i in 0..m {
                if !used[i] {
                    used[i] = true;
                    cur.push(Some(i));
                    go(k + 1, n, m, left - 1, cur, used, out);
                    cur.pop();
                    used[i] = false;
                }
            }
        }
    }
    let mut out = Vec::new();
    go(0, n, m, n.min(m), &mut Vec::new(), &mut vec![false; m], &mut out);
    out
}

/// Each slot's median epipolar distance (Sampson, the tracks' units) under the joint
/// alignment's geometry and timing, over every frame of A it maps and every point of the slot
/// both views have: a robust scale over all the points would hide one person matched wrong
/// behind another matched right.
fn slot_residuals(a: &Track, b: &Track, out: &AlignOutput) -> Vec<f64> {
    // Each point's slot (`<point>@<slot>`), and the slots this matching fills.
    let slot_of: Vec<Option<usize>> = a
        .points
        .iter()
        .map(|p| p.rsplit_once('@').and_then(|(_, s)| s.parse::<usize>().ok()))
        .collect();
    let slots = slot_of.iter().flatten().max().map_or(0, |s| s + 1);
    let present: Vec<bool> = (0..slots).map(|s| slot_of.contains(&Some(s))).collect();
    let Some(g) = &out.geometry else {
        return vec![f64::INFINITY; present.iter().filter(|&&p| p).count()];
    };
    let np = a.points.len();
    let b_index: Vec<usize> = a
        .points
        .iter()
        .map(|p| b.point_index(p).unwrap_or(usize::MAX))
        .collect();
    let mut per: Vec<Vec<f64>> = vec![Vec::new(); slots];
    // Each slot's correspondences (A's points, B's), for the homography test.
    type Points = Vec<[f64; 2]>;
    let mut pairs: Vec<(Points, Points)> = vec![(Vec::new(), Vec::new()); slots];
    let b0 = b.frames.first().copied().unwrap_or(0);
    for (&fa, &tb) in out.mapping.frame_a.iter().zip(&out.mapping.frame_b) {
        let (Ok(i), true) = (a.frames.binary_search(&fa), tb.is_finite()) else {
            continue;
        };
        let u = tb - b0 as f64;
        let j0 = u.floor();
        if j0 < 0.0 || j0 as usize + 1 > b.len() {
            continue;
        }
        let j0 = j0 as usize;
        let j1 = (j0 + 1).min(b.len() - 1);
        let w = u - j0 as f64;
        for p in 0..np {
            let (Some(s), q) = (slot_of[p], b_index[p]) else {
                continue;
            };
            if q == usize::MAX {
                continue;
            }
            let x = a.coords[i * np + p];
            let (y0, y1) = (b.at(j0, q), b.at(j1, q));
            let y = [y0[0] + w * (y1[0] - y0[0]), y0[1] + w * (y1[1] - y0[1])];
            if x[0].is_finite() && x[1].is_finite() && y[0].is_finite() && y[1].is_finite() {
                per[s].push(viewsync_core::geometry::sampson(&g.f, x, y).abs());
                pairs[s].0.push(x);
                pairs[s].1.push(y);
            }
        }
    }
    // Slots left empty in this matching (an identity without a counterpart) are not people
    // matched. A slot whose two tracks are one homography of each other is one image copied
    // (or two cameras with one centre): any F fits it, so its fit is no evidence (infinite).
    per.iter()
        .zip(&pairs)
        .zip(&present)
        .filter(|(_, &here)| here)
        .map(|((v, (x, y)), _)| {
            let planar = viewsync_core::geometry::homography_residual(x, y).is_some_and(|h| h < PLANAR_FRACTION);
            // The same view twice (a video against its own keypoints) is the same person.
            if planar && !same_view(x, y) {
                f64::INFINITY
            } else {
                viewsync_core::stats::median(v).unwrap_or(f64::INFINITY)
            }
        })
        .collect()
}

/// The points of both tracks coincide: median distance within [`SAME_VIEW_FRACTION`] of their
/// spread (one camera's view against itself, not a copy moved elsewhere).
fn same_view(x: &[[f64; 2]], y: &[[f64; 2]]) -> bool {
    let d: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
        .collect();
    let spread = |v: &[[f64; 2]], k: usize| {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        });
        hi - lo
    };
    let extent = spread(x, 0).max(spread(x, 1));
    viewsync_core::stats::median(&d).is_some_and(|m| m <= SAME_VIEW_FRACTION * extent)
}

/// See [`same_view`]: a pose estimator run twice on one video differs by well under a pixel.
const SAME_VIEW_FRACTION: f64 = 0.02;

/// A slot whose tracks one homography maps onto each other within this fraction of their
/// spread is not two views of a body (measured on the demo: true camera pairs 0.30–1.39, a
/// camera's performer pasted into another camera's view against its source 10⁻¹⁵–0.002).
pub const PLANAR_FRACTION: f64 = 0.01;

fn score_of(matching: Vec<Option<usize>>, a: &Track, b: &Track, out: &AlignOutput) -> MatchingScore {
    let (residual, inlier_ratio) = match &out.geometry {
        Some(g) => (g.scale_px, g.inlier_ratio),
        None => (f64::INFINITY, 0.0),
    };
    let slots = slot_residuals(a, b, out);
    // The mean over the people matched with evidence (a finite fit): every wrong pair raises
    // it; a matching without any evidence does not fit.
    let finite: Vec<f64> = slots.iter().copied().filter(|d| d.is_finite()).collect();
    let score = if finite.is_empty() {
        f64::INFINITY
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    MatchingScore {
        matching,
        score,
        slots,
        residual,
        inlier_ratio,
        confidence: out.confidence(),
    }
}

/// A matched person whose median epipolar distance exceeds this fraction of their height (in
/// the hub camera) may not be that person: the demo's true pairs fit at 0.6–1.2 % of the hub
/// person's height, wrong ones at 3–15 % (a figure in a pile of clothes in a re-encoded cam04:
/// 4.1 % against cam01's performer, 3.1 % against its bystander).
pub const UNMATCHED_FIT: f64 = 0.02;
/// ... and this many times the best fit of anyone in the camera's matchings (generated cameras
/// at 2 px noise fit small people at 2–3 % of their height, all alike).
pub const SUSPECT_RATIO: f64 = 2.5;
/// A best matching whose joint alignment's confidence is below this is weighed against the
/// matchings that leave people out too.
pub const SUSPECT_CONFIDENCE: f64 = 0.5;

/// The hub identities a matching fills, in slot order (as [`MatchingScore::slots`]).
fn matched_identities(matching: &[Option<usize>], m: usize) -> Vec<usize> {
    (0..m).filter(|s| matching.contains(&Some(*s))).collect()
}

/// A person's typical height in their track: the median over frames of the extent of the
/// points (the larger of width and height; 0 when no frame has points enough).
fn body_height(track: &Track) -> f64 {
    let np = track.points.len();
    let h: Vec<f64> = (0..track.len())
        .filter_map(|f| {
            let pts: Vec<&[f64; 2]> = track.coords[f * np..(f + 1) * np]
                .iter()
                .filter(|p| p[0].is_finite() && p[1].is_finite())
                .collect();
            if pts.len() < MIN_MOTION_POINTS {
                return None;
            }
            let ext = |k: usize| {
                let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[k]), hi.max(p[k]))
                });
                hi - lo
            };
            Some(ext(0).max(ext(1)))
        })
        .collect();
    viewsync_core::stats::median(&h).unwrap_or(0.0)
}

/// The matchings that leave out more people than they must (at least one pair matched):
/// the ones [`matchings`] does not list.
fn partial_matchings(n: usize, m: usize) -> Vec<Vec<Option<usize>>> {
    fn go(
        k: usize,
        m: usize,
        cur: &mut Vec<Option<usize>>,
        used: &mut Vec<bool>,
        out: &mut Vec<Vec<Option<usize>>>,
        n: usize,
    ) {
        if k == n {
            out.push(cur.clone());
            return;
        }
        cur.push(None);
        go(k + 1, m, cur, used, out, n);
        cur.pop();
        for i in 0..m {
            if !used[i] {
                used[i] = true;
                cur.push(Some(i));
                go(k + 1, m, cur, used, out, n);
                cur.pop();
                used[i] = false;
            }
        }
    }
    let mut all = Vec::new();
    go(0, m, &mut Vec::new(), &mut vec![false; m], &mut all, n);
    let most = n.min(m);
    all.into_iter()
        .filter(|mt| {
            let k = mt.iter().flatten().count();
            k >= 1 && k < most
        })
        .collect()
}

/// A matching's score with the hub's people it leaves out (or fits beyond evidence) counted:
/// the mean over the hub's identities of the matched person's median epipolar distance, or,
/// for one left out, `bar` (a fraction) of their height.
fn with_left_out(sc: &MatchingScore, m: usize, heights: &[f64], bar: f64) -> f64 {
    let filled = matched_identities(&sc.matching, m);
    let total: f64 = (0..m)
        .map(|s| {
            let d = filled
                .iter()
                .position(|&x| x == s)
                .map_or(f64::INFINITY, |i| sc.slots[i]);
            if d.is_finite() {
                d
            } else {
                bar * heights[s]
            }
        })
        .sum();
    total / m as f64
}

/// Who is who: each camera's candidates matched to the hub camera's by their joint alignment
/// (module docs), and the performer chosen. `overrides[c] = Some(k)` makes camera `c` follow
/// its candidate `k` (and, unless another override says otherwise, names the performer).
/// Candidates beyond [`MAX_CANDIDATES`] per camera (the ones that move least) are not matched.
/// `progress` counts the joint alignments and may cancel between them.
pub fn identify(
    cameras: &[Candidates],
    overrides: &[Option<usize>],
    aligner: &Aligner,
    progress: &dyn Progress,
) -> Result<Identities, Error> {
    if cameras.is_empty() {
        return Err(Error::TooFew("no camera to choose people in".into()));
    }
    for c in cameras {
        if c.people.is_empty() {
            return Err(Error::TooFew(format!("camera '{}': nobody found", c.name)));
        }
    }
    for (c, o) in overrides.iter().enumerate() {
        if let (Some(k), Some(cam)) = (o, cameras.get(c)) {
            if *k >= cam.people.len() {
                return Err(Error::options(
                    "person",
                    format!(
                        "camera '{}': person {k} asked for, {} found (0..={})",
                        cam.name,
                        cam.people.len(),
                        cam.people.len() - 1
                    ),
                ));
            }
        }
    }
    let moves: Vec<Vec<f64>> = cameras.iter().map(|c| c.people.iter().map(motion).collect()).collect();
    // The candidates matched: the ones that move most, and any asked for.
    let considered: Vec<Vec<usize>> = cameras
        .iter()
        .enumerate()
        .map(|(c, cam)| {
            let mut order: Vec<usize> = (0..cam.people.len()).collect();
            order.sort_by(|&x, &y| moves[c][y].total_cmp(&moves[c][x]));
            order.truncate(MAX_CANDIDATES);
            if let Some(Some(k)) = overrides.get(c) {
                if !order.contains(k) {
                    order.pop();
                    order.push(*k);
                }
            }
            order.sort_unstable();
            order
        })
        .collect();
    let hub = (0..cameras.len())
        .max_by(|&x, &y| considered[x].len().cmp(&considered[y].len()).then(y.cmp(&x)))
        .expect("at least one camera");
    let hub_people: Vec<usize> = considered[hub].clone();
    let m = hub_people.len();
    let jobs: usize = (0..cameras.len())
        .filter(|&c| c != hub && (m > 1 || considered[c].len() > 1))
        .map(|c| matchings(considered[c].len(), m).len())
        .sum();
    let hub_heights: Vec<f64> = hub_people
        .iter()
        .map(|&k| body_height(&cameras[hub].people[k]))
        .collect();
    let done = std::sync::atomic::AtomicU64::new(0);
    let hub_joint_all: Vec<Option<usize>> = hub_people.iter().map(|&k| Some(k)).collect();
    // One matching of camera c's candidates to the hub's identities, aligned jointly and scored.
    let align_matching = |c: usize, mt: &[Option<usize>]| -> Result<MatchingScore, Error> {
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        let cand = &considered[c];
        // Slot s of both joint tracks: hub identity s and the candidate matched to it.
        let mut slots_c: Vec<Option<usize>> = vec![None; m];
        for (i, id) in mt.iter().enumerate() {
            if let Some(s) = id {
                slots_c[*s] = Some(cand[i]);
            }
        }
        let slots_h: Vec<Option<usize>> = (0..m).map(|s| slots_c[s].and(hub_joint_all[s])).collect();
        let a = joint_track(&cameras[hub].people, &slots_h)?;
        let b = joint_track(&cameras[c].people, &slots_c)?;
        let out = aligner.align_with(&a, &b, None, progress).map_err(|e| match e {
            Error::Cancelled => Error::Cancelled,
            e => Error::Pair {
                a: cameras[hub].name.clone(),
                b: cameras[c].name.clone(),
                source: Box::new(e),
            },
        })?;
        // Candidate k of the camera (by its own index) → identity.
        let mut full = vec![None; cameras[c].people.len()];
        for (i, id) in mt.iter().enumerate() {
            full[cand[i]] = *id;
        }
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.set(k, (jobs as u64).max(k));
        Ok(score_of(full, &a, &b, &out))
    };
    // Every camera's matchings are aligned side by side (each alignment is its own; the
    // results come back in order, so the choice is the one made one after the other).
    let matched: Vec<usize> = (0..cameras.len())
        .filter(|&c| c != hub && !(m == 1 && considered[c].len() == 1))
        .collect();
    let first: Vec<(usize, Vec<Option<usize>>)> = matched
        .iter()
        .flat_map(|&c| matchings(considered[c].len(), m).into_iter().map(move |mt| (c, mt)))
        .collect();
    let first_scores: Vec<Result<MatchingScore, Error>> = aligner
        .par()
        .install(|| first.par_iter().map(|(c, mt)| align_matching(*c, mt)).collect());
    let mut scored_of: Vec<Vec<MatchingScore>> = vec![Vec::new(); cameras.len()];
    for ((c, _), r) in first.iter().zip(first_scores) {
        scored_of[*c].push(r?);
    }
    // A matching that had to pair someone with a person who is not there (a figure the
    // estimator saw in a pile of clothes, someone only this camera sees): when the best one
    // fits a person beyond the bar below (relative to their height), the matchings that
    // leave people out are weighed too, each person left out counted at the bar.
    // The bar: UNMATCHED_FIT, and SUSPECT_RATIO times the best fit of anyone in any
    // matching (relative to height): at the noise floor every true pair fits alike.
    let relative = |sc: &MatchingScore| -> Vec<f64> {
        sc.slots
            .iter()
            .zip(matched_identities(&sc.matching, m))
            .map(|(d, s)| d / hub_heights[s].max(f64::MIN_POSITIVE))
            .collect()
    };
    let bar_of = |scored: &[MatchingScore]| {
        let best_fit = scored
            .iter()
            .flat_map(relative)
            .filter(|r| r.is_finite())
            .fold(f64::INFINITY, f64::min);
        UNMATCHED_FIT.max(SUSPECT_RATIO * best_fit)
    };
    let mut suspects: Vec<usize> = Vec::new();
    for &c in &matched {
        let scored = &mut scored_of[c];
        scored.sort_by(|x, y| x.score.total_cmp(&y.score));
        let bar = bar_of(scored);
        // ... or its joint alignment unsure of itself (someone who is nobody spoils every
        // matching that includes them alike).
        let suspect = considered[c].len() > 1
            && (scored[0].confidence < SUSPECT_CONFIDENCE
                || relative(&scored[0]).iter().any(|r| r.is_nan() || *r > bar));
        if suspect {
            suspects.push(c);
        }
    }
    let second: Vec<(usize, Vec<Option<usize>>)> = suspects
        .iter()
        .flat_map(|&c| {
            partial_matchings(considered[c].len(), m)
                .into_iter()
                .map(move |mt| (c, mt))
        })
        .collect();
    let second_scores: Vec<Result<MatchingScore, Error>> = aligner
        .par()
        .install(|| second.par_iter().map(|(c, mt)| align_matching(*c, mt)).collect());
    for ((c, _), r) in second.iter().zip(second_scores) {
        match r {
            Ok(sc) => scored_of[*c].push(sc),
            Err(Error::Cancelled) => return Err(Error::Cancelled),
            // A leaving-out that cannot be aligned is no candidate.
            Err(_) => {}
        }
    }
    for &c in &suspects {
        let scored = &mut scored_of[c];
        // The bar again, over every matching weighed: a person fits as well as the best of
        // any pair here, or is better left out.
        let bar = bar_of(scored);
        for sc in scored.iter_mut() {
            sc.score = with_left_out(sc, m, &hub_heights, bar);
        }
        scored.sort_by(|x, y| x.score.total_cmp(&y.score));
    }
    let mut choices: Vec<CameraChoice> = Vec::with_capacity(cameras.len());
    // Cameras that see one person against a hub that sees several: every matching scored.
    let mut single: Vec<(usize, Vec<MatchingScore>)> = Vec::new();
    for c in 0..cameras.len() {
        let cand = &considered[c];
        let mut identity = vec![None; cameras[c].people.len()];
        if c == hub {
            for (slot, &k) in hub_people.iter().enumerate() {
                identity[k] = Some(slot);
            }
            choices.push(CameraChoice::given(identity));
            continue;
        }
        if m == 1 && cand.len() == 1 {
            identity[cand[0]] = Some(0);
            choices.push(CameraChoice::given(identity));
            continue;
        }
        let mut scored = std::mem::take(&mut scored_of[c]);
        if cand.len() == 1 {
            single.push((c, scored.clone()));
        }
        let best = scored.remove(0);
        let runner_up = (!scored.is_empty()).then(|| scored.remove(0));
        choices.push(CameraChoice {
            chosen: None,
            identity: best.matching.clone(),
            best: Some(best),
            runner_up,
            forced: false,
            unmatched: false,
        });
    }
    agree_on_one(&mut choices, &single, m);
    // Each identity's motion: the median over the cameras that see it.
    let motion: Vec<f64> = (0..m)
        .map(|s| {
            let v: Vec<f64> = choices
                .iter()
                .enumerate()
                .filter_map(|(c, ch)| ch.identity.iter().position(|&id| id == Some(s)).map(|k| moves[c][k]))
                .collect();
            viewsync_core::stats::median(&v).unwrap_or(0.0)
        })
        .collect();
    // The performer: named by the first override whose candidate has an identity, else the
    // identity that moves most.
    let asked = overrides
        .iter()
        .enumerate()
        .find_map(|(c, o)| o.and_then(|k| choices.get(c).and_then(|ch| ch.identity[k])));
    // Seen by the most cameras first (one the hub alone sees cannot be followed everywhere),
    // then the one who moves most.
    let seen_by: Vec<usize> = (0..m)
        .map(|s| choices.iter().filter(|ch| ch.identity.contains(&Some(s))).count())
        .collect();
    let performer = asked.unwrap_or_else(|| {
        (0..m)
            .max_by(|&x, &y| seen_by[x].cmp(&seen_by[y]).then(motion[x].total_cmp(&motion[y])))
            .unwrap_or(0)
    });
    for (c, ch) in choices.iter_mut().enumerate() {
        match overrides.get(c).copied().flatten() {
            Some(k) => {
                ch.chosen = Some(k);
                ch.forced = true;
            }
            None => {
                ch.chosen = ch.identity.iter().position(|&id| id == Some(performer));
                // A camera none of whose people is matched to the performer follows the one
                // who moves most there, said (`unmatched`): the sync's consistency checks it.
                if ch.chosen.is_none() {
                    ch.unmatched = true;
                    ch.chosen = (0..moves[c].len()).max_by(|&x, &y| moves[c][x].total_cmp(&moves[c][y]));
                }
            }
        }
    }
    Ok(Identities {
        hub,
        performer,
        motion,
        cameras: choices,
    })
}

/// The named tracks `sync` times the cameras on: [`timing_tracks`] where more than the performer
/// is matched, else each camera's followed person ([`performer_tracks`]); and the number of
/// identities in them.
pub fn tracks_to_time(cameras: &[Candidates], ids: &Identities) -> Result<(Vec<(String, Track)>, usize), Error> {
    Ok(match timing_tracks(cameras, ids)? {
        Some(shared) => (
            cameras.iter().map(|c| c.name.clone()).zip(shared.tracks).collect(),
            shared.identities.len(),
        ),
        None => (
            performer_tracks(cameras, ids)
                .into_iter()
                .zip(cameras)
                .filter_map(|(t, c)| t.map(|t| (c.name.clone(), t.clone())))
                .collect(),
            1,
        ),
    })
}

/// A camera that sees one person matched to one of the hub's by a fit within this factor of
/// its best joins the identity the one-person cameras agree on.
pub const CONSENSUS_FIT: f64 = 2.0;

/// The cameras that see one person each (`single`: their matchings, best first) most likely see
/// the same one, the performer; but one camera pair cannot tell a second person doing the same
/// movement from the performer (to the pair, another person is the performer seen by another
/// camera). So they agree: the identity whose fits, each relative to its camera's best, sum
/// lowest is taken by every one of them whose fit to it is within [`CONSENSUS_FIT`] of its
/// best (measured on the demo with another camera's performer pasted into one camera: each
/// camera on its own followed the copy in 32 of 48 cases).
fn agree_on_one(choices: &mut [CameraChoice], single: &[(usize, Vec<MatchingScore>)], m: usize) {
    if single.len() < 2 || m < 2 {
        return;
    }
    let score_for = |scored: &[MatchingScore], s: usize| {
        scored
            .iter()
            .find(|x| x.matching.contains(&Some(s)))
            .map_or(f64::INFINITY, |x| x.score)
    };
    let total = |s: usize| -> f64 {
        single
            .iter()
            .filter(|(_, scored)| scored[0].score.is_finite())
            .map(|(_, scored)| score_for(scored, s) / scored[0].score)
            .sum()
    };
    let Some(agreed) = (0..m)
        .filter(|&s| total(s).is_finite())
        .min_by(|&x, &y| total(x).total_cmp(&total(y)))
    else {
        return;
    };
    for (c, scored) in single {
        let best = &scored[0];
        if best.matching.contains(&Some(agreed)) || !best.score.is_finite() {
            continue;
        }
        let Some(k) = scored.iter().position(|x| x.matching.contains(&Some(agreed))) else {
            continue;
        };
        if scored[k].score <= CONSENSUS_FIT * best.score {
            let ch = &mut choices[*c];
            ch.identity = scored[k].matching.clone();
            ch.runner_up = Some(best.clone());
            ch.best = Some(scored[k].clone());
        }
    }
}

/// Each camera's track of the person followed ([`CameraChoice::chosen`]).
pub fn performer_tracks<'a>(cameras: &'a [Candidates], ids: &Identities) -> Vec<Option<&'a Track>> {
    cameras
        .iter()
        .zip(&ids.cameras)
        .map(|(cam, ch)| ch.chosen.map(|k| &cam.people[k]))
        .collect()
}

/// Another identity's points join a camera's timing track ([`timing_tracks`]) when that camera's
/// fit puts them within this factor of the performer's epipolar distance: matched as well as
/// the performer, so seen under the same geometry and time line.
pub const SHARED_FIT: f64 = 2.0;

/// What [`timing_tracks`] gives: each camera's people matched in several cameras, side by side.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SharedTiming {
    /// Per camera (input order): its trusted people's points, `<point>@<identity>`, on the
    /// union of their frames (a person a camera does not see at a frame: missing).
    pub tracks: Vec<Track>,
    /// The identities in the tracks (each seen by at least two cameras), the performer's among
    /// them.
    pub identities: Vec<usize>,
}

/// Each camera's tracks for the timing when more than the performer can time it: beside the
/// performer's points, those of every other identity matched as well as the performer in a
/// camera ([`SHARED_FIT`]) and in at least one other. Everyone seen by two cameras is filmed
/// under the same geometry on the same clock, so every matched person is evidence for the
/// timing (measured: a second person beside the performer, 2 px, frames within 1 frame 94.1 →
/// 100.0 %, docs/eval.md). `None` where only the performer is matched, a choice was forced, or
/// a camera is unmatched (identities not trusted): then each camera's followed person alone
/// ([`performer_tracks`]) times it.
pub fn timing_tracks(cameras: &[Candidates], ids: &Identities) -> Result<Option<SharedTiming>, Error> {
    if ids
        .cameras
        .iter()
        .any(|c| c.forced || c.unmatched || c.chosen.is_none())
    {
        return Ok(None);
    }
    let m = ids.motion.len();
    // trusted[c][s]: camera c's candidate for identity s, when its fit is trusted.
    let mut trusted: Vec<Vec<Option<usize>>> = Vec::with_capacity(cameras.len());
    for ch in &ids.cameras {
        let mut row = vec![None; m];
        let of = |s: usize| ch.identity.iter().position(|&id| id == Some(s));
        if let Some(b) = &ch.best {
            // `slots` follow the identities this matching fills, in identity order.
            let filled: Vec<usize> = (0..m).filter(|&s| of(s).is_some()).collect();
            let at = |s: usize| {
                filled
                    .iter()
                    .position(|&x| x == s)
                    .and_then(|i| b.slots.get(i).copied())
            };
            if let Some(rp) = at(ids.performer) {
                for &s in &filled {
                    if at(s).is_some_and(|r| r.is_finite() && r <= SHARED_FIT * rp) {
                        row[s] = of(s);
                    }
                }
            }
        }
        // The performer's is the one followed, trusted or not (the hub's, one against one).
        row[ids.performer] = ch.chosen;
        trusted.push(row);
    }
    // The hub's people name the identities: each joins where another camera trusts it.
    let mut identities = vec![ids.performer];
    for s in (0..m).filter(|&s| s != ids.performer) {
        if (0..cameras.len()).any(|c| c != ids.hub && trusted[c][s].is_some()) {
            trusted[ids.hub][s] = ids.cameras[ids.hub].identity.iter().position(|&id| id == Some(s));
            identities.push(s);
        } else {
            for row in trusted.iter_mut() {
                row[s] = None;
            }
        }
    }
    if identities.len() < 2 {
        return Ok(None);
    }
    identities.sort_unstable();
    let tracks = cameras
        .iter()
        .zip(&trusted)
        .map(|(cam, row)| joint_track(&cam.people, row))
        .collect::<Result<_, _>>()?;
    Ok(Some(SharedTiming { tracks, identities }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matchings_fill_as_many_as_they_can() {
        assert_eq!(matchings(1, 1), vec![vec![Some(0)]]);
        assert_eq!(matchings(2, 2).len(), 2);
        // One candidate against two identities: either.
        assert_eq!(matchings(1, 2), vec![vec![Some(0)], vec![Some(1)]]);
        // Two candidates against one identity: one of them left out.
        assert_eq!(matchings(2, 1), vec![vec![None, Some(0)], vec![Some(0), None]]);
        assert_eq!(matchings(3, 3).len(), 6);
        assert_eq!(matchings(3, 2).len(), 6);
    }

    #[test]
    fn partial_matchings_leave_out_more_than_they_must() {
        // Two against two: each single pair (the full ones are `matchings`').
        let p = partial_matchings(2, 2);
        assert_eq!(p.len(), 4);
        assert!(p.iter().all(|m| m.iter().flatten().count() == 1));
        // One against two: nothing to leave out beyond the empty matching, which is no matching.
        assert!(partial_matchings(1, 2).is_empty());
        // Three against two: the 6 single pairs.
        assert_eq!(partial_matchings(3, 2).len(), 6);
        for m in partial_matchings(3, 3) {
            let ids: Vec<usize> = m.iter().flatten().copied().collect();
            let mut uniq = ids.clone();
            uniq.dedup();
            assert!(!ids.is_empty() && ids.len() < 3 && uniq.len() == ids.len(), "{m:?}");
        }
    }

    #[test]
    fn a_left_out_person_counts_at_the_bar() {
        let sc = MatchingScore {
            matching: vec![Some(1), None],
            score: 0.0,
            slots: vec![3.0],
            residual: 1.0,
            inlier_ratio: 1.0,
            confidence: 1.0,
        };
        // Identity 0 left out (height 200, bar 2 %: 4 px), identity 1 at 3 px.
        assert!((with_left_out(&sc, 2, &[200.0, 100.0], 0.02) - 3.5).abs() < 1e-12);
        assert!((body_height(&walker(0.0, 0.0)) - 100.0).abs() < 1e-12);
    }

    fn walker(dx: f64, amp: f64) -> Track {
        let n = 20;
        let names: Vec<String> = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
        let coords = (0..n)
            .flat_map(|f| {
                let w = amp * (f as f64 * 0.5).sin();
                [[dx, 0.0], [dx + 10.0, 0.0], [dx + w, 100.0], [dx + 10.0 - w, 100.0]]
            })
            .collect();
        Track::new((0..n as i64).collect(), names, coords, None).unwrap()
    }

    #[test]
    fn the_one_who_moves_has_more_motion_than_one_who_stands() {
        assert!(motion(&walker(0.0, 30.0)) > 5.0 * motion(&walker(200.0, 1.0)));
        assert_eq!(motion(&walker(0.0, 0.0)), 0.0);
        // Carried along without moving a limb: no motion of their own.
        let mut carried = walker(0.0, 0.0);
        let np = carried.points.len();
        for (k, c) in carried.coords.iter_mut().enumerate() {
            c[0] += 25.0 * (k / np) as f64;
        }
        assert!(motion(&carried) < 1e-9, "{}", motion(&carried));
    }

    /// A person of 6 points over `n` frames, four limbs swinging at `amp` pixels with a period of
    /// `period` frames, each point jittered by up to `jitter` pixels (a fixed pseudo-random
    /// sequence).
    fn dancer(n: usize, amp: f64, period: f64, jitter: f64, seed: u64) -> Track {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut noise = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            jitter * (((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0)
        };
        let names: Vec<String> = (0..6).map(|i| format!("p{i}")).collect();
        let coords = (0..n)
            .flat_map(|f| {
                let w = amp * (std::f64::consts::TAU * f as f64 / period).sin();
                let base = [
                    [0.0, 0.0],
                    [20.0, 0.0],
                    [w, 60.0],
                    [20.0 - w, 60.0],
                    [-w, 100.0],
                    [20.0 + w, 100.0],
                ];
                base.map(|[x, y]| [x + noise(), y + noise()]).to_vec()
            })
            .collect();
        Track::new((0..n as i64).collect(), names, coords, None).unwrap()
    }

    /// Every `stride`-th frame of `t` (a probe's track).
    fn probe(t: &Track, stride: usize) -> Track {
        let np = t.points.len();
        let rows: Vec<usize> = (0..t.len()).filter(|&f| t.frames[f] % stride as i64 == 0).collect();
        Track::new(
            rows.iter().map(|&f| t.frames[f]).collect(),
            t.points.clone(),
            rows.iter()
                .flat_map(|&f| t.coords[f * np..(f + 1) * np].to_vec())
                .collect(),
            None,
        )
        .unwrap()
    }

    #[test]
    fn a_probe_bounds_the_motion_from_above() {
        // Dancers and still people with jitter, at several tempi: the bound from every 5th
        // frame is at least the motion from every frame (within the sampling's few percent),
        // and a still person's bound stays far below a dancer's motion.
        for seed in 0..20 {
            for (amp, period, jitter) in [(30.0, 40.0, 0.5), (15.0, 15.0, 2.0), (0.0, 30.0, 1.0), (2.0, 90.0, 3.0)] {
                let t = dancer(300, amp, period, jitter, seed);
                let (full, bound) = (motion(&t), motion_bound(&probe(&t, 5), 5));
                assert!(
                    bound >= 0.95 * full,
                    "{amp} {period} {jitter}: bound {bound} < motion {full}"
                );
            }
            let still = motion_bound(&probe(&dancer(300, 0.0, 30.0, 1.0, seed), 5), 5);
            let dancing = motion(&dancer(300, 30.0, 40.0, 1.0, seed));
            assert!(dancing > 3.0 * still, "{dancing} {still}");
        }
        // Frames not a stride apart are not a probe's rows.
        assert_eq!(motion_bound(&probe(&dancer(300, 30.0, 40.0, 0.5, 1), 5), 7), 0.0);
    }

    #[test]
    fn a_joint_track_puts_people_side_by_side_on_the_union_of_frames() {
        let a = walker(0.0, 10.0);
        let b = walker(50.0, 10.0).frames_between(5, 9);
        let j = joint_track(&[a.clone(), b], &[Some(1), Some(0)]).unwrap();
        assert_eq!(j.points[0], "a@0");
        assert_eq!(j.points[4], "a@1");
        assert_eq!(j.len(), 20);
        // Slot 0 holds person 1, seen on frames 5..=9 only.
        assert!(j.at(0, 0)[0].is_nan());
        assert_eq!(j.at(5, 0), [50.0, 0.0]);
        assert_eq!(j.at(0, 4), a.at(0, 0));
    }
}
