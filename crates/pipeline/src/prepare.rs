//! From tracks to the method's sequences: points paired by name, a moving camera stabilised,
//! each view Hartley-normalised.
use crate::{AlignOptions, Error};
use viewsync_core::rank::normalize_problem;
use viewsync_core::seq::Sequence;
use viewsync_types::{Anchors, Track};

/// The paired, normalised problem.
#[non_exhaustive]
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
    /// B frames per A frame from the tracks' frame rates, when both are known.
    pub rate: Option<f64>,
}

/// B's samples per sample of A from the tracks' frame rates, when both are known: the rates'
/// ratio, times the ratio of the tracks' frame steps (a video posed on every 2nd frame keeps
/// its frame numbers 0, 2, 4, …: one sample is two frames).
///
/// ```
/// use viewsync_pipeline::prepare::frame_rate_ratio;
/// use viewsync_types::Track;
/// let t = |frames: Vec<i64>, fps: f64| {
///     let n = frames.len();
///     Track::new(frames, vec!["p".into()], vec![[0.0; 2]; n], None).unwrap().with_fps(fps).unwrap()
/// };
/// assert_eq!(frame_rate_ratio(&t((0..10).collect(), 60.0), &t((0..10).collect(), 50.0)), Some(50.0 / 60.0));
/// // B posed on every 2nd frame: half as many samples per second.
/// let every2: Vec<i64> = (0..10).map(|k| 2 * k).collect();
/// assert_eq!(frame_rate_ratio(&t((0..10).collect(), 60.0), &t(every2, 60.0)), Some(0.5));
/// ```
pub fn frame_rate_ratio(a: &Track, b: &Track) -> Option<f64> {
    // The mean frame step (1 for consecutive frames).
    let step = |t: &Track| match (t.frames.first(), t.frames.last()) {
        (Some(f0), Some(f1)) if t.len() > 1 => (f1 - f0) as f64 / (t.len() - 1) as f64,
        _ => 1.0,
    };
    match (a.fps, b.fps) {
        (Some(fa), Some(fb)) => Some(fb / fa * step(a) / step(b)),
        _ => None,
    }
}

fn subset(track: &Track, idx: &[usize]) -> Result<Sequence, Error> {
    let np = track.points.len();
    let mut coords = Vec::with_capacity(track.len() * idx.len());
    let mut weights = Vec::with_capacity(track.len() * idx.len());
    for f in 0..track.len() {
        for &p in idx {
            coords.push(track.coords[f * np + p]);
            weights.push(track.confidence.as_ref().map_or(1.0, |c| c[f * np + p]));
        }
    }
    Ok(Sequence::new(idx.len(), coords, Some(weights)).expect("one weight per coordinate"))
}

/// Pairs the tracks by point name and normalises them (`normalize` off: pixel coordinates).
pub fn prepare(a: &Track, b: &Track, anchors: Option<&Anchors>, normalize: bool) -> Result<Prepared, Error> {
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
        return Err(Error::NoSharedPoints {
            a: list(&a.points),
            b: list(&b.points),
        });
    }
    let a_px = subset(a, &ia)?;
    let b_px = subset(b, &ib)?;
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
        rate: frame_rate_ratio(a, b),
    })
}

/// Up to six names, quoted, and how many in all.
pub(crate) fn list(v: &[String]) -> String {
    let mut s: Vec<String> = v.iter().take(6).map(|p| format!("'{p}'")).collect();
    if v.len() > 6 {
        s.push(format!("… ({} in all)", v.len()));
    }
    s.join(", ")
}

/// A stabilised track and its anchors (when given).
pub type Stabilized = (Track, Option<Vec<[f64; 2]>>);

/// The paper's moving-camera case (sec. 3.3): image coordinates relative to a static point of
/// the scene, `p − s`, with the static point itself removed; confidences multiply; anchors
/// (clicked on the first frame) are taken relative to the point's first position.
///
/// This is the one stabilisation in viewsync (the tracker's output uses it too).
pub fn stabilize(track: &Track, anchors: Option<&[[f64; 2]]>, point: &str, which: &str) -> Result<Stabilized, Error> {
    let problem = |problem: String| Error::Point {
        option: "stabilize",
        point: point.to_string(),
        track: which.to_string(),
        problem,
    };
    let Some(k) = track.point_index(point) else {
        return Err(problem(format!(
            "has no point '{point}' (it has {})",
            list(&track.points)
        )));
    };
    let np = track.points.len();
    if np < 2 {
        return Err(problem("has no other point to stabilise".into()));
    }
    if (0..track.len()).all(|f| !track.at(f, k)[0].is_finite()) {
        return Err(problem("never has the point".into()));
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
    let points = keep.iter().map(|&p| track.points[p].clone()).collect();
    let mut out = Track::new(track.frames.clone(), points, coords, conf)?;
    out.fps = track.fps;
    out.times = track.times.clone();
    Ok((out, anchors))
}

/// The inputs as the method sees them: stabilised when the options ask for it.
pub fn preprocess(
    a: &Track,
    b: &Track,
    anchors: Option<&Anchors>,
    opts: &AlignOptions,
) -> Result<(Track, Track, Option<Anchors>), Error> {
    let Some(point) = &opts.stabilize else {
        return Ok((a.clone(), b.clone(), anchors.cloned()));
    };
    let (sa, an_a) = stabilize(a, anchors.map(|x| &x.a[..]), point, "A")?;
    let (sb, an_b) = stabilize(b, anchors.map(|x| &x.b[..]), point, "B")?;
    let an = match (an_a, an_b) {
        (Some(a), Some(b)) => Some(Anchors::new(a, b)?),
        _ => None,
    };
    Ok((sa, sb, an))
}
