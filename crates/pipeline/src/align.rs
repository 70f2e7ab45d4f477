//! `align`: B's frames matched to A's, by the chosen method.
//!
//! Points are paired by name (every point present in both tracks); a moving camera is
//! stabilised; each view is Hartley-normalised; the method's local cost is built and DTW
//! (optionally inside a band, or coarse-to-fine over the temporal pyramid) finds the path. The
//! default method (`epipolar`) lives whole in `viewsync_core::epipolar`; this module only
//! hands it the paired sequences and turns its indices back into the tracks' frame numbers.
use crate::options::{Dtw, Search, Warp};
use crate::prepare::{prepare, preprocess, Prepared};
use crate::{AlignOptions, Error, Method};
use viewsync_core::cost::{Euclidean, LocalCost, SampsonCost};
use viewsync_core::dtw::{dtw_path_dependent, dtw_with, Alignment, DtwOptions, Ends, Window};
use viewsync_core::epipolar::{align_epipolar, EpipolarParams};
use viewsync_core::geometry::{CameraModel, Matrix9};
use viewsync_core::linear::{best_linear, linear_path, LinearWarp};
use viewsync_core::par::Par;
use viewsync_core::progress::{Progress, Silent};
use viewsync_core::pyramid::{coarse_to_fine, resample_sequence};
use viewsync_core::rank::{path_moments, AccumulatedRankCost, RankCost};
use viewsync_core::seq::Sequence;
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
                let (al, g, sub) = run_epipolar(&prep, e, opts, self.par)?;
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
fn run_epipolar(
    prep: &Prepared,
    e: &crate::options::Epipolar,
    opts: &AlignOptions,
    par: Par,
) -> Result<(Alignment, Geometry, Vec<f64>), Error> {
    let (n, m) = (prep.a_px.len(), prep.b_px.len());
    let anchors: Vec<([f64; 2], [f64; 2])> = prep
        .anchors_px
        .as_ref()
        .map(|an| an.pairs().collect())
        .unwrap_or_default();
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
        par,
    };
    let (_, r) = align_epipolar(&prep.a_px, &prep.b_px, &anchors, &params)?;
    let confidence = r.inlier_ratio * (-(r.scale_px / CONFIDENCE_SCALE_PX).powi(2)).exp();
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

/// The residual scale (px) at which the confidence falls to 1/e of the inlier ratio.
const CONFIDENCE_SCALE_PX: f64 = 5.0;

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
            // The cost the path was found with: on the cleaned tracks, with the final F.
            let tau = viewsync_core::epipolar::TAU_SCALES * g.cell_scale_px;
            let inputs = viewsync_core::epipolar::epipolar_inputs(&prep.a_px, &prep.b_px);
            CostMatrix::from_cost(&SegmentEpipolar::new(&inputs.a, &inputs.b, &g.f, tau)?)
        }
    })
}
