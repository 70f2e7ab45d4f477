//! 3-D motion of named points (motion capture).

/// 3-D positions of named points over frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Number of frames.
    pub n_frames: usize,
    /// Point names in file order.
    pub points: Vec<String>,
    /// `n_frames × points.len()` positions, frame-major.
    pub xyz: Vec<[f64; 3]>,
}

impl Motion {
    /// Position of point `p` at frame `f`.
    pub fn at(&self, f: usize, p: usize) -> [f64; 3] {
        self.xyz[f * self.points.len() + p]
    }
}
