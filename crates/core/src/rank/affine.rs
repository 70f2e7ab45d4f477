//! The affine camera's rank cost on rows [x', y', x, y, 1].
#[allow(unused_imports)]
use super::*;

/// 5×5 moment matrices of the affine observation rows.
pub type Matrix5 = nalgebra::SMatrix<f64, 5, 5>;

/// The affine observation row `[x', y', x, y, 1]` of `a ↔ b` (affine cameras: the constraint is
/// linear in the coordinates).
#[inline]
pub fn affine_row(a: [f64; 2], b: [f64; 2]) -> [f64; 5] {
    [a[0], a[1], b[0], b[1], 1.0]
}

/// The rank cost for affine cameras (`--camera affine`): `σ₅` of the stacked affine rows of the
/// anchors (≥ 4) and the candidate frame pair. Zero when the pair is consistent with the affine
/// epipolar geometry of the anchors.
#[derive(Debug, Clone)]
pub struct AffineRankCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    anchors: Matrix5,
}

pub(super) fn add_outer5(m: &mut Matrix5, r: &[f64; 5], w: f64) {
    for c in 0..5 {
        for q in 0..5 {
            m[(q, c)] += w * r[c] * r[q];
        }
    }
}

impl<'a> AffineRankCost<'a> {
    /// The cost with anchors `anchors_a[k] ↔ anchors_b[k]`.
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        let mut m = Matrix5::zeros();
        for (&p, &q) in anchors_a.iter().zip(anchors_b) {
            add_outer5(&mut m, &affine_row(p, q), 1.0);
        }
        Ok(Self { a, b, anchors: m })
    }
}

impl LocalCost for AffineRankCost<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        let mut m = self.anchors;
        Sequence::for_each_shared(self.a, self.b, i, j, |p, q, w| add_outer5(&mut m, &affine_row(p, q), w));
        m.symmetric_eigenvalues().min().max(0.0).sqrt()
    }
}

/// Plain reference of [`AffineRankCost`]: stacked rows, smallest singular value.
pub fn affine_rank_cost_reference(rows: &[([f64; 2], [f64; 2], f64)]) -> f64 {
    let n = rows.len().max(5);
    let mut m = DMatrix::<f64>::zeros(n, 5);
    for (r, &(a, b, w)) in rows.iter().enumerate() {
        let row = affine_row(a, b);
        for c in 0..5 {
            m[(r, c)] = row[c] * w.sqrt();
        }
    }
    m.singular_values().min()
}
