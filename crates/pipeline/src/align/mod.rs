//! `align`: B's frames matched to A's, by the chosen method.
//!
//! Points are paired by name (every point present in both tracks); a moving camera is
//! stabilised; each view is Hartley-normalised; the method's local cost is built and DTW
//! (optionally inside a band, or coarse-to-fine over the temporal pyramid) finds the path. The
//! default method (`epipolar`) lives whole in `viewsync_core::epipolar`; this module only
//! hands it the paired sequences and turns its indices back into the tracks' frame numbers.
use crate::options::TimeModel;
use crate::prepare::{prepare, preprocess};
use crate::timing;
use crate::{AlignOptions, Error, Method};
use std::borrow::Cow;
use viewsync_core::dtw::{Alignment, Ends};
use viewsync_core::epipolar::{align_default, DefaultOutput, DefaultParams};
use viewsync_core::geometry::CameraModel;
use viewsync_core::linear::LinearWarp;
use viewsync_core::par::Par;
use viewsync_core::progress::{Progress, Silent};
use viewsync_core::CoreError;
use viewsync_types::{Anchors, Mapping, PathRow, TimeBase, Track};

mod excerpt;
pub use excerpt::{locate_excerpt, Excerpt};
mod report;
pub use report::{AlignReport, FramesUnobserved};
mod search;
pub use search::{align_prepared, cost_matrix, excerpt_ends, rank_cost, MAX_COST_MATRIX_CELLS};
pub use viewsync_core::epipolar::{
    swap_groups, Geometry, TimeChoice, TimeFit, Verdict, Warning, Working, COPLANAR_CONFIDENCE, FEW_FRAMES,
    LOW_CONFIDENCE,
};

/// On a grid of frame times, the continuity repair of label swaps compares a point only with a
/// sighting at most this many grid frames old: across a run of dropped frames the motion went
/// on (a generated dance's B, 11 frames dropped, read as 48 swapped frames). Untimed tracks keep
/// every sighting: on the real demo a body hidden for 30 frames is labelled right by it.
const GRID_CONTINUITY_GAP: Option<usize> = Some(3);

/// How far beyond the ends of a grid alignment's mapping a frame of a timed track is still
/// mapped, in nominal frames: less than one grid step.
const GRID_EDGE_FRAMES: f64 = 0.999;

/// The result of an alignment.
#[derive(Debug, Clone)]
#[non_exhaustive]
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
    /// warp the least-squares line through the mapping. Where a track has frame times that are not
    /// a constant rate, in its clock (nominal frames, see [`crate::timing`]).
    pub line: Option<(f64, f64)>,
    /// First and last frame of A, and of B, on the path: the overlap.
    pub overlap: ((i64, i64), (i64, i64)),
    /// A's and B's frame rates (frames per second), where the tracks know them. When both are
    /// known the affine time model's rate is their ratio (up to a clock drift).
    pub fps: [Option<f64>; 2],
    /// `time_b = offset_s + rate_s · time_a` in seconds on the cameras' clocks, where both tracks
    /// have times or a frame rate (`line` through their time bases).
    pub seconds: Option<(f64, f64)>,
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

    /// Warnings (empty when the result looks trustworthy); `Display` words each.
    pub fn warnings(&self) -> Vec<Warning> {
        self.geometry.as_ref().map_or(Vec::new(), |g| g.all_warnings())
    }
}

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
    /// Set on the grids of tracks with frame times (see `DefaultParams::continuity_gap`).
    continuity_gap: Option<usize>,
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
            continuity_gap: None,
        })
    }
}

impl Aligner {
    /// An aligner with these options on the caller's thread (validated when it runs).
    pub fn new(options: AlignOptions) -> Self {
        Self {
            options,
            par: Par::Seq,
            continuity_gap: None,
        }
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
        let bases = [a.time_base(), b.time_base()];
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        if let Some(an) = anchors {
            check_anchors(an, opts.camera)?;
        }
        if !a.is_regular() || !b.is_regular() {
            return self.align_on_grid(a, b, anchors, progress);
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
                continuity_gap: self.continuity_gap,
            };
            let mut out = inner.align_with(&sa, &sb, an.as_ref(), progress)?;
            out.options = opts.clone();
            return Ok(out);
        }
        let prep = prepare(a, b, anchors, opts.method.normalize())?;
        let (alignment, linear, geometry, sub) = match &opts.method {
            Method::Epipolar(e) => {
                let mut p = DefaultParams::default();
                p.method = *e;
                p.subsequence = opts.subsequence;
                p.camera = opts.camera;
                p.rate = prep.rate;
                p.par = self.par;
                p.continuity_gap = self.continuity_gap;
                let (an_a, an_b) = prep
                    .anchors_px
                    .as_ref()
                    .map_or((&[][..], &[][..]), |an| (&an.a[..], &an.b[..]));
                let DefaultOutput {
                    alignment,
                    geometry,
                    times,
                    ..
                } = align_default(&prep.a_px, &prep.b_px, an_a, an_b, &prep.points, &p).map_err(|e| match e {
                    CoreError::Units { track, source } => Error::Units { track, source },
                    other => Error::Core(other),
                })?;
                (alignment, None, Some(geometry), Some(times))
            }
            _ => {
                let (al, lin) = align_prepared(&prep, opts, self.par)?;
                (al, lin, None, None)
            }
        };
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        let rows = path_rows(&alignment, a, b);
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
                let b_in_a = Ends::excerpt(a.len(), b.len()) == Ends::BExcerpt;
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
            seconds: None,
            unobserved,
        }
        .with_seconds(bases))
    }

    /// Tracks with frame times that are not a constant rate (see [`crate::timing`]): both sampled
    /// on a grid of their clocks, the grids aligned, the result carried back to the tracks' frames.
    fn align_on_grid(
        &self,
        a: &Track,
        b: &Track,
        anchors: Option<&Anchors>,
        progress: &dyn Progress,
    ) -> Result<AlignOutput, Error> {
        let bases = [a.time_base(), b.time_base()];
        let clocks = [timing::clock(a, bases[0]), timing::clock(b, bases[1])];
        let ga = timing::on_grid(a, &clocks[0], bases[0])?;
        let gb = timing::on_grid(b, &clocks[1], bases[1])?;
        let inner = Aligner {
            continuity_gap: GRID_CONTINUITY_GAP,
            ..self.clone()
        };
        let g = inner.align_with(&ga, &gb, anchors, progress)?;
        // A's frames inside the grid mapping, each to B's clock, then to B's frame index.
        let ma: Vec<f64> = g.mapping.frame_a.iter().map(|&f| f as f64).collect();
        let (Some(&lo), Some(&hi)) = (ma.first(), ma.last()) else {
            return Err(Error::TooFew("the alignment matched no frame".into()));
        };
        let b_index: Vec<f64> = (0..b.len()).map(|j| j as f64).collect();
        let last_b = (b.len() - 1) as f64;
        let mut pairs: Vec<(usize, f64)> = Vec::new();
        // A frame less than a grid step beyond the grid mapping's ends is mapped along its end
        // segment (a frame between two grid samples belongs to the overlap as much as they do).
        let (lo, hi) = (lo - GRID_EDGE_FRAMES, hi + GRID_EDGE_FRAMES);
        for (i, &ca) in clocks[0].iter().enumerate() {
            if ca <= lo || ca >= hi {
                continue;
            }
            let cb = timing::lerp(&ma, &g.mapping.frame_b, ca);
            pairs.push((i, timing::lerp(&clocks[1], &b_index, cb).clamp(0.0, last_b)));
        }
        if pairs.is_empty() {
            return Err(Error::TooFew("the alignment matched no frame of A".into()));
        }
        let mapping = Mapping {
            frame_a: pairs.iter().map(|&(i, _)| a.frames[i]).collect(),
            frame_b: pairs.iter().map(|&(_, j)| frame_at(&b.frames, j)).collect(),
        };
        // The path through the mapping's nearest frames, unit steps; each cell costs what the
        // grid's path cost at A's nearest grid frame.
        let cost_at = |i: usize| -> f64 {
            let c = clocks[0][i].round() as i64;
            let k = g.rows.partition_point(|r| r.frame_a < c).min(g.rows.len() - 1);
            g.rows[k].cost
        };
        let mut path: Vec<(usize, usize)> = Vec::new();
        for &(i, j) in &pairs {
            let j = (j.round() as usize).max(path.last().map_or(0, |p| p.1));
            if let Some(&(pi, pj)) = path.last() {
                let (mut ci, mut cj) = (pi, pj);
                while (ci, cj) != (i, j) {
                    if ci < i {
                        ci += 1;
                    }
                    if cj < j {
                        cj += 1;
                    }
                    path.push((ci, cj));
                }
            } else {
                path.push((i, j));
            }
        }
        let costs: Vec<f64> = path.iter().map(|&(i, _)| cost_at(i)).collect();
        let alignment = Alignment {
            total: costs.iter().sum(),
            path,
            costs,
        };
        let rows = path_rows(&alignment, a, b);
        let shared = |t: &Track| -> Vec<usize> { g.points.iter().filter_map(|p| t.point_index(p)).collect() };
        let (ra, rb) = (&rows[0], &rows[rows.len() - 1]);
        let excerpt = g.excerpt.is_some().then(|| {
            let b_in_a = Ends::excerpt(a.len(), b.len()) == Ends::BExcerpt;
            locate_excerpt(&mapping, b.frames[0] as f64, b.frames[b.len() - 1] as f64, b_in_a)
        });
        Ok(AlignOutput {
            options: self.options.clone(),
            alignment,
            overlap: ((ra.frame_a, rb.frame_a), (ra.frame_b, rb.frame_b)),
            rows,
            points: g.points.clone(),
            shape: (a.len(), b.len()),
            linear: g.linear,
            mapping,
            geometry: g.geometry,
            excerpt: excerpt.flatten(),
            // In clocks: nominal frames, the grid's own frame numbers.
            line: g.line,
            fps: [bases[0].map(|t| t.fps), bases[1].map(|t| t.fps)],
            seconds: None,
            unobserved: [a.unobserved_runs(&shared(a)), b.unobserved_runs(&shared(b))],
        }
        .with_seconds(bases))
    }
}

impl AlignOutput {
    /// The output with its line in seconds, where both tracks have a time base.
    fn with_seconds(mut self, bases: [Option<TimeBase>; 2]) -> Self {
        self.seconds = match (self.line, bases) {
            (Some(line), [Some(a), Some(b)]) => Some(timing::seconds_line(line, a, b)),
            _ => None,
        };
        self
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

/// The path in the tracks' frame numbers.
fn path_rows(alignment: &Alignment, a: &Track, b: &Track) -> Vec<PathRow> {
    alignment
        .path
        .iter()
        .zip(&alignment.costs)
        .map(|(&(i, j), &c)| PathRow {
            frame_a: a.frames[i],
            frame_b: b.frames[j],
            cost: c,
        })
        .collect()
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
