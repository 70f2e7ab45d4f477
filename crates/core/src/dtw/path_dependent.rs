//! DTW for costs that depend on the path so far (eq. 6).
#[allow(unused_imports)]
use super::*;

/// DTW with a path-dependent cost over `opts.window`.
///
/// For each cell and each of its three predecessors `p`, the candidate is
/// `E(p) + w·cost(state_p, i, j) (+ ρ)`; the cell keeps the best one and the state
/// `extend(state_p, i, j)`. States are kept for two rows only.
pub fn dtw_path_dependent<C: PathCost>(cost: &C, opts: &DtwOptions) -> Result<Alignment, CoreError> {
    let w = &opts.window;
    check_shape(cost.shape(), w)?;
    opts.weights.validate()?;
    let (wd, wa, wb, rho) = opts.weights.parts();
    let mut acc = vec![f64::INFINITY; w.cells()];
    let mut back = vec![FROM_START; w.cells()];
    let mut prev_states: Vec<Option<C::State>> = Vec::new();
    let mut prev_range = (1usize, 0usize);
    for i in 0..w.n() {
        let (lo, hi) = w.range(i);
        let mut states: Vec<Option<C::State>> = Vec::with_capacity(hi - lo + 1);
        for j in lo..=hi {
            let k = w.index(i, j);
            if i == 0 && j == 0 {
                let s0 = cost.initial();
                acc[k] = cost.cost(&s0, 0, 0);
                states.push(Some(cost.extend(&s0, 0, 0)));
                continue;
            }
            let (plo, phi) = prev_range;
            let prev = |jj: usize| -> Option<(f64, &C::State)> {
                if i > 0 && jj >= plo && jj <= phi {
                    let e = acc[w.index(i - 1, jj)];
                    prev_states[jj - plo].as_ref().filter(|_| e.is_finite()).map(|s| (e, s))
                } else {
                    None
                }
            };
            // The candidates (accumulated cost, step weight, penalty, direction, state); the
            // direction is also the tie-break rank (diagonal, then A, then B).
            let left = if j > lo {
                states[j - 1 - lo].as_ref().map(|s| (acc[k - 1], s))
            } else {
                None
            };
            let cands = [
                (if j > 0 { prev(j - 1) } else { None }, wd, 0.0, FROM_DIAG),
                (prev(j), wa, rho, FROM_A),
                (left, wb, rho, FROM_B),
            ];
            // Each candidate's least possible total, from the cost's floor; evaluating the most
            // promising first lets the others be skipped when even their floor cannot beat
            // (or, ranked after, tie) the best so far. The winner is the one the plain
            // recursion picks: least total, ties to the lower rank.
            let mut order: [(f64, usize); 3] = [(f64::INFINITY, 0), (f64::INFINITY, 1), (f64::INFINITY, 2)];
            for (q, (cand, weight, extra, _)) in cands.iter().enumerate() {
                if let Some((e, s)) = cand {
                    order[q] = (e + weight * cost.floor(s) + extra, q);
                }
            }
            order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            // (total, direction, candidate): the winner's state is extended as it is, right
            // after its own evaluation (which a warm-started cost refines in place).
            let mut best: Option<(f64, u8, usize)> = None;
            for &(bound, q) in &order {
                let (cand, weight, extra, dir) = &cands[q];
                let Some((e, s)) = cand else { continue };
                if let Some(b) = &best {
                    if bound > b.0 || (bound == b.0 && *dir > b.1) {
                        continue;
                    }
                }
                let total = e + weight * cost.cost(s, i, j) + extra;
                let wins = best
                    .as_ref()
                    .is_none_or(|b| total < b.0 || (total == b.0 && *dir < b.1));
                if wins {
                    best = Some((total, *dir, q));
                }
            }
            let best = best.and_then(|(e, dir, q)| cands[q].0.map(|(_, s)| (e, dir, s)));
            match best {
                Some((e, dir, s)) => {
                    acc[k] = e;
                    back[k] = dir;
                    let next = cost.extend(s, i, j);
                    states.push(Some(next));
                }
                None => states.push(None),
            }
        }
        prev_states = states;
        prev_range = (lo, hi);
    }
    if opts.ends != Ends::Fixed {
        return Err(CoreError::InvalidOption(
            "excerpt search is not available for path-dependent costs".into(),
        ));
    }
    let path = backtrack(w, &back, (w.n() - 1, w.m() - 1));
    let mut costs = Vec::with_capacity(path.len());
    let mut s = cost.initial();
    for &(i, j) in &path {
        costs.push(cost.cost(&s, i, j));
        s = cost.extend(&s, i, j);
    }
    Ok(Alignment {
        path,
        costs,
        total: acc[w.cells() - 1],
    })
}
