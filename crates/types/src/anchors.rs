//! Static correspondences between two views.
use crate::TypesError;

/// Anchor correspondences `a[k] ↔ b[k]`: the one shape anchors have in viewsync.
///
/// [`Anchors::new`] checks that both sides have as many points and that every coordinate is
/// finite; how many a method needs and whether they are degenerate is the geometry's business
/// (the pipeline checks it for the camera model in use).
///
/// ```
/// use viewsync_types::Anchors;
/// let an = Anchors::new(vec![[0.0, 0.0]], vec![[1.0, 1.0]]).unwrap();
/// assert_eq!(an.pairs().next(), Some(([0.0, 0.0], [1.0, 1.0])));
/// ```
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Anchors {
    /// Points in view A.
    pub a: Vec<[f64; 2]>,
    /// Points in view B.
    pub b: Vec<[f64; 2]>,
}

impl Anchors {
    /// Anchors, checked: as many in A as in B, every coordinate finite.
    pub fn new(a: Vec<[f64; 2]>, b: Vec<[f64; 2]>) -> Result<Self, TypesError> {
        if a.len() != b.len() {
            return Err(TypesError::Shape {
                what: "anchors of view B",
                expected: a.len(),
                found: b.len(),
            });
        }
        if let Some(v) = a.iter().chain(&b).flatten().find(|v| !v.is_finite()) {
            return Err(TypesError::Invalid(format!("anchor coordinate {v} is not finite")));
        }
        Ok(Self { a, b })
    }

    /// Number of correspondences.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// The correspondences as `(a, b)` pairs.
    pub fn pairs(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.a.iter().copied().zip(self.b.iter().copied())
    }
}
