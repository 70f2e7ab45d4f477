//! `align`: B's frames matched to A's, by the chosen method.
//!
//! Points are paired by name (every point present in both tracks); a moving camera is
//! stabilised; each view is Hartley-normalised; the method's local cost is built and DTW
//! (optionally inside a band, or coarse-to-fine over the temporal pyramid) finds the path. The
//! default method (`epipolar`) lives whole in `viewsync_core::epipolar`; this module only
//! hands it the paired sequences and turns its indices back into the tracks' frame numbers.
use crate::options::{Dtw, Search, TimeModel, Warp};
use crate::prepare::{prepare, preprocess, Prepared};
use crate::{AlignOptions, Error, Method};
use std::borrow::Cow;
use viewsync_core::cost::{Euclidean, LocalCost, SampsonCost};
use viewsync_core::dtw::{dtw_path_dependent, dtw_with, Alignment, DtwOptions, Ends, Window};
use viewsync_core::epipolar::{
    align_epipolar, epipolar_inputs, repair_swaps, repair_swaps_continuity, search_affine_time, AffineFit,
    AffineParams, EpipolarParams,
};
use viewsync_core::geometry::{CameraModel, Matrix9};
use viewsync_core::linear::{best_linear, linear_path, LinearWarp};
use viewsync_core::par::Par;
use viewsync_core::progress::{Progress, Silent};
use viewsync_core::pyramid::{coarse_to_fine, resample_sequence};
use viewsync_core::rank::{path_moments, AccumulatedRankCost, RankCost};
use viewsync_core::seq::Sequence;
use viewsync_core::units::{distance_to_units, f_to_units, ViewUnits};
use viewsync_types::{Anchors, Mapping, PathRow, Track};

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
    /// `frame_b = offset + rate · frame_a` in the tracks' frame numbers: the affine fit, or for a
    /// warp the least-squares line through the mapping.
    pub line: Option<(f64, f64)>,
    /// First and last frame of A, and of B, on the path: the overlap.
    pub overlap: ((i64, i64), (i64, i64)),
    /// A's and B's frame rates (frames per second), where the tracks know them. When both are
    /// known the affine time model's rate is their ratio (up to a clock drift).
    pub fps: [Option<f64>; 2],
    /// A's and B's runs of frames (first and last frame number) inside the aligned span where
    /// none of the points used has a value: their timing comes from the time model, not from
    /// observations.
    pub unobserved: [Vec<(i64, i64)>; 2],
}

impl AlignOutput {
    /// The time model used (`affine` or `warp`; the path-search methods are warps).
    pub fn time_model(&self) -> TimeModel {
        self.geometry
            .as_ref()
            .and_then(|g| g.time.as_ref())
            .map_or(TimeModel::Warp, |t| t.model)
    }

    /// The confidence in 0..1 (0 for methods that do not estimate one).
    pub fn confidence(&self) -> f64 {
        self.geometry.as_ref().map_or(0.0, |g| g.confidence)
    }

    /// Warnings (empty when the result looks trustworthy).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.geometry.as_ref().map_or(Vec::new(), |g| g.warnings.clone());
        if self.geometry.is_some() && self.confidence() < LOW_CONFIDENCE && w.is_empty() {
            w.push(format!(
                "low confidence {:.2}: the residuals are large against the points' motion (noisy or inconsistent points)",
                self.confidence()
            ));
        }
        w
    }
}

/// Below this confidence a result gets a warning even when no specific cause was found.
pub const LOW_CONFIDENCE: f64 = 0.5;

/// The least-squares line `frame_b = offset + rate · frame_a` through a mapping.
fn mapping_line(m: &Mapping) -> Option<(f64, f64)> {
    let xs: Vec<f64> = m.frame_a.iter().map(|&v| v as f64).collect();
    viewsync_core::stats::line_fit(&xs, &m.frame_b)
}

/// The affine fit's own line in frame numbers, `None` for a warp. The mapping is clamped to B's
/// frames where a near-full overlap is widened to the whole tracks, so a line through it is
/// pulled towards the clamped ends (a fit at −1.0001 frames read as −0.96).
fn affine_line(geometry: Option<&Geometry>, a_frames: &[i64], b_frames: &[i64]) -> Option<(f64, f64)> {
    let t = geometry?.time.as_ref()?;
    if t.model != TimeModel::Affine || !t.offset.is_finite() || !t.rate.is_finite() {
        return None;
    }
    let m = Mapping {
        frame_a: a_frames.to_vec(),
        frame_b: (0..a_frames.len())
            .map(|i| frame_at(b_frames, t.offset + t.rate * i as f64))
            .collect(),
    };
    mapping_line(&m)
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
    /// The fundamental matrix in the tracks' coordinates, `ãᵀ F b̃ = 0` (a in A, b in B), unit
    /// Frobenius norm.
    pub f: nalgebra::Matrix3<f64>,
    /// Fraction of the path's point pairs within 3 noise scales of their epipolar lines.
    pub inlier_ratio: f64,
    /// Estimated noise scale, in the tracks' units (pixels for tracks in pixels; the geometric
    /// mean of the two views' units).
    pub scale_px: f64,
    /// Scale of the DTW cost (residuals at integer frames), in the tracks' units.
    pub cell_scale_px: f64,
    /// Alternations until the path stopped changing.
    pub iterations: usize,
    /// Overall confidence in 0..1, meant to rise with the share of frames timed within 1 frame
    /// (docs/eval.md, "Reliability"). An affine fit: the probability that its line is within
    /// 1 frame (its standard error, widened by a consistent warp's departure from the line),
    /// times its unambiguity and inlier ratio. A free warp: the inlier ratio times
    /// `exp(−r / r₀)`, `r` the frames' median timing standard error times the residual scale
    /// against the view's spread, discounted when the residuals are large against the tracks'
    /// own noise.
    pub confidence: f64,
    /// Mean truncated (at 6 px) squared Sampson distance of the path's point pairs and the
    /// anchors under F: how well one epipolar geometry explains the whole alignment, comparable
    /// between alignments (recognition ranks by it).
    pub objective: f64,
    /// The time model used, when one was chosen (several points, no excerpt).
    pub time: Option<TimeFit>,
    /// Frames of B whose left/right labels were swapped back.
    pub repaired: usize,
    /// Why the result may be untrustworthy (overlap short, timing ambiguous, …).
    pub warnings: Vec<String>,
    /// Levels of halved tracks the first path came from on a long input (0: the whole grid
    /// was aligned; see [`viewsync_core::epipolar::coarse_to_fine_path`]).
    pub coarse_levels: usize,
    /// The geometry in the working pixels the method ran in (`None` only inside the method).
    pub working: Option<Working>,
    /// Per frame of A, the standard error (frames of B) of its time from that frame's points
    /// alone ([`viewsync_core::epipolar::timing_information`]): infinite where no point moves
    /// across its epipolar line, `NaN` outside the overlap.
    pub timing_se: Vec<f64>,
}

/// The geometry in working pixels ([`viewsync_core::units`]): what the path was found with.
#[derive(Debug, Clone, PartialEq)]
pub struct Working {
    /// A's and B's units: working pixels are `(x − center) · scale`.
    pub units: [ViewUnits; 2],
    /// F between working pixels, `ãᵀ F b̃ = 0`.
    pub f: nalgebra::Matrix3<f64>,
    /// The DTW cost's scale, working pixels.
    pub cell_scale_px: f64,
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
        if let Some(t) = self.geometry.as_ref().and_then(|g| g.time.as_ref()) {
            let (o, r) = self.line.unwrap_or((f64::NAN, f64::NAN));
            s.push_str(&format!(
                " time={} offset={o:.3} rate={r:.5} overlap_a={}..{} overlap_b={}..{} frames_repaired={}",
                t.model.name(),
                self.overlap.0 .0,
                self.overlap.0 .1,
                self.overlap.1 .0,
                self.overlap.1 .1,
                self.geometry.as_ref().map_or(0, |g| g.repaired)
            ));
        }
        let unseen = |runs: &[(i64, i64)]| runs.iter().map(|(f0, f1)| f1 - f0 + 1).sum::<i64>();
        let [ua, ub] = [unseen(&self.unobserved[0]), unseen(&self.unobserved[1])];
        if ua + ub > 0 {
            // Said only when there are some: their timing is the time model's, not observed.
            s.push_str(&format!(" frames_unobserved_a={ua} frames_unobserved_b={ub}"));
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
            if g.coarse_levels > 0 {
                // Long inputs: said, since the path then comes from a pyramid.
                s.push_str(&format!(" coarse_to_fine_levels={}", g.coarse_levels));
            }
        }
        s
    }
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
) -> Result<Box<dyn LocalCost + 'a>, Error> {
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

/// Checks anchors for the camera model: enough of them (8 perspective, 4 affine), not
/// degenerate (collinear, repeated points).
pub fn check_anchors(anchors: &Anchors, camera: CameraModel) -> Result<(), Error> {
    use viewsync_core::geometry::{validate_anchors, validate_anchors_affine};
    match camera {
        CameraModel::Perspective => validate_anchors(&anchors.a, &anchors.b),
        CameraModel::Affine => validate_anchors_affine(&anchors.a, &anchors.b),
    }?;
    Ok(())
}

/// Aligns B to A with `opts`, on the caller's thread.
///
/// ```
/// use viewsync_pipeline::{align, AlignOptions};
/// use viewsync_types::Track;
/// // One point moving along a parabola, seen twice; `rank` without anchors needs 9 points,
/// // so this uses the Euclidean baseline on identical tracks.
/// let xy: Vec<[f64; 2]> = (0..20).map(|i| [i as f64, (i * i) as f64 / 10.0]).collect();
/// let t = Track::new((0..20).collect(), vec!["p".into()], xy, None).unwrap();
/// let out = align(&t, &t, None, &"euclidean".parse().unwrap()).unwrap();
/// assert!(out.alignment.path.iter().all(|&(i, j)| i == j));
/// ```
pub fn align(a: &Track, b: &Track, anchors: Option<&Anchors>, opts: &AlignOptions) -> Result<AlignOutput, Error> {
    Aligner::new(opts.clone()).align(a, b, anchors)
}

/// An alignment job: options, parallelism and progress, built once and run on many pairs.
///
/// ```
/// use viewsync_pipeline::{Aligner, Method};
/// use viewsync_core::par::Par;
/// let aligner = Aligner::builder().method(Method::from_name("rank").unwrap()).par(Par::rayon(2)).build().unwrap();
/// assert_eq!(aligner.options().to_string(), "rank");
/// ```
#[derive(Debug, Clone)]
pub struct Aligner {
    options: AlignOptions,
    par: Par,
}

/// Builds an [`Aligner`] (options as they grow, checked at [`build`](AlignerBuilder::build)).
#[derive(Debug, Clone, Default)]
pub struct AlignerBuilder {
    options: AlignOptions,
    par: Par,
}

impl AlignerBuilder {
    /// The method and its parameters.
    pub fn method(mut self, m: Method) -> Self {
        self.options.method = m;
        self
    }

    /// All options at once.
    pub fn options(mut self, o: AlignOptions) -> Self {
        self.options = o;
        self
    }

    /// Partial overlap: the shorter track is an excerpt of the longer.
    pub fn subsequence(mut self, yes: bool) -> Self {
        self.options.subsequence = yes;
        self
    }

    /// Moving camera: coordinates relative to this static point.
    pub fn stabilize(mut self, point: Option<String>) -> Self {
        self.options.stabilize = point;
        self
    }

    /// The camera model.
    pub fn camera(mut self, c: CameraModel) -> Self {
        self.options.camera = c;
        self
    }

    /// The threads to use.
    pub fn par(mut self, par: Par) -> Self {
        self.par = par;
        self
    }

    /// The aligner, its options validated.
    pub fn build(self) -> Result<Aligner, Error> {
        self.options.validate()?;
        Ok(Aligner {
            options: self.options,
            par: self.par,
        })
    }
}

impl Aligner {
    /// An aligner with these options on the caller's thread (validated when it runs).
    pub fn new(options: AlignOptions) -> Self {
        Self { options, par: Par::Seq }
    }

    /// A builder, from the defaults.
    pub fn builder() -> AlignerBuilder {
        AlignerBuilder::default()
    }

    /// The options.
    pub fn options(&self) -> &AlignOptions {
        &self.options
    }

    /// The threads it uses.
    pub fn par(&self) -> Par {
        self.par
    }

    /// The same options with other threads.
    pub fn with_par(mut self, par: Par) -> Self {
        self.par = par;
        self
    }

    /// Aligns B to A.
    pub fn align(&self, a: &Track, b: &Track, anchors: Option<&Anchors>) -> Result<AlignOutput, Error> {
        self.align_with(a, b, anchors, &Silent)
    }

    /// Aligns B to A, reporting to `progress` (and stopping when it cancels).
    pub fn align_with(
        &self,
        a: &Track,
        b: &Track,
        anchors: Option<&Anchors>,
        progress: &dyn Progress,
    ) -> Result<AlignOutput, Error> {
        let opts = &self.options;
        opts.validate()?;
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        if let Some(an) = anchors {
            check_anchors(an, opts.camera)?;
        }
        let (a, b) = (observed(a, "A", &opts.method)?, observed(b, "B", &opts.method)?);
        let (a, b) = (a.as_ref(), b.as_ref());
        if opts.stabilize.is_some() {
            let (sa, sb, an) = preprocess(a, b, anchors, opts)?;
            let inner = Aligner {
                options: AlignOptions {
                    stabilize: None,
                    ..opts.clone()
                },
                par: self.par,
            };
            let mut out = inner.align_with(&sa, &sb, an.as_ref(), progress)?;
            out.options = opts.clone();
            return Ok(out);
        }
        let prep = prepare(a, b, anchors, opts.method.normalize())?;
        let (alignment, linear, geometry, sub) = match &opts.method {
            Method::Epipolar(e) => {
                let (al, mut g, sub) = run_epipolar(&prep, e, opts, self.par)?;
                if let (Some(an), CameraModel::Perspective) = (anchors, opts.camera) {
                    coplanar_anchors(an, &mut g);
                }
                few_frames(&sub, &mut g);
                (al, None, Some(g), Some(sub))
            }
            _ => {
                let (al, lin) = align_prepared(&prep, opts, self.par)?;
                (al, lin, None, None)
            }
        };
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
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
            None => Mapping::from_rows(&rows),
        };
        let shared = |t: &Track| -> Vec<usize> { prep.points.iter().filter_map(|p| t.point_index(p)).collect() };
        let unobserved = [a.unobserved_runs(&shared(a)), b.unobserved_runs(&shared(b))];
        let overlap = (
            (
                rows.first().map_or(0, |r| r.frame_a),
                rows.last().map_or(0, |r| r.frame_a),
            ),
            (
                rows.first().map_or(0, |r| r.frame_b),
                rows.last().map_or(0, |r| r.frame_b),
            ),
        );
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
            line: affine_line(geometry.as_ref(), &a.frames, &b.frames).or_else(|| mapping_line(&mapping)),
            overlap,
            mapping,
            geometry,
            fps: [a.fps, b.fps],
            unobserved,
        })
    }
}

/// The confidence of a result whose anchors lie on one plane: they fix F only through their
/// noise, and such starts misaligned most frames of generated cases (issue 33).
pub const COPLANAR_CONFIDENCE: f64 = 0.3;

/// Anchors on one plane of the scene (a homography maps them within
/// [`COPLANAR_ANCHOR_FRACTION`](viewsync_core::geometry::COPLANAR_ANCHOR_FRACTION) of their
/// spread): a warning, and the confidence held at [`COPLANAR_CONFIDENCE`].
fn coplanar_anchors(an: &Anchors, g: &mut Geometry) {
    use viewsync_core::geometry::{homography_residual, COPLANAR_ANCHOR_FRACTION};
    let Some(r) = homography_residual(&an.a, &an.b) else {
        return;
    };
    if r < COPLANAR_ANCHOR_FRACTION {
        g.warnings.push(format!(
            "anchors on one plane: a homography maps A's to B's within {:.2} % of their spread, so they fix the epipolar geometry only through their noise; add anchors off that plane (at other depths), or leave them out when the tracks have 5 points or more",
            100.0 * r
        ));
        g.confidence = g.confidence.min(COPLANAR_CONFIDENCE);
    }
}

/// Below this many frames of A timed, a result's evidence is thin whatever its residuals: the
/// confidence is scaled by the fraction, and a warning says so (a view seen for 5 frames was
/// timed at confidence 1.0).
pub const FEW_FRAMES: usize = 20;

/// [`FEW_FRAMES`]' warning and scaled confidence, from the sub-frame times of A's frames.
fn few_frames(times: &[f64], g: &mut Geometry) {
    let timed: Vec<f64> = times.iter().copied().filter(|t| t.is_finite()).collect();
    // The frames of B they span count too: 25 frames of A against 18 of B rest on 18.
    let (lo, hi) = timed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &t| (l.min(t), h.max(t)));
    let of_b = if timed.is_empty() {
        0
    } else {
        (hi - lo).round() as usize + 1
    };
    let k = timed.len().min(of_b);
    if k < FEW_FRAMES {
        g.warnings.push(format!(
            "few frames: {k} frames are timed (at least {FEW_FRAMES} give a timing to rely on)"
        ));
        g.confidence *= k as f64 / FEW_FRAMES as f64;
    }
}

/// The part of a track the method aligns. The default method: from the first to the last
/// frame where some point is seen (empty frames before and after are not part of the
/// recording's motion; inside, a frame without values is a missing observation). The methods
/// that need complete frames: the track as it is, refused when a frame has no value at all
/// (gaps are filled when the track is read, up to `max_gap`).
fn observed<'t>(track: &'t Track, which: &'static str, method: &Method) -> Result<Cow<'t, Track>, Error> {
    let np = track.points.len();
    let Some((lo, hi)) = track.span() else {
        return Err(Error::Options {
            option: "tracks",
            message: format!("track {which} has no value at any frame"),
        });
    };
    if !method.needs_complete_frames() {
        return Ok(if (lo, hi) == (0, track.len() - 1) {
            Cow::Borrowed(track)
        } else {
            Cow::Owned(track.frames_between(lo, hi))
        });
    }
    let all: Vec<usize> = (0..np).collect();
    if let Some(&(f0, f1)) = track.unobserved_runs(&all).first() {
        return Err(Error::Options {
            option: "max_gap",
            message: format!(
                "method {} needs every frame observed: track {which} has no value at frames {f0}..={f1} (fill the gaps when reading the track, or use the default method)",
                method.name()
            ),
        });
    }
    Ok(Cow::Borrowed(track))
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

/// The default method on a prepared problem: `(alignment, geometry, sub-frame times of B)`.
///
/// With several points (or the affine model asked for) B's time is first fitted as an affine
/// function of A's with open ends; `auto` then runs the free warp on the overlap and keeps it
/// only when it explains the data clearly better ([`AUTO_WARP_MARGIN`]). Left/right label swaps
/// of B are repaired against A under the chosen timing, and the chosen model refitted.
///
/// The method runs in working pixels ([`viewsync_core::units`]): each view's median point at
/// the origin and its spread scaled to
/// [`WORKING_SPREAD_PX`](viewsync_core::units::WORKING_SPREAD_PX), so that its pixel scales hold for
/// coordinates in any units. F and the noise scales are given back in the tracks' units.
fn run_epipolar(
    prep: &Prepared,
    e: &crate::options::Epipolar,
    opts: &AlignOptions,
    par: Par,
) -> Result<(Alignment, Geometry, Vec<f64>), Error> {
    let (an_a, an_b) = prep
        .anchors_px
        .as_ref()
        .map_or((&[][..], &[][..]), |an| (&an.a[..], &an.b[..]));
    let units = |track: &'static str, s: &Sequence, an: &[[f64; 2]]| {
        ViewUnits::of(s, an).map_err(|source| Error::Units { track, source })
    };
    let (ua, ub) = (units("A", &prep.a_px, an_a)?, units("B", &prep.b_px, an_b)?);
    let (a_w, b_w) = (ua.apply(&prep.a_px), ub.apply(&prep.b_px));
    let anchors: Vec<([f64; 2], [f64; 2])> = an_a
        .iter()
        .zip(an_b)
        .map(|(&p, &q)| (ua.to_working(p), ub.to_working(q)))
        .collect();
    let to_units = distance_to_units(1.0, &ua, &ub);
    let (al, mut g, times) = run_working(&a_w, &b_w, &anchors, &prep.points, prep.rate, e, opts, par, to_units)?;
    g.working = Some(Working {
        units: [ua, ub],
        f: g.f,
        cell_scale_px: g.cell_scale_px,
    });
    g.f = f_to_units(&g.f, &ua, &ub);
    g.scale_px *= to_units;
    g.cell_scale_px *= to_units;
    Ok((al, g, times))
}

/// [`run_epipolar`] in working pixels; `to_units` converts a working distance to the tracks'
/// units (for the messages).
#[allow(clippy::too_many_arguments)]
fn run_working(
    a_w: &Sequence,
    b_w: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    points: &[String],
    rate: Option<f64>,
    e: &crate::options::Epipolar,
    opts: &AlignOptions,
    par: Par,
    to_units: f64,
) -> Result<(Alignment, Geometry, Vec<f64>), Error> {
    let (n, m) = (a_w.len(), b_w.len());
    // The tracks' own frame-to-frame noise: the swap repair's jump threshold, and what a free
    // warp's residuals are held against in its confidence.
    let noise = [
        viewsync_core::epipolar::track_noise(a_w),
        viewsync_core::epipolar::track_noise(b_w),
    ];
    let params = EpipolarParams {
        penalty: e.prior,
        band: e.band,
        ends: if opts.subsequence {
            excerpt_ends(n, m)
        } else {
            Ends::Fixed
        },
        model: opts.camera,
        smooth_warp: e.warp == Warp::Smooth,
        max_iterations: e.iterations,
        starts: e.starts,
        par,
    };
    // auto on long recordings: the affine search tries every offset at every candidate rate
    // (minutes beyond this length), so the warp over the full overlap stands, said in a warning.
    let too_long = e.time == TimeModel::Auto && n + m > AUTO_AFFINE_MAX_FRAMES;
    let timed = !opts.subsequence
        && e.time != TimeModel::Warp
        && e.band.is_none()
        && !too_long
        && (e.time == TimeModel::Affine || points.len() >= viewsync_core::epipolar::MIN_POINTS_ANCHOR_FREE);
    if !timed {
        let (_, r) = align_epipolar(a_w, b_w, anchors, &params)?;
        // Only a long input that auto would otherwise have timed is said to be long.
        let long_auto = too_long && points.len() >= viewsync_core::epipolar::MIN_POINTS_ANCHOR_FREE;
        let reason = if long_auto {
            Some(format!(
                "{} frames in all, more than the affine search's {AUTO_AFFINE_MAX_FRAMES}: the free warp over the full overlap",
                n + m
            ))
        } else {
            (e.time == TimeModel::Warp).then(|| "warp asked for".to_string())
        };
        let warnings = if long_auto {
            vec![format!(
                "long input: no affine time model or partial overlap was searched ({} frames); the time model affine searches them, slowly",
                n + m
            )]
        } else {
            Vec::new()
        };
        let asked = reason.map(|reason| TimeFit {
            model: TimeModel::Warp,
            offset: f64::NAN,
            rate: f64::NAN,
            offset_se: f64::NAN,
            reason,
        });
        return Ok(warp_output((a_w, b_w), r, asked, 0, warnings, noise, None));
    }
    let groups = swap_groups(points);
    let aparams = AffineParams {
        min_overlap: e.min_overlap,
        model: opts.camera,
        // Frame rates that both tracks know leave one candidate rate: their ratio (the fine
        // search still frees it within a clock drift).
        rates: rate.into_iter().collect(),
        par,
    };
    // Swaps within each track first (continuity), so the search sees the right labels.
    let jump = |noise: f64| SWAP_JUMP_SCALES * noise.max(SWAP_MIN_JUMP_PX);
    let (a_px, fixed_a) = repair_swaps_continuity(a_w, &groups, jump(noise[0]));
    let (mut b_px, fixed_b) = repair_swaps_continuity(b_w, &groups, jump(noise[1]));
    let continuity = fixed_a.len() + fixed_b.len();
    let mut repaired = Vec::new();
    // Two rounds: fit, repair under the fit, refit (a second repair rarely finds more).
    for round in 0..2 {
        let inputs = epipolar_inputs(&a_px, &b_px);
        // The fit's diagnostics (standard errors, ambiguity) wait until it is kept: a first
        // round that repairs, or a warp chosen instead, discards it.
        let search = search_affine_time(&inputs.a, &inputs.b, &aparams)?;
        let fit = search.fit().clone();
        // auto: the free warp over both whole tracks (full overlap, today's default) and, when
        // the affine overlap is partial, over that overlap. A partial overlap is accepted only
        // when the full-overlap warp explains the data clearly worse than the affine fit; then
        // affine against the warp on the overlap, by the same margin.
        const CLEARLY: &str = "the warp explains the data clearly better";
        const DEPARTS: &str = "the warp strays from the line by more than 3 frames: a change of tempo";
        let (warp, why) = if e.time == TimeModel::Auto {
            let (_, rf) = align_epipolar(&a_px, &b_px, anchors, &params)?;
            let tf = rf.times.clone();
            // A warp whose residuals are within the tracks' own noise fits the motion, not the
            // points' systematic errors: a smaller margin is then evidence of a change of tempo.
            let clearly = |worse: f64, better: f64| {
                let margin = if consistency_ratio(better, noise) <= AUTO_INCONSISTENT {
                    AUTO_WARP_MARGIN_CONSISTENT
                } else {
                    AUTO_WARP_MARGIN
                };
                worse > (1.0 + margin) * better
            };
            // Residuals far above the tracks' own noise are systematic errors of the points,
            // which a free warp over the whole tracks partly fits, ends forced to match
            // included: there its fit is no evidence against the affine fit's partial overlap,
            // unless it fits far better than systematic errors explain (AUTO_SYSTEMATIC_MAX):
            // then the affine overlap is the line's, not the data's (a generated non-linear
            // warp, rate 1.43, fitted by a line at rate 1 over a third of the frames, issue 33).
            let partial_evident = rf.scale_px > (1.0 + AUTO_PARTIAL_MARGIN) * fit.scale_px
                || (consistency_ratio(rf.scale_px, noise) > AUTO_INCONSISTENT
                    && fit.scale_px <= AUTO_SYSTEMATIC_MAX * rf.scale_px);
            // A warp whose residuals are far above the tracks' own noise fits the points'
            // systematic errors: fitting better (by less than AUTO_SYSTEMATIC_MAX) is evidence
            // of a change of tempo only when it also leaves the line by more than
            // AUTO_WARP_FRAMES or its rate by AUTO_WARP_RATE (real cameras of one event: a warp
            // 30 % better within a frame or two of the right line, issue 33).
            let tempo = |scale: f64, times: &[f64]| {
                consistency_ratio(scale, noise) <= AUTO_INCONSISTENT
                    || fit.scale_px > AUTO_SYSTEMATIC_MAX * scale
                    || viewsync_core::stats::median(&departures(&fit, times)).is_some_and(|d| d > AUTO_WARP_FRAMES)
                    || times_rate(times).is_some_and(|r| (r / fit.time.rate - 1.0).abs() > AUTO_WARP_RATE)
            };
            if span(&fit, n, m) == (0, n - 1, 0, m - 1) || !partial_evident {
                let partial = span(&fit, n, m) != (0, n - 1, 0, m - 1);
                let why = if partial {
                    Some("the affine overlap is partial, but a warp over both whole tracks fits better by more than 3 %: the full overlap is kept")
                } else if clearly(fit.scale_px, rf.scale_px) && tempo(rf.scale_px, &tf) {
                    Some(CLEARLY)
                } else if departs(&fit, &tf, rf.scale_px) {
                    Some(DEPARTS)
                } else {
                    None
                };
                (Some((rf, tf)), why)
            } else {
                let crop = warp_on_overlap(&a_px, &b_px, anchors, &params, &fit)?;
                let why = if clearly(fit.scale_px, crop.0.scale_px) && tempo(crop.0.scale_px, &crop.1) {
                    Some(CLEARLY)
                } else if departs(&fit, &crop.1, crop.0.scale_px) {
                    Some(DEPARTS)
                } else {
                    None
                };
                // The warp chosen (on the affine overlap, as the decision) then covers the
                // overlap it finds itself, where that fits about as well and plausibly: the
                // affine overlap is the line's, and a warp that departs from the line has its
                // own ends.
                let affine = span(&fit, n, m);
                let crop = match (why, overlap_shape(affine, n, m)) {
                    (Some(_), Some(shape)) => match warp_own_overlap(&a_px, &b_px, anchors, &params, affine, shape) {
                        Ok(own)
                            if own.0.scale_px <= (1.0 + OWN_OVERLAP_MARGIN) * crop.0.scale_px
                                && plausible_own(&own.1, &fit, e.min_overlap * n.min(m) as f64) =>
                        {
                            own
                        }
                        _ => crop,
                    },
                    _ => crop,
                };
                (Some(crop), why)
            }
        } else {
            (None, None)
        };
        let use_warp = why.is_some();
        let mut reason = match &warp {
            None => "affine asked for".to_string(),
            Some((r, _)) => format!(
                "residual scale {:.3} affine vs {:.3} free warp, in the tracks' units ({})",
                fit.scale_px * to_units,
                r.scale_px * to_units,
                why.unwrap_or("a free warp does not explain the data better")
            ),
        };
        if let Some(r) = rate {
            reason.push_str(&format!("; the affine rate from the frame rates given, {r:.5}"));
        }
        // B's frame j → A's time, under the chosen model, for the repair.
        let times_warp = warp.as_ref().map(|(r, t)| (r.f, t.clone(), r.scale_px));
        let (f, a_time_of_b, scale): (nalgebra::Matrix3<f64>, TimeOfB, f64) = match (&times_warp, use_warp) {
            (Some((f, times, sc)), true) => {
                let t = times.clone();
                (*f, Box::new(move |j| invert_times(&t, j as f64)), *sc)
            }
            _ => {
                let tm = fit.time;
                (
                    fit.f,
                    Box::new(move |j| Some((j as f64 - tm.offset) / tm.rate)),
                    fit.scale_px,
                )
            }
        };
        if round == 0 && !groups.is_empty() && !use_warp {
            let (fixed, changed) = repair_swaps(&inputs.a, &b_px, &f, &*a_time_of_b, &groups, scale);
            if !changed.is_empty() {
                b_px = fixed;
                repaired = changed;
                continue;
            }
        }
        let mut warnings = Vec::new();
        // The overlap of the answer given: the affine fit's, or the warp's (both whole tracks,
        // or the crop it was run on), never the rejected fit's.
        let overlap_a = match (&warp, use_warp) {
            (Some((_, t)), true) => {
                let inside: Vec<usize> = (0..n).filter(|&i| t.get(i).is_some_and(|x| x.is_finite())).collect();
                inside.first().zip(inside.last()).map_or(0, |(a, b)| b - a + 1)
            }
            _ => (fit.overlap.1 - fit.overlap.0 + 1) as usize,
        };
        let short = overlap_a as f64 / n.min(m) as f64;
        if short < SHORT_OVERLAP {
            warnings.push(format!("overlap short: {:.0} % of the shorter track", 100.0 * short));
        }
        if use_warp {
            let (r, _) = warp.expect("warp chosen");
            let time = TimeFit {
                model: TimeModel::Warp,
                offset: f64::NAN,
                rate: f64::NAN,
                offset_se: f64::NAN,
                reason,
            };
            // Kept only for straying from the line: its margin over the line's residual scale.
            let strayed = (why == Some(DEPARTS)).then(|| fit.scale_px / r.scale_px - 1.0);
            return Ok(warp_output(
                (&a_px, &b_px),
                r,
                Some(time),
                continuity + repaired.len(),
                warnings,
                noise,
                strayed,
            ));
        }
        // A warp that fits the motion (residuals within the tracks' noise) and strays from the
        // line says the line may be wrong by about as much: its deviation joins the error.
        let strays = warp
            .as_ref()
            .filter(|(r, _)| consistency_ratio(r.scale_px, noise) <= AUTO_INCONSISTENT)
            .map_or(0.0, |(_, t)| rms_departure(&fit, t));
        return affine_output(
            &a_px,
            &b_px,
            &search.diagnose(),
            strays,
            reason,
            continuity + repaired.len(),
            warnings,
        );
    }
    unreachable!("the second round always returns")
}

/// A free warp's confidence halves when its residual scale is this many times the tracks' own
/// noise: generated cases sit at 0.4–0.6, real pose tracks whose warps are wrong at 2–5
/// (docs/eval.md, "Units").
const CONSISTENCY_HALF: f64 = 1.5;

/// The residual scale against the tracks' own frame-to-frame noise (A's and B's, their RMS).
fn consistency_ratio(scale: f64, [na, nb]: [f64; 2]) -> f64 {
    use viewsync_core::epipolar::MIN_NOISE_PX;
    let noise = ((na * na + nb * nb) / 2.0).sqrt();
    scale
        / if noise.is_finite() {
            noise.max(MIN_NOISE_PX)
        } else {
            MIN_NOISE_PX
        }
}

/// `auto` searches the affine time model only when A and B have at most this many frames
/// together (about 3 minutes of each at 30 fps): its search tries every offset at every
/// candidate rate, 470 s at 30,000 + 22,000 frames (docs/eval.md).
pub const AUTO_AFFINE_MAX_FRAMES: usize = 12_000;

/// A warp that fits at least as well as the affine line and strays from it by more than this
/// (median over A's frames, frames of B) is a real change of tempo, not noise: real cameras'
/// warps wander a frame or two around the line, different performances many frames.
pub const AUTO_WARP_FRAMES: f64 = 3.0;

/// How far (frames of B) a warp's times lie from the affine line, on the frames the warp times.
fn departures(fit: &AffineFit, warp_times: &[f64]) -> Vec<f64> {
    warp_times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, t)| (t - fit.time.at(i as f64)).abs())
        .collect()
}

/// The RMS of [`departures`] (0 when the warp times no frame).
fn rms_departure(fit: &AffineFit, warp_times: &[f64]) -> f64 {
    let dev = departures(fit, warp_times);
    if dev.is_empty() {
        0.0
    } else {
        (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt()
    }
}

/// True when a warp with residual scale `warp_scale` and times `warp_times` is a different
/// tempo rather than the affine fit plus noise (see [`AUTO_WARP_FRAMES`]).
fn departs(fit: &AffineFit, warp_times: &[f64], warp_scale: f64) -> bool {
    warp_scale <= fit.scale_px
        && viewsync_core::stats::median(&departures(fit, warp_times)).is_some_and(|d| d > AUTO_WARP_FRAMES)
}

/// A line whose residual scale is more than this many times a warp's is not the right line
/// with the points' systematic errors (those cost the line 1.3 times the warp's on real
/// footage): a generated warp's telephoto case, noise-free, 7.5 times.
pub const AUTO_SYSTEMATIC_MAX: f64 = 2.0;

/// A warp whose line's rate differs from the affine fit's by more than this fraction says the
/// affine fit's rate candidate may be wrong (a 50 fps camera timed at rate 1: 17 %), whatever
/// its residuals; cameras of one event timed right sit within a few % (real late start: 4.5 %).
pub const AUTO_WARP_RATE: f64 = 0.10;

/// The slope of the least-squares line through a per-A-frame time table (`NaN` = untimed).
fn times_rate(times: &[f64]) -> Option<f64> {
    let (xs, ys): (Vec<f64>, Vec<f64>) = times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, &t)| (i as f64, t))
        .unzip();
    viewsync_core::stats::line_fit(&xs, &ys).map(|(_, rate)| rate)
}

/// B's frame → A's (fractional) time, `None` outside the overlap.
type TimeOfB = Box<dyn Fn(usize) -> Option<f64>>;

/// B's fractional frame `j` mapped back to A through a per-A-frame time table (monotone, `NaN`
/// outside the overlap).
fn invert_times(times: &[f64], j: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = times
        .iter()
        .enumerate()
        .filter(|(_, t)| t.is_finite())
        .map(|(i, &t)| (t, i as f64))
        .collect();
    if pts.len() < 2 || j < pts[0].0 || j > pts[pts.len() - 1].0 {
        return None;
    }
    let k = pts.partition_point(|p| p.0 <= j).clamp(1, pts.len() - 1);
    let ((t0, i0), (t1, i1)) = (pts[k - 1], pts[k]);
    Some(if t1 > t0 {
        i0 + (j - t0) / (t1 - t0) * (i1 - i0)
    } else {
        i0
    })
}

/// `auto` keeps the free warp only when the affine fit's residual scale exceeds the warp's by
/// this fraction: a warp always fits noise a little better, a real change of tempo far better.
pub const AUTO_WARP_MARGIN: f64 = 0.25;
/// [`AUTO_WARP_MARGIN`] when the warp's residuals are consistent with the tracks' own noise
/// (at most 1.5 times it, `AUTO_INCONSISTENT`): generated affine cases reach 1.07 (1 and 2 px),
/// non-linear ones that kept the line 1.06–1.25 (docs/eval.md).
pub const AUTO_WARP_MARGIN_CONSISTENT: f64 = 0.10;
/// The continuity repair looks only at frames whose points jump by more than this many noise
/// scales on average: a label swap moves points by a limb's width, noise and single glitches
/// by much less.
const SWAP_JUMP_SCALES: f64 = 8.0;
/// ... and by at least this many pixels.
const SWAP_MIN_JUMP_PX: f64 = 1.0;
/// A partial overlap is accepted unless the warp over both whole tracks fits better than the
/// affine fit on the overlap by more than this fraction (a negative margin): frames forced to
/// match outside a true overlap make the whole-track warp worse, but its freedom fits noise a
/// little better (1.3 % on a short generated affine clip that the old +5 % rule lost).
pub const AUTO_PARTIAL_MARGIN: f64 = -0.03;
/// A warp whose residual scale is above this many times the tracks' own noise (generated cases
/// 0.4–0.6, real pose tracks 2–5) does not decide the overlap: see `run_working`.
const AUTO_INCONSISTENT: f64 = CONSISTENCY_HALF;
/// The warp on the overlap it finds itself is kept unless its residual scale exceeds the warp's
/// on the affine overlap by more than this fraction: the longer span's ends fit a little worse
/// even when they are right (+0.2–9 % on generated excerpts whose ends it found within a frame,
/// docs/eval.md), a wrong one far worse (30×).
const OWN_OVERLAP_MARGIN: f64 = 0.15;
/// ... and unless its line's rate leaves the affine fit's by more than this fraction (a demo
/// camera starting late: an excerpt search that matched B to a few frames of A, rate 4.4, at
/// a residual scale within the margin).
const OWN_OVERLAP_RATE: f64 = 0.25;

/// The warp on its own overlap (`times`: A's frames in B, `NaN` outside) spans at least
/// `min_frames` of A at a rate within [`OWN_OVERLAP_RATE`] of the affine fit's.
fn plausible_own(times: &[f64], fit: &AffineFit, min_frames: f64) -> bool {
    let inside = times.iter().filter(|t| t.is_finite()).count();
    inside as f64 >= min_frames.max(2.0)
        && times_rate(times).is_some_and(|r| (r / fit.time.rate - 1.0).abs() <= OWN_OVERLAP_RATE)
}

/// An overlap shorter than this fraction of the shorter track gets a warning.
const SHORT_OVERLAP: f64 = 0.5;
/// A rate doubt ([`AffineFit::rate_doubt`]) above this is said in a warning.
const RATE_DOUBT_WARN: f64 = 0.2;

/// The confidence falls to 0 when another timing (≥ 3 frames away) fits within this fraction
/// of the best.
const AMBIGUITY_MARGIN: f64 = 0.3;

/// The free warp on the affine fit's overlap (both tracks cropped to it): the refinement and its
/// per-A-frame times (indices of the whole tracks, `NaN` outside).
fn warp_on_overlap(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    fit: &AffineFit,
) -> Result<(viewsync_core::epipolar::Refined, Vec<f64>), Error> {
    warp_on_span(a, b, anchors, params, span(fit, a.len(), b.len()))
}

/// Which ends of a partial affine overlap `(a0, a1, b0, b1)` are free: the tracks' ends that
/// lie outside it (beyond [`NEAR_FULL_FRAMES`] of the track's end).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// B whole inside A: A's start and end are free.
    BInA,
    /// A whole inside B: B's start and end are free.
    AInB,
    /// A starts first, B ends last: A's start and B's end are free.
    AFirst,
    /// B starts first, A ends last: B's start and A's end are free.
    BFirst,
}

fn overlap_shape((a0, a1, b0, b1): (usize, usize, usize, usize), n: usize, m: usize) -> Option<Shape> {
    let near = |k: usize, len: usize| (k as f64) <= NEAR_FULL_FRAMES.max(NEAR_FULL_FRACTION * len as f64);
    let (a_start, a_end) = (near(a0, n), near(n - 1 - a1, n));
    let (b_start, b_end) = (near(b0, m), near(m - 1 - b1, m));
    match (a_start && a_end, b_start && b_end) {
        (false, true) => Some(Shape::BInA),
        (true, false) => Some(Shape::AInB),
        _ if !a_start && a_end && b_start && !b_end => Some(Shape::AFirst),
        _ if a_start && !a_end && !b_start && b_end => Some(Shape::BFirst),
        _ => None,
    }
}

/// The free warp on the overlap it finds itself. One track inside the other: an excerpt search
/// over both whole tracks locates the excerpt's ends. Staggered tracks (each starts or ends
/// outside the other): two excerpt searches, each on one track whole and the other cut
/// [`OWN_OVERLAP_INSET`] inside the affine overlap's end there (so that it lies inside the
/// first), find the two free ends. Then the warp with fixed ends runs on that span (the excerpt
/// search keeps DTW's path, without the warp's prior on tempo).
fn warp_own_overlap(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    affine: (usize, usize, usize, usize),
    shape: Shape,
) -> Result<(viewsync_core::epipolar::Refined, Vec<f64>), Error> {
    let (n, m) = (a.len(), b.len());
    let (a0, a1, b0, b1) = affine;
    // A path's first and last cells.
    type PathEnds = ((usize, usize), (usize, usize));
    let ends_of = |x: &Sequence, y: &Sequence, ends: Ends| -> Result<PathEnds, Error> {
        let search = EpipolarParams { ends, ..params.clone() };
        let (_, r) = align_epipolar(x, y, anchors, &search)?;
        let p = &r.alignment.path;
        Ok((p[0], p[p.len() - 1]))
    };
    let inset = |len: usize| (OWN_OVERLAP_INSET * len as f64).ceil().max(NEAR_FULL_FRAMES) as usize;
    let found = match shape {
        Shape::BInA => {
            let (first, last) = ends_of(a, b, Ends::BExcerpt)?;
            (first.0, last.0, 0, m - 1)
        }
        Shape::AInB => {
            let (first, last) = ends_of(a, b, Ends::AExcerpt)?;
            (0, n - 1, first.1, last.1)
        }
        Shape::AFirst => {
            // B's head (cut short of the affine end) inside A: where in A it starts.
            let k = inset(b1 - b0 + 1);
            let (first, _) = ends_of(a, &b.slice(0, b1.saturating_sub(k).max(1)), Ends::BExcerpt)?;
            // A's tail (cut past the affine start) inside B: where in B it ends.
            let k = inset(a1 - a0 + 1);
            let (_, last) = ends_of(&a.slice((a0 + k).min(n - 2), n - 1), b, Ends::AExcerpt)?;
            (first.0, n - 1, 0, last.1)
        }
        Shape::BFirst => {
            let k = inset(a1 - a0 + 1);
            let (first, _) = ends_of(&a.slice(0, a1.saturating_sub(k).max(1)), b, Ends::AExcerpt)?;
            let k = inset(b1 - b0 + 1);
            let lo = (b0 + k).min(m - 2);
            let (_, last) = ends_of(a, &b.slice(lo, m - 1), Ends::BExcerpt)?;
            (0, last.0, first.1, m - 1)
        }
    };
    warp_on_span(a, b, anchors, params, found)
}

/// The staggered case's excerpt searches cut the other track this fraction of the affine
/// overlap inside its end there, so that what they look for lies inside (an affine end a few
/// frames too far out would force frames outside the overlap to match).
const OWN_OVERLAP_INSET: f64 = 0.1;

/// The free warp on the span `(a0, a1, b0, b1)` of both tracks (cropped to it): the refinement
/// and its per-A-frame times (indices of the whole tracks, `NaN` outside).
fn warp_on_span(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    params: &EpipolarParams,
    (a0, a1, b0, b1): (usize, usize, usize, usize),
) -> Result<(viewsync_core::epipolar::Refined, Vec<f64>), Error> {
    let (n, m) = (a.len(), b.len());
    let (ca, cb) = (a.slice(a0, a1), b.slice(b0, b1.max(b0 + 1).min(m - 1)));
    let (_, r) = align_epipolar(&ca, &cb, anchors, params)?;
    let mut times = vec![f64::NAN; n];
    for (k, t) in r.times.iter().enumerate() {
        times[a0 + k] = t + b0 as f64;
    }
    let mut r = r;
    r.alignment.path = r.alignment.path.iter().map(|&(i, j)| (i + a0, j + b0)).collect();
    r.times = times.clone();
    Ok((r, times))
}

/// Within this many frames (or this fraction of the length) of both ends, an overlap is full:
/// the ends are frames the timing cannot place better than this.
const NEAR_FULL_FRAMES: f64 = 3.0;
/// See [`NEAR_FULL_FRAMES`].
const NEAR_FULL_FRACTION: f64 = 0.03;

/// The frames `(a0, a1, b0, b1)` the affine fit overlaps, widened to the whole tracks when it
/// is within [`NEAR_FULL_FRAMES`] of their ends.
fn span(fit: &AffineFit, n: usize, m: usize) -> (usize, usize, usize, usize) {
    let (a0, a1) = fit.overlap;
    let b0 = fit.time.at(a0 as f64).floor().clamp(0.0, (m - 1) as f64) as usize;
    let b1 = fit.time.at(a1 as f64).ceil().clamp(0.0, (m - 1) as f64) as usize;
    let near = |k: usize, len: usize| (k as f64) <= NEAR_FULL_FRAMES.max(NEAR_FULL_FRACTION * len as f64);
    if near(a0, n) && near(n - 1 - a1, n) && near(b0, m) && near(m - 1 - b1, m) {
        (0, n - 1, 0, m - 1)
    } else {
        (a0, a1, b0, b1)
    }
}

/// The left/right pairs of point names, grouped by body part (face, arms, legs, the rest):
/// pose estimators swap whole sides or single limbs.
pub fn swap_groups(points: &[String]) -> Vec<Vec<(usize, usize)>> {
    const PARTS: [(&str, &[&str]); 3] = [
        ("face", &["eye", "ear", "mouth", "eye_inner", "eye_outer"]),
        (
            "arms",
            &["shoulder", "elbow", "wrist", "pinky", "index", "thumb", "hand"],
        ),
        ("legs", &["hip", "knee", "ankle", "heel", "foot_index", "foot", "toe"]),
    ];
    // Several people side by side (`<point>@<person>`, crate::people): a group per person.
    // (part, person) → its pairs.
    type Keyed<'a> = ((usize, &'a str), Vec<(usize, usize)>);
    let mut keyed: Vec<Keyed> = Vec::new();
    for (l, name) in points.iter().enumerate() {
        let Some(rest) = name.strip_prefix("left_") else {
            continue;
        };
        let Some(r) = points.iter().position(|q| q.strip_prefix("right_") == Some(rest)) else {
            continue;
        };
        let (part, person) = rest.split_once('@').unwrap_or((rest, ""));
        let g = PARTS
            .iter()
            .position(|(_, parts)| parts.contains(&part))
            .unwrap_or(PARTS.len());
        match keyed.iter_mut().find(|(k, _)| *k == (g, person)) {
            Some((_, pairs)) => pairs.push((l, r)),
            None => keyed.push(((g, person), vec![(l, r)])),
        }
    }
    keyed.sort_by(|x, y| x.0.cmp(&y.0));
    keyed.into_iter().map(|(_, g)| g).collect()
}

/// The warp's result as the pipeline reports it. `strayed`: when `auto` kept the warp only for
/// straying from the affine line, the warp's margin over the line (residual scales, line / warp
/// − 1).
fn warp_output(
    (a, b): (&Sequence, &Sequence),
    r: viewsync_core::epipolar::Refined,
    time: Option<TimeFit>,
    repaired: usize,
    mut warnings: Vec<String>,
    tracks_noise: [f64; 2],
    strayed: Option<f64>,
) -> (Alignment, Geometry, Vec<f64>) {
    // A free warp's confidence has no timing term: it is discounted when the residuals are
    // large against the tracks' own noise (a geometry that does not explain the tracks, e.g.
    // a pose estimator's systematic errors, which a free warp then fits).
    let rho = consistency_ratio(r.scale_px, tracks_noise);
    let k = 1.0 / (1.0 + (rho / CONSISTENCY_HALF).powi(4));
    if k < 0.5 {
        warnings.push(format!(
            "geometry inconsistent: the residuals are {rho:.1} times the tracks' own noise (systematic errors of the points, which a free warp fits)"
        ));
    }
    let timing_se = timing_se(a, b, &r.f, &r.times, r.scale_px);
    // The warp's errors come in runs of many frames where F's own error (which grows with the
    // noise) and a weak frame's timing agree: measured, they grow with the frames' timing
    // standard error times the residual scale against the view's spread.
    let se: Vec<f64> = timing_se.iter().copied().filter(|v| !v.is_nan()).collect();
    let median_se = viewsync_core::stats::median(&se).unwrap_or(f64::INFINITY);
    let resolution = median_se * r.scale_px / viewsync_core::units::WORKING_SPREAD_PX;
    let timing = (-resolution / WARP_RESOLUTION_SCALE).exp();
    if timing < 0.5 {
        warnings.push(format!(
            "timing weak: a frame's points time it to {median_se:.2} frames at this noise (they move little across their epipolar lines)"
        ));
    }
    // A warp kept only for straying, with residuals far above the tracks' noise (it may be
    // fitting the points' systematic errors), against a line that fits nearly as well: the two
    // models disagree by frames on nearly equal evidence, so the timing is only as sure as the
    // warp's margin over the line is of a clear one.
    let evidence = match strayed {
        Some(margin) if rho > AUTO_INCONSISTENT => (margin / AUTO_WARP_MARGIN).clamp(0.0, 1.0),
        _ => 1.0,
    };
    if evidence < 0.5 {
        warnings.push(format!(
            "time model uncertain: the affine line fits within {:.0} % as well as the warp, which strays more than {AUTO_WARP_FRAMES:.0} frames from it",
            100.0 * strayed.unwrap_or(0.0)
        ));
    }
    let confidence = r.inlier_ratio * timing * k * evidence;
    let g = Geometry {
        f: r.f,
        inlier_ratio: r.inlier_ratio,
        scale_px: r.scale_px,
        cell_scale_px: r.cell_scale_px,
        iterations: r.iterations,
        confidence,
        objective: r.objective,
        time,
        repaired,
        warnings,
        coarse_levels: r.coarse_levels,
        working: None,
        timing_se,
    };
    (r.alignment, g, r.times)
}

/// The affine fit's result: the path through its times, the costs under its F.
fn affine_output(
    a: &Sequence,
    b: &Sequence,
    fit: &AffineFit,
    strays: f64,
    reason: String,
    repaired: usize,
    mut warnings: Vec<String>,
) -> Result<(Alignment, Geometry, Vec<f64>), Error> {
    use viewsync_core::cost::SegmentEpipolar;
    let (n, m) = (a.len(), b.len());
    let (a0, a1, ..) = span(fit, n, m);
    let top = (m - 1) as f64;
    let mut times = vec![f64::NAN; n];
    for i in a0..=a1 {
        times[i] = fit.time.at(i as f64).clamp(0.0, top);
    }
    let inner: Vec<f64> = times[a0..=a1].to_vec();
    // A full overlap spans both tracks: the path starts at (0, 0) and ends at (n−1, m−1).
    let full = span(fit, n, m) == (0, n - 1, 0, m - 1);
    let b0 = if full { 0 } else { inner[0].floor() as usize };
    let rel: Vec<f64> = inner.iter().map(|t| t - b0 as f64).collect();
    let b1 = if full {
        m - 1
    } else {
        inner[inner.len() - 1].ceil().min(top) as usize
    };
    let path: Vec<(usize, usize)> = viewsync_core::epipolar::path_from_times(&rel, b1 - b0 + 1)
        .into_iter()
        .map(|(i, j)| (i + a0, j + b0))
        .collect();
    let tau = AFFINE_COST_TAU_SCALES * fit.scale_px;
    let cost = SegmentEpipolar::new(a, b, &fit.f, tau)?;
    let costs: Vec<f64> = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    let total = costs.iter().sum();
    let se = fit.offset_se.hypot(fit.rate_se * (a1 - a0) as f64 / 2.0).hypot(strays);
    let p_within_1 = erf(1.0 / (std::f64::consts::SQRT_2 * se.max(1e-9)));
    if strays > 1.0 {
        warnings.push(format!(
            "timing may not be affine: a free warp that fits as well strays {strays:.1} frames (RMS) from the line"
        ));
    }
    let unambiguous = ((fit.ambiguity_ratio - 1.0) / AMBIGUITY_MARGIN).clamp(0.0, 1.0);
    let ambiguous = || {
        format!(
            "timing ambiguous: another offset fits within {:.0} % as well (too little or too repetitive motion)",
            100.0 * (fit.ambiguity_ratio - 1.0)
        )
    };
    if unambiguous < 0.5 {
        warnings.push(ambiguous());
    }
    let poor = || {
        format!(
            "geometry poor: only {:.0} % of the point pairs fit it",
            100.0 * fit.inlier_ratio
        )
    };
    if fit.inlier_ratio < 0.8 {
        warnings.push(poor());
    }
    // A frame rate chosen among close candidates (48 against 50 fps on a short clip).
    let rate_sure = 1.0 - fit.rate_doubt;
    if fit.rate_doubt > RATE_DOUBT_WARN {
        warnings.push(format!(
            "frame rate uncertain: another common frame rate fits almost as well (a {:.0} % chance by the fit); the tracks' frame rates, when known, settle it",
            100.0 * fit.rate_doubt
        ));
    }
    let confidence = p_within_1 * unambiguous * fit.inlier_ratio * rate_sure;
    // A low confidence without a named cause: name the weakest of its factors.
    if confidence < LOW_CONFIDENCE && warnings.is_empty() {
        warnings.push(if p_within_1 <= unambiguous.min(fit.inlier_ratio) {
            format!(
                "offset uncertain: its standard error is {se:.2} frame (the fits on the overlap's two halves differ, or the motion times it weakly)"
            )
        } else if unambiguous <= fit.inlier_ratio {
            ambiguous()
        } else {
            poor()
        });
    }
    let g = Geometry {
        f: fit.f,
        inlier_ratio: fit.inlier_ratio,
        scale_px: fit.scale_px,
        cell_scale_px: fit.scale_px,
        iterations: 1,
        confidence,
        objective: fit.objective,
        time: Some(TimeFit {
            model: TimeModel::Affine,
            offset: fit.time.offset,
            rate: fit.time.rate,
            offset_se: fit.offset_se,
            reason,
        }),
        repaired,
        warnings,
        // The affine fit searches strided frames; no pyramid.
        coarse_levels: 0,
        working: None,
        timing_se: timing_se(a, b, &fit.f, &times, fit.scale_px),
    };
    Ok((Alignment { path, costs, total }, g, times))
}

/// Per frame, `1 / √I` of [`viewsync_core::epipolar::timing_information`] (`NaN` where the
/// time is undefined).
fn timing_se(a: &Sequence, b: &Sequence, f: &nalgebra::Matrix3<f64>, times: &[f64], scale: f64) -> Vec<f64> {
    viewsync_core::epipolar::timing_information(a, b, f, times, scale)
        .iter()
        .zip(times)
        .map(|(i, t)| if t.is_finite() { 1.0 / i.sqrt() } else { f64::NAN })
        .collect()
}

/// Truncation of the reported path costs under the affine fit, in noise scales.
const AFFINE_COST_TAU_SCALES: f64 = 3.0;

/// The error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t + 0.254_829_592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

/// How B's time was modelled.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeFit {
    /// `Affine` or `Warp` (what was used).
    pub model: TimeModel,
    /// Affine: B's index at A's index 0 (`NaN` for a warp).
    pub offset: f64,
    /// Affine: B frames per A frame.
    pub rate: f64,
    /// Affine: standard error of the offset, frames.
    pub offset_se: f64,
    /// Why this model.
    pub reason: String,
}

/// A free warp's confidence falls to 1/e of the inlier ratio when its frames' median timing
/// standard error times the residual scale (a fraction of the view's spread) reaches this:
/// generated warps keep ≥ 95 % of their frames within 1 frame below a fifth of it (docs/eval.md).
const WARP_RESOLUTION_SCALE: f64 = 0.45 / viewsync_core::units::WORKING_SPREAD_PX;

fn needs_anchors(prep: &Prepared, opts: &AlignOptions) -> Result<(), Error> {
    let has = prep.anchors_px.is_some();
    let min = opts.camera.min_points() + 1;
    match &opts.method {
        Method::Fmatrix(_) if !has => Err(Error::NeedsAnchors {
            method: "fmatrix",
            min_points: None,
            shared: prep.points.len(),
        }),
        Method::Rank(_) | Method::Linear(_) if !has && prep.points.len() < min => Err(Error::NeedsAnchors {
            method: opts.method.name(),
            min_points: Some(min),
            shared: prep.points.len(),
        }),
        _ => Ok(()),
    }
}

/// Aligns a prepared problem with a path-search method or `linear`: `(alignment in indices,
/// linear warp for linear)`.
pub fn align_prepared(
    prep: &Prepared,
    opts: &AlignOptions,
    par: Par,
) -> Result<(Alignment, Option<LinearWarp>), Error> {
    needs_anchors(prep, opts)?;
    let (n, m) = (prep.a.len(), prep.b.len());
    let f = match (&opts.method, &prep.anchors_px) {
        (Method::Fmatrix(_), Some(an)) => {
            let pairs: Vec<_> = an.pairs().collect();
            Some(opts.camera.from_anchors(&pairs)?)
        }
        _ => None,
    };
    let dtw_settings: Dtw = match &opts.method {
        Method::Linear(_) => {
            let cost = rank_cost(&prep.a, &prep.b, &prep.anchors_a, &prep.anchors_b, opts.camera)?;
            let cost = &*cost;
            let warp = best_linear(&cost)?;
            let path = linear_path(&warp, n, m);
            let costs: Vec<f64> = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
            let total = costs.iter().sum();
            return Ok((Alignment { path, costs, total }, Some(warp)));
        }
        Method::Epipolar(_) => {
            return Err(Error::Unsupported(
                "the epipolar method is not a plain path search".into(),
            ))
        }
        other => *other.dtw().expect("path-search methods have DTW settings"),
    };
    let accumulate = opts.method.accumulate();
    // One level: build the level's sequences and run DTW in `window`.
    let run_level = |a: &Sequence, b: &Sequence, window: Window, seed: Option<Matrix9>| -> Result<Alignment, Error> {
        let dopts = DtwOptions {
            window,
            weights: dtw_settings.weights,
            ends: if opts.subsequence {
                excerpt_ends(n, m)
            } else {
                Ends::Fixed
            },
        };
        Ok(match &opts.method {
            Method::Euclidean(_) => dtw_with(&Euclidean::new(a, b)?, &dopts, par)?,
            Method::Fmatrix(_) => dtw_with(&SampsonCost::new(a, b, f.expect("F computed above"))?, &dopts, par)?,
            Method::Rank(_) if accumulate => {
                let mut c = AccumulatedRankCost::new(a, b, &prep.anchors_a, &prep.anchors_b)?;
                if let Some(s) = seed {
                    c = c.with_seed(s);
                }
                dtw_path_dependent(&viewsync_core::rank::WarmRankCost::new(c), &dopts)?
            }
            _ => {
                let c = rank_cost(a, b, &prep.anchors_a, &prep.anchors_b, opts.camera)?;
                dtw_with(&&*c, &dopts, par)?
            }
        })
    };
    // Euclidean and Sampson costs are in pixels; the rank cost on normalised coordinates.
    let (sa, sb) = match &opts.method {
        Method::Euclidean(_) | Method::Fmatrix(_) => (&prep.a_px, &prep.b_px),
        _ => (&prep.a, &prep.b),
    };
    let pyramid = match dtw_settings.search {
        Search::Full => return Ok((run_level(sa, sb, Window::full(n, m)?, None)?, None)),
        Search::Band(r) => return Ok((run_level(sa, sb, Window::sakoe_chiba(n, m, r)?, None)?, None)),
        Search::Pyramid(p) => p,
    };
    let levels = pyramid.levels;
    let la = viewsync_core::pyramid::level_lengths(n, levels);
    let lb = viewsync_core::pyramid::level_lengths(m, levels);
    let mut err: Option<Error> = None;
    let result = coarse_to_fine(n, m, levels, pyramid.radius, |level, window, coarser| {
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
            Some(c) if pyramid.seed && accumulate => {
                let ca = resample_sequence(sa, la[level + 1]);
                let cb = resample_sequence(sb, lb[level + 1]);
                Some(path_moments(&ca, &cb, &c.path))
            }
            _ => None,
        };
        run_level(&a, &b, window, seed).map_err(|e| match e {
            Error::Core(c) => c,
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

/// The most cells [`cost_matrix`] computes (25 M cells: 200 MB of costs).
pub const MAX_COST_MATRIX_CELLS: usize = 25_000_000;

/// The full cost matrix behind an alignment, for plots: the method's own path-independent cost
/// (eq. 5 for `rank` and `linear`, also when the path was found with eq. 6; for `epipolar` the
/// final F's segment cost on the cleaned tracks). `a`, `b` and `anchors` are the inputs `out`
/// was aligned from.
pub fn cost_matrix(
    a: &Track,
    b: &Track,
    anchors: Option<&Anchors>,
    out: &AlignOutput,
) -> Result<viewsync_core::cost::CostMatrix, Error> {
    use viewsync_core::cost::{CostMatrix, SegmentEpipolar};
    let o = &out.options;
    let (n, m) = out.shape;
    if n * m > MAX_COST_MATRIX_CELLS {
        return Err(Error::Unsupported(format!(
            "the full {n}x{m} cost matrix is too large to draw (at most {MAX_COST_MATRIX_CELLS} cells)"
        )));
    }
    let (a, b, anchors) = preprocess(a, b, anchors, o)?;
    let prep = prepare(&a, &b, anchors.as_ref(), o.method.normalize())?;
    Ok(match &o.method {
        Method::Euclidean(_) => CostMatrix::from_cost(&Euclidean::new(&prep.a_px, &prep.b_px)?),
        Method::Fmatrix(_) => {
            let an = anchors.as_ref().ok_or(Error::NeedsAnchors {
                method: "fmatrix",
                min_points: None,
                shared: prep.points.len(),
            })?;
            let f = o.camera.from_anchors(&an.pairs().collect::<Vec<_>>())?;
            CostMatrix::from_cost(&SampsonCost::new(&prep.a_px, &prep.b_px, f)?)
        }
        Method::Rank(_) | Method::Linear(_) => {
            let c = rank_cost(&prep.a, &prep.b, &prep.anchors_a, &prep.anchors_b, o.camera)?;
            CostMatrix::from_cost(&&*c)
        }
        Method::Epipolar(_) => {
            let g = out
                .geometry
                .as_ref()
                .ok_or_else(|| Error::Unsupported("an epipolar alignment without its geometry".into()))?;
            // The cost the path was found with: on the cleaned tracks in working pixels, with
            // the final F.
            let w = g
                .working
                .as_ref()
                .ok_or_else(|| Error::Unsupported("an epipolar alignment without its working units".into()))?;
            let tau = viewsync_core::epipolar::TAU_SCALES * w.cell_scale_px;
            let (a_w, b_w) = (w.units[0].apply(&prep.a_px), w.units[1].apply(&prep.b_px));
            let inputs = viewsync_core::epipolar::epipolar_inputs(&a_w, &b_w);
            CostMatrix::from_cost(&SegmentEpipolar::new(&inputs.a, &inputs.b, &w.f, tau)?)
        }
    })
}

/// The alignment report (`FORMATS.md`, "Alignment report"): what a script needs without
/// parsing the summary. Every field is present; `None` is written as `null`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AlignReport {
    /// The method's label.
    pub method: String,
    /// `"affine"` or `"warp"`: what was used.
    pub time_model: &'static str,
    /// Why that time model (auto's evidence), when one was chosen.
    pub time_model_reason: Option<String>,
    /// `frame_b = offset_frames + rate · frame_a` (the affine fit, or the least-squares line
    /// through a warp's mapping).
    pub offset_frames: Option<f64>,
    /// See `offset_frames`.
    pub rate: Option<f64>,
    /// Standard error of the affine offset, frames.
    pub offset_se_frames: Option<f64>,
    /// First and last frame of A inside the overlap.
    pub overlap_a: [i64; 2],
    /// First and last frame of B inside the overlap.
    pub overlap_b: [i64; 2],
    /// Confidence in 0..1.
    pub confidence: Option<f64>,
    /// F with `x_bᵀ F x_a = 0` in the tracks' coordinates (pixels for tracks in pixels),
    /// row-major.
    pub fundamental_matrix: Option<[[f64; 3]; 3]>,
    /// Fraction of point pairs within 3 noise scales of their epipolar lines.
    pub inlier_ratio: Option<f64>,
    /// The residual noise scale in the tracks' units (px for tracks in pixels).
    pub noise_px: Option<f64>,
    /// Frames where left/right label swaps were undone.
    pub frames_repaired: usize,
    /// Why the result may be untrustworthy.
    pub warnings: Vec<String>,
    /// Levels of halved tracks the first path came from (0: the whole grid was aligned).
    pub coarse_to_fine_levels: usize,
    /// A's frame rate (frames per second), where known (a video's, or given).
    pub fps_a: Option<f64>,
    /// B's frame rate, where known. With both known, `rate` is timed from their ratio.
    pub fps_b: Option<f64>,
    /// Per view (`a`, `b`), the runs of frames `[first, last]` inside the aligned span where
    /// no point used was observed.
    pub frames_unobserved: FramesUnobserved,
}

/// Per view, runs of frames `[first, last]` that were not observed (see
/// [`AlignReport::frames_unobserved`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FramesUnobserved {
    /// A's runs.
    pub a: Vec<[i64; 2]>,
    /// B's runs.
    pub b: Vec<[i64; 2]>,
}

impl AlignOutput {
    /// The report.
    pub fn report(&self) -> AlignReport {
        let g = self.geometry.as_ref();
        let t = g.and_then(|g| g.time.as_ref());
        let finite = |v: f64| v.is_finite().then_some(v);
        AlignReport {
            method: self.options.label(),
            time_model: self.time_model().name(),
            time_model_reason: t.map(|t| t.reason.clone()),
            offset_frames: self.line.map(|l| l.0).and_then(finite),
            rate: self.line.map(|l| l.1).and_then(finite),
            offset_se_frames: t.map(|t| t.offset_se).and_then(finite),
            overlap_a: [self.overlap.0 .0, self.overlap.0 .1],
            overlap_b: [self.overlap.1 .0, self.overlap.1 .1],
            confidence: g.map(|g| g.confidence),
            fundamental_matrix: g.map(|g| {
                // Ours is ãᵀ F b̃ = 0; the report's is x_bᵀ F x_a = 0: the transpose.
                let f = g.f.transpose();
                [
                    [f[(0, 0)], f[(0, 1)], f[(0, 2)]],
                    [f[(1, 0)], f[(1, 1)], f[(1, 2)]],
                    [f[(2, 0)], f[(2, 1)], f[(2, 2)]],
                ]
            }),
            inlier_ratio: g.map(|g| g.inlier_ratio),
            noise_px: g.map(|g| g.scale_px),
            frames_repaired: g.map_or(0, |g| g.repaired),
            warnings: self.warnings(),
            coarse_to_fine_levels: g.map_or(0, |g| g.coarse_levels),
            fps_a: self.fps[0],
            fps_b: self.fps[1],
            frames_unobserved: FramesUnobserved {
                a: self.unobserved[0].iter().map(|&(f0, f1)| [f0, f1]).collect(),
                b: self.unobserved[1].iter().map(|&(f0, f1)| [f0, f1]).collect(),
            },
        }
    }
}
