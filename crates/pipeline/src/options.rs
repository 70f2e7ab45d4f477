//! How to align, as types: one enum of methods, each with its own parameters and defaults.
//!
//! Combinations that cannot work are not representable where that is cheap (a band *or* a
//! pyramid; eq. 6 only for `rank`; the temporal prior only for `epipolar`); the few that remain
//! are refused by [`AlignOptions::validate`] with a typed [`Error::Options`].
//!
//! The options have one text form, the *label* used in tables and accepted by every front end:
//! a method name followed by `+`-separated modifiers, e.g. `epipolar`, `epipolar+dtw`,
//! `rank+eq6+pyr3seed`, `rank+raw`, `euclidean+band10`, `fmatrix+subseq+affine`.
//!
//! ```
//! use viewsync_pipeline::{AlignOptions, Method};
//! let o: AlignOptions = "rank+eq6+pyr3seed".parse().unwrap();
//! assert!(matches!(&o.method, Method::Rank(r) if r.accumulate));
//! assert_eq!(o.to_string(), "rank+eq6+pyr3seed");
//! assert_eq!(AlignOptions::default().to_string(), "epipolar");
//! ```
use crate::Error;
use std::fmt;
use std::str::FromStr;
use viewsync_core::dtw::StepWeights;
use viewsync_core::epipolar::DEFAULT_PENALTY;
use viewsync_core::geometry::CameraModel;

/// The pyramid's default search radius: two frames either side of the propagated path absorbs
/// the factor-2 rounding and one frame of coarse error.
pub const DEFAULT_PYRAMID_RADIUS: usize = 2;

/// The temporal pyramid of sec. 2.3: coarse-to-fine DTW.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Pyramid {
    /// Levels, at least 2 (1 level is no pyramid).
    pub levels: usize,
    /// Frames around the propagated path searched at each finer level.
    pub radius: usize,
    /// Seed eq. 6's `M_P` at each finer level with the coarser level's matches (step 3).
    pub seed: bool,
}

impl Pyramid {
    /// `levels` levels with the default radius, unseeded.
    pub fn new(levels: usize) -> Self {
        Self {
            levels,
            radius: DEFAULT_PYRAMID_RADIUS,
            seed: false,
        }
    }
}

/// Which cells DTW searches.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Search {
    /// Every cell.
    #[default]
    Full,
    /// A Sakoe–Chiba band of this radius (frames of B) around the straight diagonal.
    Band(f64),
    /// Coarse-to-fine over the temporal pyramid.
    Pyramid(Pyramid),
}

/// The DTW settings of the path-search methods (`rank`, `euclidean`, `fmatrix`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct Dtw {
    /// Which cells are searched.
    pub search: Search,
    /// Step weights and the penalty per non-diagonal step.
    pub weights: StepWeights,
}

/// The paper's rank constraint (σ₉ of the observation matrix, eq. 5; eq. 6 when accumulating).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Rank {
    /// Hartley-normalise each view (off reproduces the paper literally).
    pub normalize: bool,
    /// Eq. 6: stack the rows of the pairs matched on the path (perspective camera only).
    pub accumulate: bool,
    /// The DTW settings.
    pub dtw: Dtw,
}

impl Default for Rank {
    fn default() -> Self {
        Self {
            normalize: true,
            accumulate: false,
            dtw: Dtw::default(),
        }
    }
}

/// The best linear warp `a·i + b` under the rank cost.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Linear {
    /// Hartley-normalise each view.
    pub normalize: bool,
}

impl Default for Linear {
    fn default() -> Self {
        Self { normalize: true }
    }
}

pub use viewsync_core::epipolar::{Epipolar, TimeModel, Warp};

/// The method, with its own parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Method {
    /// Beyond the paper, the default (see [`Epipolar`]).
    Epipolar(Epipolar),
    /// The paper's rank constraint.
    Rank(Rank),
    /// Euclidean distance of raw coordinates (not view-invariant).
    Euclidean(Dtw),
    /// Sampson distance to the epipolar geometry of F estimated from the anchors.
    Fmatrix(Dtw),
    /// The best linear warp under the rank cost.
    Linear(Linear),
}

impl Default for Method {
    fn default() -> Self {
        Method::Epipolar(Epipolar::default())
    }
}

/// The method names, as the label grammar spells them.
pub const METHOD_NAMES: [&str; 5] = ["epipolar", "rank", "euclidean", "fmatrix", "linear"];

impl Method {
    /// True for the methods whose costs need every frame observed (rank, euclidean, fmatrix,
    /// linear): their tracks' gaps are filled when read. The default method takes missing
    /// observations as they are: a frame weighs by the points it shows, and where nothing is
    /// seen the time model carries the timing.
    pub fn needs_complete_frames(&self) -> bool {
        !matches!(self, Method::Epipolar(_))
    }

    /// The method's name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Epipolar(_) => "epipolar",
            Method::Rank(_) => "rank",
            Method::Euclidean(_) => "euclidean",
            Method::Fmatrix(_) => "fmatrix",
            Method::Linear(_) => "linear",
        }
    }

    /// The method of this name with its defaults.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "epipolar" => Method::Epipolar(Epipolar::default()),
            "rank" => Method::Rank(Rank::default()),
            "euclidean" => Method::Euclidean(Dtw::default()),
            "fmatrix" => Method::Fmatrix(Dtw::default()),
            "linear" => Method::Linear(Linear::default()),
            _ => return None,
        })
    }

    /// The DTW settings, for the methods that have them.
    pub fn dtw(&self) -> Option<&Dtw> {
        match self {
            Method::Rank(r) => Some(&r.dtw),
            Method::Euclidean(d) | Method::Fmatrix(d) => Some(d),
            _ => None,
        }
    }

    /// The DTW settings, mutable.
    pub fn dtw_mut(&mut self) -> Option<&mut Dtw> {
        match self {
            Method::Rank(r) => Some(&mut r.dtw),
            Method::Euclidean(d) | Method::Fmatrix(d) => Some(d),
            _ => None,
        }
    }

    /// The pyramid, when the method searches one.
    pub fn pyramid(&self) -> Option<Pyramid> {
        match self.dtw()?.search {
            Search::Pyramid(p) => Some(p),
            _ => None,
        }
    }

    /// The band radius, when the method searches a band.
    pub fn band(&self) -> Option<f64> {
        match self {
            Method::Epipolar(e) => e.band,
            _ => match self.dtw()?.search {
                Search::Band(r) => Some(r),
                _ => None,
            },
        }
    }

    /// Whether the rank cost runs on normalised coordinates (always, for the other methods'
    /// view-invariant costs; they work in pixels).
    pub fn normalize(&self) -> bool {
        match self {
            Method::Rank(r) => r.normalize,
            Method::Linear(l) => l.normalize,
            _ => true,
        }
    }

    /// Eq. 6.
    pub fn accumulate(&self) -> bool {
        matches!(self, Method::Rank(r) if r.accumulate)
    }
}

/// How to align: the method and what applies to every method.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct AlignOptions {
    /// The method and its parameters.
    pub method: Method,
    /// Partial overlap: the shorter track is an excerpt of the longer (open begin and end).
    pub subsequence: bool,
    /// Moving camera: subtract this static point's track from every other point of its view.
    pub stabilize: Option<String>,
    /// Camera model: perspective (8-point geometry) or affine (distant or zoomed cameras).
    pub camera: CameraModel,
}

impl AlignOptions {
    /// Options with this method and the rest by default.
    pub fn with_method(method: Method) -> Self {
        Self {
            method,
            ..Self::default()
        }
    }

    /// Refuses the combinations the types cannot rule out.
    pub fn validate(&self) -> Result<(), Error> {
        let m = &self.method;
        if let Method::Epipolar(e) = m {
            if e.iterations == 0 {
                return Err(Error::options("iterations", "must be at least 1"));
            }
        }
        if let Some(p) = m.pyramid() {
            if p.levels < 2 {
                return Err(Error::options("pyramid", "needs at least 2 levels"));
            }
        }
        if let Some(r) = m.band() {
            if !(r.is_finite() && r >= 0.0) {
                return Err(Error::options(
                    "band",
                    format!("the radius must be a finite number >= 0, got {r}"),
                ));
            }
        }
        if let Method::Epipolar(e) = m {
            if !(e.min_overlap > 0.0 && e.min_overlap <= 1.0) {
                return Err(Error::options(
                    "min_overlap",
                    format!("must be in (0, 1], got {}", e.min_overlap),
                ));
            }
            if e.time == TimeModel::Affine && self.subsequence {
                return Err(Error::options(
                    "subsequence",
                    "an excerpt is a warp's special case: with the affine time model the overlap is found on its own",
                ));
            }
            if !(e.prior.is_finite() && e.prior >= 0.0) {
                return Err(Error::options(
                    "prior",
                    format!("must be a finite number >= 0, got {}", e.prior),
                ));
            }
        }
        if m.accumulate() && self.camera == CameraModel::Affine {
            return Err(Error::options(
                "accumulate",
                "eq. 6 is implemented for the perspective camera only",
            ));
        }
        if self.subsequence
            && (matches!(m, Method::Linear(_)) || m.pyramid().is_some() || m.accumulate() || m.band().is_some())
        {
            return Err(Error::options(
                "subsequence",
                "works with the full DTW of epipolar, rank (eq. 5), euclidean and fmatrix; not with linear, a pyramid, eq. 6 or a band",
            ));
        }
        Ok(())
    }

    /// The label (same as `to_string()`).
    pub fn label(&self) -> String {
        self.to_string()
    }
}

impl fmt::Display for AlignOptions {
    /// The label: the method's name and the modifiers that differ from the defaults.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.method;
        f.write_str(m.name())?;
        if matches!(m, Method::Rank(_) | Method::Linear(_)) {
            if m.accumulate() {
                f.write_str("+eq6")?;
            }
            if !m.normalize() {
                f.write_str("+raw")?;
            }
        }
        if let Some(p) = m.pyramid() {
            write!(f, "+pyr{}", p.levels)?;
            if p.seed {
                f.write_str("seed")?;
            }
            if p.radius != DEFAULT_PYRAMID_RADIUS {
                write!(f, "+radius{}", p.radius)?;
            }
        }
        if let Some(b) = m.band() {
            write!(f, "+band{b}")?;
        }
        if self.subsequence {
            f.write_str("+subseq")?;
        }
        if let Some(p) = &self.stabilize {
            write!(f, "+stabilize:{p}")?;
        }
        if self.camera == CameraModel::Affine {
            f.write_str("+affine")?;
        }
        if let Method::Epipolar(e) = m {
            if e.prior != DEFAULT_PENALTY {
                write!(f, "+prior{}", e.prior)?;
            }
            if e.warp == Warp::Dtw {
                f.write_str("+dtw")?;
            }
            if e.time != TimeModel::Auto {
                write!(f, "+time:{}", e.time.name())?;
            }
            if e.min_overlap != viewsync_core::epipolar::DEFAULT_MIN_OVERLAP {
                write!(f, "+overlap{}", e.min_overlap)?;
            }
            if e.iterations != viewsync_core::epipolar::MAX_ITERATIONS {
                write!(f, "+iter{}", e.iterations)?;
            }
            if e.starts != viewsync_core::epipolar::START_SLOPES.len() {
                write!(f, "+starts{}", e.starts)?;
            }
        }
        Ok(())
    }
}

/// Why a label did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LabelError {
    /// The first part is not a method name.
    #[error("unknown method '{0}': use epipolar, rank, euclidean, fmatrix or linear")]
    UnknownMethod(String),
    /// A modifier that does not exist or does not apply to the method.
    #[error("'{modifier}' does not apply to method {method}")]
    Modifier {
        /// The method.
        method: &'static str,
        /// The modifier.
        modifier: String,
    },
}

impl FromStr for AlignOptions {
    type Err = LabelError;

    /// Parses a label (the inverse of `Display`; modifiers in any order).
    fn from_str(label: &str) -> Result<Self, LabelError> {
        let mut parts = label.split('+');
        let name = parts.next().unwrap_or("");
        let method = Method::from_name(name).ok_or_else(|| LabelError::UnknownMethod(name.to_string()))?;
        let mut o = AlignOptions::with_method(method);
        let method_name = o.method.name();
        for p in parts {
            let bad = || LabelError::Modifier {
                method: method_name,
                modifier: p.to_string(),
            };
            let num = |prefix: &str| p.strip_prefix(prefix).and_then(|v| v.parse::<f64>().ok());
            match (p, &mut o.method) {
                ("eq6", Method::Rank(r)) => r.accumulate = true,
                ("raw", Method::Rank(Rank { normalize, .. }) | Method::Linear(Linear { normalize })) => {
                    *normalize = false
                }
                ("dtw", Method::Epipolar(e)) => e.warp = Warp::Dtw,
                ("time:auto", Method::Epipolar(e)) => e.time = TimeModel::Auto,
                ("time:affine", Method::Epipolar(e)) => e.time = TimeModel::Affine,
                ("time:warp", Method::Epipolar(e)) => e.time = TimeModel::Warp,
                (_, Method::Epipolar(e)) if p.starts_with("starts") => {
                    e.starts = p["starts".len()..]
                        .parse()
                        .ok()
                        .filter(|k| (1..=viewsync_core::epipolar::START_SLOPES.len()).contains(k))
                        .ok_or_else(bad)?
                }
                (_, Method::Epipolar(e)) if p.starts_with("iter") => {
                    e.iterations = p["iter".len()..].parse().ok().filter(|&k| k >= 1).ok_or_else(bad)?
                }
                (_, Method::Epipolar(e)) if p.starts_with("overlap") => {
                    e.min_overlap = num("overlap").ok_or_else(bad)?
                }
                ("subseq", _) => o.subsequence = true,
                ("affine", _) => o.camera = CameraModel::Affine,
                _ if p.starts_with("stabilize:") => o.stabilize = Some(p["stabilize:".len()..].to_string()),
                (_, Method::Epipolar(e)) if p.starts_with("prior") => e.prior = num("prior").ok_or_else(bad)?,
                (_, Method::Epipolar(e)) if p.starts_with("band") => e.band = Some(num("band").ok_or_else(bad)?),
                (_, m) if p.starts_with("pyr") => {
                    let rest = &p[3..];
                    let (digits, seed) = match rest.strip_suffix("seed") {
                        Some(d) => (d, true),
                        None => (rest, false),
                    };
                    let levels = digits.parse().map_err(|_| bad())?;
                    let d = m.dtw_mut().ok_or_else(bad)?;
                    let radius = match d.search {
                        Search::Pyramid(p) => p.radius,
                        _ => DEFAULT_PYRAMID_RADIUS,
                    };
                    d.search = Search::Pyramid(Pyramid { levels, radius, seed });
                }
                (_, m) if p.starts_with("radius") => {
                    let r = num("radius")
                        .filter(|r| r.fract() == 0.0 && *r >= 0.0)
                        .ok_or_else(bad)? as usize;
                    match m.dtw_mut() {
                        Some(Dtw {
                            search: Search::Pyramid(py),
                            ..
                        }) => py.radius = r,
                        _ => return Err(bad()),
                    }
                }
                (_, m) if p.starts_with("band") => {
                    let r = num("band").ok_or_else(bad)?;
                    m.dtw_mut().ok_or_else(bad)?.search = Search::Band(r);
                }
                _ => return Err(bad()),
            }
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every choice's names: each value prints as a name that parses back to it, and an unknown
    /// name lists the known ones (the CLI and Python parse with these, and nothing else).
    #[test]
    fn choice_names_round_trip() {
        for t in [TimeModel::Auto, TimeModel::Affine, TimeModel::Warp] {
            assert_eq!(t.to_string().parse::<TimeModel>(), Ok(t));
        }
        for w in [Warp::Smooth, Warp::Dtw] {
            assert_eq!(w.to_string().parse::<Warp>(), Ok(w));
        }
        for c in [CameraModel::Perspective, CameraModel::Affine] {
            assert_eq!(c.to_string().parse::<CameraModel>(), Ok(c));
        }
        let e = "fast".parse::<TimeModel>().unwrap_err();
        assert_eq!(e.to_string(), "unknown time model 'fast': use auto, affine or warp");
        assert_eq!(
            "Affine".parse::<CameraModel>().unwrap_err().expected,
            "perspective or affine"
        );
        assert!("".parse::<Warp>().is_err());
    }

    #[test]
    fn labels_round_trip() {
        for l in [
            "epipolar",
            "epipolar+dtw",
            "epipolar+prior2",
            "epipolar+band10",
            "rank",
            "rank+raw",
            "rank+eq6",
            "rank+pyr3",
            "rank+eq6+pyr3seed",
            "rank+pyr4+radius3",
            "euclidean+band12.5",
            "fmatrix+subseq+affine",
            "linear+raw",
            "epipolar+stabilize:pole",
            "epipolar+time:affine",
            "epipolar+time:warp+overlap0.5",
            "epipolar+dtw+time:warp+iter4",
            "epipolar+dtw+time:warp+iter3+starts1",
        ] {
            let o: AlignOptions = l.parse().unwrap_or_else(|e| panic!("{l}: {e}"));
            assert_eq!(o.to_string(), l);
        }
    }

    #[test]
    fn bad_labels() {
        assert!(matches!(
            "nope".parse::<AlignOptions>(),
            Err(LabelError::UnknownMethod(_))
        ));
        assert!(matches!(
            "epipolar+eq6".parse::<AlignOptions>(),
            Err(LabelError::Modifier { .. })
        ));
        assert!(matches!(
            "linear+pyr3".parse::<AlignOptions>(),
            Err(LabelError::Modifier { .. })
        ));
    }

    #[test]
    fn validation() {
        let bad = |l: &str| l.parse::<AlignOptions>().unwrap().validate().unwrap_err();
        assert!(matches!(
            bad("rank+eq6+affine"),
            Error::Options {
                option: "accumulate",
                ..
            }
        ));
        assert!(matches!(
            bad("rank+pyr3+subseq"),
            Error::Options {
                option: "subsequence",
                ..
            }
        ));
        assert!(matches!(bad("rank+pyr1"), Error::Options { option: "pyramid", .. }));
        assert!("epipolar+subseq".parse::<AlignOptions>().unwrap().validate().is_ok());
    }
}
