//! Fixed-size 9×9 kernels for the warm-started eq. 6 solve, where nalgebra's generic
//! factorisations cost more than the arithmetic (its LU and triangular solves were half of
//! [`crate::rank::WarmRankCost`]'s time; this LDLᵀ and its solve take ~110 ns together). The
//! references are nalgebra's `cholesky()` and `lu().solve()`; a property test compares them.
use crate::geometry::Matrix9;

/// `m − σI = L D Lᵀ` for a symmetric 9×9 `m` (its lower triangle is read), `L` unit lower
/// triangular, kept with `D⁻¹`.
#[derive(Debug, Clone)]
pub struct Ldlt9 {
    l: [[f64; 9]; 9],
    inv_d: [f64; 9],
}

/// The factorisation of `m − shift·I` when every pivot is positive (the matrix is positive
/// definite: no eigenvalue of `m` at or below `shift`), `None` otherwise. Divisions instead of
/// Cholesky's square roots: the pivots form a chain, and a division is the shorter step.
#[inline(always)]
pub fn ldlt9(m: &Matrix9, shift: f64) -> Option<Ldlt9> {
    factor9::<true>(m, shift)
}

/// `m − shift·I = L D Lᵀ` with pivots of either sign (`None` only on a zero or non-finite
/// pivot): unpivoted, so possibly inaccurate on an indefinite matrix, which is all inverse
/// iteration needs (its direction, not its accuracy, matters; the caller certifies the result).
#[inline(always)]
pub fn ldlt9_indefinite(m: &Matrix9, shift: f64) -> Option<Ldlt9> {
    factor9::<false>(m, shift)
}

#[inline(always)]
fn factor9<const POSITIVE: bool>(m: &Matrix9, shift: f64) -> Option<Ldlt9> {
    let mut l = [[0.0f64; 9]; 9];
    // ld[j][k] = L[j][k]·D[k], reused by every row below j.
    let mut ld = [[0.0f64; 9]; 9];
    let mut inv_d = [0.0f64; 9];
    for j in 0..9 {
        let mut d = m[(j, j)] - shift;
        for k in 0..j {
            d -= l[j][k] * ld[j][k];
        }
        let usable = if POSITIVE { d > 0.0 } else { d != 0.0 };
        if !(usable && d.is_finite()) {
            return None;
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        l[j][j] = 1.0;
        for i in j + 1..9 {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * ld[j][k];
            }
            ld[i][j] = s;
            l[i][j] = s * inv;
        }
    }
    Some(Ldlt9 { l, inv_d })
}

impl Ldlt9 {
    /// `x = (L D Lᵀ)⁻¹ b`.
    #[inline(always)]
    pub fn solve(&self, b: &[f64; 9]) -> [f64; 9] {
        let l = &self.l;
        let mut y = *b;
        for i in 0..9 {
            for k in 0..i {
                y[i] -= l[i][k] * y[k];
            }
        }
        for i in 0..9 {
            y[i] *= self.inv_d[i];
        }
        for i in (0..9).rev() {
            for k in i + 1..9 {
                y[i] -= l[k][i] * y[k];
            }
        }
        y
    }
}

/// Whether the symmetric `m` is positive definite (the reference is nalgebra's
/// `cholesky().is_some()`).
#[inline]
pub fn positive_definite9(m: &Matrix9) -> bool {
    ldlt9(m, 0.0).is_some()
}
