//! The eq. 5 cost: one rank-k update of the anchors' moment matrix and a 9×9 eigen solve per cell.
#[allow(unused_imports)]
use super::*;

/// Eq. 5: `dist(i, j) = σ₉([anchor rows; rows of frame i ↔ frame j])`, path-independent.
///
/// Coordinates are used as given: normalise them first (see [`normalize_problem`]).
#[derive(Debug, Clone)]
pub struct RankCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    pub(super) anchors: Matrix9,
}

impl<'a> RankCost<'a> {
    /// The cost with anchors `anchors_a[k] ↔ anchors_b[k]` (may be empty for many-point frames).
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        Ok(Self {
            a,
            b,
            anchors: anchor_moments(anchors_a, anchors_b),
        })
    }
}

pub(super) fn anchor_moments(anchors_a: &[[f64; 2]], anchors_b: &[[f64; 2]]) -> Matrix9 {
    let pairs: Vec<_> = anchors_a.iter().copied().zip(anchors_b.iter().copied()).collect();
    moment_matrix(&pairs)
}

impl LocalCost for RankCost<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        let mut m = self.anchors;
        add_frame_rows(&mut m, self.a, self.b, i, j);
        sigma_min(&m)
    }
}
