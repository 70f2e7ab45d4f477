//! Long inputs coarse to fine: the first path from a pyramid of halved sequences, then every
//! pass of the refinement inside a window around it.
//!
//! ```text
//! level 0 = (A, B);  level k+1 = level k with each pair of frames averaged,
//!                    while that loses at most LONG_MAX_DETAIL of the motion
//! top:      DTW over the whole grid under the starting F
//! level k:  DTW inside LONG_RADIUS frames of level k+1's path
//! refine:   every DTW inside LONG_BAND frames of level 0's path; the geometry search on
//!           LONG_SEARCH_CHUNKS chunks of rows; the window moved once to the searched F's path;
//!           the smooth warp on a quarter-frame grid in a LONG_WARP_BAND_FRAMES band, once
//! ```
//!
//! Averaging pairs of frames halves the noise's variance and keeps the motion as long as its
//! fast parts last many frames; [`detail_lost`] measures when they no longer do, since a level
//! that has lost them aligns whole movements wrongly. The work is then linear in the length
//! below the top, and the top is the coarsest grid that still shows the motion. Measured
//! (`viewsync bench`, `docs/eval.md`): one point with anchors, 100,000 × 144,613 frames in 7 s
//! with 98 % of frames within one frame.
#[allow(unused_imports)]
use super::*;

/// Grids above this many cells are aligned coarse to fine (500 × 500 frames): the eval
/// suites' cases (up to about 230 × 340) stay on the whole grid; at 1,000 frames the whole
/// grid's geometry search already takes 10–20 s and the window loses nothing (docs/eval.md).
pub(crate) const LONG_CELLS: usize = 250_000;
/// The top of the pyramid has at most this many cells: one full-grid DTW there is well under a
/// second.
pub(crate) const LONG_TOP_CELLS: usize = 500_000;
/// Radius (frames of the finer level) of the window around a coarser level's path: the coarser
/// path is off by a frame or two of its own level, i.e. up to four of the finer.
pub(crate) const LONG_RADIUS: usize = 6;
/// Radius (frames) of the window around the pyramid's path that the refinement searches:
/// the warp's own band ([`WARP_BAND_FRAMES`]) plus room for F to move the path.
pub(crate) const LONG_BAND: usize = 16;

/// Subdivisions of a frame in the smooth warp of a long input: a quarter frame is well inside
/// the frame the accuracy is counted in, and the warp's time is linear in them.
pub(crate) const LONG_WARP_SUBDIVISIONS: usize = 4;

/// Half-width (frames of B) of the smooth warp's band around a long input's path: its DTW path
/// has been searched and windowed already, and the warp's time and memory (its back-pointers)
/// are linear in the band.
pub(crate) const LONG_WARP_BAND_FRAMES: f64 = 6.0;

/// Each pair of frames averaged (a point missing in one frame of the pair takes the other's
/// value; missing in both stays missing). The last frame of an odd length stands alone.
pub fn halve(s: &Sequence) -> Sequence {
    let (n, p) = (s.len(), s.n_points());
    let half = n.div_ceil(2);
    let mut coords = Vec::with_capacity(half * p);
    let mut weights = Vec::with_capacity(half * p);
    for k in 0..half {
        let f0 = 2 * k;
        let f1 = (2 * k + 1).min(n - 1);
        let (x0, x1) = (s.frame(f0), s.frame(f1));
        let (w0, w1) = (s.frame_weights(f0), s.frame_weights(f1));
        for q in 0..p {
            let ok0 = x0[q][0].is_finite() && x0[q][1].is_finite();
            let ok1 = x1[q][0].is_finite() && x1[q][1].is_finite();
            let (c, w) = match (ok0, ok1) {
                (true, true) => (
                    [0.5 * (x0[q][0] + x1[q][0]), 0.5 * (x0[q][1] + x1[q][1])],
                    0.5 * (w0[q] + w1[q]),
                ),
                (true, false) => (x0[q], w0[q]),
                (false, true) => (x1[q], w1[q]),
                (false, false) => ([f64::NAN; 2], 0.0),
            };
            coords.push(c);
            weights.push(w);
        }
    }
    Sequence::new(p, coords, Some(weights)).expect("whole frames of the same points")
}

/// Alternations of path and geometry at most on a long input: F has converged by then
/// (measured in docs/eval.md), and each one is a DTW and a sub-frame mapping over every frame.
pub(crate) const LONG_MAX_ITERATIONS: usize = 4;

/// The pyramid follows at most this many points (the most moving ones): its whole-grid top
/// costs in proportion to the points, and a handful of moving points time a motion as well as
/// eighteen (the refinement then uses them all).
pub const PYRAMID_MAX_POINTS: usize = 6;

/// The sequence restricted to the points `keep` (in that order), weights kept.
fn select_points(s: &Sequence, keep: &[usize]) -> Sequence {
    let mut coords = Vec::with_capacity(s.len() * keep.len());
    let mut weights = Vec::with_capacity(s.len() * keep.len());
    for f in 0..s.len() {
        let (x, w) = (s.frame(f), s.frame_weights(f));
        for &p in keep {
            coords.push(x[p]);
            weights.push(w[p]);
        }
    }
    Sequence::new(keep.len(), coords, Some(weights)).expect("whole frames")
}

/// The [`PYRAMID_MAX_POINTS`] points that move most in A.
fn moving_points(a: &Sequence) -> Vec<usize> {
    most_moving_points(a, PYRAMID_MAX_POINTS)
}

/// The `k` points that move most in `a` (RMS distance from their mean position), in index
/// order; all of them when there are no more.
pub fn most_moving_points(a: &Sequence, k: usize) -> Vec<usize> {
    let p = a.n_points();
    if p <= k {
        return (0..p).collect();
    }
    let mut spread: Vec<(f64, usize)> = (0..p).map(|q| (spread_of(a, q).0, q)).collect();
    spread.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let mut keep: Vec<usize> = spread[..k].iter().map(|v| v.1).collect();
    keep.sort_unstable();
    keep
}

/// [`most_moving_points`] among the points seen in both sequences on at least half as many
/// frames as each one's best-seen point (a person followed in one camera and missing in the
/// other has no pairs), the others after them; in index order.
pub fn most_moving_points_seen(a: &Sequence, b: &Sequence, k: usize) -> Vec<usize> {
    let p = a.n_points().min(b.n_points());
    if p <= k {
        return (0..p).collect();
    }
    let seen_a: Vec<usize> = (0..p).map(|q| spread_of(a, q).1).collect();
    let seen_b: Vec<usize> = (0..p).map(|q| spread_of(b, q).1).collect();
    let (best_a, best_b) = (
        seen_a.iter().copied().max().unwrap_or(0),
        seen_b.iter().copied().max().unwrap_or(0),
    );
    let mut order: Vec<(bool, f64, usize)> = (0..p)
        .map(|q| {
            let seen = 2 * seen_a[q] >= best_a && 2 * seen_b[q] >= best_b && seen_a[q] > 0 && seen_b[q] > 0;
            (seen, spread_of(a, q).0, q)
        })
        .collect();
    order.sort_by(|x, y| y.0.cmp(&x.0).then(y.1.total_cmp(&x.1)).then(x.2.cmp(&y.2)));
    let mut keep: Vec<usize> = order[..k].iter().map(|v| v.2).collect();
    keep.sort_unstable();
    keep
}

/// Point `q`'s mean squared distance from its mean position in `a`, and the frames it is seen.
fn spread_of(a: &Sequence, q: usize) -> (f64, usize) {
    let (xs, ys) = a.point_track(q);
    let ok: Vec<(f64, f64)> = xs
        .iter()
        .zip(&ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(&x, &y)| (x, y))
        .collect();
    if ok.is_empty() {
        return (0.0, 0);
    }
    let k = ok.len() as f64;
    let (mx, my) = (
        ok.iter().map(|v| v.0).sum::<f64>() / k,
        ok.iter().map(|v| v.1).sum::<f64>() / k,
    );
    let v = ok.iter().map(|v| (v.0 - mx).powi(2) + (v.1 - my).powi(2)).sum::<f64>() / k;
    (v, ok.len())
}

/// The path DTW finds under `f` from the top of the pyramid down to the full grid, and the
/// number of levels above the full grid. `penalty` is the temporal prior κ. With many points
/// per frame the pyramid follows the most moving [`PYRAMID_MAX_POINTS`].
pub fn coarse_to_fine_path(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    penalty: f64,
    ends: Ends,
    par: Par,
) -> Result<(Vec<(usize, usize)>, usize), CoreError> {
    let keep = moving_points(a);
    let mut levels = if keep.len() == a.n_points() {
        vec![(a.clone(), b.clone())]
    } else {
        vec![(select_points(a, &keep), select_points(b, &keep))]
    };
    // The level above the top, when halving stopped for lost motion: the top's scale is
    // measured there (a quarter of the cells; the scale is the noise's and F's, not timing's).
    let mut above: Option<(Sequence, Sequence)> = None;
    loop {
        let (x, y) = levels.last().expect("level 0");
        if x.len().saturating_mul(y.len()) <= LONG_TOP_CELLS || x.len() < 4 || y.len() < 4 {
            break;
        }
        let next = (halve(x), halve(y));
        if detail_lost(x, &next.0).max(detail_lost(y, &next.1)) > LONG_MAX_DETAIL {
            above = Some(next);
            break;
        }
        levels.push(next);
    }
    let scale = |x: &Sequence, y: &Sequence, window: Window| -> Result<f64, CoreError> {
        let opts = DtwOptions {
            window,
            weights: StepWeights {
                penalty: 0.0,
                ..StepWeights::default()
            },
            ends,
        };
        // As the refinement does: a pass without the prior measures the cell scale.
        let first = dtw(
            &SegmentEpipolar::new(x, y, f, TAU_SCALES * INITIAL_SCALE_PX)?,
            &opts,
            par,
        )?;
        Ok((1.4826 * median(first.costs.iter().map(|c| c.sqrt()).collect())).max(MIN_SCALE_PX))
    };
    // A level's path and its grid's shape.
    type LevelPath = (Vec<(usize, usize)>, (usize, usize));
    let mut path: Option<LevelPath> = None;
    for (x, y) in levels.iter().rev() {
        let (n, m) = (x.len(), y.len());
        let window = match &path {
            None => Window::full(n, m)?,
            Some((p, shape)) => Window::around_path(p, *shape, n, m, LONG_RADIUS)?,
        };
        let cell = match (&path, above.take()) {
            (None, Some((u, w))) => {
                let full = Window::full(u.len(), w.len())?;
                scale(&u, &w, full)?
            }
            _ => scale(x, y, window.clone())?,
        };
        let opts = DtwOptions {
            window,
            weights: StepWeights {
                penalty: penalty * cell * cell,
                ..StepWeights::default()
            },
            ends,
        };
        let al = dtw(&SegmentEpipolar::new(x, y, f, TAU_SCALES * cell)?, &opts, par)?;
        path = Some((al.path, (n, m)));
    }
    let (p, _) = path.expect("at least the full level");
    Ok((p, levels.len() - 1))
}

/// The largest share of a level's motion a halving may lose ([`detail_lost`]): beyond it the
/// coarser level no longer shows the motion's faster parts and its path can go wrong by whole
/// movements (measured on a long one-point track: 32 frames averaged lost 300-frame
/// stretches).
pub const LONG_MAX_DETAIL: f64 = 0.03;

/// The RMS difference between `fine` and `coarse` interpolated (Catmull–Rom) back to `fine`'s frames,
/// relative to the RMS spread of `fine` about its mean: the share of the motion that halving
/// lost. Missing points are skipped.
pub fn detail_lost(fine: &Sequence, coarse: &Sequence) -> f64 {
    let (n, p) = (fine.len(), fine.n_points());
    let (mut lost, mut spread, mut count) = (0.0, 0.0, 0usize);
    for q in 0..p {
        let (xs, ys) = fine.point_track(q);
        let ok: Vec<usize> = (0..n).filter(|&f| xs[f].is_finite() && ys[f].is_finite()).collect();
        if ok.is_empty() {
            continue;
        }
        let mx = ok.iter().map(|&f| xs[f]).sum::<f64>() / ok.len() as f64;
        let my = ok.iter().map(|&f| ys[f]).sum::<f64>() / ok.len() as f64;
        for &f in &ok {
            // Fine frame f sits at coarse time (f − ½) / 2: pair k averages frames 2k and 2k+1.
            let t = ((f as f64 - 0.5) / 2.0).clamp(0.0, (coarse.len() - 1) as f64);
            let c = coarse.interpolate(q, t);
            if c[0].is_finite() && c[1].is_finite() {
                lost += (xs[f] - c[0]).powi(2) + (ys[f] - c[1]).powi(2);
                spread += (xs[f] - mx).powi(2) + (ys[f] - my).powi(2);
                count += 1;
            }
        }
    }
    if count == 0 || spread <= 0.0 {
        return 0.0;
    }
    (lost / spread).sqrt()
}

/// Rows of A the geometry searches of a long input are run on ([`search_excerpt`]): F has 8–9
/// unknowns, and a few thousand frames pin it as well as a hundred thousand.
pub const LONG_SEARCH_ROWS: usize = 2400;
/// Chunks those rows are taken in, spread over the whole input (a geometry fitted to one
/// stretch of motion can be off elsewhere).
pub const LONG_SEARCH_CHUNKS: usize = 8;

/// The rows and columns of a long alignment that the geometry search runs on: when `a` has more
/// than [`LONG_SEARCH_ROWS`] frames, [`LONG_SEARCH_CHUNKS`] evenly spread chunks of A's rows,
/// each with B's columns that `window` allows for it, concatenated, with the window's ranges
/// carried over (consecutive chunks join at their corners). Returns the inputs as they are
/// otherwise.
pub fn search_excerpt(a: &Sequence, b: &Sequence, window: &Window) -> Result<(Sequence, Sequence, Window), CoreError> {
    let n = a.len();
    if n <= LONG_SEARCH_ROWS || window.n() != n {
        return Ok((a.clone(), b.clone(), window.clone()));
    }
    let len = LONG_SEARCH_ROWS / LONG_SEARCH_CHUNKS;
    let (mut ac, mut aw, mut bc, mut bw) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    let mut offset = 0;
    for k in 0..LONG_SEARCH_CHUNKS {
        let i0 = k * (n - len) / (LONG_SEARCH_CHUNKS - 1);
        let (c0, _) = window.range(i0);
        let (_, c1) = window.range(i0 + len - 1);
        for i in i0..i0 + len {
            ac.extend_from_slice(a.frame(i));
            aw.extend_from_slice(a.frame_weights(i));
            let (l, h) = window.range(i);
            lo.push(offset + l - c0);
            hi.push(offset + h - c0);
        }
        for j in c0..=c1 {
            bc.extend_from_slice(b.frame(j));
            bw.extend_from_slice(b.frame_weights(j));
        }
        offset += c1 - c0 + 1;
    }
    // The first chunk starts at the window's first column only if it is A's first row.
    lo[0] = 0;
    let (p, q) = (a.n_points(), b.n_points());
    let a2 = Sequence::new(p, ac, Some(aw)).expect("whole frames");
    let b2 = Sequence::new(q, bc, Some(bw)).expect("whole frames");
    let w2 = Window::new(offset, lo, hi)?;
    Ok((a2, b2, w2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halving_averages_pairs_and_keeps_missing_points_missing() {
        let s = Sequence::new(
            1,
            vec![[0.0, 0.0], [2.0, 4.0], [f64::NAN, f64::NAN], [6.0, 6.0], [8.0, 1.0]],
            None,
        )
        .unwrap();
        let h = halve(&s);
        assert_eq!(h.len(), 3);
        assert_eq!(h.frame(0)[0], [1.0, 2.0]);
        assert_eq!(h.frame(1)[0], [6.0, 6.0]);
        assert_eq!(h.frame(2)[0], [8.0, 1.0]);
    }

    #[test]
    fn search_chunks_keep_the_window_and_join_at_corners() {
        let (n, m) = (5000, 5600);
        let a = Sequence::single_point(&(0..n).map(|i| [i as f64, 0.0]).collect::<Vec<_>>());
        let b = Sequence::single_point(&(0..m).map(|j| [j as f64, 1.0]).collect::<Vec<_>>());
        let w = Window::sakoe_chiba(n, m, 10.0).unwrap();
        let (a2, b2, w2) = search_excerpt(&a, &b, &w).unwrap();
        assert_eq!(a2.len(), LONG_SEARCH_ROWS);
        assert_eq!((w2.n(), w2.m()), (a2.len(), b2.len()));
        // Each chunk's rows are A's rows, and each row's columns are the window's, shifted.
        let len = LONG_SEARCH_ROWS / LONG_SEARCH_CHUNKS;
        let i0 = n - len; // the last chunk ends at A's last row
        let (lo, hi) = w.range(i0 + 5);
        let (lo2, hi2) = w2.range(7 * len + 5);
        assert_eq!(a2.frame(7 * len + 5)[0], a.frame(i0 + 5)[0]);
        assert_eq!(hi2 - lo2, hi - lo);
        assert_eq!(b2.frame(lo2)[0], b.frame(lo)[0]);
        // Short inputs are returned as they are.
        let (s, _, sw) = search_excerpt(&a2, &b2, &w2).unwrap();
        assert_eq!((s.len(), sw), (a2.len(), w2));
    }
}
