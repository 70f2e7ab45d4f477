//! Warping paths and per-frame mappings, in the tracks' frame numbers.

/// One step of a warping path, in the tracks' frame numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathRow {
    /// Frame of A.
    pub frame_a: i64,
    /// Frame of B.
    pub frame_b: i64,
    /// Local cost of the step.
    pub cost: f64,
}

/// A per-frame mapping from A's frames to (fractional) times in B.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mapping {
    /// Frames of A, increasing.
    pub frame_a: Vec<i64>,
    /// The corresponding time in B, in frames.
    pub frame_b: Vec<f64>,
}

impl Mapping {
    /// The per-A-frame mapping of a path: the mean B frame over the path's cells at each A frame.
    pub fn from_rows(rows: &[PathRow]) -> Mapping {
        let mut m = Mapping::default();
        let mut k = 0;
        while k < rows.len() {
            let fa = rows[k].frame_a;
            let (mut sum, mut cnt) = (0.0, 0.0);
            while k < rows.len() && rows[k].frame_a == fa {
                sum += rows[k].frame_b as f64;
                cnt += 1.0;
                k += 1;
            }
            m.frame_a.push(fa);
            m.frame_b.push(sum / cnt);
        }
        m
    }

    /// Number of frames mapped.
    pub fn len(&self) -> usize {
        self.frame_a.len()
    }

    /// True when nothing is mapped.
    pub fn is_empty(&self) -> bool {
        self.frame_a.is_empty()
    }
}
