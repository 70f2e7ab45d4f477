//! The units of a view's coordinates, taken out.
//!
//! The default method's noise floors, truncations and its confidence are scales in pixels of
//! a typical view (a detector's noise of a pixel or two against a performer a few hundred
//! pixels wide). Coordinates in other units — normalised to 0..1 as MediaPipe and COCO tools
//! give them, millimetres, or pixels of a 4K camera far from the scene — would make those
//! scales mean something else. Each view is therefore mapped to *working pixels* first:
//!
//! ```text
//! x_w = (x − c) · s,   s = WORKING_SPREAD_PX / spread
//! ```
//!
//! where `c` is the view's median point (coordinate-wise, over every frame and point) and
//! `spread` the median distance of the points from it. Scaling or translating a view's
//! coordinates changes `c` and `spread` with them and leaves `x_w` the same (to rounding), so
//! the method's result does not depend on the units. Both are robust: up to half the values
//! may be gross errors.
//!
//! ```
//! use viewsync_core::{seq::Sequence, units::{ViewUnits, WORKING_SPREAD_PX}};
//! let pts: Vec<[f64; 2]> = (0..50).map(|k| [k as f64, (k * k % 7) as f64]).collect();
//! let px = Sequence::single_point(&pts);
//! let mm = px.map_coords(|p| [0.25 * p[0] + 1e6, 0.25 * p[1] - 3.0]);
//! let (u, v) = (ViewUnits::of(&px, &[]).unwrap(), ViewUnits::of(&mm, &[]).unwrap());
//! let (a, b) = (u.apply(&px), v.apply(&mm));
//! for (p, q) in a.coords().iter().zip(b.coords()) {
//!     assert!((p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6);
//! }
//! assert!((v.spread() / u.spread() - 0.25).abs() < 1e-12);
//! assert!((u.scale * u.spread() - WORKING_SPREAD_PX).abs() < 1e-9);
//! ```
use crate::seq::Sequence;
use crate::stats::median;
use thiserror::Error;

/// The spread (median distance from the median point) a view has in working pixels: about
/// that of the generated cases the method's pixel scales were measured on (docs/eval.md,
/// "Units").
pub const WORKING_SPREAD_PX: f64 = 50.0;

/// Below this spread relative to the distance of the view from the origin, the coordinates'
/// differences are lost to rounding (an f64 holds about 16 digits; this keeps 6 of them for the
/// motion).
pub(crate) const MIN_RELATIVE_SPREAD: f64 = 1e-10;

/// Why a view's units cannot be taken out.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum UnitsError {
    /// The view has no finite coordinate.
    #[error("no coordinate is given (every point is missing)")]
    Missing,
    /// Every point is at one place: there is no scale to measure.
    #[error("every point is at the same place ({x}, {y}): the coordinates have no scale")]
    NoSpread {
        /// Where.
        x: f64,
        /// Where.
        y: f64,
    },
    /// The coordinates lie so far from the origin against their spread that their differences
    /// are rounding, or so far that they overflow.
    #[error(
        "the coordinates' spread ({spread:e}) is lost in their magnitude ({magnitude:e}): they cannot be computed with"
    )]
    OutOfScale {
        /// The spread.
        spread: f64,
        /// The median point's distance from the origin.
        magnitude: f64,
    },
}

/// One view's units: working coordinates are `(x − center) · scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewUnits {
    /// The view's median point, in its own units.
    pub center: [f64; 2],
    /// Working pixels per unit of the view.
    pub scale: f64,
}

impl ViewUnits {
    /// Measures a view's units from its track and anchors (the anchors are mapped with the
    /// view; they do not enter the measure, so that their number does not move the scale).
    pub fn of(seq: &Sequence, anchors: &[[f64; 2]]) -> Result<ViewUnits, UnitsError> {
        let pts: Vec<[f64; 2]> = seq
            .coords()
            .iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        if pts.is_empty() {
            return Err(UnitsError::Missing);
        }
        let xs: Vec<f64> = pts.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p[1]).collect();
        let c = [
            median(&xs).ok_or(UnitsError::Missing)?,
            median(&ys).ok_or(UnitsError::Missing)?,
        ];
        // hypot and halved differences keep the measure finite up to f64's largest values.
        let d: Vec<f64> = pts
            .iter()
            .map(|p| 2.0 * (p[0] / 2.0 - c[0] / 2.0).hypot(p[1] / 2.0 - c[1] / 2.0))
            .collect();
        let mut spread = median(&d).unwrap_or(0.0);
        if spread == 0.0 {
            // More than half the values at the median point (a point resting most of the
            // time): the mean distance still measures the motion.
            spread = d.iter().sum::<f64>() / d.len() as f64;
        }
        let magnitude = c[0].hypot(c[1]);
        if spread == 0.0 {
            return Err(UnitsError::NoSpread { x: c[0], y: c[1] });
        }
        let scale = WORKING_SPREAD_PX / spread;
        let fits = |p: &[f64; 2]| ((p[0] - c[0]) * scale).is_finite() && ((p[1] - c[1]) * scale).is_finite();
        if !spread.is_finite()
            || !scale.is_finite()
            || spread < MIN_RELATIVE_SPREAD * magnitude
            || !pts.iter().chain(anchors).all(fits)
        {
            return Err(UnitsError::OutOfScale { spread, magnitude });
        }
        Ok(ViewUnits { center: c, scale })
    }

    /// The view's spread in its own units.
    pub fn spread(&self) -> f64 {
        WORKING_SPREAD_PX / self.scale
    }

    /// A point in working pixels.
    pub fn to_working(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.center[0]) * self.scale,
            (p[1] - self.center[1]) * self.scale,
        ]
    }

    /// A sequence in working pixels.
    pub fn apply(&self, seq: &Sequence) -> Sequence {
        seq.map_coords(|p| self.to_working(p))
    }

    /// The homogeneous map from the view's coordinates to working pixels.
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let s = self.scale;
        nalgebra::Matrix3::new(s, 0.0, -s * self.center[0], 0.0, s, -s * self.center[1], 0.0, 0.0, 1.0)
    }
}

/// A fundamental matrix `ãᵀ F b̃ = 0` between working pixels, in the views' own units (unit
/// Frobenius norm, sign as given).
pub fn f_to_units(f_working: &nalgebra::Matrix3<f64>, a: &ViewUnits, b: &ViewUnits) -> nalgebra::Matrix3<f64> {
    let f = a.matrix().transpose() * f_working * b.matrix();
    let n = f.norm();
    if n > 0.0 && n.is_finite() {
        f / n
    } else {
        f
    }
}

/// A distance in working pixels, in the two views' units (their geometric mean: pixels for
/// two views in pixels of about the same size).
pub fn distance_to_units(d_working: f64, a: &ViewUnits, b: &ViewUnits) -> f64 {
    d_working / (a.scale.sqrt() * b.scale.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(pts: &[[f64; 2]]) -> Sequence {
        Sequence::single_point(pts)
    }

    #[test]
    fn the_working_coordinates_do_not_depend_on_the_units() {
        let pts: Vec<[f64; 2]> = (0..97)
            .map(|k| {
                [
                    300.0 + 80.0 * (k as f64 * 0.1).sin(),
                    200.0 + 40.0 * (k as f64 * 0.07).cos(),
                ]
            })
            .collect();
        let base = seq(&pts);
        let w0 = ViewUnits::of(&base, &[]).unwrap().apply(&base);
        for (k, t) in [
            (1.0 / 640.0, 0.0),
            (1000.0, 0.0),
            (1e6, 0.0),
            (1.0, 1e6),
            (1e-3, -5e4),
            (1e300 / 640.0, 0.0),
        ] {
            let s = base.map_coords(|p| [k * p[0] + t, k * p[1] + t]);
            let w = ViewUnits::of(&s, &[]).unwrap().apply(&s);
            for (p, q) in w0.coords().iter().zip(w.coords()) {
                assert!(
                    (p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6,
                    "×{k} +{t}: {p:?} {q:?}"
                );
            }
        }
    }

    #[test]
    fn robust_to_a_minority_of_gross_errors() {
        let mut pts: Vec<[f64; 2]> = (0..100).map(|k| [k as f64, 0.0]).collect();
        let clean = ViewUnits::of(&seq(&pts), &[]).unwrap();
        for p in pts.iter_mut().step_by(5) {
            *p = [1e9, -1e9];
        }
        let dirty = ViewUnits::of(&seq(&pts), &[]).unwrap();
        assert!((dirty.spread() / clean.spread() - 1.0).abs() < 0.3);
    }

    #[test]
    fn a_point_resting_most_of_the_time_still_has_a_scale() {
        let mut pts = vec![[5.0, 5.0]; 80];
        pts.extend((0..20).map(|k| [5.0 + k as f64, 5.0]));
        let u = ViewUnits::of(&seq(&pts), &[]).unwrap();
        assert!(u.spread() > 0.0 && u.spread().is_finite());
    }

    #[test]
    fn refuses_what_has_no_scale() {
        assert_eq!(ViewUnits::of(&seq(&[[f64::NAN; 2]; 4]), &[]), Err(UnitsError::Missing));
        assert!(matches!(
            ViewUnits::of(&seq(&[[3.0, 4.0]; 10]), &[]),
            Err(UnitsError::NoSpread { .. })
        ));
        let far = seq(&[[1e12, 0.0], [1e12 + 1e-4, 0.0], [1e12, 1e-4]]);
        assert!(matches!(ViewUnits::of(&far, &[]), Err(UnitsError::OutOfScale { .. })));
        // Values near f64's largest have a scale while their differences from the median point
        // stay finite, and none when they overflow.
        let huge = seq(&[[1e308, 0.0], [-1e308, 0.0], [0.0, 0.0]]);
        assert!(ViewUnits::of(&huge, &[]).is_ok());
        let over = seq(&[[1.7e308, 0.0], [-1.7e308, 0.0], [-1.7e308, 0.0]]);
        assert!(matches!(ViewUnits::of(&over, &[]), Err(UnitsError::OutOfScale { .. })));
        // An anchor far beyond the track's scale overflows in working pixels.
        let ok = seq(&[[0.0, 0.0], [1e-300, 0.0], [0.0, 1e-300]]);
        assert!(matches!(
            ViewUnits::of(&ok, &[[1e300, 0.0]]),
            Err(UnitsError::OutOfScale { .. })
        ));
    }

    #[test]
    fn f_back_in_the_views_units_holds_the_same_correspondences() {
        let a = ViewUnits {
            center: [300.0, 200.0],
            scale: 0.5,
        };
        let b = ViewUnits {
            center: [-4.0, 7.0],
            scale: 80.0,
        };
        let fw = nalgebra::Matrix3::new(0.1, -0.3, 0.2, 0.5, 0.05, -0.7, -0.2, 0.6, 0.01);
        let f = f_to_units(&fw, &a, &b);
        let (pa, pb) = ([310.0, 190.0], [-3.9, 7.2]);
        let (wa, wb) = (a.to_working(pa), b.to_working(pb));
        let lhs_w = nalgebra::Vector3::new(wa[0], wa[1], 1.0).dot(&(fw * nalgebra::Vector3::new(wb[0], wb[1], 1.0)));
        let lhs = nalgebra::Vector3::new(pa[0], pa[1], 1.0).dot(&(f * nalgebra::Vector3::new(pb[0], pb[1], 1.0)));
        let n = (a.matrix().transpose() * fw * b.matrix()).norm();
        assert!((lhs * n - lhs_w).abs() < 1e-9 * lhs_w.abs().max(1.0));
        assert!((f.norm() - 1.0).abs() < 1e-12);
    }
}
