//! Kernel-based mean-shift tracking (Comaniciu, Ramesh & Meer, CVPR 2000), the tracker of the
//! paper's experiments.
//!
//! A target is a disc of radius `h` around a point (by default sized to the blob under the point
//! on the first frame, [`target_radius`]). Its model is a colour histogram (8 levels
//! per channel) weighted by the Epanechnikov profile `k(r) = 1 − r²` (`r` = distance / `h`):
//!
//! ```text
//!   q_u = C · Σ_i k(‖x_i − y‖² / h²) · δ[b(x_i) − u]
//! ```
//!
//! and a candidate at `y` has the histogram `p_u(y)` built the same way. Their similarity is the
//! Bhattacharyya coefficient `ρ(y) = Σ_u √(p_u(y) q_u)`. Maximising ρ by mean shift: with the
//! Epanechnikov kernel the shadow kernel is flat, so each step moves to the weighted centroid
//!
//! ```text
//!   y₁ = Σ_i x_i w_i / Σ_i w_i,    w_i = √(q_{b(x_i)} / p_{b(x_i)}(y₀)),
//! ```
//!
//! over the pixels of the disc around `y₀`, until the step is below `EPSILON_PX`.
//!
//! Two additions make it dependable on small markers and fast limbs:
//! * the target model is *background-weighted*: each bin is scaled by its contrast
//!   `clamp((d_u − κ o_u)/d_u, 0, 1)` between its density `d_u` inside the disc and `o_u` in a
//!   ring around it (κ = 3), so the scene a marker moves over gets no weight: the mean-shift step becomes the
//!   centroid of the marker's own pixels (sub-pixel, unbiased), and a vanished marker drops ρ to
//!   ~0. A target with too little distinct colour (a textured patch) falls back to the classic
//!   background weighting `min(o*/o_u, 1)` (the "corrected BWH" of Ning et al. 2012);
//! * the start of each frame's search is predicted with constant velocity, and when the
//!   similarity at convergence falls below the loss threshold the tracker searches a ring of
//!   starts around the prediction before declaring the target lost. A lost target yields missing
//!   values (never a guess) until the search finds it again.
//!
//! Pixel centres are at integer coordinates: pixel `(i, j)` is the point `(i, j)`.
//!
//! ```
//! use image::{Rgb, RgbImage};
//! use viewsync_vision::tracker::{MeanShift, TrackerOptions};
//! // A red disc moving right by 3 px per frame over grey.
//! let frame = |cx: f64| {
//!     RgbImage::from_fn(80, 60, |x, y| {
//!         let d = ((x as f64 - cx).powi(2) + (y as f64 - 30.0).powi(2)).sqrt();
//!         if d < 6.0 { Rgb([220, 30, 30]) } else { Rgb([120, 120, 120]) }
//!     })
//! };
//! let mut t = MeanShift::new(&frame(20.0), [20.0, 30.0], &TrackerOptions::default()).unwrap();
//! for k in 1..10 {
//!     let obs = t.track(&frame(20.0 + 3.0 * k as f64));
//!     let p = obs.position.unwrap();
//!     assert!((p[0] - (20.0 + 3.0 * k as f64)).abs() < 0.5 && (p[1] - 30.0).abs() < 0.5);
//! }
//! ```
use crate::VisionError as AppError;
use image::RgbImage;
use std::path::Path;
use std::time::Instant;
use viewsync_io::video::VideoReader;
use viewsync_types::Track;

/// Histogram levels per colour channel (8³ bins). Measured on rendered H.264 cases
/// (`viewsync track --evaluate`): 16 levels split a small marker's colour, blurred by yuv420p's
/// half-resolution chroma, over neighbouring bins from frame to frame and lost a cartwheel's
/// markers in 30 % of frames; 8 levels lose under 2 % and still tell saturated markers from a
/// muted scene.
pub const LEVELS: usize = 8;
const BINS: usize = LEVELS * LEVELS * LEVELS;
/// Mean shift stops when a step is shorter than this (pixels).
pub const EPSILON_PX: f64 = 0.02;
/// At most this many mean-shift steps per start.
pub const MAX_ITER: usize = 30;
/// The background ring reaches this many radii from the target's centre.
const BACKGROUND_RING: f64 = 2.5;
/// Default relative similarity ρ/ρ₀ (ρ₀ = the coefficient where the target was learned) below
/// which the target counts as lost: a marker half the size it was learned at, or partly hidden,
/// still scores ~0.7; the scene without the marker scores ~0 (its colours carry no weight).
pub const DEFAULT_LOST_BELOW: f64 = 0.5;
/// Default kernel radius (pixels): covers a marker of radius ≤ 8 px with some margin.
pub const DEFAULT_RADIUS: f64 = 10.0;
/// A colour counts as the target's only where it is this many times denser inside the kernel
/// than in the ring around it: 1 would let a floor tile that happens to fill more of the kernel
/// than of the ring pull the centroid by pixels.
const CONTRAST_KAPPA: f64 = 3.0;
/// Below this share of the model's mass in colours distinct from the surroundings, the target is
/// a textured patch rather than a marker and gets the classic background weighting.
const MIN_DISTINCT: f64 = 0.2;
/// Re-detection starts: this many directions on each ring around the prediction.
const RING_STARTS: usize = 8;
/// An automatic kernel radius is this many target radii…
const AUTO_RADIUS_SCALE: f64 = 1.4;
/// …plus this margin (pixels): room for the target to move between frames.
const AUTO_RADIUS_MARGIN: f64 = 3.0;
/// Bounds of the automatic radius (pixels).
pub const AUTO_RADIUS_RANGE: (f64, f64) = (6.0, 40.0);
/// Rings at these multiples of the radius.
const RING_RADII: [f64; 3] = [1.0, 2.0, 3.0];

/// Tracker settings.
#[derive(Debug, Clone)]
pub struct TrackerOptions {
    /// Kernel radius `h` (pixels); with `auto_radius`, only the fallback.
    pub radius: f64,
    /// Size the kernel to each target on the first frame ([`target_radius`]).
    pub auto_radius: bool,
    /// Relative similarity ρ/ρ₀ below which the target is lost.
    pub lost_below: f64,
}

impl Default for TrackerOptions {
    fn default() -> Self {
        Self {
            radius: DEFAULT_RADIUS,
            auto_radius: true,
            lost_below: DEFAULT_LOST_BELOW,
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Where the target is, or `None` when it is lost.
    pub position: Option<[f64; 2]>,
    /// The Bhattacharyya coefficient at the reported (or best) position, relative to its value
    /// on the frame where the target was learned, in [0, 1].
    pub similarity: f64,
}

#[inline]
fn bin(p: &[u8]) -> usize {
    const SHIFT: u32 = 8 - LEVELS.trailing_zeros();
    ((p[0] as usize >> SHIFT) * LEVELS + (p[1] as usize >> SHIFT)) * LEVELS + (p[2] as usize >> SHIFT)
}

/// Pixels of the disc of radius `h` around `c`, clipped to the image: calls `f(x, y, bin, r²/h²)`.
fn for_disc(img: &RgbImage, c: [f64; 2], h: f64, mut f: impl FnMut(f64, f64, usize, f64)) {
    let (w, ht) = (img.width() as i64, img.height() as i64);
    let x0 = ((c[0] - h).ceil() as i64).max(0);
    let x1 = ((c[0] + h).floor() as i64).min(w - 1);
    let y0 = ((c[1] - h).ceil() as i64).max(0);
    let y1 = ((c[1] + h).floor() as i64).min(ht - 1);
    let inv = 1.0 / (h * h);
    let raw = img.as_raw();
    for y in y0..=y1 {
        let dy = y as f64 - c[1];
        let row = (y * w) as usize * 3;
        for x in x0..=x1 {
            let dx = x as f64 - c[0];
            let r2 = (dx * dx + dy * dy) * inv;
            if r2 < 1.0 {
                let i = row + x as usize * 3;
                f(x as f64, y as f64, bin(&raw[i..i + 3]), r2);
            }
        }
    }
}

/// Epanechnikov-weighted histogram around `c`, normalised to sum 1 (all zeros if empty).
fn histogram(img: &RgbImage, c: [f64; 2], h: f64, out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    let mut total = 0.0;
    for_disc(img, c, h, |_, _, b, r2| {
        let k = 1.0 - r2;
        out[b] += k;
        total += k;
    });
    if total > 0.0 {
        out.iter_mut().for_each(|v| *v /= total);
    }
}

/// A mean-shift tracker of one target.
#[derive(Debug, Clone)]
pub struct MeanShift {
    model: Vec<f64>,
    /// Bins present in the model (the only ones that can contribute to ρ).
    support: Vec<usize>,
    pos: [f64; 2],
    vel: [f64; 2],
    lost: bool,
    opts: TrackerOptions,
    scratch: Vec<f64>,
    rho_ref: f64,
}

impl MeanShift {
    /// Learns the target at `center` of `frame`.
    pub fn new(frame: &RgbImage, center: [f64; 2], opts: &TrackerOptions) -> Result<Self, AppError> {
        let (w, h) = (frame.width() as f64, frame.height() as f64);
        if !(opts.radius.is_finite() && opts.radius >= 2.0) {
            return Err(AppError::options(
                "radius",
                format!("must be at least 2 px, got {}", opts.radius),
            ));
        }
        if !(opts.lost_below >= 0.0 && opts.lost_below < 1.0) {
            return Err(AppError::options(
                "lost_below",
                format!("must be in [0, 1), got {}", opts.lost_below),
            ));
        }
        if !(center[0] >= 0.0 && center[1] >= 0.0 && center[0] <= w - 1.0 && center[1] <= h - 1.0) {
            return Err(AppError::Target(format!(
                "({}, {}) is outside the {}×{} frame",
                center[0], center[1], w, h
            )));
        }
        let mut opts = opts.clone();
        if opts.auto_radius {
            if let Some(t) = target_radius(frame, center) {
                opts.radius =
                    (AUTO_RADIUS_SCALE * t + AUTO_RADIUS_MARGIN).clamp(AUTO_RADIUS_RANGE.0, AUTO_RADIUS_RANGE.1);
            }
        }
        let opts = &opts;
        let r = opts.radius;
        let mut model = vec![0.0; BINS];
        histogram(frame, center, r, &mut model);
        // Background weighting, from colour densities (per pixel) inside the disc and in the
        // ring r..BACKGROUND_RING·r around it.
        let (mut inner, mut ring) = (vec![0.0f64; BINS], vec![0.0f64; BINS]);
        let (mut n_in, mut n_ring) = (0.0f64, 0.0f64);
        for_disc(frame, center, BACKGROUND_RING * r, |x, y, b, _| {
            if (x - center[0]).powi(2) + (y - center[1]).powi(2) < r * r {
                inner[b] += 1.0;
                n_in += 1.0;
            } else {
                ring[b] += 1.0;
                n_ring += 1.0;
            }
        });
        if n_ring > 0.0 && n_in > 0.0 {
            // A colour keeps the weight (d_in − κ·d_ring)/d_in (clipped to [0, 1]): a marker's
            // colour, absent around it, keeps 1; the scene it moves over, as dense around the
            // target as inside (or up to κ times denser inside, on a tile edge), gets 0.
            let contrast: Vec<f64> = (0..BINS)
                .map(|b| {
                    let (di, dr) = (inner[b] / n_in, ring[b] / n_ring);
                    if di > 0.0 {
                        ((di - CONTRAST_KAPPA * dr) / di).clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect();
            let kept: f64 = model.iter().zip(&contrast).map(|(q, c)| q * c).sum();
            if kept >= MIN_DISTINCT {
                model.iter_mut().zip(&contrast).for_each(|(q, c)| *q *= c);
            } else {
                // A target coloured like its surroundings (a textured patch): the classic
                // background-weighted histogram, v_u = min(o*/o_u, 1).
                let o_min = ring.iter().copied().filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
                for (q, &o) in model.iter_mut().zip(&ring) {
                    if o > 0.0 {
                        *q *= (o_min / o).min(1.0);
                    }
                }
            }
            let s: f64 = model.iter().sum();
            if s > 0.0 {
                model.iter_mut().for_each(|q| *q /= s);
            }
        }
        let support = (0..BINS).filter(|&b| model[b] > 0.0).collect();
        let mut t = Self {
            model,
            support,
            pos: center,
            vel: [0.0, 0.0],
            lost: false,
            opts: opts.clone(),
            scratch: vec![0.0; BINS],
            rho_ref: 1.0,
        };
        // ρ of the target where it was learned: a small marker in a large kernel never scores
        // near 1, so similarities are reported (and compared with the threshold) relative to it.
        histogram(frame, center, r, &mut t.scratch);
        let rho0 = t.rho();
        if rho0 <= 0.0 {
            return Err(AppError::Target(format!(
                "({}, {}): nothing to track there (the kernel is empty)",
                center[0], center[1]
            )));
        }
        t.rho_ref = rho0;
        Ok(t)
    }

    /// ρ between the model and the candidate histogram in `scratch`.
    fn rho(&self) -> f64 {
        self.support
            .iter()
            .map(|&b| (self.model[b] * self.scratch[b]).sqrt())
            .sum::<f64>()
            .min(1.0)
    }

    /// Mean shift from `start`: the converged position and its similarity.
    fn converge(&mut self, frame: &RgbImage, start: [f64; 2]) -> ([f64; 2], f64) {
        let h = self.opts.radius;
        let (w, ht) = (frame.width() as f64 - 1.0, frame.height() as f64 - 1.0);
        let mut y = [start[0].clamp(0.0, w), start[1].clamp(0.0, ht)];
        for _ in 0..MAX_ITER {
            let mut p = std::mem::take(&mut self.scratch);
            histogram(frame, y, h, &mut p);
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            let model = &self.model;
            for_disc(frame, y, h, |x, yy, b, _| {
                let q = model[b];
                if q > 0.0 && p[b] > 0.0 {
                    let wi = (q / p[b]).sqrt();
                    sx += wi * x;
                    sy += wi * yy;
                    sw += wi;
                }
            });
            self.scratch = p;
            if sw <= 0.0 {
                break;
            }
            let next = [(sx / sw).clamp(0.0, w), (sy / sw).clamp(0.0, ht)];
            let step = ((next[0] - y[0]).powi(2) + (next[1] - y[1]).powi(2)).sqrt();
            y = next;
            if step < EPSILON_PX {
                break;
            }
        }
        histogram(frame, y, h, &mut self.scratch);
        (y, (self.rho() / self.rho_ref).min(1.0))
    }

    /// Finds the target in the next frame.
    pub fn track(&mut self, frame: &RgbImage) -> Observation {
        let predicted = [self.pos[0] + self.vel[0], self.pos[1] + self.vel[1]];
        let (mut best, mut best_rho) = self.converge(frame, predicted);
        if best_rho < self.opts.lost_below {
            // Re-detect: the unpredicted position, then rings of starts around the prediction
            // (wider while the target stays lost).
            let mut starts = vec![self.pos];
            let reach = if self.lost { RING_RADII.len() } else { 2 };
            for &m in &RING_RADII[..reach] {
                for k in 0..RING_STARTS {
                    let a = std::f64::consts::TAU * k as f64 / RING_STARTS as f64;
                    let d = m * self.opts.radius;
                    starts.push([predicted[0] + d * a.cos(), predicted[1] + d * a.sin()]);
                }
            }
            for s in starts {
                let (y, rho) = self.converge(frame, s);
                if rho > best_rho {
                    (best, best_rho) = (y, rho);
                }
            }
        }
        if best_rho >= self.opts.lost_below {
            self.vel = if self.lost {
                [0.0, 0.0]
            } else {
                [best[0] - self.pos[0], best[1] - self.pos[1]]
            };
            self.pos = best;
            self.lost = false;
            Observation {
                position: Some(best),
                similarity: best_rho,
            }
        } else {
            self.lost = true;
            self.vel = [0.0, 0.0];
            Observation {
                position: None,
                similarity: best_rho,
            }
        }
    }

    /// The kernel radius in use (pixels).
    pub fn radius(&self) -> f64 {
        self.opts.radius
    }

    /// Whether the last frame lost the target.
    pub fn is_lost(&self) -> bool {
        self.lost
    }
}

/// The radius (pixels) of the uniformly coloured blob under `center`: the colour bins of the
/// pixels within 1.5 px of it, followed outwards ring by ring until fewer than half of a
/// ring's pixels have them. `None` when the point is not on such a blob (a textured patch), or
/// the blob is larger than [`AUTO_RADIUS_RANGE`] allows.
pub fn target_radius(frame: &RgbImage, center: [f64; 2]) -> Option<f64> {
    let mut core = Vec::new();
    for_disc(frame, center, 1.5, |_, _, b, _| core.push(b));
    if core.is_empty() {
        return None;
    }
    core.sort_unstable();
    // The core's dominant bin and any bin holding a quarter of it (edge and compression shades).
    let mut counts: Vec<(usize, usize)> = Vec::new();
    for b in core {
        match counts.last_mut() {
            Some((cb, n)) if *cb == b => *n += 1,
            _ => counts.push((b, 1)),
        }
    }
    let top = counts.iter().map(|c| c.1).max().unwrap_or(0);
    let bins: Vec<usize> = counts.iter().filter(|c| 4 * c.1 >= top).map(|c| c.0).collect();
    let max_r = AUTO_RADIUS_RANGE.1;
    let mut ring_in = vec![0usize; max_r as usize + 2];
    let mut ring_all = vec![0usize; max_r as usize + 2];
    for_disc(frame, center, max_r + 1.0, |x, y, b, _| {
        let d = (x - center[0]).hypot(y - center[1]) as usize;
        ring_all[d] += 1;
        if bins.contains(&b) {
            ring_in[d] += 1;
        }
    });
    (1..ring_all.len())
        .find(|&d| ring_all[d] > 0 && 2 * ring_in[d] < ring_all[d])
        .map(|d| d as f64)
        .filter(|&d| d < max_r)
}

/// A single-target tracker: learns a target on one frame, then follows it frame by frame.
///
/// [`MeanShift`] is the one viewsync has; [`MultiTracker`] runs one per named point and works
/// with any implementation.
pub trait Tracker: Send {
    /// Follows the target into the next frame.
    fn track(&mut self, frame: &RgbImage) -> Observation;
}

impl Tracker for MeanShift {
    fn track(&mut self, frame: &RgbImage) -> Observation {
        MeanShift::track(self, frame)
    }
}

/// Several named targets tracked together (one [`Tracker`] each), collected into a track.
#[derive(Debug, Clone)]
pub struct MultiTracker<T: Tracker = MeanShift> {
    names: Vec<String>,
    trackers: Vec<T>,
    first_frame: i64,
    coords: Vec<[f64; 2]>,
    confidence: Vec<f64>,
    frames: usize,
}

impl MultiTracker<MeanShift> {
    /// Learns every `(name, position)` target on `frame`, which is frame number `first_frame`
    /// (its positions are the first row of the track, confidence 1).
    pub fn new(
        frame: &RgbImage,
        first_frame: i64,
        points: &[(String, [f64; 2])],
        opts: &TrackerOptions,
    ) -> Result<Self, AppError> {
        if points.is_empty() {
            return Err(AppError::options("point", "at least one point to track is needed"));
        }
        let mut names: Vec<String> = Vec::new();
        let mut trackers = Vec::new();
        for (name, c) in points {
            if names.contains(name) {
                return Err(AppError::options("point", format!("'{name}' is given twice")));
            }
            trackers.push(MeanShift::new(frame, *c, opts).map_err(|e| AppError::Point {
                name: name.clone(),
                source: Box::new(e),
            })?);
            names.push(name.clone());
        }
        Ok(Self {
            names,
            trackers,
            first_frame,
            coords: points.iter().map(|p| p.1).collect(),
            confidence: vec![1.0; points.len()],
            frames: 1,
        })
    }
}

impl<T: Tracker> MultiTracker<T> {
    /// Several targets with trackers of one's own, learned on frame number `first_frame` at
    /// `points` (the first row of the track, confidence 1).
    pub fn with_trackers(first_frame: i64, points: &[(String, [f64; 2])], trackers: Vec<T>) -> Result<Self, AppError> {
        if trackers.len() != points.len() || points.is_empty() {
            return Err(AppError::options("point", "one tracker per point, at least one point"));
        }
        Ok(Self {
            names: points.iter().map(|p| p.0.clone()).collect(),
            trackers,
            first_frame,
            coords: points.iter().map(|p| p.1).collect(),
            confidence: vec![1.0; points.len()],
            frames: 1,
        })
    }

    /// Tracks every target into the next frame (in parallel when there are several).
    pub fn step(&mut self, frame: &RgbImage) -> Vec<Observation> {
        use rayon::prelude::*;
        let obs: Vec<Observation> = self.trackers.par_iter_mut().map(|t| t.track(frame)).collect();
        for o in &obs {
            self.coords.push(o.position.unwrap_or([f64::NAN, f64::NAN]));
            self.confidence.push(o.similarity);
        }
        self.frames += 1;
        obs
    }

    /// The track so far: frames numbered from `first_frame`, missing where a target was lost,
    /// `confidence` = the Bhattacharyya similarity.
    pub fn into_track(self) -> Result<Track, AppError> {
        let frames = (0..self.frames as i64).map(|k| self.first_frame + k).collect();
        let conf = self.confidence.into_iter().map(|c| c.clamp(0.0, 1.0)).collect();
        Ok(Track::new(frames, self.names, self.coords, Some(conf))?)
    }
}

/// Removes the motion of the static point `name` (a camera that pans or shakes, the paper's
/// moving-camera case): every other point becomes `x(t) − s(t) + s(t₀)`, in the image
/// coordinates of the first frame where `s` is seen; `name` itself is dropped; confidences
/// multiply. Frames where `s` is lost become missing. The subtraction is the pipeline's
/// [`stabilize`](viewsync_pipeline::prepare::stabilize) (one implementation): this adds back
/// the first position so the track stays in image coordinates.
pub fn stabilized(track: &Track, name: &str) -> Result<Track, AppError> {
    let (mut t, _) = viewsync_pipeline::prepare::stabilize(track, None, name, "tracked")?;
    let k = track.point_index(name).unwrap_or(0);
    let s0 = (0..track.len())
        .map(|f| track.at(f, k))
        .find(|s| s[0].is_finite())
        .unwrap_or([0.0; 2]);
    for c in t.coords.iter_mut() {
        *c = [c[0] + s0[0], c[1] + s0[1]];
    }
    Ok(t)
}

/// A tracked video.
#[derive(Debug, Clone)]
pub struct TrackedVideo {
    /// The track: every frame of the video, missing where a target was lost.
    pub track: Track,
    /// Frames decoded.
    pub frames: usize,
    /// Frames in which each point was lost.
    pub lost: Vec<usize>,
    /// Wall time of decoding and tracking, seconds.
    pub seconds: f64,
}

/// Frames before `--start` are kept in memory to be tracked backwards: at most this many
/// (about 0.9 GB at 640×480).
pub const MAX_BACKWARD_FRAMES: usize = 1000;

/// Tracks `points` (positions on frame `start`) through the whole video: forwards from `start`
/// to the end, and backwards from `start` to frame 0 (so the start can be a frame where every
/// target is clearly visible). `progress(frames_done)`.
pub fn track_video(
    path: &Path,
    start: usize,
    points: &[(String, [f64; 2])],
    opts: &TrackerOptions,
    progress: &dyn Fn(usize),
) -> Result<TrackedVideo, AppError> {
    let t0 = Instant::now();
    let name = path.display().to_string();
    if start > MAX_BACKWARD_FRAMES {
        return Err(AppError::Video {
            file: name,
            source: Box::new(AppError::options(
                "start",
                format!("{start}: frames before the start are tracked backwards from memory, at most {MAX_BACKWARD_FRAMES}; cut the video first"),
            )),
        });
    }
    let mut reader = VideoReader::open(path)?;
    let info = reader.info().clone();
    let mut before = Vec::with_capacity(start);
    let mut frame = image::RgbImage::new(info.width, info.height);
    loop {
        if !reader.read_into(&mut frame)? {
            return Err(AppError::Video {
                file: name,
                source: Box::new(AppError::options(
                    "start",
                    format!(
                        "{start} is past the video's last frame ({})",
                        reader.position() as i64 - 1
                    ),
                )),
            });
        }
        if reader.position() > start {
            break;
        }
        before.push(frame.clone());
    }
    let first = frame.clone();
    let mut fwd = MultiTracker::new(&first, start as i64, points, opts).map_err(|e| AppError::Video {
        file: name.clone(),
        source: Box::new(e),
    })?;
    let np = points.len();
    let mut lost = vec![0; np];
    let count = |obs: &[Observation], lost: &mut Vec<usize>| {
        for (k, o) in obs.iter().enumerate() {
            lost[k] += o.position.is_none() as usize;
        }
    };
    while reader.read_into(&mut frame)? {
        let obs = fwd.step(&frame);
        count(&obs, &mut lost);
        progress(reader.position());
    }
    let forward = fwd.into_track()?;
    let track = if before.is_empty() {
        forward
    } else {
        let mut back = MultiTracker::new(&first, start as i64, points, opts)?;
        for f in before.iter().rev() {
            let obs = back.step(f);
            count(&obs, &mut lost);
        }
        let back = back.into_track()?;
        // `back` holds frames start, start−1, …, 0 in that order (numbered upwards): reverse.
        let rows = back.len();
        let mut coords = Vec::with_capacity((rows - 1 + forward.len()) * np);
        let mut conf = Vec::with_capacity(coords.capacity());
        let bc = back.confidence.as_deref().unwrap_or(&[]);
        for r in (1..rows).rev() {
            coords.extend_from_slice(&back.coords[r * np..(r + 1) * np]);
            conf.extend_from_slice(&bc[r * np..(r + 1) * np]);
        }
        coords.extend_from_slice(&forward.coords);
        conf.extend_from_slice(forward.confidence.as_deref().unwrap_or(&[]));
        Track::new(
            (0..(rows - 1 + forward.len()) as i64).collect(),
            forward.points,
            coords,
            Some(conf),
        )?
    };
    Ok(TrackedVideo {
        frames: track.len(),
        track,
        lost,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn scene(markers: &[([f64; 2], [u8; 3])]) -> RgbImage {
        RgbImage::from_fn(120, 90, |x, y| {
            let mut c = if (x / 8 + y / 8) % 2 == 0 {
                Rgb([130, 125, 115])
            } else {
                Rgb([95, 100, 105])
            };
            for &(m, col) in markers {
                if (x as f64 - m[0]).powi(2) + (y as f64 - m[1]).powi(2) < 36.0 {
                    c = Rgb(col);
                }
            }
            c
        })
    }

    #[test]
    fn follows_a_marker_over_texture() {
        let red = [230, 40, 40];
        let path = |k: usize| [30.0 + 4.0 * k as f64, 40.0 + 10.0 * (k as f64 * 0.3).sin()];
        let mut t = MeanShift::new(&scene(&[(path(0), red)]), path(0), &TrackerOptions::default()).unwrap();
        for k in 1..15 {
            let o = t.track(&scene(&[(path(k), red)]));
            let p = o.position.expect("tracked");
            assert!(
                (p[0] - path(k)[0]).hypot(p[1] - path(k)[1]) < 0.6,
                "frame {k}: {p:?} vs {:?}",
                path(k)
            );
            assert!(o.similarity > 0.6, "{}", o.similarity);
        }
    }

    #[test]
    fn lost_target_gives_missing_then_recovers() {
        let red = [230, 40, 40];
        let mut t = MeanShift::new(&scene(&[([50.0, 40.0], red)]), [50.0, 40.0], &TrackerOptions::default()).unwrap();
        let gone = t.track(&scene(&[]));
        assert!(gone.position.is_none() && gone.similarity < DEFAULT_LOST_BELOW);
        let back = t.track(&scene(&[([60.0, 45.0], red)]));
        let p = back.position.expect("recovered");
        assert!((p[0] - 60.0).hypot(p[1] - 45.0) < 0.6, "{p:?}");
    }

    #[test]
    fn ignores_another_colour_nearby() {
        let (red, blue) = ([230, 40, 40], [40, 60, 230]);
        let mut t = MeanShift::new(
            &scene(&[([40.0, 40.0], red), ([60.0, 40.0], blue)]),
            [40.0, 40.0],
            &TrackerOptions::default(),
        )
        .unwrap();
        let o = t.track(&scene(&[([45.0, 40.0], red), ([58.0, 40.0], blue)]));
        let p = o.position.unwrap();
        assert!((p[0] - 45.0).abs() < 0.6, "{p:?}");
    }

    #[test]
    fn stabilized_removes_the_static_points_motion() {
        // The camera pans right 2 px per frame: the static point and the hand both move.
        let t = Track::new(
            vec![0, 1, 2],
            vec!["hand".into(), "pole".into()],
            vec![
                [10.0, 5.0],
                [50.0, 40.0],
                [13.0, 5.0],
                [52.0, 40.0],
                [f64::NAN, f64::NAN],
                [54.0, 40.0],
            ],
            Some(vec![1.0, 1.0, 0.9, 0.8, 0.0, 1.0]),
        )
        .unwrap();
        let s = stabilized(&t, "pole").unwrap();
        assert_eq!(s.points, vec!["hand".to_string()]);
        assert_eq!(s.coords[0], [10.0, 5.0]);
        assert_eq!(s.coords[1], [11.0, 5.0]);
        assert!(s.coords[2][0].is_nan());
        // Confidences multiply (the pipeline's stabilisation).
        let c = s.confidence.unwrap();
        assert!(c[0] == 1.0 && (c[1] - 0.72).abs() < 1e-12 && c[2] == 0.0, "{c:?}");
        assert!(stabilized(&t, "nothing").is_err());
    }

    #[test]
    fn kernel_sizes_itself_to_a_large_marker() {
        let big = |c: [f64; 2]| {
            RgbImage::from_fn(160, 120, |x, y| {
                if (x as f64 - c[0]).hypot(y as f64 - c[1]) < 15.0 {
                    Rgb([40, 200, 60])
                } else if (x / 8 + y / 8) % 2 == 0 {
                    Rgb([130, 125, 115])
                } else {
                    Rgb([95, 100, 105])
                }
            })
        };
        let r = target_radius(&big([60.0, 60.0]), [60.0, 60.0]).unwrap();
        assert!((14.0..=16.0).contains(&r), "{r}");
        // Clicked off-centre, on a marker twice the default kernel: found and followed.
        let mut t = MeanShift::new(&big([60.0, 60.0]), [55.0, 62.0], &TrackerOptions::default()).unwrap();
        assert!(t.radius() > 20.0);
        for k in 1..8 {
            let c = [60.0 + 5.0 * k as f64, 60.0 - 2.0 * k as f64];
            let p = t.track(&big(c)).position.unwrap();
            assert!((p[0] - c[0]).hypot(p[1] - c[1]) < 0.6, "frame {k}: {p:?} vs {c:?}");
        }
    }

    #[test]
    fn refuses_points_outside() {
        let err = MeanShift::new(&scene(&[]), [500.0, 10.0], &TrackerOptions::default()).unwrap_err();
        assert!(err.to_string().contains("outside"), "{err}");
    }
}
