//! Two-view geometry on image points: Hartley normalisation, the normalised eight-point
//! fundamental matrix, the Sampson distance and homographies.
//!
//! Convention used throughout viewsync: a correspondence is `a ↔ b` with `a` a point of view A
//! (the paper's primed coordinates, trajectory `I`) and `b` a point of view B. The fundamental
//! matrix satisfies `ãᵀ F b̃ = 0` for homogeneous `ã = (x', y', 1)`, `b̃ = (x, y, 1)`, so that its
//! row-major entries `f` solve `r · f = 0` with the observation row `r = ã ⊗ b̃` of eq. 5.
use crate::CoreError;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// A correspondence `a ↔ b` (view A, view B).
pub type Pair = ([f64; 2], [f64; 2]);

/// 9×9 matrices: moment matrices `MᵀM` of observation matrices.
pub type Matrix9 = SMatrix<f64, 9, 9>;

/// Relative tolerance below which eigenvalues of a moment matrix count as zero when checking
/// anchors: eigenvalues are squared singular values, so this is a singular-value ratio of 1e-7,
/// well above rounding (1e-16 relative) and well below any real configuration's spread.
const DEGENERATE_EIG_RATIO: f64 = 1e-14;

/// A similarity transform `p ↦ s·(p − c)`: Hartley's normalisation of one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalizer {
    /// Centroid subtracted.
    pub center: [f64; 2],
    /// Scale applied after centring.
    pub scale: f64,
}

impl Normalizer {
    /// The identity transform (for reproducing the paper literally, without normalisation).
    pub fn identity() -> Self {
        Self {
            center: [0.0, 0.0],
            scale: 1.0,
        }
    }

    /// Hartley's normalisation: zero mean and mean distance √2 from the origin, over the finite
    /// points given. Falls back to the identity scale when all points coincide.
    pub fn hartley<'a>(points: impl IntoIterator<Item = &'a [f64; 2]>) -> Self {
        let pts: Vec<[f64; 2]> = points
            .into_iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .copied()
            .collect();
        if pts.is_empty() {
            return Self::identity();
        }
        let n = pts.len() as f64;
        let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
        let mean_d = pts.iter().map(|p| (p[0] - cx).hypot(p[1] - cy)).sum::<f64>() / n;
        let scale = if mean_d > 0.0 {
            std::f64::consts::SQRT_2 / mean_d
        } else {
            1.0
        };
        Self {
            center: [cx, cy],
            scale,
        }
    }

    /// Applies the transform.
    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.center[0]) * self.scale,
            (p[1] - self.center[1]) * self.scale,
        ]
    }

    /// The transform as a 3×3 homogeneous matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = self.scale;
        Matrix3::new(s, 0.0, -s * self.center[0], 0.0, s, -s * self.center[1], 0.0, 0.0, 1.0)
    }
}

/// The observation row of eq. 5 for `a ↔ b`: `[x'x, x'y, x', y'x, y'y, y', x, y, 1]`.
#[inline]
pub fn epipolar_row(a: [f64; 2], b: [f64; 2]) -> [f64; 9] {
    let [xp, yp] = a;
    let [x, y] = b;
    [xp * x, xp * y, xp, yp * x, yp * y, yp, x, y, 1.0]
}

/// Adds `w · r rᵀ` to a moment matrix.
#[inline]
pub fn add_outer(m: &mut Matrix9, r: &[f64; 9], w: f64) {
    for c in 0..9 {
        let rc = w * r[c];
        for (rr, &rv) in r.iter().enumerate() {
            m[(rr, c)] += rc * rv;
        }
    }
}

/// The moment matrix `Σ r rᵀ` of the correspondences.
pub fn moment_matrix(pairs: &[([f64; 2], [f64; 2])]) -> Matrix9 {
    let mut m = Matrix9::zeros();
    for &(a, b) in pairs {
        add_outer(&mut m, &epipolar_row(a, b), 1.0);
    }
    m
}

/// How far (in median spreads of the anchors about their median) one anchor may lie: beyond,
/// it is a typo or an overflow, not a point of the scene.
pub(crate) const ANCHOR_OUT_OF_SCALE: f64 = 1e6;

/// Checks that anchors can define epipolar geometry: at least 8, no repeated point, not all on
/// one line in either view, and an observation matrix of rank ≥ 8 (which also rejects, e.g.,
/// a planar scene seen by two cameras).
pub fn validate_anchors(a: &[[f64; 2]], b: &[[f64; 2]]) -> Result<(), CoreError> {
    if a.len() != b.len() {
        return Err(CoreError::DegenerateAnchors(format!(
            "{} points in view A but {} in view B",
            a.len(),
            b.len()
        )));
    }
    if a.len() < 8 {
        return Err(CoreError::TooFewAnchors {
            needed: 8,
            got: a.len(),
        });
    }
    for (view, pts) in [("A", a), ("B", b)] {
        if let Some(p) = pts.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(CoreError::DegenerateAnchors(format!(
                "non-finite coordinate {p:?} in view {view}"
            )));
        }
        // One point far out of scale with the others (a typo, 1e308) would dominate the
        // normalisation and make the others look like one point: named for what it is.
        let median_of = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let center = [
            median_of(pts.iter().map(|p| p[0]).collect()),
            median_of(pts.iter().map(|p| p[1]).collect()),
        ];
        let off = |p: &[f64; 2]| (p[0] - center[0]).abs().max((p[1] - center[1]).abs());
        let spread = median_of(pts.iter().map(off).collect());
        if spread > 0.0 {
            if let Some(k) = pts.iter().position(|p| off(p) > ANCHOR_OUT_OF_SCALE * spread) {
                return Err(CoreError::DegenerateAnchors(format!(
                    "anchor {} ({:e}, {:e}) in view {view} is out of scale with the others (their median spread is {spread:.3e})",
                    k + 1,
                    pts[k][0],
                    pts[k][1]
                )));
            }
        }
        let norm = Normalizer::hartley(pts.iter());
        let q: Vec<[f64; 2]> = pts.iter().map(|&p| norm.apply(p)).collect();
        for i in 0..q.len() {
            for j in i + 1..q.len() {
                if (q[i][0] - q[j][0]).hypot(q[i][1] - q[j][1]) < 1e-9 {
                    return Err(CoreError::DegenerateAnchors(format!(
                        "anchors {} and {} are the same point in view {view}",
                        i + 1,
                        j + 1
                    )));
                }
            }
        }
        let (sxx, sxy, syy) = q.iter().fold((0.0, 0.0, 0.0), |(a, b, c), p| {
            (a + p[0] * p[0], b + p[0] * p[1], c + p[1] * p[1])
        });
        let tr = sxx + syy;
        let det = sxx * syy - sxy * sxy;
        if tr <= 0.0 || det / (tr * tr) < 1e-12 {
            return Err(CoreError::DegenerateAnchors(format!(
                "all anchors lie on one line in view {view}"
            )));
        }
    }
    let na = Normalizer::hartley(a.iter());
    let nb = Normalizer::hartley(b.iter());
    let pairs: Vec<_> = a.iter().zip(b).map(|(&p, &q)| (na.apply(p), nb.apply(q))).collect();
    let mut eig: Vec<f64> = moment_matrix(&pairs).symmetric_eigenvalues().iter().copied().collect();
    eig.sort_by(f64::total_cmp);
    if eig[1] <= DEGENERATE_EIG_RATIO * eig[8] {
        return Err(CoreError::DegenerateAnchors(
            "the anchor observation matrix has rank < 8 (e.g. all anchors on one plane, or too few distinct points)"
                .into(),
        ));
    }
    Ok(())
}

/// Anchors a homography maps within this fraction of their spread in B (RMS) lie on one plane
/// of the scene, up to the noise of clicking them (1–2 px on a 100–500 px spread: 0.3–2 %; a
/// test's floor points, 1.1 %): they fix a homography, and the epipolar geometry only through
/// their noise. Anchors through a scene's depth are far above (generated scenes: 19 % at least,
/// 60 seeds).
pub const COPLANAR_ANCHOR_FRACTION: f64 = 0.03;

/// The RMS transfer error of the best homography from A's anchors to B's, as a fraction of the
/// anchors' RMS spread in B (`None` with fewer than 5 anchors: 4 always fit one). Near 0: the
/// anchors lie on one plane of the scene ([`COPLANAR_ANCHOR_FRACTION`]), a degenerate geometry
/// that [`validate_anchors`] refuses only when it is exact.
///
/// ```
/// use viewsync_core::geometry::homography_residual;
/// let a: Vec<[f64; 2]> = (0..9).map(|k| [(k % 3) as f64 * 100.0, (k / 3) as f64 * 80.0 + (k * k) as f64]).collect();
/// let on_plane: Vec<[f64; 2]> = a.iter().map(|p| [2.0 * p[0] + 5.0, 1.5 * p[1] - 3.0]).collect();
/// assert!(homography_residual(&a, &on_plane).unwrap() < 1e-9);
/// ```
pub fn homography_residual(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 5 {
        return None;
    }
    let (na, nb) = (Normalizer::hartley(a.iter()), Normalizer::hartley(b.iter()));
    let (qa, qb): (Vec<[f64; 2]>, Vec<[f64; 2]>) = (
        a.iter().map(|&p| na.apply(p)).collect(),
        b.iter().map(|&p| nb.apply(p)).collect(),
    );
    // DLT: two rows per pair, h (row-major H) the null vector of their moment matrix.
    let mut m = Matrix9::zeros();
    for (p, q) in qa.iter().zip(&qb) {
        let (x, y, u, v) = (p[0], p[1], q[0], q[1]);
        add_outer(&mut m, &[x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u], 1.0);
        add_outer(&mut m, &[0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v], 1.0);
    }
    let h = smallest_eigenvector(&nalgebra::DMatrix::from_column_slice(9, 9, m.as_slice()));
    let h = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    // Transfer error in B's normalised units (RMS distance √2 from the centroid).
    let mut sum = 0.0;
    for (p, q) in qa.iter().zip(&qb) {
        let t = apply_homography(&h, *p);
        if !(t[0].is_finite() && t[1].is_finite()) {
            return Some(f64::INFINITY);
        }
        sum += (t[0] - q[0]).powi(2) + (t[1] - q[1]).powi(2);
    }
    Some((sum / a.len() as f64).sqrt() / std::f64::consts::SQRT_2)
}

/// Eigenvector of the smallest eigenvalue of a symmetric matrix.
fn smallest_eigenvector(m: &nalgebra::DMatrix<f64>) -> nalgebra::DVector<f64> {
    let eig = m.clone().symmetric_eigen();
    let k = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .map(|(k, _)| k)
        .unwrap_or(0);
    eig.eigenvectors.column(k).into_owned()
}

/// Projects a 3×3 matrix onto the nearest rank-2 matrix (Frobenius norm).
///
/// `F = U Σ Vᵀ`; removing the smallest singular component is `F (I − v₃v₃ᵀ)` with `v₃` the
/// eigenvector of the smallest eigenvalue of `FᵀF`. This avoids a 3×3 SVD of a nearly singular
/// matrix, where nalgebra's SVD has known accuracy problems.
pub fn enforce_rank2(f: &Matrix3<f64>) -> Matrix3<f64> {
    let ftf = f.transpose() * f;
    let v3 = smallest_eigenvector(&nalgebra::DMatrix::from_column_slice(3, 3, ftf.as_slice()));
    let v3 = Vector3::new(v3[0], v3[1], v3[2]);
    f * (Matrix3::identity() - v3 * v3.transpose())
}

/// The fundamental matrix from ≥ 8 correspondences `a ↔ b` by the normalised eight-point
/// algorithm (Hartley 1997): normalise each view, take `f` as the smallest eigenvector of the
/// 9×9 moment matrix, enforce rank 2, undo the normalisation (`F = T_aᵀ F̂ T_b`), unit
/// Frobenius norm. Satisfies `ãᵀ F b̃ ≈ 0`.
pub fn eight_point(pairs: &[([f64; 2], [f64; 2])]) -> Result<Matrix3<f64>, CoreError> {
    let (a, b): (Vec<_>, Vec<_>) = pairs.iter().copied().unzip();
    validate_anchors(&a, &b)?;
    Ok(eight_point_unchecked(pairs))
}

/// [`eight_point`] without the degeneracy checks (for robust estimators' minimal samples).
pub fn eight_point_unchecked(pairs: &[([f64; 2], [f64; 2])]) -> Matrix3<f64> {
    let na = Normalizer::hartley(pairs.iter().map(|p| &p.0));
    let nb = Normalizer::hartley(pairs.iter().map(|p| &p.1));
    let normed: Vec<_> = pairs.iter().map(|&(a, b)| (na.apply(a), nb.apply(b))).collect();
    let mm = moment_matrix(&normed);
    let f = smallest_eigenvector(&nalgebra::DMatrix::from_column_slice(9, 9, mm.as_slice()));
    let fhat = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    let fhat = enforce_rank2(&fhat);
    let f = na.matrix().transpose() * fhat * nb.matrix();
    let n = f.norm();
    if n > 0.0 {
        f / n
    } else {
        f
    }
}

/// Weighted normalised eight-point fit: `f` minimises `Σ w_k (ã_kᵀ F b̃_k)²` over unit `f` in
/// Hartley-normalised coordinates, rank 2 enforced, returned in the input coordinates with unit
/// Frobenius norm. Needs ≥ 8 pairs with non-zero weight in general position (not checked).
pub fn fit_fundamental_weighted(pairs: &[([f64; 2], [f64; 2])], weights: &[f64]) -> Matrix3<f64> {
    let na = Normalizer::hartley(pairs.iter().map(|p| &p.0));
    let nb = Normalizer::hartley(pairs.iter().map(|p| &p.1));
    fit_fundamental_normalized(pairs, weights, &na, &nb)
}

/// [`fit_fundamental_weighted`] with the pairs' Hartley normalisations given (they depend on the
/// points alone: a reweighting loop computes them once).
fn fit_fundamental_normalized(
    pairs: &[([f64; 2], [f64; 2])],
    weights: &[f64],
    na: &Normalizer,
    nb: &Normalizer,
) -> Matrix3<f64> {
    let mut mm = Matrix9::zeros();
    for (&(a, b), &w) in pairs.iter().zip(weights) {
        if w > 0.0 {
            add_outer(&mut mm, &epipolar_row(na.apply(a), nb.apply(b)), w);
        }
    }
    let f = smallest_eigenvector(&nalgebra::DMatrix::from_column_slice(9, 9, mm.as_slice()));
    let fhat = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    denormalized(&fhat, na, nb)
}

/// `f̂` of normalised coordinates made rank 2 and taken back to the input coordinates
/// (`F = T_aᵀ F̂ T_b`), unit Frobenius norm.
fn denormalized(fhat: &Matrix3<f64>, na: &Normalizer, nb: &Normalizer) -> Matrix3<f64> {
    let f = na.matrix().transpose() * enforce_rank2(fhat) * nb.matrix();
    let n = f.norm();
    if n > 0.0 {
        f / n
    } else {
        f
    }
}

/// [`fit_fundamental_weighted`] for screening many candidates (a long input's affine search):
/// the same least-squares F to rounding and up to its sign, without allocating (Hartley's
/// normalisation by `sqrt`, the moment matrix's upper triangle, a fixed-size eigensolver).
/// Non-finite points are skipped in the normalisation, as there.
pub fn fit_fundamental_fast(pairs: &[([f64; 2], [f64; 2])], weights: &[f64]) -> Matrix3<f64> {
    let normalizer = |pick: fn(&Pair) -> [f64; 2]| {
        let (mut cx, mut cy, mut k) = (0.0, 0.0, 0.0);
        for p in pairs.iter().map(pick).filter(|p| p[0].is_finite() && p[1].is_finite()) {
            cx += p[0];
            cy += p[1];
            k += 1.0;
        }
        if k == 0.0 {
            return Normalizer::identity();
        }
        let (cx, cy) = (cx / k, cy / k);
        let mean_d = pairs
            .iter()
            .map(pick)
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
            .sum::<f64>()
            / k;
        Normalizer {
            center: [cx, cy],
            scale: if mean_d > 0.0 {
                std::f64::consts::SQRT_2 / mean_d
            } else {
                1.0
            },
        }
    };
    let (na, nb) = (normalizer(|p| p.0), normalizer(|p| p.1));
    let mut upper = [0.0f64; 45];
    for (&(a, b), &w) in pairs.iter().zip(weights) {
        if w > 0.0 {
            let r = epipolar_row(na.apply(a), nb.apply(b));
            let mut k = 0;
            for i in 0..9 {
                let wi = w * r[i];
                for rj in &r[i..] {
                    upper[k] += wi * rj;
                    k += 1;
                }
            }
        }
    }
    let mut mm = Matrix9::zeros();
    let mut k = 0;
    for i in 0..9 {
        for j in i..9 {
            mm[(i, j)] = upper[k];
            mm[(j, i)] = upper[k];
            k += 1;
        }
    }
    let eig = mm.symmetric_eigen();
    let c = eig.eigenvalues.iamin();
    let f = eig.eigenvectors.column(c);
    let fhat = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    denormalized(&fhat, &na, &nb)
}

/// The camera model behind the epipolar geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CameraModel {
    /// Perspective cameras: a general rank-2 `F`, at least 8 correspondences.
    #[default]
    Perspective,
    /// Affine cameras (distant or zoomed): `F = [[0,0,a],[0,0,b],[c,d,e]]`, so the constraint is
    /// `a x' + b y' + c x + d y + e = 0`; at least 4 correspondences.
    Affine,
}

viewsync_types::choice_names!(
    CameraModel,
    "camera model",
    "perspective or affine",
    [
        ("perspective", CameraModel::Perspective),
        ("affine", CameraModel::Affine)
    ]
);

impl CameraModel {
    /// Correspondences needed to determine the geometry.
    pub fn min_points(self) -> usize {
        match self {
            CameraModel::Perspective => 8,
            CameraModel::Affine => 4,
        }
    }

    /// The weighted least-squares geometry of the model (no degeneracy checks).
    pub fn fit(self, pairs: &[Pair], weights: &[f64]) -> Matrix3<f64> {
        match self {
            CameraModel::Perspective => fit_fundamental_weighted(pairs, weights),
            CameraModel::Affine => fit_affine_weighted(pairs, weights),
        }
    }

    /// The geometry from anchors, checked (≥ `min_points`, not degenerate).
    pub fn from_anchors(self, pairs: &[Pair]) -> Result<Matrix3<f64>, CoreError> {
        match self {
            CameraModel::Perspective => eight_point(pairs),
            CameraModel::Affine => {
                let (a, b): (Vec<_>, Vec<_>) = pairs.iter().copied().unzip();
                validate_anchors_affine(&a, &b)?;
                Ok(fit_affine_weighted(pairs, &vec![1.0; pairs.len()]))
            }
        }
    }
}

/// Checks anchors for the affine model: at least 4, not all on one line in either view.
pub fn validate_anchors_affine(a: &[[f64; 2]], b: &[[f64; 2]]) -> Result<(), CoreError> {
    if a.len() < 4 || a.len() != b.len() {
        return Err(CoreError::TooFewAnchors {
            needed: 4,
            got: a.len().min(b.len()),
        });
    }
    for (view, pts) in [("A", a), ("B", b)] {
        let norm = Normalizer::hartley(pts.iter());
        let q: Vec<[f64; 2]> = pts.iter().map(|&p| norm.apply(p)).collect();
        let (sxx, sxy, syy) = q.iter().fold((0.0, 0.0, 0.0), |(a, b, c), p| {
            (a + p[0] * p[0], b + p[0] * p[1], c + p[1] * p[1])
        });
        let tr = sxx + syy;
        if tr <= 0.0 || (sxx * syy - sxy * sxy) / (tr * tr) < 1e-12 {
            return Err(CoreError::DegenerateAnchors(format!(
                "all anchors lie on one line in view {view}"
            )));
        }
    }
    Ok(())
}

/// The affine fundamental matrix by weighted orthogonal regression (the Gold Standard for affine
/// cameras, Hartley & Zisserman 14.2): with `z = (x', y', x, y)`, `n` is the smallest eigenvector
/// of the weighted covariance of `z` and `e = −n·z̄`.
pub fn fit_affine_weighted(pairs: &[Pair], weights: &[f64]) -> Matrix3<f64> {
    let mut wsum = 0.0;
    let mut mean = [0.0; 4];
    for (&(a, b), &w) in pairs.iter().zip(weights) {
        let z = [a[0], a[1], b[0], b[1]];
        for k in 0..4 {
            mean[k] += w * z[k];
        }
        wsum += w;
    }
    if wsum <= 0.0 {
        return Matrix3::zeros();
    }
    mean.iter_mut().for_each(|v| *v /= wsum);
    let mut c = nalgebra::DMatrix::<f64>::zeros(4, 4);
    for (&(a, b), &w) in pairs.iter().zip(weights) {
        let z = [a[0] - mean[0], a[1] - mean[1], b[0] - mean[2], b[1] - mean[3]];
        for r in 0..4 {
            for q in 0..4 {
                c[(r, q)] += w * z[r] * z[q];
            }
        }
    }
    let n = smallest_eigenvector(&c);
    let e = -(n[0] * mean[0] + n[1] * mean[1] + n[2] * mean[2] + n[3] * mean[3]);
    let f = Matrix3::new(0.0, 0.0, n[0], 0.0, 0.0, n[1], n[2], n[3], e);
    f / f.norm().max(1e-300)
}

/// Iterations of [`fit_fundamental_robust`]: the Sampson reweighting converges in a handful.
pub(crate) const IRLS_ITERATIONS: usize = 8;

/// Robust fundamental matrix by iteratively reweighted least squares.
///
/// Each iteration weighs pair `k` by `prior_k · ψ(d_k) / g_k`, where `d_k` is the Sampson
/// distance (pixels) under the previous estimate, `g_k` the squared gradient norm that turns
/// the algebraic residual into the Sampson distance (so the fit approximates the geometric
/// error, Torr & Murray), and `ψ(d) = 1 / (1 + (d/c)²)` the Cauchy weight with scale `c`
/// pixels, which makes gross outliers (tracker glitches) count for almost nothing; the second
/// half of the iterations drops pairs beyond `3c`.
/// Returns the estimate and the final per-pair Sampson distances.
pub fn fit_fundamental_robust(
    pairs: &[([f64; 2], [f64; 2])],
    prior: &[f64],
    init: Option<Matrix3<f64>>,
    scale_px: f64,
    model: CameraModel,
) -> (Matrix3<f64>, Vec<f64>) {
    // The normalisations depend on the points alone: computed once, not at every refit.
    let norms = (model == CameraModel::Perspective).then(|| {
        (
            Normalizer::hartley(pairs.iter().map(|p| &p.0)),
            Normalizer::hartley(pairs.iter().map(|p| &p.1)),
        )
    });
    let refit = |w: &[f64]| match &norms {
        Some((na, nb)) => fit_fundamental_normalized(pairs, w, na, nb),
        None => model.fit(pairs, w),
    };
    let mut f = init.unwrap_or_else(|| refit(prior));
    let c2 = (scale_px * scale_px).max(1e-12);
    let mut w = vec![0.0; pairs.len()];
    for it in 0..IRLS_ITERATIONS {
        // The last iterations drop pairs beyond 3 scales outright: Cauchy weights alone still
        // let many gross outliers pull the estimate by a fraction of a pixel.
        let hard = it >= IRLS_ITERATIONS / 2;
        let mut gsum = 0.0;
        let mut cnt = 0.0;
        let grads: Vec<f64> = pairs
            .iter()
            .map(|&(a, b)| {
                let g = sampson_gradient2(&f, a, b);
                gsum += g;
                cnt += 1.0;
                g
            })
            .collect();
        let gmean = if cnt > 0.0 { gsum / cnt } else { 1.0 };
        for k in 0..pairs.len() {
            let d = sampson(&f, pairs[k].0, pairs[k].1);
            // Gradients are floored at 1% of the mean: a pair near an epipole must not dominate.
            let psi = if hard && d * d > 9.0 * c2 {
                0.0
            } else {
                1.0 / (1.0 + d * d / c2)
            };
            w[k] = prior[k] * psi / grads[k].max(0.01 * gmean).max(1e-300);
        }
        if w.iter().filter(|&&x| x > 0.0).count() < model.min_points() {
            break;
        }
        f = refit(&w);
    }
    let d = pairs.iter().map(|&(a, b)| sampson(&f, a, b)).collect();
    (f, d)
}

/// `(Fb̃)₁² + (Fb̃)₂² + (Fᵀã)₁² + (Fᵀã)₂²`: the squared gradient of the epipolar residual.
pub fn sampson_gradient2(f: &Matrix3<f64>, a: [f64; 2], b: [f64; 2]) -> f64 {
    let fb = f * Vector3::new(b[0], b[1], 1.0);
    let fta = f.transpose() * Vector3::new(a[0], a[1], 1.0);
    fb[0] * fb[0] + fb[1] * fb[1] + fta[0] * fta[0] + fta[1] * fta[1]
}

/// `l = Fᵀã`: the epipolar line in B of A's point `a` (`l · b̃ = 0` on it), not normalised.
pub fn epipolar_line(f: &Matrix3<f64>, a: [f64; 2]) -> [f64; 3] {
    let l = f.transpose() * Vector3::new(a[0], a[1], 1.0);
    [l[0], l[1], l[2]]
}

/// The algebraic epipolar residual `ãᵀ F b̃`.
pub fn epipolar_residual(f: &Matrix3<f64>, a: [f64; 2], b: [f64; 2]) -> f64 {
    Vector3::new(a[0], a[1], 1.0).dot(&(f * Vector3::new(b[0], b[1], 1.0)))
}

/// Sampson's first-order geometric distance (in the images' units) of `a ↔ b` to the
/// epipolar constraint `ãᵀ F b̃ = 0`:
/// `d = |ãᵀFb̃| / √((Fb̃)₁² + (Fb̃)₂² + (Fᵀã)₁² + (Fᵀã)₂²)`.
pub fn sampson(f: &Matrix3<f64>, a: [f64; 2], b: [f64; 2]) -> f64 {
    let ah = Vector3::new(a[0], a[1], 1.0);
    sampson_with(f, &ah, &(f.transpose() * ah), b)
}

/// [`sampson`] with A's side given: `ah = ã` and `fta = Fᵀã` (as `f.transpose() * ah`), for
/// many points of B against one of A. The same value bit for bit.
#[inline]
pub fn sampson_with(f: &Matrix3<f64>, ah: &Vector3<f64>, fta: &Vector3<f64>, b: [f64; 2]) -> f64 {
    let bh = Vector3::new(b[0], b[1], 1.0);
    let fb = f * bh;
    let e = ah.dot(&fb);
    let den = fb[0] * fb[0] + fb[1] * fb[1] + fta[0] * fta[0] + fta[1] * fta[1];
    if den > 0.0 {
        e.abs() / den.sqrt()
    } else {
        e.abs()
    }
}

/// Applies a homography to an image point.
pub fn apply_homography(h: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let v = h * Vector3::new(p[0], p[1], 1.0);
    [v[0] / v[2], v[1] / v[2]]
}

/// The projection matrix `K [R | t]` of a pinhole camera at `center` looking at `target`:
/// focal length `focal` (pixels), principal point `principal`, image `x` right and `y` down,
/// turned by `roll` (radians) about the viewing direction; world `z` is up (world `x` when
/// looking straight down or up).
///
/// The one camera of viewsync's generated cases and tests.
///
/// ```
/// use viewsync_core::geometry::{look_at, project};
/// let p = look_at([0.0, -5.0, 0.0], [0.0; 3], 800.0, [320.0, 240.0], 0.0);
/// let c = project(&p, [0.0; 3]);
/// assert!((c[0] - 320.0).abs() < 1e-9 && (c[1] - 240.0).abs() < 1e-9);
/// ```
pub fn look_at(
    center: [f64; 3],
    target: [f64; 3],
    focal: f64,
    principal: [f64; 2],
    roll: f64,
) -> nalgebra::Matrix3x4<f64> {
    let center = Vector3::new(center[0], center[1], center[2]);
    let target = Vector3::new(target[0], target[1], target[2]);
    let fwd = (target - center).normalize();
    let up = if fwd.cross(&Vector3::z()).norm() < 1e-6 {
        Vector3::x()
    } else {
        Vector3::z()
    };
    let right0 = fwd.cross(&up).normalize();
    let down0 = fwd.cross(&right0);
    let (s, c) = roll.sin_cos();
    let right = right0 * c + down0 * s;
    let down = -right0 * s + down0 * c;
    let r = Matrix3::from_rows(&[right.transpose(), down.transpose(), fwd.transpose()]);
    let t = -r * center;
    let k = Matrix3::new(focal, 0.0, principal[0], 0.0, focal, principal[1], 0.0, 0.0, 1.0);
    let mut rt = nalgebra::Matrix3x4::zeros();
    rt.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    rt.set_column(3, &t);
    k * rt
}

/// The image of the 3-D point `x` under the projection matrix `p`.
pub fn project(p: &nalgebra::Matrix3x4<f64>, x: [f64; 3]) -> [f64; 2] {
    let v = p * nalgebra::Vector4::new(x[0], x[1], x[2], 1.0);
    [v[0] / v[2], v[1] / v[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3x4;

    /// A camera on a circle looking at the origin.
    pub(crate) fn camera(yaw: f64, dist: f64, f: f64) -> Matrix3x4<f64> {
        let (s, c) = yaw.sin_cos();
        look_at([dist * c, dist * s, 0.3], [0.0; 3], f, [320.0, 240.0], 0.0)
    }

    fn scene() -> Vec<[f64; 3]> {
        (0..20)
            .map(|k| {
                let t = k as f64;
                [(t * 1.3).sin(), (t * 0.7).cos(), (t * 2.1).sin() * 0.8]
            })
            .collect()
    }

    #[test]
    fn eight_point_matches_known_camera_pair() {
        let pa = camera(0.2, 6.0, 800.0);
        let pb = camera(1.4, 5.0, 700.0);
        let pts = scene();
        let pairs: Vec<_> = pts.iter().map(|&x| (project(&pa, x), project(&pb, x))).collect();
        let f = eight_point(&pairs[..10]).unwrap();
        // Held-out points satisfy the epipolar constraint to rounding.
        for &(a, b) in &pairs[10..] {
            assert!(sampson(&f, a, b) < 1e-6, "sampson {}", sampson(&f, a, b));
        }
        // And F is rank 2: F e_b = 0 for the epipole.
        let det = f.determinant();
        assert!(det.abs() < 1e-10, "det {det}");
        // A point moved 5 px off its epipolar line (along the line's normal) is ~5 px away in
        // Sampson terms (in one image only, so the first-order distance is slightly below 5).
        let (a, b) = pairs[12];
        let l = f * Vector3::new(b[0], b[1], 1.0);
        let nrm = l[0].hypot(l[1]);
        let moved = [a[0] + 5.0 * l[0] / nrm, a[1] + 5.0 * l[1] / nrm];
        let d = sampson(&f, moved, b);
        assert!(d > 2.5 && d < 5.01, "moved point should be ~5 px off the line: {d}");
    }

    #[test]
    fn robust_fit_ignores_outliers() {
        let pa = camera(0.2, 6.0, 800.0);
        let pb = camera(1.4, 5.0, 700.0);
        let pts: Vec<[f64; 3]> = (0..60)
            .map(|k| {
                let t = k as f64;
                [(t * 1.3).sin(), (t * 0.7).cos(), (t * 2.1).sin() * 0.8]
            })
            .collect();
        let mut pairs: Vec<_> = pts.iter().map(|&x| (project(&pa, x), project(&pb, x))).collect();
        let truth = eight_point(&pairs).unwrap();
        // A fifth of the pairs are gross outliers (a tracker on the wrong limb).
        for k in (0..60).step_by(5) {
            pairs[k].1[0] += 40.0 + k as f64;
            pairs[k].1[1] -= 25.0;
        }
        let plain = fit_fundamental_weighted(&pairs, &vec![1.0; 60]);
        let (robust, d) = fit_fundamental_robust(&pairs, &vec![1.0; 60], None, 2.0, CameraModel::Perspective);
        let clean: Vec<_> = pts.iter().map(|&x| (project(&pa, x), project(&pb, x))).collect();
        let err = |f: &Matrix3<f64>| clean.iter().map(|&(a, b)| sampson(f, a, b)).fold(0.0, f64::max);
        assert!(err(&robust) < 0.05, "robust F off by {} px", err(&robust));
        assert!(
            err(&plain) > 10.0 * err(&robust),
            "plain {} robust {}",
            err(&plain),
            err(&robust)
        );
        assert!(d[5] > 5.0 && d[1] < 0.05);
        let _ = truth;
    }

    /// The screen's fast fit is the weighted fit, to rounding and up to the sign.
    #[test]
    fn the_fast_fit_is_the_weighted_fit() {
        let pa = camera(0.2, 6.0, 800.0);
        let pb = camera(1.4, 5.0, 700.0);
        for seed in 0..20u32 {
            let pairs: Vec<_> = scene()
                .iter()
                .enumerate()
                .map(|(k, &x)| {
                    let (a, mut b) = (project(&pa, x), project(&pb, x));
                    let j = ((k as u32 * 7 + seed * 13) % 11) as f64 - 5.0;
                    b[0] += 0.3 * j;
                    b[1] -= 0.2 * j * (seed as f64 / 10.0);
                    (a, b)
                })
                .collect();
            let w: Vec<f64> = (0..pairs.len())
                .map(|k| {
                    if (k as u32 + seed).is_multiple_of(9) {
                        0.0
                    } else {
                        0.2 + ((k as u32 * seed) % 5) as f64
                    }
                })
                .collect();
            let (plain, fast) = (fit_fundamental_weighted(&pairs, &w), fit_fundamental_fast(&pairs, &w));
            let d = (plain - fast).norm().min((plain + fast).norm());
            assert!(d < 1e-9, "seed {seed}: {d}");
        }
    }

    /// The robust fit's normalisations, computed once, give the F of the plain loop that
    /// normalises at every refit, bit for bit.
    #[test]
    fn robust_fit_equals_the_loop_that_normalises_every_refit() {
        let pa = camera(0.2, 6.0, 800.0);
        let pb = camera(1.4, 5.0, 700.0);
        let mut pairs: Vec<_> = scene().iter().map(|&x| (project(&pa, x), project(&pb, x))).collect();
        for (k, p) in pairs.iter_mut().enumerate() {
            p.1[0] += if k % 7 == 0 { 30.0 } else { 0.3 * (k as f64).sin() };
        }
        let prior: Vec<f64> = (0..pairs.len()).map(|k| 0.5 + (k % 3) as f64 / 4.0).collect();
        for model in [CameraModel::Perspective, CameraModel::Affine] {
            // The reference: the loop as written before, every refit through `model.fit`.
            let c2: f64 = 1.5f64 * 1.5;
            let mut f = model.fit(&pairs, &prior);
            for it in 0..IRLS_ITERATIONS {
                let hard = it >= IRLS_ITERATIONS / 2;
                let g: Vec<f64> = pairs.iter().map(|&(a, b)| sampson_gradient2(&f, a, b)).collect();
                let gmean = g.iter().sum::<f64>() / g.len() as f64;
                let w: Vec<f64> = (0..pairs.len())
                    .map(|k| {
                        let d = sampson(&f, pairs[k].0, pairs[k].1);
                        let psi = if hard && d * d > 9.0 * c2 {
                            0.0
                        } else {
                            1.0 / (1.0 + d * d / c2)
                        };
                        prior[k] * psi / g[k].max(0.01 * gmean).max(1e-300)
                    })
                    .collect();
                f = model.fit(&pairs, &w);
            }
            let (fast, _) = fit_fundamental_robust(&pairs, &prior, None, 1.5, model);
            assert_eq!(fast, f, "{model:?}");
        }
    }

    #[test]
    fn affine_fit_matches_affine_cameras() {
        // Two affine cameras: x = M X + t.
        let ma = nalgebra::Matrix2x3::new(300.0, 20.0, -40.0, 10.0, -280.0, 60.0);
        let mb = nalgebra::Matrix2x3::new(150.0, 250.0, 30.0, -30.0, 40.0, -290.0);
        let proj = |m: &nalgebra::Matrix2x3<f64>, x: [f64; 3]| {
            let v = m * Vector3::new(x[0], x[1], x[2]);
            [v[0] + 320.0, v[1] + 240.0]
        };
        let pts: Vec<[f64; 3]> = (0..20)
            .map(|k| {
                let t = k as f64;
                [(t * 1.3).sin(), (t * 0.7).cos(), (t * 2.1).sin()]
            })
            .collect();
        let pairs: Vec<Pair> = pts.iter().map(|&x| (proj(&ma, x), proj(&mb, x))).collect();
        let f = CameraModel::Affine.from_anchors(&pairs[..4]).unwrap();
        for &(a, b) in &pairs[4..] {
            assert!(sampson(&f, a, b) < 1e-6, "{}", sampson(&f, a, b));
        }
        assert!(CameraModel::Affine.from_anchors(&pairs[..3]).is_err());
    }

    #[test]
    fn rank2_projection_is_idempotent_and_rank2() {
        let m = Matrix3::new(1.0, 2.0, 3.0, 0.5, -1.0, 2.0, 4.0, 0.1, 1.0);
        let r = enforce_rank2(&m);
        assert!(r.determinant().abs() < 1e-10);
        let rr = enforce_rank2(&r);
        assert!((rr - r).norm() < 1e-10);
    }

    #[test]
    fn degenerate_anchors_are_rejected() {
        let a: Vec<[f64; 2]> = (0..8).map(|k| [k as f64, 2.0 * k as f64 + 1.0]).collect();
        let b: Vec<[f64; 2]> = (0..8).map(|k| [k as f64 * 1.5, (k * k) as f64]).collect();
        assert!(matches!(validate_anchors(&a, &b), Err(CoreError::DegenerateAnchors(_))));
        let pa = camera(0.2, 6.0, 800.0);
        let pb = camera(1.4, 5.0, 700.0);
        let mut pairs: Vec<_> = scene().iter().map(|&x| (project(&pa, x), project(&pb, x))).collect();
        pairs.truncate(8);
        pairs[3] = pairs[2];
        let (a, b): (Vec<_>, Vec<_>) = pairs.into_iter().unzip();
        let err = validate_anchors(&a, &b).unwrap_err();
        assert!(err.to_string().contains("same point"), "{err}");
        // One anchor of 1e308 is named as out of scale, not as two others being one point.
        let mut far = a.clone();
        far[0] = [1e308, far[0][1]];
        let err = validate_anchors(&far, &b).unwrap_err().to_string();
        assert!(err.contains("anchor 1") && err.contains("out of scale"), "{err}");
        assert!(matches!(
            validate_anchors(&a[..7], &b[..7]),
            Err(CoreError::TooFewAnchors { .. })
        ));
        // Coplanar scene: rank < 8.
        let planar: Vec<[f64; 3]> = (0..10)
            .map(|k| [(k as f64).sin(), (k as f64 * 0.3).cos(), 0.0])
            .collect();
        let (a, b): (Vec<_>, Vec<_>) = planar.iter().map(|&x| (project(&pa, x), project(&pb, x))).unzip();
        assert!(validate_anchors(&a, &b).is_err());
    }
}
