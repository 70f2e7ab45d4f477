//! Pose-estimator label swaps (left ↔ right, for whole sides or single limbs) repaired between
//! two views by the epipolar geometry: a swapped frame fits the other view better swapped back.
#[allow(unused_imports)]
use super::*;

/// A swap is applied only when it removes at least this fraction of the frame's residual.
pub const SWAP_GAIN: f64 = 0.5;
/// ... and the frame's residual (truncated squared distances summed over the swappable
/// points) is at least this many squared noise scales per point: frames that already fit are
/// left alone.
pub(crate) const SWAP_MIN_SCALES2: f64 = 4.0;

/// Repairs label swaps in B's frames against A: for each frame `j` of B with an A time
/// `a_time(j)` (fractional, `None` outside the overlap), every combination of the `groups`
/// (each a list of `(left, right)` point indices swapped together) is tried, and the one with
/// the lowest truncated epipolar residual under `f` is kept when it beats the labels as given by
/// [`SWAP_GAIN`]. Returns the repaired B and the frames changed.
pub fn repair_swaps(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    a_time: &dyn Fn(usize) -> Option<f64>,
    groups: &[Vec<(usize, usize)>],
    scale_px: f64,
) -> (Sequence, Vec<usize>) {
    let np = b.n_points();
    let mut coords: Vec<[f64; 2]> = (0..b.len()).flat_map(|j| b.frame(j).to_vec()).collect();
    let mut changed = Vec::new();
    if groups.is_empty() || groups.len() > 8 {
        return (b.clone(), changed);
    }
    let tau2 = (AFFINE_TAU_SCALES_REPAIR * scale_px).powi(2);
    for j in 0..b.len() {
        let Some(t) = a_time(j) else { continue };
        if !(t >= 0.0 && t <= (a.len() - 1) as f64) {
            continue;
        }
        let pa: Vec<[f64; 2]> = (0..np).map(|p| a.interpolate(p, t)).collect();
        let frame = &coords[j * np..(j + 1) * np];
        let cost = |points: &[usize], perm: &[usize]| -> f64 {
            points
                .iter()
                .map(|&p| {
                    let (x, y) = (pa[p], frame[perm[p]]);
                    if x[0].is_finite() && y[0].is_finite() {
                        sampson(f, x, y).powi(2).min(tau2)
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        // A group's swap changes only its own points' terms, so each group is decided alone:
        // a swapped face (4 points) is not drowned by the arms and legs that fit.
        let identity: Vec<usize> = (0..np).collect();
        let mut perm = identity.clone();
        for (g, pairs) in groups.iter().enumerate() {
            let points: Vec<usize> = pairs.iter().flat_map(|&(l, r)| [l, r]).collect();
            let base = cost(&points, &identity);
            if base < SWAP_MIN_SCALES2 * scale_px * scale_px * points.len() as f64 {
                continue;
            }
            let flipped = swapped(&identity, groups, 1 << g);
            if cost(&points, &flipped) < (1.0 - SWAP_GAIN) * base {
                for &(l, r) in pairs {
                    perm.swap(l, r);
                }
            }
        }
        if perm != identity {
            let swapped: Vec<[f64; 2]> = perm.iter().map(|&q| frame[q]).collect();
            coords[j * np..(j + 1) * np].copy_from_slice(&swapped);
            changed.push(j);
        }
    }
    // Confidences stay with their frame (a swapped pair has both sides' confidences anyway).
    (
        Sequence::new(np, coords, Some(b.weights().to_vec())).unwrap_or_else(|| b.clone()),
        changed,
    )
}

/// Truncation (noise scales) of the repair's residuals: a swapped limb is far off, a correct one
/// within a few scales.
const AFFINE_TAU_SCALES_REPAIR: f64 = 6.0;

/// Repairs label swaps within one track by temporal continuity: frame by frame, every
/// combination of the `groups` is tried against where the points were (their previous repaired
/// positions) and against where they were going (a constant-velocity prediction from the two
/// frames before). The labels that move least are kept when they beat the labels as given by
/// [`SWAP_GAIN`] against both, and the given labels jump by more than `min_jump_px` on average:
/// two limbs that cross in the image at speed come closer to the other's last position, but not
/// to the other's predicted one (a generated dance's wrists, issue 33), while a swap is a jump
/// against both. With `max_gap`, a point last seen more than that many frames before is not
/// compared (see `DefaultParams::continuity_gap`). Returns the repaired track
/// and the frames changed.
pub fn repair_swaps_continuity(
    s: &Sequence,
    groups: &[Vec<(usize, usize)>],
    min_jump_px: f64,
    max_gap: Option<usize>,
) -> (Sequence, Vec<usize>) {
    let np = s.n_points();
    let mut coords: Vec<[f64; 2]> = (0..s.len()).flat_map(|j| s.frame(j).to_vec()).collect();
    let mut changed = Vec::new();
    if groups.is_empty() || groups.len() > 8 || s.len() < 2 {
        return (s.clone(), changed);
    }
    let involved: Vec<usize> = groups.iter().flatten().flat_map(|&(l, r)| [l, r]).collect();
    // Per point: its last repaired position, and the one before it when both are from the two
    // frames just before (a velocity over a gap is not one).
    let mut last: Vec<[f64; 2]> = coords[..np].to_vec();
    let mut seen: Vec<Option<usize>> = (0..np).map(|p| last[p][0].is_finite().then_some(0)).collect();
    let mut before: Vec<Option<[f64; 2]>> = vec![None; np];
    for j in 1..s.len() {
        let frame = coords[j * np..(j + 1) * np].to_vec();
        let predicted: Vec<[f64; 2]> = (0..np)
            .map(|p| match (before[p], seen[p]) {
                (Some(b), Some(k)) if k + 1 == j => [2.0 * last[p][0] - b[0], 2.0 * last[p][1] - b[1]],
                _ => last[p],
            })
            .collect();
        // With a limit (`max_gap`), a point last seen longer ago is not compared.
        let fresh: Vec<bool> = (0..np)
            .map(|p| max_gap.is_none_or(|g| seen[p].is_some_and(|k| j - k <= g)))
            .collect();
        let cost = |to: &[[f64; 2]], perm: &[usize]| -> (f64, usize) {
            let mut c = 0.0;
            let mut k = 0;
            for &p in &involved {
                let (x, y) = (to[p], frame[perm[p]]);
                if fresh[p] && fresh[perm[p]] && x[0].is_finite() && y[0].is_finite() {
                    c += (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2);
                    k += 1;
                }
            }
            (c, k)
        };
        let identity: Vec<usize> = (0..np).collect();
        let (base, k) = cost(&last, &identity);
        let (base_ahead, _) = cost(&predicted, &identity);
        let mut best = (base, identity.clone());
        if k > 0 && base > (min_jump_px * min_jump_px) * k as f64 {
            for mask in 1u32..(1 << groups.len()) {
                let perm = swapped(&identity, groups, mask);
                let (c, kk) = cost(&last, &perm);
                if kk == k && c < best.0 && cost(&predicted, &perm).0 < (1.0 - SWAP_GAIN) * base_ahead {
                    best = (c, perm);
                }
            }
        }
        let fixed: Vec<[f64; 2]> = if best.0 < (1.0 - SWAP_GAIN) * base {
            changed.push(j);
            best.1.iter().map(|&q| frame[q]).collect()
        } else {
            frame
        };
        coords[j * np..(j + 1) * np].copy_from_slice(&fixed);
        for p in 0..np {
            if fixed[p][0].is_finite() {
                before[p] = (seen[p] == Some(j - 1)).then_some(last[p]);
                last[p] = fixed[p];
                seen[p] = Some(j);
            }
        }
    }
    (
        Sequence::new(np, coords, Some(s.weights().to_vec())).unwrap_or_else(|| s.clone()),
        changed,
    )
}

/// `identity` with the left/right pairs of the groups whose bit is set in `mask` swapped.
fn swapped(identity: &[usize], groups: &[Vec<(usize, usize)>], mask: u32) -> Vec<usize> {
    let mut perm = identity.to_vec();
    for (g, pairs) in groups.iter().enumerate() {
        if mask & (1 << g) != 0 {
            for &(l, r) in pairs {
                perm.swap(l, r);
            }
        }
    }
    perm
}

/// The left/right pairs of point names, grouped by body part (face, arms, legs, the rest):
/// pose estimators swap whole sides or single limbs.
pub fn swap_groups(points: &[String]) -> Vec<Vec<(usize, usize)>> {
    const PARTS: [(&str, &[&str]); 3] = [
        ("face", &["eye", "ear", "mouth", "eye_inner", "eye_outer"]),
        (
            "arms",
            &["shoulder", "elbow", "wrist", "pinky", "index", "thumb", "hand"],
        ),
        ("legs", &["hip", "knee", "ankle", "heel", "foot_index", "foot", "toe"]),
    ];
    // Several people side by side (`<point>@<person>`, crate::people): a group per person.
    // (part, person) → its pairs.
    type Keyed<'a> = ((usize, &'a str), Vec<(usize, usize)>);
    let mut keyed: Vec<Keyed> = Vec::new();
    for (l, name) in points.iter().enumerate() {
        let Some(rest) = name.strip_prefix("left_") else {
            continue;
        };
        let Some(r) = points.iter().position(|q| q.strip_prefix("right_") == Some(rest)) else {
            continue;
        };
        let (part, person) = rest.split_once('@').unwrap_or((rest, ""));
        let g = PARTS
            .iter()
            .position(|(_, parts)| parts.contains(&part))
            .unwrap_or(PARTS.len());
        match keyed.iter_mut().find(|(k, _)| *k == (g, person)) {
            Some((_, pairs)) => pairs.push((l, r)),
            None => keyed.push(((g, person), vec![(l, r)])),
        }
    }
    keyed.sort_by(|x, y| x.0.cmp(&y.0));
    keyed.into_iter().map(|(_, g)| g).collect()
}
