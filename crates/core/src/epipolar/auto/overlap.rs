//! The overlap a warp covers: the affine fit's span, widened to the whole tracks near their
//! ends, its shape, and the warp on the overlap it finds itself.
use super::*;

/// The free warp on the affine fit's overlap (both tracks cropped to it): the refinement and its
/// per-A-frame times (indices of the whole tracks, `NaN` outside).
pub(super) fn warp_on_overlap(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    fit: &AffineFit,
) -> Result<(Refined, Vec<f64>), CoreError> {
    warp_on_span(a, b, anchors, params, span(fit, a.len(), b.len()))
}

/// Which ends of a partial affine overlap `(a0, a1, b0, b1)` are free: the tracks' ends that
/// lie outside it (beyond [`NEAR_FULL_FRAMES`] of the track's end).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shape {
    /// B whole inside A: A's start and end are free.
    BInA,
    /// A whole inside B: B's start and end are free.
    AInB,
    /// A starts first, B ends last: A's start and B's end are free.
    AFirst,
    /// B starts first, A ends last: B's start and A's end are free.
    BFirst,
}

pub(super) fn overlap_shape((a0, a1, b0, b1): (usize, usize, usize, usize), n: usize, m: usize) -> Option<Shape> {
    let (a_start, a_end) = (near(a0, n), near(n - 1 - a1, n));
    let (b_start, b_end) = (near(b0, m), near(m - 1 - b1, m));
    match (a_start && a_end, b_start && b_end) {
        (false, true) => Some(Shape::BInA),
        (true, false) => Some(Shape::AInB),
        _ if !a_start && a_end && b_start && !b_end => Some(Shape::AFirst),
        _ if a_start && !a_end && !b_start && b_end => Some(Shape::BFirst),
        _ => None,
    }
}

/// The free warp on the overlap it finds itself. One track inside the other: an excerpt search
/// over both whole tracks locates the excerpt's ends. Staggered tracks (each starts or ends
/// outside the other): two excerpt searches, each on one track whole and the other cut
/// [`OWN_OVERLAP_INSET`] inside the affine overlap's end there (so that it lies inside the
/// first), find the two free ends. Then the warp with fixed ends runs on that span (the excerpt
/// search keeps DTW's path, without the warp's prior on tempo).
pub(super) fn warp_own_overlap(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    affine: (usize, usize, usize, usize),
    shape: Shape,
) -> Result<(Refined, Vec<f64>), CoreError> {
    let (n, m) = (a.len(), b.len());
    let (a0, a1, b0, b1) = affine;
    // A path's first and last cells.
    type PathEnds = ((usize, usize), (usize, usize));
    let ends_of = |x: &Sequence, y: &Sequence, ends: Ends| -> Result<PathEnds, CoreError> {
        let search = EpipolarParams { ends, ..params.clone() };
        let (_, r) = align_epipolar(x, y, anchors, &search)?;
        let p = &r.alignment.path;
        Ok((p[0], p[p.len() - 1]))
    };
    let inset = |len: usize| (OWN_OVERLAP_INSET * len as f64).ceil().max(NEAR_FULL_FRAMES) as usize;
    let found = match shape {
        Shape::BInA => {
            let (first, last) = ends_of(a, b, Ends::BExcerpt)?;
            (first.0, last.0, 0, m - 1)
        }
        Shape::AInB => {
            let (first, last) = ends_of(a, b, Ends::AExcerpt)?;
            (0, n - 1, first.1, last.1)
        }
        Shape::AFirst => {
            // B's head (cut short of the affine end) inside A: where in A it starts.
            let k = inset(b1 - b0 + 1);
            let (first, _) = ends_of(a, &b.slice(0, b1.saturating_sub(k).max(1)), Ends::BExcerpt)?;
            // A's tail (cut past the affine start) inside B: where in B it ends.
            let k = inset(a1 - a0 + 1);
            let (_, last) = ends_of(&a.slice((a0 + k).min(n - 2), n - 1), b, Ends::AExcerpt)?;
            (first.0, n - 1, 0, last.1)
        }
        Shape::BFirst => {
            let k = inset(a1 - a0 + 1);
            let (first, _) = ends_of(&a.slice(0, a1.saturating_sub(k).max(1)), b, Ends::AExcerpt)?;
            let k = inset(b1 - b0 + 1);
            let lo = (b0 + k).min(m - 2);
            let (_, last) = ends_of(a, &b.slice(lo, m - 1), Ends::BExcerpt)?;
            (0, last.0, first.1, m - 1)
        }
    };
    warp_on_span(a, b, anchors, params, found)
}

/// The staggered case's excerpt searches cut the other track this fraction of the affine
/// overlap inside its end there, so that what they look for lies inside (an affine end a few
/// frames too far out would force frames outside the overlap to match).
pub(super) const OWN_OVERLAP_INSET: f64 = 0.1;

/// The free warp on the span `(a0, a1, b0, b1)` of both tracks (cropped to it): the refinement
/// and its per-A-frame times (indices of the whole tracks, `NaN` outside).
pub(super) fn warp_on_span(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    (a0, a1, b0, b1): (usize, usize, usize, usize),
) -> Result<(Refined, Vec<f64>), CoreError> {
    let (n, m) = (a.len(), b.len());
    let (ca, cb) = (a.slice(a0, a1), b.slice(b0, b1.max(b0 + 1).min(m - 1)));
    let (_, r) = align_epipolar(&ca, &cb, anchors, params)?;
    let mut times = vec![f64::NAN; n];
    for (k, t) in r.times.iter().enumerate() {
        times[a0 + k] = t + b0 as f64;
    }
    let mut r = r;
    r.alignment.path = r.alignment.path.iter().map(|&(i, j)| (i + a0, j + b0)).collect();
    r.times = times.clone();
    Ok((r, times))
}

/// True when `k` frames from a track's end of `len` frames is at its end ([`NEAR_FULL_FRAMES`]).
fn near(k: usize, len: usize) -> bool {
    (k as f64) <= NEAR_FULL_FRAMES.max(NEAR_FULL_FRACTION * len as f64)
}

/// Within this many frames (or this fraction of the length) of both ends, an overlap is full:
/// the ends are frames the timing cannot place better than this.
pub(super) const NEAR_FULL_FRAMES: f64 = 3.0;
/// See [`NEAR_FULL_FRAMES`].
pub(super) const NEAR_FULL_FRACTION: f64 = 0.03;

/// The frames `(a0, a1, b0, b1)` the affine fit overlaps, widened to the whole tracks when it
/// is within [`NEAR_FULL_FRAMES`] of their ends.
pub(super) fn span(fit: &AffineFit, n: usize, m: usize) -> (usize, usize, usize, usize) {
    let (a0, a1) = fit.overlap;
    let b0 = fit.time.at(a0 as f64).floor().clamp(0.0, (m - 1) as f64) as usize;
    let b1 = fit.time.at(a1 as f64).ceil().clamp(0.0, (m - 1) as f64) as usize;
    if near(a0, n) && near(n - 1 - a1, n) && near(b0, m) && near(m - 1 - b1, m) {
        (0, n - 1, 0, m - 1)
    } else {
        (a0, a1, b0, b1)
    }
}
