//! The alignment pipeline behind `viewsync align`.
//!
//! Points are paired by name (every point present in both tracks); each view is
//! Hartley-normalised (unless switched off); the method's local cost is built on the normalised
//! coordinates and DTW (optionally inside a band, or coarse-to-fine over the temporal pyramid)
//! finds the path.
use crate::AppError;
use viewsync_core::cost::{Euclidean, LocalCost, SampsonCost};
use viewsync_core::dtw::{dtw, dtw_path_dependent, Alignment, DtwOptions, Ends, StepWeights, Window};
use viewsync_core::geometry::{CameraModel, Matrix9};
use viewsync_core::linear::{best_linear, linear_path, LinearWarp};
use viewsync_core::pyramid::{coarse_to_fine, resample_sequence};
use viewsync_core::rank::{normalize_problem, path_moments, AccumulatedRankCost, RankCost};
use viewsync_core::seq::Sequence;
use viewsync_io::anchors::Anchors;
use viewsync_io::path::{Mapping, PathRow};
use viewsync_io::track::Track;

/// The local cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The paper's rank constraint, σ₉ of the observation matrix (eq. 5, or eq. 6 with
    /// `accumulate`).
    Rank,
    /// Euclidean distance of raw coordinates (not view-invariant).
    Euclidean,
    /// Sampson distance to the epipolar geometry of F estimated from the anchors.
    Fmatrix,
    /// The best linear warp `a·i + b` under the rank cost.
    Linear,
    /// Beyond the paper: DTW on a robust sub-frame epipolar cost with the geometry re-estimated
    /// from the path until it stops changing, a temporal prior, and sub-frame timing; works
    /// without anchors when frames have several points. The default.
    Epipolar,
}

impl Method {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rank => "rank",
            Method::Euclidean => "euclidean",
            Method::Fmatrix => "fmatrix",
            Method::Linear => "linear",
            Method::Epipolar => "epipolar",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "rank" => Method::Rank,
            "euclidean" => Method::Euclidean,
            "fmatrix" => Method::Fmatrix,
            "linear" => Method::Linear,
            "epipolar" => Method::Epipolar,
            _ => return None,
        })
    }
}

/// How to align.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignOptions {
    /// The local cost.
    pub method: Method,
    /// Hartley-normalise each view (off reproduces the paper literally).
    pub normalize: bool,
    /// Eq. 6: accumulate the rows of the pairs matched on the path (rank only).
    pub accumulate: bool,
    /// Pyramid levels (1 = no pyramid).
    pub pyramid: usize,
    /// Radius (frames) around the propagated path at each finer level.
    pub pyramid_radius: usize,
    /// Seed eq. 6's `M_P` with the coarser level's matches (sec. 2.3 step 3).
    pub pyramid_seed: bool,
    /// Sakoe–Chiba band radius in frames of B (no pyramid only).
    pub band: Option<f64>,
    /// Step weights and penalty.
    pub weights: StepWeights,
    /// Temporal prior of `epipolar`: penalty `κ c²` per non-diagonal step (`c` = noise scale).
    pub prior: f64,
    /// Partial overlap: the shorter track is an excerpt of the longer (open begin and end).
    pub subsequence: bool,
    /// Moving camera: subtract this static point's track from every other point of its view.
    pub stabilize: Option<String>,
    /// Camera model: perspective (8-point geometry) or affine (distant or zoomed cameras).
    pub camera: CameraModel,
    /// `epipolar`: the smooth warp (a prior on changes of tempo) in place of the DTW path on
    /// noisy tracks (`false` keeps DTW's path, the `+dtw` label).
    pub smooth_warp: bool,
}

/// The rank cost of the camera model (eq. 5, or its affine form on rows `[x', y', x, y, 1]`);
/// with one point per frame and anchors, the secular-equation kernel ([`FastRankCost`], the same
/// values to rounding, ~50× faster).
///
/// [`FastRankCost`]: viewsync_core::rank::FastRankCost
pub fn rank_cost<'a>(
    a: &'a Sequence,
    b: &'a Sequence,
    anchors_a: &[[f64; 2]],
    anchors_b: &[[f64; 2]],
    camera: CameraModel,
) -> Result<Box<dyn LocalCost + 'a>, AppError> {
    Ok(match camera {
        CameraModel::Perspective if a.n_points() == 1 && anchors_a.len() >= 8 => {
            Box::new(viewsync_core::rank::FastRankCost::new(a, b, anchors_a, anchors_b)?)
        }
        CameraModel::Perspective => Box::new(RankCost::new(a, b, anchors_a, anchors_b)?),
        CameraModel::Affine => Box::new(viewsync_core::rank::AffineRankCost::new(a, b, anchors_a, anchors_b)?),
    })
}

/// The path's ends for an excerpt search: the shorter sequence is the excerpt.
pub fn excerpt_ends(n: usize, m: usize) -> Ends {
    if m <= n {
        Ends::BExcerpt
    } else {
        Ends::AExcerpt
    }
}

/// The pyramid's default search radius: two frames either side of the propagated path absorbs
/// the factor-2 rounding and one frame of coarse error.
pub const DEFAULT_PYRAMID_RADIUS: usize = 2;

impl Default for AlignOptions {
    /// The project's default: `epipolar` (see the README's evaluation table for why).
    fn default() -> Self {
        Self {
            method: Method::Epipolar,
            normalize: true,
            accumulate: false,
            pyramid: 1,
            pyramid_radius: DEFAULT_PYRAMID_RADIUS,
            pyramid_seed: false,
            band: None,
            weights: StepWeights::default(),
            prior: viewsync_core::epipolar::DEFAULT_PENALTY,
            subsequence: false,
            stabilize: None,
            camera: CameraModel::Perspective,
            smooth_warp: true,
        }
    }
}

impl AlignOptions {
    /// A short label for tables ("rank+eq6+pyr3").
    pub fn label(&self) -> String {
        let mut s = self.method.name().to_string();
        if self.method == Method::Rank || self.method == Method::Linear {
            if self.accumulate {
                s.push_str("+eq6");
            }
            if !self.normalize {
                s.push_str("+raw");
            }
        }
        if self.pyramid > 1 {
            s.push_str(&format!("+pyr{}", self.pyramid));
            if self.pyramid_seed {
                s.push_str("seed");
            }
        }
        if let Some(b) = self.band {
            s.push_str(&format!("+band{b}"));
        }
        if self.subsequence {
            s.push_str("+subseq");
        }
        if let Some(p) = &self.stabilize {
            s.push_str(&format!("+stabilize:{p}"));
        }
        if self.camera == CameraModel::Affine {
            s.push_str("+affine");
        }
        if self.method == Method::Epipolar && self.prior != viewsync_core::epipolar::DEFAULT_PENALTY {
            s.push_str(&format!("+prior{}", self.prior));
        }
        if self.method == Method::Epipolar && !self.smooth_warp {
            s.push_str("+dtw");
        }
        s
    }
}

/// The result of an alignment.
#[derive(Debug, Clone)]
pub struct AlignOutput {
    /// Options used.
    pub options: AlignOptions,
    /// The path in frame indices, with local costs and total.
    pub alignment: Alignment,
    /// The path in the tracks' frame numbers.
    pub rows: Vec<PathRow>,
    /// Points used (shared by both tracks).
    pub points: Vec<String>,
    /// Frames of A and B.
    pub shape: (usize, usize),
    /// The linear warp, for `linear`.
    pub linear: Option<LinearWarp>,
    /// The per-frame mapping A → B: sub-frame for `epipolar`, else the mean B frame over the
    /// path's cells of each A frame.
    pub mapping: Mapping,
    /// The estimated geometry, for `epipolar`.
    pub geometry: Option<Geometry>,
    /// With `subsequence`: where the excerpt lies in the longer sequence.
    pub excerpt: Option<Excerpt>,
}

/// Where an excerpt lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excerpt {
    /// True when B is the excerpt (it lies in A); false when A lies in B.
    pub b_in_a: bool,
    /// First (fractional) frame of the longer sequence that the excerpt shows.
    pub start: f64,
    /// Last (fractional) frame.
    pub end: f64,
}

/// Frames at each end of an excerpt fitted by a line to extrapolate where it begins and ends.
const EXCERPT_FIT_FRAMES: usize = 6;

/// Locates an excerpt from a mapping A → B (frame numbers).
///
/// When A lies in B its ends are the mapping's ends. When B lies in A, the mapping's first and
/// last stretches are fitted by lines `t = α + β·i` and solved for B's first and last frames:
/// the DTW path's free ends stop where the costs stop improving, which noise shifts by a frame
/// or two, while the fitted lines use the sub-frame timing of several frames.
pub fn locate_excerpt(mapping: &Mapping, b_first: f64, b_last: f64, b_in_a: bool) -> Option<Excerpt> {
    let (fa, fb) = (&mapping.frame_a, &mapping.frame_b);
    if fa.is_empty() {
        return None;
    }
    if !b_in_a {
        return Some(Excerpt {
            b_in_a,
            start: fb[0],
            end: fb[fb.len() - 1],
        });
    }
    let inner: Vec<(f64, f64)> = fa
        .iter()
        .zip(fb)
        .map(|(&a, &b)| (a as f64, b))
        .filter(|&(_, b)| b > b_first + 0.5 && b < b_last - 0.5)
        .collect();
    let fit = |pts: &[(f64, f64)], target: f64| -> Option<f64> {
        if pts.len() < 2 {
            return None;
        }
        let k = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / k,
            pts.iter().map(|p| p.1).sum::<f64>() / k,
        );
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let beta = sxy / sxx;
        (beta > 1e-6).then(|| mx + (target - my) / beta)
    };
    let k = EXCERPT_FIT_FRAMES.min(inner.len());
    let first_row = fa[0] as f64;
    let last_row = fa[fa.len() - 1] as f64;
    let start = fit(&inner[..k], b_first)
        .unwrap_or(first_row)
        .clamp(first_row - 3.0, last_row);
    let end = fit(&inner[inner.len() - k..], b_last)
        .unwrap_or(last_row)
        .clamp(start, last_row + 3.0);
    Some(Excerpt { b_in_a, start, end })
}

/// What `epipolar` estimated besides the path.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The fundamental matrix, pixels, `ãᵀ F b̃ = 0` (a in A, b in B), unit Frobenius norm.
    pub f: nalgebra::Matrix3<f64>,
    /// Fraction of the path's point pairs within 3 noise scales of their epipolar lines.
    pub inlier_ratio: f64,
    /// Estimated noise scale, px.
    pub scale_px: f64,
    /// Scale of the DTW cost (residuals at integer frames), px.
    pub cell_scale_px: f64,
    /// Alternations until the path stopped changing.
    pub iterations: usize,
    /// Overall confidence in 0..1: the inlier ratio discounted when the residual scale is large
    /// against the image (`exp(−(c / 5 px)²)`): a path with most pairs well inside a few pixels of
    /// their epipolar lines is trustworthy.
    pub confidence: f64,
    /// Mean truncated (at 6 px) squared Sampson distance of the path's point pairs and the
    /// anchors under F: how well one epipolar geometry explains the whole alignment, comparable
    /// between alignments (recognition ranks by it).
    pub objective: f64,
}

impl AlignOutput {
    /// The one-line summary printed by `viewsync align`.
    pub fn summary(&self) -> String {
        let al = &self.alignment;
        let mean = al.costs.iter().sum::<f64>() / al.costs.len().max(1) as f64;
        let mut s = format!(
            "method={} frames_a={} frames_b={} points={} path_length={} total_cost={:.6e} mean_step_cost={:.6e}",
            self.options.label(),
            self.shape.0,
            self.shape.1,
            self.points.len(),
            al.path.len(),
            al.total,
            mean
        );
        if let Some(w) = self.linear {
            s.push_str(&format!(" slope={:.4} offset={:.2}", w.a, w.b));
        }
        if let Some(e) = &self.excerpt {
            let (which, other) = if e.b_in_a { ("B", "A") } else { ("A", "B") };
            s.push_str(&format!(
                " excerpt={which} starts_at_{other}_frame={:.2} ends_at_{other}_frame={:.2}",
                e.start, e.end
            ));
        }
        if let Some(g) = &self.geometry {
            let f: Vec<String> = g.f.transpose().iter().map(|v| format!("{v:.6e}")).collect();
            s.push_str(&format!(
                " inlier_ratio={:.3} noise_scale_px={:.3} iterations={} confidence={:.3} F=[{}]",
                g.inlier_ratio,
                g.scale_px,
                g.iterations,
                g.confidence,
                f.join(",")
            ));
        }
        s
    }
}

/// The paired, normalised problem.
pub struct Prepared {
    /// A (points shared with B, in A's order), normalised.
    pub a: Sequence,
    /// B, same points, normalised.
    pub b: Sequence,
    /// A in pixels.
    pub a_px: Sequence,
    /// B in pixels.
    pub b_px: Sequence,
    /// Anchors in view A, normalised.
    pub anchors_a: Vec<[f64; 2]>,
    /// Anchors in view B, normalised.
    pub anchors_b: Vec<[f64; 2]>,
    /// Anchors in pixels (for F).
    pub anchors_px: Option<Anchors>,
    /// Shared point names.
    pub points: Vec<String>,
}

fn subset(track: &Track, idx: &[usize]) -> Sequence {
    let np = track.points.len();
    let mut coords = Vec::with_capacity(track.len() * idx.len());
    let mut weights = Vec::with_capacity(track.len() * idx.len());
    for f in 0..track.len() {
        for &p in idx {
            coords.push(track.coords[f * np + p]);
            weights.push(track.confidence.as_ref().map_or(1.0, |c| c[f * np + p]));
        }
    }
    Sequence::new(idx.len(), coords, Some(weights)).expect("consistent sizes")
}

/// Pairs the tracks by point name and normalises them.
pub fn prepare(a: &Track, b: &Track, anchors: Option<&Anchors>, normalize: bool) -> Result<Prepared, AppError> {
    let mut ia = Vec::new();
    let mut ib = Vec::new();
    let mut names = Vec::new();
    for (k, name) in a.points.iter().enumerate() {
        if let Some(q) = b.point_index(name) {
            ia.push(k);
            ib.push(q);
            names.push(name.clone());
        }
    }
    if names.is_empty() {
        return Err(AppError::Input(format!(
            "the tracks share no point name: A has {}, B has {}",
            list(&a.points),
            list(&b.points)
        )));
    }
    let a_px = subset(a, &ia);
    let b_px = subset(b, &ib);
    let (aa, ab) = anchors.map_or((&[][..], &[][..]), |an| (&an.a[..], &an.b[..]));
    let p = normalize_problem(&a_px, &b_px, aa, ab, normalize);
    Ok(Prepared {
        a: p.a,
        b: p.b,
        a_px,
        b_px,
        anchors_a: p.anchors_a,
        anchors_b: p.anchors_b,
        anchors_px: anchors.cloned(),
        points: names,
    })
}

fn list(v: &[String]) -> String {
    let mut s: Vec<String> = v.iter().take(6).map(|p| format!("'{p}'")).collect();
    if v.len() > 6 {
        s.push(format!("… ({} in all)", v.len()));
    }
    s.join(", ")
}

/// A stabilised track and its anchors.
pub type Stabilized = (Track, Option<Vec<[f64; 2]>>);

/// The paper's moving-camera case (sec. 3.3): image coordinates relative to a static point of
/// the scene, `p − s`, with the static point itself removed; anchors (clicked on the first
/// frame) are taken relative to its first position.
pub fn stabilize(
    track: &Track,
    anchors: Option<&[[f64; 2]]>,
    point: &str,
    which: &str,
) -> Result<Stabilized, AppError> {
    let Some(k) = track.point_index(point) else {
        return Err(AppError::Input(format!(
            "--stabilize {point}: track {which} has no point '{point}' (it has {})",
            list(&track.points)
        )));
    };
    let np = track.points.len();
    if np < 2 {
        return Err(AppError::Input(format!(
            "--stabilize {point}: track {which} has no other point to stabilise"
        )));
    }
    let keep: Vec<usize> = (0..np).filter(|&p| p != k).collect();
    let mut coords = Vec::with_capacity(track.len() * keep.len());
    let mut conf = track
        .confidence
        .as_ref()
        .map(|_| Vec::with_capacity(track.len() * keep.len()));
    for f in 0..track.len() {
        let s = track.at(f, k);
        for &p in &keep {
            let q = track.at(f, p);
            coords.push([q[0] - s[0], q[1] - s[1]]);
            if let (Some(out), Some(c)) = (conf.as_mut(), track.confidence.as_ref()) {
                out.push(c[f * np + p] * c[f * np + k]);
            }
        }
    }
    let first = (0..track.len())
        .map(|f| track.at(f, k))
        .find(|s| s[0].is_finite())
        .unwrap_or([0.0; 2]);
    let anchors = anchors.map(|an| an.iter().map(|q| [q[0] - first[0], q[1] - first[1]]).collect());
    Ok((
        Track {
            frames: track.frames.clone(),
            points: keep.iter().map(|&p| track.points[p].clone()).collect(),
            coords,
            confidence: conf,
        },
        anchors,
    ))
}

/// The inputs as the method sees them: stabilised when `--stabilize` asks for it.
pub fn preprocess(
    a: &Track,
    b: &Track,
    anchors: Option<&Anchors>,
    opts: &AlignOptions,
) -> Result<(Track, Track, Option<Anchors>), AppError> {
    let Some(point) = &opts.stabilize else {
        return Ok((a.clone(), b.clone(), anchors.cloned()));
    };
    let (sa, an_a) = stabilize(a, anchors.map(|x| &x.a[..]), point, "A")?;
    let (sb, an_b) = stabilize(b, anchors.map(|x| &x.b[..]), point, "B")?;
    let an = match (an_a, an_b) {
        (Some(a), Some(b)) => Some(Anchors { a, b }),
        _ => None,
    };
    Ok((sa, sb, an))
}

/// Aligns B to A.
pub fn align(a: &Track, b: &Track, anchors: Option<&Anchors>, opts: &AlignOptions) -> Result<AlignOutput, AppError> {
    if opts.stabilize.is_some() {
        let (sa, sb, an) = preprocess(a, b, anchors, opts)?;
        let inner = AlignOptions {
            stabilize: None,
            ..opts.clone()
        };
        let mut out = align(&sa, &sb, an.as_ref(), &inner)?;
        out.options = opts.clone();
        return Ok(out);
    }
    let prep = prepare(a, b, anchors, opts.normalize)?;
    let (alignment, linear, geometry, sub) = if opts.method == Method::Epipolar {
        let (al, g, sub) = align_epipolar(&prep, opts)?;
        (al, None, Some(g), Some(sub))
    } else {
        let (al, lin) = align_prepared(&prep, opts)?;
        (al, lin, None, None)
    };
    let rows = alignment
        .path
        .iter()
        .zip(&alignment.costs)
        .map(|(&(i, j), &c)| PathRow {
            frame_a: a.frames[i],
            frame_b: b.frames[j],
            cost: c,
        })
        .collect::<Vec<_>>();
    let mapping = match sub {
        Some(times) => Mapping {
            frame_a: (0..a.len())
                .filter(|&i| times[i].is_finite())
                .map(|i| a.frames[i])
                .collect(),
            frame_b: times
                .iter()
                .filter(|t| t.is_finite())
                .map(|t| frame_at(&b.frames, *t))
                .collect(),
        },
        None => mapping_from_rows(&rows),
    };
    Ok(AlignOutput {
        options: opts.clone(),
        alignment,
        rows,
        points: prep.points,
        shape: (a.len(), b.len()),
        excerpt: if opts.subsequence {
            let b_in_a = excerpt_ends(a.len(), b.len()) == Ends::BExcerpt;
            locate_excerpt(&mapping, b.frames[0] as f64, b.frames[b.len() - 1] as f64, b_in_a)
        } else {
            None
        },
        linear,
        mapping,
        geometry,
    })
}

/// The frame number at fractional index `t` (frame numbers may not start at 0 or be contiguous).
fn frame_at(frames: &[i64], t: f64) -> f64 {
    let k = (t.floor() as usize).min(frames.len().saturating_sub(2));
    if frames.len() < 2 {
        return frames.first().copied().unwrap_or(0) as f64;
    }
    let u = t - k as f64;
    frames[k] as f64 + u * (frames[k + 1] - frames[k]) as f64
}

/// With fewer points per frame than this, anchors are required: F needs correspondences from
/// somewhere, and 5 points over a few dozen frames give enough to start from a guessed warp.
pub const MIN_POINTS_ANCHOR_FREE: usize = 5;
/// Slopes (relative to the uniform warp) of the candidate starting warps without anchors.
pub const START_SLOPES: [f64; 3] = [1.0, 0.8, 1.25];
/// Scale (px) of the robust fit of F to a guessed warp: wide, since the guess may be frames off.
const START_SCALE_PX: f64 = 10.0;
/// Truncation (px) of the objective that compares refinements from different starts.
const OBJECTIVE_TAU_PX: f64 = 6.0;

/// Half-window (frames) of the Savitzky–Golay smoothing of noisy tracks: 9 frames
/// keep cubic motion and a third of a 30 fps second, and measured best of 7, 9 and 11 frames on
/// the `joints5` and `joints18-noanchors` suites.
pub const SMOOTHING_HALF_WINDOW: usize = 4;

/// Below this tracker noise (px) smoothing the tracks would only blur real motion.
pub const SMOOTH_MIN_NOISE_PX: f64 = 0.3;

/// The noise (as a fraction of the measured σ) a single smoothed point is aligned with. The
/// smoother keeps c₀ = 0.255 of white noise's variance (√c₀ ≈ 0.5 of its σ), but what is left
/// is correlated over the window, so per-frame terms that took it as independent would count it
/// several times: 0.6 (the likelihood tempered) measured better than 0.5 and than the raw σ.
/// Measured on 100 seeds at 1 px (`viewsync eval --suite curve,mocap-joint --noise 0.5,1,2
/// --seeds 100 --methods epipolar`): curve 81.4 → 86.3 %, mocap joint 72.0 → 74.8 % within 1
/// frame; at 2 px 65.0 → 72.1 and 51.7 → 61.0; at 0.5 px unchanged (93.4 → 92.9, 84.4 → 84.6).
pub const SMOOTHED_SINGLE_NOISE_FACTOR: f64 = 0.6;

/// What `epipolar` aligns: the sequences (pixels) and the noise to align them with.
#[derive(Debug, Clone)]
pub struct EpipolarInputs {
    /// A, denoised when noisy.
    pub a: Sequence,
    /// B, denoised when noisy.
    pub b: Sequence,
    /// The σ (px) the tracks are aligned with.
    pub noise_px: f64,
    /// The tracker noise σ (px) measured on the raw tracks: the anchors' noise (they are
    /// located as the tracks are, and not smoothed).
    pub measured_noise_px: f64,
}

/// The sequences `epipolar` aligns and the tracker noise σ to align them with.
///
/// Noisy tracks are denoised (a temporal prior on the motion itself). With several points,
/// glitches are dropped first (a missing point is skipped, a wrong one misleads), and the
/// measured σ is kept (the alternation measures what is left). With one point nothing is
/// dropped (a dropped sample leaves its frame with nothing), and the σ is scaled by
/// [`SMOOTHED_SINGLE_NOISE_FACTOR`].
pub fn epipolar_inputs(prep: &Prepared) -> EpipolarInputs {
    use viewsync_core::epipolar::{reject_glitches, savitzky_golay, track_noise};
    let noise = (0.5 * (track_noise(&prep.a_px).powi(2) + track_noise(&prep.b_px).powi(2))).sqrt();
    let single = prep.points.len() < 2;
    let (ca, cb) = if single {
        (prep.a_px.clone(), prep.b_px.clone())
    } else {
        (
            reject_glitches(&prep.a_px, noise).0,
            reject_glitches(&prep.b_px, noise).0,
        )
    };
    let (a, b, noise_px) = if noise > SMOOTH_MIN_NOISE_PX {
        let aligned_noise = if single {
            noise * SMOOTHED_SINGLE_NOISE_FACTOR
        } else {
            noise
        };
        (
            savitzky_golay(&ca, SMOOTHING_HALF_WINDOW),
            savitzky_golay(&cb, SMOOTHING_HALF_WINDOW),
            aligned_noise,
        )
    } else {
        (ca, cb, noise)
    };
    EpipolarInputs {
        a,
        b,
        noise_px,
        measured_noise_px: noise,
    }
}

/// `epipolar`: robust alignment with the geometry refined from the path.
pub fn align_epipolar(prep: &Prepared, opts: &AlignOptions) -> Result<(Alignment, Geometry, Vec<f64>), AppError> {
    use viewsync_core::epipolar::{refine, RefineOptions};
    use viewsync_core::geometry::fit_fundamental_robust;
    use viewsync_core::warp::WarpPrior;
    let inputs = epipolar_inputs(prep);
    let (a, b, noise) = (&inputs.a, &inputs.b, inputs.noise_px);
    let (n, m) = (a.len(), b.len());
    if opts.pyramid > 1 || opts.accumulate {
        return Err(AppError::Input(
            "--pyramid and --accumulate apply to method rank, not epipolar".into(),
        ));
    }
    let anchors: Vec<([f64; 2], [f64; 2])> = prep
        .anchors_px
        .as_ref()
        .map(|an| an.a.iter().copied().zip(an.b.iter().copied()).collect())
        .unwrap_or_default();
    let ropts = RefineOptions {
        penalty: opts.prior,
        window: match opts.band {
            Some(r) => Some(Window::sakoe_chiba(n, m, r)?),
            None => None,
        },
        noise_px: Some(noise),
        anchor_noise_px: Some(inputs.measured_noise_px),
        ends: if opts.subsequence {
            excerpt_ends(n, m)
        } else {
            Ends::Fixed
        },
        model: opts.camera,
        warp: opts.smooth_warp.then(WarpPrior::default),
        ..RefineOptions::default()
    };
    let starts: Vec<nalgebra::Matrix3<f64>> = if !anchors.is_empty() {
        vec![opts.camera.from_anchors(&anchors)?]
    } else {
        if prep.points.len() < MIN_POINTS_ANCHOR_FREE {
            return Err(AppError::Input(format!(
                "method epipolar without --anchors needs at least {MIN_POINTS_ANCHOR_FREE} points per frame shared by both tracks (they share {})",
                prep.points.len()
            )));
        }
        // Candidate warps: the uniform one at three tempi; for an excerpt, slope 1 at five places.
        let guesses: Vec<(f64, f64)> = if opts.subsequence {
            let free = n.abs_diff(m) as f64;
            let sign = if m <= n { -1.0 } else { 1.0 };
            (0..5).map(|k| (1.0, sign * free * k as f64 / 4.0)).collect()
        } else {
            let nominal = if n > 1 { (m - 1) as f64 / (n - 1) as f64 } else { 0.0 };
            START_SLOPES.iter().map(|&s| (nominal * s, 0.0)).collect()
        };
        guesses
            .iter()
            .map(|&(slope, offset)| {
                let times: Vec<f64> = (0..n)
                    .map(|i| (i as f64 * slope + offset).clamp(0.0, (m - 1) as f64))
                    .collect();
                let mut pairs = Vec::new();
                for (i, &t) in times.iter().enumerate() {
                    for p in 0..a.n_points() {
                        let (pa, pb) = (a.frame(i)[p], b.interpolate(p, t));
                        if pa.iter().chain(&pb).all(|v| v.is_finite()) {
                            pairs.push((pa, pb));
                        }
                    }
                }
                let prior = vec![1.0; pairs.len()];
                fit_fundamental_robust(&pairs, &prior, None, START_SCALE_PX, opts.camera).0
            })
            .collect()
    };
    let mut best: Option<viewsync_core::epipolar::Refined> = None;
    for f0 in starts {
        let r = refine(a, b, &anchors, f0, &ropts, OBJECTIVE_TAU_PX)?;
        if best.as_ref().is_none_or(|b| r.objective < b.objective) {
            best = Some(r);
        }
    }
    let r = best.expect("at least one start");
    let confidence = r.inlier_ratio * (-(r.scale_px / 5.0).powi(2)).exp();
    let g = Geometry {
        f: r.f,
        inlier_ratio: r.inlier_ratio,
        scale_px: r.scale_px,
        cell_scale_px: r.cell_scale_px,
        iterations: r.iterations,
        confidence,
        objective: r.objective,
    };
    Ok((r.alignment, g, r.times))
}

/// The per-A-frame mapping of a path: the mean B frame over the path's cells at each A frame.
pub fn mapping_from_rows(rows: &[PathRow]) -> Mapping {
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

fn needs_anchors(prep: &Prepared, opts: &AlignOptions) -> Result<(), AppError> {
    let has = prep.anchors_px.is_some();
    match opts.method {
        Method::Euclidean | Method::Epipolar => Ok(()),
        Method::Fmatrix if !has => Err(AppError::Input(
            "method fmatrix estimates F from the anchors: give --anchors ANCHORS.csv".into(),
        )),
        Method::Rank | Method::Linear if !has && prep.points.len() < opts.camera.min_points() + 1 => Err(AppError::Input(format!(
            "method {} needs --anchors ANCHORS.csv, or at least {} points per frame shared by both tracks (they share {})",
            opts.method.name(),
            opts.camera.min_points() + 1,
            prep.points.len()
        ))),
        _ => Ok(()),
    }
}

/// Aligns a prepared problem: `(alignment in indices, linear warp for linear)`.
pub fn align_prepared(prep: &Prepared, opts: &AlignOptions) -> Result<(Alignment, Option<LinearWarp>), AppError> {
    needs_anchors(prep, opts)?;
    let (n, m) = (prep.a.len(), prep.b.len());
    if opts.band.is_some() && opts.pyramid > 1 {
        return Err(AppError::Input(
            "--band and --pyramid cannot be combined: the pyramid already limits the search".into(),
        ));
    }
    if opts.accumulate && opts.camera == CameraModel::Affine {
        return Err(AppError::Input(
            "--accumulate (eq. 6) is implemented for the perspective camera only".into(),
        ));
    }
    if opts.accumulate && !matches!(opts.method, Method::Rank) {
        return Err(AppError::Input(format!(
            "--accumulate (eq. 6) applies to method rank, not {}",
            opts.method.name()
        )));
    }
    let f = match (opts.method, &prep.anchors_px) {
        (Method::Fmatrix, Some(an)) => {
            let pairs: Vec<_> = an.a.iter().copied().zip(an.b.iter().copied()).collect();
            Some(opts.camera.from_anchors(&pairs)?)
        }
        _ => None,
    };
    if opts.subsequence && (opts.method == Method::Linear || opts.pyramid > 1 || opts.accumulate || opts.band.is_some())
    {
        return Err(AppError::Input(
            "--subsequence works with the full DTW of epipolar, rank (eq. 5), euclidean and fmatrix; not with linear, --pyramid, --accumulate or --band".into(),
        ));
    }
    if opts.method == Method::Linear {
        let cost = rank_cost(&prep.a, &prep.b, &prep.anchors_a, &prep.anchors_b, opts.camera)?;
        let cost = &*cost;
        let warp = best_linear(&cost)?;
        let path = linear_path(&warp, n, m);
        let costs: Vec<f64> = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
        let total = costs.iter().sum();
        return Ok((Alignment { path, costs, total }, Some(warp)));
    }
    // One level: build the level's sequences and run DTW in `window`.
    let run_level =
        |a: &Sequence, b: &Sequence, window: Window, seed: Option<Matrix9>| -> Result<Alignment, AppError> {
            let dopts = DtwOptions {
                window,
                weights: opts.weights,
                ends: if opts.subsequence {
                    excerpt_ends(n, m)
                } else {
                    Ends::Fixed
                },
            };
            Ok(match opts.method {
                Method::Euclidean => dtw(&Euclidean::new(a, b)?, &dopts)?,
                Method::Fmatrix => dtw(&SampsonCost::new(a, b, f.expect("F computed above"))?, &dopts)?,
                Method::Rank if opts.accumulate => {
                    let mut c = AccumulatedRankCost::new(a, b, &prep.anchors_a, &prep.anchors_b)?;
                    if let Some(s) = seed {
                        c = c.with_seed(s);
                    }
                    dtw_path_dependent(&viewsync_core::rank::WarmRankCost::new(c), &dopts)?
                }
                Method::Rank | Method::Linear | Method::Epipolar => {
                    let c = rank_cost(a, b, &prep.anchors_a, &prep.anchors_b, opts.camera)?;
                    dtw(&&*c, &dopts)?
                }
            })
        };
    // Euclidean and Sampson costs are in pixels; the rank cost on normalised coordinates.
    let (sa, sb) = match opts.method {
        Method::Euclidean | Method::Fmatrix => (&prep.a_px, &prep.b_px),
        _ => (&prep.a, &prep.b),
    };
    if opts.pyramid <= 1 {
        let window = match opts.band {
            Some(r) => Window::sakoe_chiba(n, m, r)?,
            None => Window::full(n, m)?,
        };
        return Ok((run_level(sa, sb, window, None)?, None));
    }
    let levels = opts.pyramid;
    let la = viewsync_core::pyramid::level_lengths(n, levels);
    let lb = viewsync_core::pyramid::level_lengths(m, levels);
    let mut err: Option<AppError> = None;
    let result = coarse_to_fine(n, m, levels, opts.pyramid_radius, |level, window, coarser| {
        let a = if level == 0 {
            sa.clone()
        } else {
            resample_sequence(sa, la[level])
        };
        let b = if level == 0 {
            sb.clone()
        } else {
            resample_sequence(sb, lb[level])
        };
        let seed = match coarser {
            Some(c) if opts.pyramid_seed && opts.accumulate => {
                let ca = resample_sequence(sa, la[level + 1]);
                let cb = resample_sequence(sb, lb[level + 1]);
                Some(path_moments(&ca, &cb, &c.path))
            }
            _ => None,
        };
        run_level(&a, &b, window, seed).map_err(|e| match e {
            AppError::Core(c) => c,
            other => {
                let msg = other.to_string();
                err = Some(other);
                viewsync_core::CoreError::InvalidOption(msg)
            }
        })
    });
    match (result, err) {
        (_, Some(e)) => Err(e),
        (r, None) => Ok((r?, None)),
    }
}
