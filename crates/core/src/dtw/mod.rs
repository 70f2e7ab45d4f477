//! Dynamic time warping over a window, for path-independent and path-dependent costs.
//!
//! The accumulated cost is (sec. 2.2 of the paper, with optional step weights `w` and an
//! additive penalty `ρ` on non-diagonal steps, both 1 and 0 in the paper):
//!
//! ```text
//! E(0, 0) = d(0, 0)
//! E(i, j) = min{ E(i−1, j−1) + w_d·d(i, j),
//!                E(i−1, j)   + w_a·d(i, j) + ρ,     (A advances, B waits)
//!                E(i, j−1)   + w_b·d(i, j) + ρ }    (B advances, A waits)
//! ```
//!
//! and the path is traced back from `(n−1, m−1)`. Ties prefer the diagonal step, so a sequence
//! aligned with itself gives the diagonal. Only cells inside a [`Window`] are evaluated; time and
//! memory are O(cells in the window).
use crate::cost::{LocalCost, PathCost};
use crate::CoreError;

/// Step weights and the temporal prior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepWeights {
    /// Weight of the local cost on a diagonal step (1, 1).
    pub diagonal: f64,
    /// Weight on a step (1, 0): A advances while B waits.
    pub a_step: f64,
    /// Weight on a step (0, 1): B advances while A waits.
    pub b_step: f64,
    /// Additive penalty on each non-diagonal step.
    pub penalty: f64,
}

impl Default for StepWeights {
    /// The paper's DTW: all weights 1, no penalty.
    fn default() -> Self {
        Self {
            diagonal: 1.0,
            a_step: 1.0,
            b_step: 1.0,
            penalty: 0.0,
        }
    }
}

impl StepWeights {
    /// `(diagonal, a_step, b_step, penalty)`, for the recursions.
    pub fn parts(&self) -> (f64, f64, f64, f64) {
        (self.diagonal, self.a_step, self.b_step, self.penalty)
    }

    fn validate(&self) -> Result<(), CoreError> {
        for (name, v) in [
            ("diagonal", self.diagonal),
            ("a_step", self.a_step),
            ("b_step", self.b_step),
            ("penalty", self.penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::InvalidOption(format!(
                    "step weight {name} must be finite and >= 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// Where a path may start and end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ends {
    /// From `(0, 0)` to `(n−1, m−1)`: both sequences cover the same motion.
    #[default]
    Fixed,
    /// B is an excerpt of A (subsequence DTW): from `(i₀, 0)` to `(i₁, m−1)` for any `i₀ ≤ i₁`.
    BExcerpt,
    /// A is an excerpt of B: from `(0, j₀)` to `(n−1, j₁)`.
    AExcerpt,
}

impl Ends {
    /// The ends of an excerpt search between `n` frames of A and `m` of B: the shorter sequence
    /// is the excerpt.
    pub fn excerpt(n: usize, m: usize) -> Ends {
        if m <= n {
            Ends::BExcerpt
        } else {
            Ends::AExcerpt
        }
    }
}

/// DTW options: where to look and how steps are weighted.
#[derive(Debug, Clone, PartialEq)]
pub struct DtwOptions {
    /// The cells DTW may visit.
    pub window: Window,
    /// Step weights.
    pub weights: StepWeights,
    /// Where paths start and end.
    pub ends: Ends,
}

impl DtwOptions {
    /// Unconstrained DTW with the paper's weights.
    ///
    /// # Panics
    /// When `n` or `m` is 0 (a programming error: sequences are checked non-empty before).
    pub fn full(n: usize, m: usize) -> Self {
        Self {
            window: Window::full(n, m).expect("non-empty sequences"),
            weights: StepWeights::default(),
            ends: Ends::Fixed,
        }
    }
}

/// A warping path with its costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// Cells `(i, j)`, from `(0, 0)` to `(n−1, m−1)`, each step (1,0), (0,1) or (1,1).
    pub path: Vec<(usize, usize)>,
    /// The local cost of each path cell (for a path-dependent cost, given the path before it).
    pub costs: Vec<f64>,
    /// The accumulated cost `E(n−1, m−1)`.
    pub total: f64,
}

pub(super) const FROM_START: u8 = 0;
pub(super) const FROM_DIAG: u8 = 1;
pub(super) const FROM_A: u8 = 2; // from (i-1, j)
pub(super) const FROM_B: u8 = 3; // from (i, j-1)

pub(super) fn check_shape(shape: (usize, usize), window: &Window) -> Result<(), CoreError> {
    if shape != (window.n(), window.m()) {
        return Err(CoreError::InvalidWindow(format!(
            "window is {}x{} but the cost is {}x{}",
            window.n(),
            window.m(),
            shape.0,
            shape.1
        )));
    }
    Ok(())
}

/// Picks the best predecessor: `(accumulated, direction)`, preferring the diagonal on ties.
#[inline]
pub(super) fn best_step(diag: f64, from_a: f64, from_b: f64) -> (f64, u8) {
    let mut best = (diag, FROM_DIAG);
    if from_a < best.0 {
        best = (from_a, FROM_A);
    }
    if from_b < best.0 {
        best = (from_b, FROM_B);
    }
    best
}

pub(super) fn backtrack(window: &Window, back: &[u8], end: (usize, usize)) -> Vec<(usize, usize)> {
    backtrack_by(|i, j| window.index(i, j), back, end)
}

/// The path into `end` following the back-pointers, `index` placing cell `(i, j)` in `back`.
pub(super) fn backtrack_by(
    index: impl Fn(usize, usize) -> usize,
    back: &[u8],
    end: (usize, usize),
) -> Vec<(usize, usize)> {
    let (mut i, mut j) = end;
    let mut path = vec![(i, j)];
    loop {
        match back[index(i, j)] {
            FROM_DIAG => {
                i -= 1;
                j -= 1;
            }
            FROM_A => i -= 1,
            FROM_B => j -= 1,
            _ => break,
        }
        path.push((i, j));
    }
    path.reverse();
    path
}

mod window;
pub use window::*;
mod rows;
pub use rows::*;
mod wavefront;
#[allow(unused_imports)]
use wavefront::*;
mod parallel;
pub use parallel::*;
mod path_dependent;
pub use path_dependent::*;
mod reference;
pub use reference::*;
mod hirschberg;
pub use hirschberg::*;
