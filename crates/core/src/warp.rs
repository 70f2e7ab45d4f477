//! Smooth time warps by dynamic programming under a second-order prior.
//!
//! DTW's prior is first order: it charges each non-diagonal step, so where the data say nothing
//! (one tracked point moving along its epipolar line, a foot in stance) the path drifts to
//! whatever the noise prefers, or to the diagonal, never to the tempo around it. Real warps are
//! smooth: a change of *speed* is what is rare. This module finds the warp
//!
//! ```text
//! t̂ = argmin_t  Σ_i D_i(t_i)  +  Σ_i min(λ (s_i − s_{i−1})², C)  +  J · #jumps
//!     s_i = t_i − t_{i−1}  (B frames per A frame, 0 ≤ s_i ≤ s_max),  t_0 = 0,  t_{n−1} = m − 1
//! ```
//!
//! exactly, over times `t_i` on a grid of `1/q` frame of B. `D_i(t)` is any data cost (a
//! negative log-likelihood: the caller's epipolar residuals, say); the slope-change penalty is
//! truncated at `C` so that a real change of tempo costs a bounded amount; a *jump* (a step
//! steeper than `s_max`, i.e. B pausing while A moves on) costs `J` and keeps the slope before
//! it, so no pause is ever ruled out. The state of the dynamic programme is `(t_i, s_i)`: `n ×
//! T × S` states (`T` grid times in the band, `S = q·s_max + 1` slopes). A slope change of more
//! than `R = ⌊q·√(C/λ)⌋` grid units costs the cap `C` whatever its size, so each state looks at
//! the `2R + 1` nearer slopes of its predecessor time and at that time's best slope (plus `C`);
//! jumps go through a running minimum. The cost is `O(n·T·S·R)`, against `O(n·T·S²)` for
//! trying every transition ([`smooth_warp_reference`]).
//!
//! The grid matters more than it seems: on a grid of `1/q` frame a true slope between two grid
//! slopes is only followed by alternating them, and each alternation pays `λ/q²`, so the prior
//! pulls the warp towards grid slopes where the data are weak. Measured on the one-point suites
//! at 1 px (100 seeds): `q = 4` 86.3 / 74.8 % within one frame (curve / mocap joint), `q = 8`
//! 89.6 / 77.2, `q = 16` 89.9 / 79.2.
//!
//! ```
//! use viewsync_core::warp::{smooth_warp, WarpPrior};
//! // B is A at half speed: B's frame 2i shows A's frame i.
//! let a: Vec<f64> = (0..20).map(|i| (i as f64 * 0.4).sin()).collect();
//! let b = |t: f64| (t * 0.2).sin();
//! let data = |i: usize, t: f64| 100.0 * (a[i] - b(t)).powi(2);
//! let w = smooth_warp(20, 39, None, &data, &WarpPrior::default()).unwrap();
//! assert!(w.times.iter().enumerate().all(|(i, &t)| (t - 2.0 * i as f64).abs() <= 0.5));
//! ```
use crate::CoreError;

/// The prior of [`smooth_warp`]. The defaults were measured on the `curve` and `mocap-joint`
/// suites (one point, 1 px of noise): see `docs/eval.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarpPrior {
    /// `λ`: cost of a slope change of one B frame per A frame (squared). 96 makes a change of
    /// a quarter frame per frame cost 6 nats, about three noise-σ² of one residual: the tempo
    /// changes only where several frames agree that it must. Measured against 64 and 128 on
    /// the one-point suites (100 seeds): within a point of both, best on the mocap joint.
    pub slope_change: f64,
    /// `C`: the most one slope change costs (a real change of tempo is not ruled out).
    pub slope_change_cap: f64,
    /// `J`: the cost of a jump (B pausing for more than `max_slope` frames while A moves one).
    pub jump: f64,
    /// `q`: grid points per frame of B. Sixteen: slopes in sixteenths, so that the smallest
    /// slope change costs `λ/256` (0.4 nats) and the prior no longer pulls the warp towards
    /// grid slopes (see the module docs for the measured effect of 4, 8 and 16).
    pub subdivisions: usize,
    /// `s_max`: the steepest ordinary step, B frames per A frame; steeper is a jump.
    pub max_slope: f64,
}

impl WarpPrior {
    /// `S = ⌊q·s_max⌋ + 1`: the ordinary slopes, in grid units `0..S`; a step of `S` or more
    /// grid units is a jump.
    pub fn slopes(&self) -> usize {
        (self.max_slope * self.subdivisions as f64).floor() as usize + 1
    }
}

impl Default for WarpPrior {
    fn default() -> Self {
        Self {
            slope_change: 96.0,
            slope_change_cap: 20.0,
            jump: 20.0,
            subdivisions: 16,
            max_slope: 3.0,
        }
    }
}

/// A warp found by [`smooth_warp`].
#[derive(Debug, Clone, PartialEq)]
pub struct Warp {
    /// `t_i`: the time in B of each frame of A (on the grid), non-decreasing, from 0 to `m − 1`.
    pub times: Vec<f64>,
    /// The minimised energy (data plus prior).
    pub total: f64,
}

/// Largest number of DP states (grid times × slopes, summed over A's frames): 4 bytes of
/// back-pointer each, so 250 million is 1 GB. Beyond it, give a band.
pub(crate) const MAX_STATES: usize = 250_000_000;

/// The smooth warp of A (`n` frames) onto B (`m` frames) under `data(i, t)` (the cost of A's
/// frame `i` at time `t` of B) and `prior`; see the module docs. `band[i] = (lo, hi)` restricts
/// `t_i` to `[lo, hi]` (B frames; it must contain 0 at `i = 0` and `m − 1` at the last frame);
/// `None` is the whole of B. Non-finite data costs forbid their states.
pub fn smooth_warp(
    n: usize,
    m: usize,
    band: Option<&[(f64, f64)]>,
    data: &dyn Fn(usize, f64) -> f64,
    prior: &WarpPrior,
) -> Result<Warp, CoreError> {
    warp_dp(n, m, band, data, prior, true)
}

/// [`smooth_warp`] with every transition tried (`O(n·T·S²)`): the plain reference the
/// neighbourhood-limited programme is tested against. Same energy, bit for bit; on exact ties
/// the two may return different (equally good) warps.
pub fn smooth_warp_reference(
    n: usize,
    m: usize,
    band: Option<&[(f64, f64)]>,
    data: &dyn Fn(usize, f64) -> f64,
    prior: &WarpPrior,
) -> Result<Warp, CoreError> {
    warp_dp(n, m, band, data, prior, false)
}

/// Grid range of each row (grid units of `1/q` frame), clamped to B.
fn grid_rows(n: usize, m: usize, band: Option<&[(f64, f64)]>, q: usize) -> Vec<(usize, usize)> {
    let top = (m.max(1) - 1) * q;
    (0..n)
        .map(|i| {
            let (lo, hi) = band
                .and_then(|b| b.get(i).copied())
                .unwrap_or((0.0, (m.max(1) - 1) as f64));
            let lo = (lo * q as f64).ceil().max(0.0) as usize;
            let hi = ((hi * q as f64).floor().max(0.0) as usize).min(top);
            (lo, hi)
        })
        .collect()
}

/// The number of states [`smooth_warp`] would keep a back-pointer for (4 bytes each) with
/// this band and prior: what a caller compares with its memory budget before choosing `q`.
pub fn warp_states(n: usize, m: usize, band: Option<&[(f64, f64)]>, prior: &WarpPrior) -> usize {
    let ns = prior.slopes();
    grid_rows(n, m, band, prior.subdivisions)
        .iter()
        .map(|&(lo, hi)| (hi + 1).saturating_sub(lo) * ns)
        .sum()
}

/// The dynamic programme; `limited`: slope changes beyond the cap's reach are taken through
/// the previous time's best slope (see [`smooth_warp`]).
fn warp_dp(
    n: usize,
    m: usize,
    band: Option<&[(f64, f64)]>,
    data: &dyn Fn(usize, f64) -> f64,
    prior: &WarpPrior,
    limited: bool,
) -> Result<Warp, CoreError> {
    if n == 0 || m == 0 {
        return Err(CoreError::EmptySequence(if n == 0 { "A" } else { "B" }));
    }
    let p = prior;
    if p.subdivisions == 0
        || !(p.max_slope.is_finite() && p.max_slope > 0.0)
        || [p.slope_change, p.slope_change_cap, p.jump]
            .iter()
            .any(|v| !(v.is_finite() && *v >= 0.0))
    {
        return Err(CoreError::InvalidOption(format!("invalid warp prior {p:?}")));
    }
    let q = p.subdivisions;
    let top = (m - 1) * q;
    let ns = p.slopes();
    if let Some(b) = band {
        if b.len() != n {
            return Err(CoreError::InvalidWindow(format!(
                "a warp band needs one range per frame of A ({n}), got {}",
                b.len()
            )));
        }
    }
    let rows = grid_rows(n, m, band, q);
    if rows[0].0 != 0 || rows[n - 1].1 != top || rows.iter().any(|&(lo, hi)| lo > hi) {
        return Err(CoreError::InvalidWindow(
            "a warp band must be non-empty in every frame and contain both ends".into(),
        ));
    }
    let states: usize = rows.iter().map(|&(lo, hi)| (hi - lo + 1) * ns).sum();
    if states > MAX_STATES {
        return Err(CoreError::TooLarge(format!(
            "{states} warp states (more than {MAX_STATES}); restrict the warp to a band"
        )));
    }
    let qf = q as f64;
    // pen[sp * ns + s]: the prior's cost of going from slope sp to slope s (grid units).
    let pen: Vec<f64> = (0..ns * ns)
        .map(|x| {
            let d = (x / ns) as f64 - (x % ns) as f64;
            (p.slope_change * (d / qf).powi(2)).min(p.slope_change_cap)
        })
        .collect();
    // Slope changes of more than `reach` grid units cost the cap whatever their size, so the
    // best of them is the previous time's best slope plus the cap: only the `2·reach + 1`
    // nearer slopes need the penalty table. With λ = 96, C = 20 and q = 16 that is 15 of 49.
    let reach = if limited && p.slope_change > 0.0 {
        ((qf * (p.slope_change_cap / p.slope_change).sqrt()).floor() as usize).min(ns - 1)
    } else {
        ns - 1
    };
    let inf = f64::INFINITY;
    let (lo0, hi0) = rows[0];
    // The first frame is at t = 0 (the band contains it); its slope is free.
    let mut v = vec![inf; (hi0 - lo0 + 1) * ns];
    let d0 = data(0, 0.0);
    if d0.is_finite() {
        v[..ns].iter_mut().for_each(|x| *x = d0);
    }
    // back[row i][state]: the previous state as (grid time · ns + slope), u32::MAX at none.
    let mut back: Vec<Vec<u32>> = Vec::with_capacity(n.saturating_sub(1));
    let mut prefix: Vec<(f64, u32)> = Vec::new();
    let mut row_best: Vec<(f64, usize)> = Vec::new();
    for i in 1..n {
        let (plo, phi) = rows[i - 1];
        let (lo, hi) = rows[i];
        // Running minimum of the previous row over times, per slope: the best jump origin.
        prefix.clear();
        prefix.resize((phi - plo + 1) * ns, (inf, u32::MAX));
        for k in plo..=phi {
            let r = (k - plo) * ns;
            for s in 0..ns {
                let here = (v[r + s], (k * ns + s) as u32);
                prefix[r + s] = if k > plo && prefix[r - ns + s].0 <= here.0 {
                    prefix[r - ns + s]
                } else {
                    here
                };
            }
        }
        // The best slope at each previous time: the origin of every capped slope change.
        row_best.clear();
        row_best.extend((plo..=phi).map(|k| {
            let r = &v[(k - plo) * ns..(k - plo + 1) * ns];
            r.iter()
                .enumerate()
                .fold((inf, 0), |b, (s, &c)| if c < b.0 { (c, s) } else { b })
        }));
        let mut nv = vec![inf; (hi - lo + 1) * ns];
        let mut bk = vec![u32::MAX; (hi - lo + 1) * ns];
        for k in lo..=hi {
            let dk = data(i, k as f64 / qf);
            if !dk.is_finite() {
                continue;
            }
            let r = (k - lo) * ns;
            for s in 0..ns.min(k + 1) {
                let kp = k - s;
                let (mut best, mut arg) = (inf, u32::MAX);
                if (plo..=phi).contains(&kp) {
                    let pr = (kp - plo) * ns;
                    if reach + 1 < ns {
                        let (c, sp) = row_best[kp - plo];
                        if c + p.slope_change_cap < best {
                            best = c + p.slope_change_cap;
                            arg = (kp * ns + sp) as u32;
                        }
                    }
                    for sp in s.saturating_sub(reach)..=(s + reach).min(ns - 1) {
                        let c = v[pr + sp] + pen[sp * ns + s];
                        if c < best {
                            best = c;
                            arg = (kp * ns + sp) as u32;
                        }
                    }
                }
                // A jump lands here from any earlier time more than s_max back, slope kept.
                if k >= ns && k - ns >= plo {
                    let (c, a) = prefix[((k - ns).min(phi) - plo) * ns + s];
                    if c + p.jump < best {
                        best = c + p.jump;
                        arg = a;
                    }
                }
                if best < inf {
                    nv[r + s] = best + dk;
                    bk[r + s] = arg;
                }
            }
        }
        back.push(bk);
        v = nv;
    }
    let (lo, _) = rows[n - 1];
    let r = (top - lo) * ns;
    let (s_end, total) = (0..ns)
        .map(|s| (s, v[r + s]))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap_or((0, inf));
    if !total.is_finite() {
        return Err(CoreError::InvalidWindow(
            "no warp reaches the end with finite cost (every path meets a missing frame)".into(),
        ));
    }
    let mut times = vec![0.0; n];
    let mut state = top * ns + s_end;
    for i in (0..n).rev() {
        times[i] = (state / ns) as f64 / qf;
        if i > 0 {
            let (lo, _) = rows[i];
            state = back[i - 1][(state / ns - lo) * ns + state % ns] as usize;
        }
    }
    Ok(Warp { times, total })
}

/// The energy of [`smooth_warp`] of given grid times (`f64::INFINITY` when they break its
/// rules): the reference the dynamic programme is tested against. The slope before a jump is
/// carried across it; the first slope is free (the cheapest choice is taken).
pub fn warp_energy(times: &[f64], m: usize, data: &dyn Fn(usize, f64) -> f64, prior: &WarpPrior) -> f64 {
    let q = prior.subdivisions as f64;
    let ns = prior.slopes();
    let n = times.len();
    let k: Vec<i64> = times.iter().map(|t| (t * q).round() as i64).collect();
    if n == 0 || k[0] != 0 || k[n - 1] != ((m - 1) * prior.subdivisions) as i64 {
        return f64::INFINITY;
    }
    let mut e: f64 = (0..n).map(|i| data(i, times[i])).sum();
    // Slopes in grid units; a jump is a step of ns or more and carries the slope before it.
    let mut slopes: Vec<Option<usize>> = Vec::with_capacity(n);
    for w in k.windows(2) {
        let d = w[1] - w[0];
        if d < 0 {
            return f64::INFINITY;
        }
        if d as usize >= ns {
            e += prior.jump;
            slopes.push(None);
        } else {
            slopes.push(Some(d as usize));
        }
    }
    let pen =
        |a: usize, b: usize| (prior.slope_change * ((a as f64 - b as f64) / q).powi(2)).min(prior.slope_change_cap);
    let mut current: Option<usize> = None;
    for s in slopes.into_iter().flatten() {
        if let Some(c) = current {
            e += pen(c, s);
        }
        current = Some(s);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_inputs_are_errors() {
        let d = |_: usize, _: f64| 0.0;
        assert!(smooth_warp(0, 3, None, &d, &WarpPrior::default()).is_err());
        let bad = WarpPrior {
            subdivisions: 0,
            ..WarpPrior::default()
        };
        assert!(smooth_warp(3, 3, None, &d, &bad).is_err());
        let band = [(0.0, 1.0), (1.0, 1.0), (1.0, 1.5)];
        assert!(matches!(
            smooth_warp(3, 3, Some(&band), &d, &WarpPrior::default()),
            Err(CoreError::InvalidWindow(_))
        ));
        let nan = |i: usize, _: f64| if i == 1 { f64::NAN } else { 0.0 };
        assert!(smooth_warp(3, 3, None, &nan, &WarpPrior::default()).is_err());
    }

    #[test]
    fn a_pause_is_a_jump_not_a_ramp() {
        // B holds A's frame 10 for 12 frames: the warp jumps there and keeps slope 1 around it.
        let (n, m) = (20, 31);
        let truth: Vec<f64> = (0..n)
            .map(|i| if i <= 10 { i as f64 } else { i as f64 + 11.0 })
            .collect();
        let b_at = |t: f64| {
            if t <= 10.0 {
                t
            } else if t <= 21.0 {
                10.0
            } else {
                t - 11.0
            }
        };
        let data = |i: usize, t: f64| 50.0 * (i as f64 - b_at(t)).powi(2);
        let w = smooth_warp(n, m, None, &data, &WarpPrior::default()).unwrap();
        for (i, (&t, &g)) in w.times.iter().zip(&truth).enumerate() {
            // Frame 10 may sit anywhere in the pause: B shows it at every time there.
            if i != 10 {
                assert!((t - g).abs() <= 0.25, "frame {i}: {t} vs {g}");
            }
        }
    }
}
