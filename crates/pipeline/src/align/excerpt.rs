//! Where an excerpt lies in the longer track.
use viewsync_types::Mapping;

/// Where an excerpt lies.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Excerpt {
    /// True when B is the excerpt (it lies in A); false when A lies in B.
    pub b_in_a: bool,
    /// First (fractional) frame of the longer sequence that the excerpt shows.
    pub start: f64,
    /// Last (fractional) frame.
    pub end: f64,
}

/// Frames at each end of an excerpt fitted by a line to extrapolate where it begins and ends.
const EXCERPT_FIT_FRAMES: usize = 6;

/// Locates an excerpt from a mapping A → B (frame numbers).
///
/// When A lies in B its ends are the mapping's ends. When B lies in A, the mapping's first and
/// last stretches are fitted by lines `t = α + β·i` and solved for B's first and last frames:
/// the DTW path's free ends stop where the costs stop improving, which noise shifts by a frame
/// or two, while the fitted lines use the sub-frame timing of several frames.
pub fn locate_excerpt(mapping: &Mapping, b_first: f64, b_last: f64, b_in_a: bool) -> Option<Excerpt> {
    let (fa, fb) = (&mapping.frame_a, &mapping.frame_b);
    if fa.is_empty() {
        return None;
    }
    if !b_in_a {
        return Some(Excerpt {
            b_in_a,
            start: fb[0],
            end: fb[fb.len() - 1],
        });
    }
    let inner: Vec<(f64, f64)> = fa
        .iter()
        .zip(fb)
        .map(|(&a, &b)| (a as f64, b))
        .filter(|&(_, b)| b > b_first + 0.5 && b < b_last - 0.5)
        .collect();
    let fit = |pts: &[(f64, f64)], target: f64| -> Option<f64> {
        if pts.len() < 2 {
            return None;
        }
        let k = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / k,
            pts.iter().map(|p| p.1).sum::<f64>() / k,
        );
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let beta = sxy / sxx;
        (beta > 1e-6).then(|| mx + (target - my) / beta)
    };
    let k = EXCERPT_FIT_FRAMES.min(inner.len());
    let first_row = fa[0] as f64;
    let last_row = fa[fa.len() - 1] as f64;
    let start = fit(&inner[..k], b_first)
        .unwrap_or(first_row)
        .clamp(first_row - 3.0, last_row);
    let end = fit(&inner[inner.len() - k..], b_last)
        .unwrap_or(last_row)
        .clamp(start, last_row + 3.0);
    Some(Excerpt { b_in_a, start, end })
}
