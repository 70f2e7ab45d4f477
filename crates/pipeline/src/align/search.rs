//! The path-search methods (the paper's and the baselines) and `linear` on a prepared problem,
//! and the full cost matrix behind any alignment, for plots.
use super::AlignOutput;
use crate::options::{Dtw, Search};
use crate::prepare::{prepare, preprocess, Prepared};
use crate::{AlignOptions, Error, Method};
use viewsync_core::cost::{Euclidean, LocalCost, SampsonCost};
use viewsync_core::dtw::{dtw_path_dependent, dtw_with, Alignment, DtwOptions, Ends, Window};
use viewsync_core::geometry::{CameraModel, Matrix9};
use viewsync_core::linear::{best_linear, linear_path, LinearWarp};
use viewsync_core::par::Par;
use viewsync_core::pyramid::{coarse_to_fine, resample_sequence};
use viewsync_core::rank::{path_moments, AccumulatedRankCost, RankCost};
use viewsync_core::seq::Sequence;
use viewsync_types::{Anchors, Track};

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
    Ends::excerpt(n, m)
}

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
