//! The blocked engine that runs row blocks on several threads.
#[allow(unused_imports)]
use super::*;
use crate::par::Par;

/// Rows whose costs [`dtw_parallel`] evaluates at once: enough work per task to keep the
/// threads busy, and a bounded buffer (rows × window width) whatever the problem size.
pub(crate) const PARALLEL_BLOCK_ROWS: usize = 64;

/// [`dtw`] with the local costs of each block of rows evaluated in parallel (rayon's pool; set
/// its size with `RAYON_NUM_THREADS` or a global pool). The recursion itself is sequential; the
/// result is identical to [`dtw`].
pub fn dtw_parallel(cost: &impl LocalCost, opts: &DtwOptions) -> Result<Alignment, CoreError> {
    if let Some(r) = beyond_memory(cost, opts) {
        return r;
    }
    if let Some(r) = dtw_wavefront(cost, opts) {
        return r;
    }
    dtw_blocks(cost, opts, PARALLEL_BLOCK_ROWS, true)
}

/// [`dtw`] on one thread for [`Par::Seq`], [`dtw_parallel`] in the pool of `par` otherwise: the
/// same result either way.
pub fn dtw_with(cost: &impl LocalCost, opts: &DtwOptions, par: Par) -> Result<Alignment, CoreError> {
    match par {
        Par::Seq => dtw(cost, opts),
        Par::Rayon(_) => par.install(|| dtw_parallel(cost, opts)),
    }
}

/// The recursion over `opts.window`, with the costs of `block` rows evaluated at a time (in
/// parallel when `block > 1`).
pub(super) fn dtw_blocks<C: LocalCost + ?Sized>(
    cost: &C,
    opts: &DtwOptions,
    block: usize,
    parallel: bool,
) -> Result<Alignment, CoreError> {
    let fill = |i: usize, out: &mut [f64]| cost.row(i, opts.window.range(i).0, out);
    use rayon::prelude::*;
    let w = &opts.window;
    check_shape(cost.shape(), w)?;
    opts.weights.validate()?;
    let (wd, wa, wb, rho) = opts.weights.parts();
    if opts.ends != Ends::Fixed && w.cells() != w.n() * w.m() {
        return Err(CoreError::InvalidOption(
            "an excerpt search needs the full DTW window (no band)".into(),
        ));
    }

    let (n, m) = (w.n(), w.m());
    // Two rows of accumulated cost, full width and offset by one (index j + 1; index 0 is the
    // column before the first, always ∞), so the recursion reads its predecessors without
    // range checks; only the back-pointers are kept for every cell.
    let mut prev = vec![f64::INFINITY; m + 1];
    let mut cur = vec![f64::INFINITY; m + 1];
    // The range each buffer last held, to reset what the new row does not overwrite.
    let mut cur_held = (1usize, 0usize);
    let mut prev_held = (1usize, 0usize);
    let mut last_col = vec![f64::INFINITY; if opts.ends == Ends::BExcerpt { n } else { 0 }];
    let mut back = vec![FROM_START; w.cells()];
    let mut scratch: Vec<Vec<f64>> = (0..INTERLEAVE).map(|_| vec![f64::INFINITY; m + 1]).collect();
    let mut buf: Vec<f64> = Vec::new();
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + block.max(1)).min(n);
        let (base, len) = (w.offsets[r0], w.offsets[r1] - w.offsets[r0]);
        buf.clear();
        buf.resize(len, 0.0);
        // Split the block's buffer into its rows and fill them.
        let mut rows: Vec<(usize, &mut [f64])> = Vec::with_capacity(r1 - r0);
        let mut rest = &mut buf[..];
        for i in r0..r1 {
            let (row, tail) = rest.split_at_mut(w.offsets[i + 1] - w.offsets[i]);
            rows.push((i, row));
            rest = tail;
        }
        if parallel {
            rows.into_par_iter().for_each(|(i, row)| fill(i, row));
        } else {
            rows.into_iter().for_each(|(i, row)| fill(i, row));
        }
        let mut i = r0;
        while i < r1 {
            // Full rows, several at a time: their recursions run interleaved (see `rows_interleaved`).
            if i >= 1
                && i + INTERLEAVE <= r1
                && opts.ends != Ends::BExcerpt
                && (i..i + INTERLEAVE).all(|r| w.range(r) == (0, m - 1))
            {
                let cbase = w.offsets[i];
                let backs = &mut back[cbase..cbase + INTERLEAVE * m];
                let costs = &buf[cbase - base..cbase - base + INTERLEAVE * m];
                rows_interleaved(
                    &prev,
                    &mut scratch,
                    |k, j| costs[k * m + j],
                    backs,
                    m,
                    (wd, wa, wb, rho),
                );
                // The last of them becomes the previous row; the other buffer may hold anything.
                std::mem::swap(&mut prev, &mut scratch[INTERLEAVE - 1]);
                prev_held = (0, m - 1);
                cur_held = (0, m - 1);
                if !last_col.is_empty() {
                    for (k, s) in scratch[..INTERLEAVE - 1].iter().enumerate() {
                        last_col[i + k] = s[m];
                    }
                    last_col[i + INTERLEAVE - 1] = prev[m];
                }
                i += INTERLEAVE;
                continue;
            }
            let (lo, hi) = w.range(i);
            let cbase = w.offsets[i];
            let row = &buf[cbase - base..cbase - base + (hi - lo + 1)];
            let backs = &mut back[cbase..cbase + row.len()];
            // Clear what this buffer held two rows ago outside the new range, and the cell
            // before the range (read as the left neighbour of the first cell).
            for j in cur_held.0..=cur_held.1 {
                if j < lo || j > hi {
                    cur[j + 1] = f64::INFINITY;
                }
            }
            cur[lo] = f64::INFINITY;
            let fresh_row = i == 0 && opts.ends != Ends::BExcerpt;
            if fresh_row {
                // Row 0: (0, 0) starts the path (or, for an A excerpt, every cell may).
                let mut left = f64::INFINITY;
                for (q, &c) in row.iter().enumerate() {
                    let j = lo + q;
                    let e = if j == 0 || opts.ends == Ends::AExcerpt {
                        backs[q] = FROM_START;
                        c
                    } else {
                        backs[q] = FROM_B;
                        left + wb * c + rho
                    };
                    cur[j + 1] = e;
                    left = e;
                }
            } else {
                let mut left = f64::INFINITY;
                let mut start = 0;
                if lo == 0 && opts.ends == Ends::BExcerpt {
                    // A B excerpt may start at any frame of A.
                    cur[1] = row[0];
                    backs[0] = FROM_START;
                    left = row[0];
                    start = 1;
                }
                // The hot loop: predecessors prev[j] (diagonal) and prev[j + 1] (from A).
                let p = &prev[lo + start..=hi + 1];
                let out = &mut cur[lo + start + 1..=hi + 1];
                for (((pp, o), &c), bk) in p
                    .windows(2)
                    .zip(out.iter_mut())
                    .zip(&row[start..])
                    .zip(&mut backs[start..])
                {
                    let (e, dir) = best_step(pp[0] + wd * c, pp[1] + wa * c + rho, left + wb * c + rho);
                    *o = e;
                    *bk = dir;
                    left = e;
                }
            }
            if !last_col.is_empty() && hi == m - 1 {
                last_col[i] = cur[m];
            }
            cur_held = (lo, hi);
            std::mem::swap(&mut prev, &mut cur);
            std::mem::swap(&mut prev_held, &mut cur_held);
            i += 1;
        }
        r0 = r1;
    }
    // `prev` now holds the last row.
    let end = match opts.ends {
        Ends::Fixed => (n - 1, m - 1),
        Ends::BExcerpt => (
            (0..n)
                .min_by(|&x, &y| last_col[x].total_cmp(&last_col[y]))
                .unwrap_or(n - 1),
            m - 1,
        ),
        Ends::AExcerpt => (
            n - 1,
            (0..m)
                .min_by(|&x, &y| prev[x + 1].total_cmp(&prev[y + 1]))
                .unwrap_or(m - 1),
        ),
    };
    let total = match opts.ends {
        Ends::BExcerpt => last_col[end.0],
        _ => prev[end.1 + 1],
    };
    let path = backtrack(w, &back, end);
    let costs = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    Ok(Alignment { path, costs, total })
}
