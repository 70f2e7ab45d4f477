//! Two-view cases with known truth (sec. 3.1 of the paper, made harder).
//!
//! A 3-D motion — the paper's sinusoidal curve or a motion-capture clip — is seen by two random
//! perspective cameras (640×480, focal 600–1000 px, viewing directions 30–120° apart, the whole
//! scene in front of both). View A shows the motion at its own rate; view B shows it through a
//! random smooth monotone time warp: B's frame `k` shows the motion at A-time `h(k)`, with local
//! speed `h'(k)` in [0.5, 2] (and an optional near-pause at 0.05×), B up to 1.5× longer or
//! shorter than A. Static anchor points are scattered through the scene. Gaussian noise of σ
//! pixels (or σ in Hartley-normalised units, the paper's setting) is added to tracks and anchors.
//! The ground truth is `g(i) = h⁻¹(i)`, the B-time of each A frame.
use crate::SynthError as AppError;
use nalgebra::{Matrix3x4, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use viewsync_core::geometry::Normalizer;
use viewsync_types::{Anchors, Mapping, Motion, Track};

/// Image size of the virtual cameras.
pub const IMAGE_SIZE: (f64, f64) = (640.0, 480.0);
/// Frames of the synthetic curve: the paper's Fig. 2 has 183 points.
pub const CURVE_FRAMES: usize = 183;
/// Local speed bounds of the warp.
pub const SPEED_RANGE: (f64, f64) = (0.5, 2.0);
/// Speed during a near-pause.
pub const PAUSE_SPEED: f64 = 0.05;
/// Longest length ratio between B and A.
pub const MAX_LENGTH_RATIO: f64 = 1.5;
/// Angle between the two viewing directions, degrees.
pub const VIEW_ANGLE_DEG: (f64, f64) = (30.0, 120.0);
/// Focal length range, pixels.
pub const FOCAL_RANGE: (f64, f64) = (600.0, 1000.0);
/// Default number of static anchors (the paper's eight, plus margin for robust estimation).
pub const DEFAULT_ANCHORS: usize = 8;
/// The scene (motion plus anchors) fills at most this fraction of the image's half-height.
const FILL: f64 = 0.8;
/// Sub-steps per B frame when tabulating the warp (for an accurate inverse).
const WARP_SUBSTEPS: usize = 16;

/// What moves.
#[derive(Debug, Clone)]
pub enum Source {
    /// The paper's 3-D sinusoidal curve (one point, `frames` samples).
    Curve {
        /// Number of frames of A.
        frames: usize,
    },
    /// A recording that goes on: one point moving at the paper's curve's speed per frame along
    /// a non-repeating sum of sinusoids ([`long_curve_point`]), `frames` samples. Unlike
    /// [`Source::Curve`], a longer clip is more motion, not the same motion sampled finer: what
    /// an hour of video of a moving person looks like to the aligner.
    LongCurve {
        /// Number of frames of A.
        frames: usize,
    },
    /// A motion-capture clip, restricted to `points` (all when empty).
    Motion {
        /// The clip.
        motion: Motion,
        /// Points to keep.
        points: Vec<String>,
    },
}

/// How noise σ is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseUnits {
    /// Pixels.
    Pixels,
    /// Hartley-normalised units of each view (the paper's σ = 1e-5).
    Normalized,
}

/// Options of a synthetic case.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    /// What moves.
    pub source: Source,
    /// Random seed (everything is reproducible from it).
    pub seed: u64,
    /// Noise σ.
    pub noise: f64,
    /// Units of `noise`.
    pub noise_units: NoiseUnits,
    /// Static anchor points (≥ 8).
    pub anchors: usize,
    /// Insert a near-pause in B.
    pub pause: bool,
    /// Make B an excerpt of this fraction of A's duration (at a random place).
    pub excerpt: Option<f64>,
    /// Multiplies focal lengths and distances (same image size): large values make the
    /// cameras nearly affine (a telephoto lens far away).
    pub focal_scale: f64,
    /// Tracker failures: the fraction of (frame, point) values left missing, and the fraction
    /// replaced by a gross error (20–60 px off, as a detector jumping to another limb).
    pub glitches: (f64, f64),
    /// A trainee's mistake: `(point, start, frames)` moves that point of B away from the motion
    /// by 25 cm (with 3-frame smooth ramps) over B's frames `start..start + frames`.
    pub deviation: Option<(String, usize, usize)>,
    /// Cameras filming one event: B's frames are an affine function of A's (the ratio of two
    /// frame rates of [`AFFINE_FPS`] within [`AFFINE_RATES`], times a clock drift of up to
    /// [`AFFINE_DRIFT`]) instead of a warp, and the two
    /// recordings overlap partially (B starts after A, A stops before B, each by a random
    /// [`AFFINE_CUT`] fraction of the clip). Goes with neither a pause nor an excerpt.
    pub affine: bool,
    /// With `affine`: the rate drawn continuously (log-uniform in [`AFFINE_RATES`]: a phone's
    /// real average rate, a slowed clip) instead of a ratio of common frame rates.
    pub continuous_rate: bool,
    /// With `affine`: B's rate exactly this (B frames per A frame) instead of a drawn one: a
    /// clock drift of two 30 fps cameras (1.0002: 200 ppm), or their frame rates' ratio.
    pub rate: Option<f64>,
    /// With `affine`: cameras that do not film at a constant rate (tracks with frame times).
    pub timing: Timing,
}

/// Frame times of an affine case's cameras: A's inter-frame intervals jittered (a phone's
/// variable frame rate), B's frames dropped (a webcam's). Any of them set, both tracks carry
/// every frame's capture time (each camera's clock starting at a random second). Drawn from a
/// random stream of their own: a case without them is the case it always was.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// A's intervals are `(1 + u) / fps` with `u` uniform in `±jitter` (0.2: ±20 %).
    pub jitter: f64,
    /// Fraction of B's frames dropped at random.
    pub drops: f64,
    /// A run of this many consecutive B frames dropped (at a random place), besides.
    pub drop_run: usize,
}

impl Timing {
    /// True when any is set.
    pub fn any(&self) -> bool {
        self.jitter > 0.0 || self.drops > 0.0 || self.drop_run > 0
    }
}

/// A timed case's cameras' clocks start within this many seconds of 0.
pub const CLOCK_START_S: f64 = 100.0;

/// Frame rates an affine case's cameras run at (each drawn from these).
pub const AFFINE_FPS: [f64; 5] = [24.0, 25.0, 30.0, 50.0, 60.0];

/// The range of an affine case's rate (B frames per A frame): 50 against 60 fps and the
/// reverse, and the ratios between.
pub const AFFINE_RATES: (f64, f64) = (0.8, 1.25);

/// Largest relative clock drift of an affine case's rate (crystal clocks: tens of ppm).
pub const AFFINE_DRIFT: f64 = 1e-4;

/// Fractions of the clip an affine case cuts from B's start and from A's end.
pub const AFFINE_CUT: (f64, f64) = (0.05, 0.25);

impl SynthOptions {
    /// A case of `source` with the defaults: σ px of noise, 8 anchors, no pause, no excerpt, no
    /// glitches, ordinary lenses, no deviation.
    pub fn new(source: Source, seed: u64, noise: f64) -> Self {
        Self {
            source,
            seed,
            noise,
            noise_units: NoiseUnits::Pixels,
            anchors: DEFAULT_ANCHORS,
            pause: false,
            excerpt: None,
            glitches: (0.0, 0.0),
            focal_scale: 1.0,
            deviation: None,
            affine: false,
            continuous_rate: false,
            rate: None,
            timing: Timing::default(),
        }
    }
}

/// How far (metres) a `deviation` moves its point at the bump's peak.
pub const DEVIATION_M: f64 = 0.25;

/// A generated case.
#[derive(Debug, Clone)]
pub struct SynthCase {
    /// View A's track.
    pub a: Track,
    /// View B's track.
    pub b: Track,
    /// Anchors A ↔ B.
    pub anchors: Anchors,
    /// For each frame of A, its true time in B.
    pub truth: Mapping,
    /// Angle between the viewing directions, degrees.
    pub view_angle_deg: f64,
    /// Noise σ in pixels actually applied to A and B.
    pub noise_px: (f64, f64),
    /// For an excerpt: the A-times `(start, end)` that B shows.
    pub excerpt: Option<(f64, f64)>,
    /// For an affine case: the true `(offset, rate)` of `frame_b = offset + rate · frame_a`
    /// (with [`Timing`], in the cameras' clocks: nominal frames).
    pub affine: Option<(f64, f64)>,
    /// For a timed case: the true `(offset_s, rate_s)` of `time_b = offset_s + rate_s · time_a`.
    pub seconds: Option<(f64, f64)>,
    /// For an affine case: the cameras' nominal frame rates `(A, B)` (their ratio is the rate up
    /// to the clock drift): what its videos are written at.
    pub fps: Option<(f64, f64)>,
    /// B's near-pause as frames `(first, last)` of B, if any.
    pub pause_frames: Option<(usize, usize)>,
    /// The cameras and the noise-free image positions, for rendering test videos.
    pub scene: Scene,
}

/// What the two cameras see, before noise: enough to render the case as videos.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Cameras of view A and view B.
    pub cameras: [Camera; 2],
    /// Noise-free image positions per view, frame-major (`frame · points + point`).
    pub clean: [Vec<[f64; 2]>; 2],
    /// Depth of each of those positions along the camera's axis (metres).
    pub depth: [Vec<f64>; 2],
    /// Height of the floor (the lowest point of the motion, metres).
    pub floor_z: f64,
    /// Points per frame.
    pub points: usize,
}

/// A perspective camera looking at a point.
#[derive(Debug, Clone)]
pub struct Camera {
    /// The 3×4 projection matrix `K [R | t]`.
    pub p: Matrix3x4<f64>,
    /// Centre of projection.
    pub center: Vector3<f64>,
    /// Unit viewing direction.
    pub fwd: Vector3<f64>,
    /// Focal length, pixels.
    pub focal: f64,
}

impl Camera {
    fn look_at(dir: Vector3<f64>, target: Vector3<f64>, dist: f64, f: f64, roll: f64) -> Self {
        let center = target + dir * dist;
        let fwd = (target - center).normalize();
        let pp = [IMAGE_SIZE.0 / 2.0, IMAGE_SIZE.1 / 2.0];
        Self {
            p: viewsync_core::geometry::look_at(center.into(), target.into(), f, pp, roll),
            center,
            fwd,
            focal: f,
        }
    }

    /// Image position of a 3-D point.
    pub fn project(&self, x: [f64; 3]) -> [f64; 2] {
        viewsync_core::geometry::project(&self.p, x)
    }

    /// Direction (world frame, not normalised) of the ray through pixel `(u, v)`.
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        let m = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        m.try_inverse()
            .map(|mi| mi * Vector3::new(u, v, 1.0))
            .unwrap_or(self.fwd)
    }

    /// Depth of a 3-D point along the viewing direction.
    pub fn depth(&self, x: [f64; 3]) -> f64 {
        (Vector3::new(x[0], x[1], x[2]) - self.center).dot(&self.fwd)
    }
}

/// The paper's 3-D sinusoidal curve at `s ∈ [0, 1]` (metres).
pub fn curve_point(s: f64) -> [f64; 3] {
    use std::f64::consts::PI;
    [
        2.0 * (s - 0.5),
        0.6 * (3.0 * PI * s).sin(),
        1.0 + 0.4 * (5.0 * PI * s + 0.5).sin(),
    ]
}

/// The point of [`Source::LongCurve`] at frame `t` (metres): two sinusoids per axis with
/// incommensurate periods of 73–300 frames, so that it never repeats, in a box like the
/// paper's curve's, at about its mean speed (3.5 cm per frame).
pub fn long_curve_point(t: f64) -> [f64; 3] {
    [
        0.8 * (0.021 * t + 0.3).sin() + 0.3 * (0.0517 * t).sin(),
        0.6 * (0.0331 * t + 1.1).sin() + 0.25 * (0.0713 * t + 0.4).sin(),
        1.0 + 0.4 * (0.0859 * t + 0.5).sin() + 0.15 * (0.0291 * t + 2.0).sin(),
    ]
}

/// Catmull–Rom interpolation of a sampled 3-D trajectory at fractional frame `t`.
fn interp(samples: &[[f64; 3]], t: f64) -> [f64; 3] {
    let n = samples.len();
    if n == 1 {
        return samples[0];
    }
    let t = t.clamp(0.0, (n - 1) as f64);
    let k = (t.floor() as usize).min(n - 2);
    let u = t - k as f64;
    let p = |q: isize| samples[q.clamp(0, n as isize - 1) as usize];
    let (p0, p1, p2, p3) = (p(k as isize - 1), p(k as isize), p(k as isize + 1), p(k as isize + 2));
    let mut out = [0.0; 3];
    for d in 0..3 {
        out[d] = 0.5
            * (2.0 * p1[d]
                + (-p0[d] + p2[d]) * u
                + (2.0 * p0[d] - 5.0 * p1[d] + 4.0 * p2[d] - p3[d]) * u * u
                + (-p0[d] + 3.0 * p1[d] - 3.0 * p2[d] + p3[d]) * u * u * u);
    }
    out
}

/// A random smooth monotone warp: `h` tabulated at `WARP_SUBSTEPS` per B frame with
/// `h(0) = 0`, `h(n_b − 1) = n_a − 1`.
fn random_warp(rng: &mut ChaCha8Rng, span: f64, n_b: usize, pause: bool) -> Vec<f64> {
    let steps = (n_b - 1) * WARP_SUBSTEPS;
    let du = 1.0 / WARP_SUBSTEPS as f64;
    let comps: Vec<(f64, f64, f64)> = (0..3)
        .map(|k| {
            let freq = rng.gen_range(0.5..2.5) * (k + 1) as f64 / (n_b as f64);
            (
                rng.gen_range(0.1..0.35),
                freq * std::f64::consts::TAU,
                rng.gen_range(0.0..std::f64::consts::TAU),
            )
        })
        .collect();
    let mut v: Vec<f64> = (0..steps)
        .map(|s| {
            let u = (s as f64 + 0.5) * du;
            comps
                .iter()
                .map(|&(a, w, ph)| a * (w * u + ph).sin())
                .sum::<f64>()
                .exp()
        })
        .collect();
    // A pause of 8–15 B frames somewhere in the middle half.
    let paused: Vec<bool> = if pause && n_b > 40 {
        let len = rng.gen_range(8..=15) * WARP_SUBSTEPS;
        let start = rng.gen_range(steps / 4..(3 * steps / 4).saturating_sub(len).max(steps / 4 + 1));
        (0..steps).map(|s| s >= start && s < start + len).collect()
    } else {
        vec![false; steps]
    };
    let target = span;
    for _ in 0..50 {
        let moving: f64 = v.iter().zip(&paused).filter(|(_, &p)| !p).map(|(x, _)| x * du).sum();
        let fixed = paused.iter().filter(|&&p| p).count() as f64 * PAUSE_SPEED * du;
        let c = (target - fixed) / moving;
        for (x, &p) in v.iter_mut().zip(&paused) {
            *x = if p {
                PAUSE_SPEED
            } else {
                (*x * c).clamp(SPEED_RANGE.0, SPEED_RANGE.1)
            };
        }
    }
    let mut h = Vec::with_capacity(steps + 1);
    h.push(0.0);
    let mut acc = 0.0;
    for x in &v {
        acc += x * du;
        h.push(acc);
    }
    // Remove the residual of the clipping iteration exactly (a tiny uniform rescale).
    let scale = target / acc;
    h.iter_mut().for_each(|x| *x *= scale);
    h
}

/// `g(t) = h⁻¹(t)` in B frames, by inverting the tabulated warp.
fn invert_warp(h: &[f64], t: f64) -> f64 {
    let k = h.partition_point(|&x| x < t);
    if k == 0 {
        return 0.0;
    }
    if k >= h.len() {
        return (h.len() - 1) as f64 / WARP_SUBSTEPS as f64;
    }
    let (h0, h1) = (h[k - 1], h[k]);
    let u = if h1 > h0 { (t - h0) / (h1 - h0) } else { 0.0 };
    ((k - 1) as f64 + u) / WARP_SUBSTEPS as f64
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    v.normalize()
}

/// Generates a case.
pub fn synthesize(opts: &SynthOptions) -> Result<SynthCase, AppError> {
    if !(opts.focal_scale.is_finite() && opts.focal_scale >= 1.0) {
        return Err(AppError::options(
            "focal_scale",
            format!("must be >= 1, got {}", opts.focal_scale),
        ));
    }
    if opts.anchors < 8 {
        return Err(AppError::options(
            "anchors",
            format!("must be at least 8, got {}", opts.anchors),
        ));
    }
    if !(opts.noise >= 0.0 && opts.noise.is_finite()) {
        return Err(AppError::options(
            "noise",
            format!("must be a finite number >= 0, got {}", opts.noise),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // Samples of the motion at A's frames: samples[f][p].
    let (names, samples): (Vec<String>, Vec<Vec<[f64; 3]>>) = match &opts.source {
        Source::Curve { frames } => {
            if *frames < 10 {
                return Err(AppError::Source(format!(
                    "the curve needs at least 10 frames, got {frames}"
                )));
            }
            let f = *frames;
            (
                vec!["point".into()],
                vec![(0..f).map(|k| curve_point(k as f64 / (f - 1) as f64)).collect()],
            )
        }
        Source::LongCurve { frames } => {
            if *frames < 10 {
                return Err(AppError::Source(format!(
                    "the curve needs at least 10 frames, got {frames}"
                )));
            }
            (
                vec!["point".into()],
                vec![(0..*frames).map(|k| long_curve_point(k as f64)).collect()],
            )
        }
        Source::Motion { motion, points } => {
            let keep: Vec<usize> = if points.is_empty() {
                (0..motion.points.len()).collect()
            } else {
                points
                    .iter()
                    .map(|p| {
                        motion.points.iter().position(|q| q == p).ok_or_else(|| {
                            AppError::Source(format!(
                                "the motion has no point '{p}' (it has {})",
                                motion.points.join(", ")
                            ))
                        })
                    })
                    .collect::<Result<_, _>>()?
            };
            if motion.n_frames < 10 {
                return Err(AppError::Source(format!(
                    "the motion has {} frames; at least 10 are needed",
                    motion.n_frames
                )));
            }
            let names = keep.iter().map(|&p| motion.points[p].clone()).collect();
            let samples = keep
                .iter()
                .map(|&p| (0..motion.n_frames).map(|f| motion.at(f, p)).collect())
                .collect();
            (names, samples)
        }
    };
    let n_a = samples[0].len();
    // Scene extent.
    let all: Vec<[f64; 3]> = samples.iter().flatten().copied().collect();
    let lo = (0..3)
        .map(|d| all.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min))
        .collect::<Vec<_>>();
    let hi = (0..3)
        .map(|d| all.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max))
        .collect::<Vec<_>>();
    let center = Vector3::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0);
    let half = Vector3::new((hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, (hi[2] - lo[2]) / 2.0).map(|v| v.max(0.25));
    // Anchors: static points spread through a box 1.3× the motion's.
    let anchors3: Vec<[f64; 3]> = (0..opts.anchors)
        .map(|_| {
            let r = |rng: &mut ChaCha8Rng, k: usize| center[k] + half[k] * 1.3 * rng.gen_range(-1.0..1.0);
            [r(&mut rng, 0), r(&mut rng, 1), r(&mut rng, 2)]
        })
        .collect();
    let radius = all
        .iter()
        .chain(&anchors3)
        .map(|p| (Vector3::new(p[0], p[1], p[2]) - center).norm())
        .fold(0.0, f64::max);
    // Cameras: A from a random azimuth, slightly above; B rotated 30–120° away from A.
    let elev_a: f64 = rng.gen_range(5f64..30.0).to_radians();
    let az_a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let dir_a = Vector3::new(az_a.cos() * elev_a.cos(), az_a.sin() * elev_a.cos(), elev_a.sin());
    let (dir_b, angle) = loop {
        let angle = rng.gen_range(VIEW_ANGLE_DEG.0..VIEW_ANGLE_DEG.1).to_radians();
        let axis0 = unit(dir_a.cross(&Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        )));
        let d = unit(dir_a * angle.cos() + axis0.cross(&dir_a) * angle.sin());
        let elev = d[2].asin().to_degrees();
        if (-10.0..=60.0).contains(&elev) {
            break (d, angle.to_degrees());
        }
    };
    let make = |rng: &mut ChaCha8Rng, dir: Vector3<f64>| {
        let f = rng.gen_range(FOCAL_RANGE.0..FOCAL_RANGE.1) * opts.focal_scale;
        // Distance so that the scene's bounding sphere fills at most FILL of the half-height.
        let dist = radius * (1.0 + f / (FILL * IMAGE_SIZE.1 / 2.0));
        Camera::look_at(dir, center, dist, f, rng.gen_range(-0.1..0.1))
    };
    let cam_a = make(&mut rng, dir_a);
    let cam_b = make(&mut rng, dir_b);
    for cam in [&cam_a, &cam_b] {
        if all.iter().chain(&anchors3).any(|&p| cam.depth(p) <= 0.1 * radius) {
            return Err(AppError::Source("internal: a scene point fell behind a camera".into()));
        }
    }
    // Warp (onto A-times [start, start + span]: all of A, or an excerpt).
    let ratio = MAX_LENGTH_RATIO.powf(rng.gen_range(-1.0..1.0));
    let full = (n_a - 1) as f64;
    let (start, span) = match opts.excerpt {
        None => (0.0, full),
        Some(fr) if fr > 0.0 && fr < 1.0 => {
            let span = fr * full;
            (rng.gen_range(0.0..=(full - span)), span)
        }
        Some(fr) => {
            return Err(AppError::options(
                "excerpt",
                format!("must be between 0 and 1, got {fr}"),
            ))
        }
    };
    if opts.affine && (opts.pause || opts.excerpt.is_some()) {
        return Err(AppError::options(
            "affine",
            "an affine case has neither a pause nor an excerpt",
        ));
    }
    let t = opts.timing;
    if t.any() && !opts.affine {
        return Err(AppError::options(
            "timing",
            "frame times go with an affine case (cameras of one event)",
        ));
    }
    if !(0.0..0.5).contains(&t.jitter) || !(0.0..0.5).contains(&t.drops) {
        return Err(AppError::options(
            "timing",
            "the jitter and the fraction of drops must be in 0..0.5",
        ));
    }
    // A timed case's clocks: its own random stream, so that nothing else of the case moves.
    let mut trng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x7173_6e63_7469_6d65);
    // A's frames at clip times `a_clock` (0, 1, 2, … without jitter).
    let a_clock: Vec<f64> = if t.jitter > 0.0 {
        let mut c = vec![0.0];
        loop {
            let next = c[c.len() - 1] + 1.0 + trng.gen_range(-t.jitter..t.jitter);
            if next > full {
                break c;
            }
            c.push(next);
        }
    } else {
        (0..n_a).map(|k| k as f64).collect()
    };
    // An affine case: B starts `b0` clip frames in, at `rate` frames per A frame; A stops
    // at `a_last`. Otherwise the warp.
    let mut fps_ab = (30.0, 30.0);
    let (n_b, h, b_times, affine, a_last) = if opts.affine {
        let rate = if let Some(r) = opts.rate {
            if !(AFFINE_RATES.0..=AFFINE_RATES.1).contains(&r) {
                return Err(AppError::options(
                    "rate",
                    format!("must be within {}..{}, got {r}", AFFINE_RATES.0, AFFINE_RATES.1),
                ));
            }
            // 30 fps cameras; a rate beyond a clock drift is B's frame rate.
            fps_ab = (30.0, if (r - 1.0).abs() < 0.01 { 30.0 } else { 30.0 * r });
            r
        } else if opts.continuous_rate {
            rng.gen_range(AFFINE_RATES.0.ln()..AFFINE_RATES.1.ln()).exp()
        } else {
            loop {
                let fa = AFFINE_FPS[rng.gen_range(0..AFFINE_FPS.len())];
                let fb = AFFINE_FPS[rng.gen_range(0..AFFINE_FPS.len())];
                if (AFFINE_RATES.0..=AFFINE_RATES.1).contains(&(fb / fa)) {
                    fps_ab = (fa, fb);
                    break fb / fa * (1.0 + rng.gen_range(-AFFINE_DRIFT..AFFINE_DRIFT));
                }
            }
        };
        if opts.continuous_rate && opts.rate.is_none() {
            fps_ab = (30.0, 30.0 * rate);
        }
        let b0 = rng.gen_range(AFFINE_CUT.0..AFFINE_CUT.1) * full;
        let a_last = ((1.0 - rng.gen_range(AFFINE_CUT.0..AFFINE_CUT.1)) * full).floor() as usize;
        // With jitter, A's last frame is the last one captured by that clip time.
        let a_last = a_clock.partition_point(|&c| c <= a_last as f64 + 1e-9).max(1) - 1;
        let n_b = ((full - b0) * rate).floor() as usize + 1;
        let b_times: Vec<f64> = (0..n_b).map(|k| b0 + k as f64 / rate).collect();
        (n_b, Vec::new(), b_times, Some((-b0 * rate, rate)), a_last)
    } else {
        let n_b = (((span + 1.0) * ratio).round() as usize).max(10);
        let h = random_warp(&mut rng, span, n_b, opts.pause);
        let b_times: Vec<f64> = (0..n_b).map(|k| start + h[k * WARP_SUBSTEPS]).collect();
        (n_b, h, b_times, None, n_a - 1)
    };
    // Clean projections.
    let n_a = a_clock.len();
    let np = names.len();
    let mut a_xy = vec![[0.0; 2]; n_a * np];
    let mut b_xy = vec![[0.0; 2]; n_b * np];
    let mut depth = [vec![0.0; n_a * np], vec![0.0; n_b * np]];
    for (p, s) in samples.iter().enumerate() {
        for f in 0..n_a {
            let x = if t.jitter > 0.0 { interp(s, a_clock[f]) } else { s[f] };
            a_xy[f * np + p] = cam_a.project(x);
            depth[0][f * np + p] = cam_a.depth(x);
        }
        for (k, &t) in b_times.iter().enumerate() {
            let mut x = interp(s, t);
            if let Some((point, start, len)) = &opts.deviation {
                if &names[p] == point && k >= *start && k < start + len {
                    // Out to the side and up: a limb held differently, with 3-frame smooth ramps.
                    let edge = (k - start).min(start + len - 1 - k) as f64;
                    let u = (edge / 3.0).min(1.0);
                    let bump = DEVIATION_M * u * u * (3.0 - 2.0 * u);
                    x = [x[0] + 0.6 * bump, x[1] - 0.5 * bump, x[2] + 0.6 * bump];
                }
            }
            b_xy[k * np + p] = cam_b.project(x);
            depth[1][k * np + p] = cam_b.depth(x);
        }
    }
    if let Some((point, start, len)) = &opts.deviation {
        if !names.contains(point) {
            return Err(AppError::options(
                "deviation",
                format!("no point '{point}' in the case"),
            ));
        }
        if start + len > n_b {
            return Err(AppError::options(
                "deviation",
                format!("frames {start}..{} exceed B's {n_b} frames", start + len),
            ));
        }
    }
    // B's near-pause, if any: the frames where B's motion all but stops.
    let slow: Vec<bool> = b_times.windows(2).map(|w| w[1] - w[0] < 2.0 * PAUSE_SPEED).collect();
    let pause_frames = slow.iter().position(|&x| x).map(|s0| {
        let len = slow[s0..].iter().take_while(|&&x| x).count();
        (s0, s0 + len)
    });
    let mut an_a: Vec<[f64; 2]> = anchors3.iter().map(|&x| cam_a.project(x)).collect();
    let mut an_b: Vec<[f64; 2]> = anchors3.iter().map(|&x| cam_b.project(x)).collect();
    let clean = [a_xy.clone(), b_xy.clone()];
    // Noise.
    let sigma_px = |pts: &[[f64; 2]], anchors: &[[f64; 2]]| match opts.noise_units {
        NoiseUnits::Pixels => opts.noise,
        NoiseUnits::Normalized => opts.noise / Normalizer::hartley(pts.iter().chain(anchors)).scale,
    };
    let (sa, sb) = (sigma_px(&a_xy, &an_a), sigma_px(&b_xy, &an_b));
    for (pts, s) in [(&mut a_xy, sa), (&mut an_a, sa), (&mut b_xy, sb), (&mut an_b, sb)] {
        if s > 0.0 {
            let normal = Normal::new(0.0, s).map_err(|e| AppError::Source(e.to_string()))?;
            for p in pts.iter_mut() {
                p[0] += normal.sample(&mut rng);
                p[1] += normal.sample(&mut rng);
            }
        }
    }
    let (dropout, outliers) = opts.glitches;
    if !(0.0..0.5).contains(&dropout) || !(0.0..0.5).contains(&outliers) {
        return Err(AppError::options(
            "glitches",
            "the fractions of dropouts and outliers must be below 0.5",
        ));
    }
    if dropout > 0.0 || outliers > 0.0 {
        for xy in [&mut a_xy, &mut b_xy] {
            for p in xy.iter_mut() {
                let u: f64 = rng.gen_range(0.0..1.0);
                if u < dropout {
                    *p = [f64::NAN; 2];
                } else if u < dropout + outliers {
                    let (r, th): (f64, f64) = (rng.gen_range(20.0..60.0), rng.gen_range(0.0..std::f64::consts::TAU));
                    p[0] += r * th.cos();
                    p[1] += r * th.sin();
                }
            }
        }
    }
    let truth = match affine {
        // The frames of A that B also shows, and where.
        Some((offset, rate)) => {
            let inside: Vec<usize> = (0..=a_last)
                .filter(|&i| {
                    let t = offset + rate * a_clock[i];
                    t >= -1e-9 && t <= (n_b - 1) as f64 + 1e-9
                })
                .collect();
            Mapping {
                frame_a: inside.iter().map(|&i| i as i64).collect(),
                frame_b: inside.iter().map(|&i| offset + rate * a_clock[i]).collect(),
            }
        }
        None => {
            let inside: Vec<usize> = (0..n_a)
                .filter(|&i| i as f64 >= start - 1e-9 && i as f64 <= start + span + 1e-9)
                .collect();
            Mapping {
                frame_a: inside.iter().map(|&i| i as i64).collect(),
                frame_b: inside.iter().map(|&i| invert_warp(&h, i as f64 - start)).collect(),
            }
        }
    };
    // An affine case's A stops at `a_last`.
    let n_a = a_last + 1;
    a_xy.truncate(n_a * np);
    let mut clean = clean;
    clean[0].truncate(n_a * np);
    depth[0].truncate(n_a * np);
    let track = |n: usize, xy: Vec<[f64; 2]>| Track::new((0..n as i64).collect(), names.clone(), xy, None);
    let (mut a, mut b) = (track(n_a, a_xy)?, track(n_b, b_xy)?);
    let (mut truth, mut seconds) = (truth, None);
    if let (true, Some((offset, rate))) = (t.any(), affine) {
        // Each camera's clock: A's clip times at A's rate, B's frames at B's, from random starts.
        let (fa, fb) = fps_ab;
        let (ta0, tb0) = (trng.gen_range(0.0..CLOCK_START_S), trng.gen_range(0.0..CLOCK_START_S));
        a = a.with_times(a_clock[..n_a].iter().map(|c| ta0 + c / fa).collect())?;
        let b_clock: Vec<f64> = (0..n_b).map(|k| k as f64).collect();
        // B's frames dropped: a run at a random place, and a fraction at random.
        let mut keep = vec![true; n_b];
        if t.drop_run > 0 && t.drop_run + 2 < n_b {
            let at = trng.gen_range(1..n_b - t.drop_run - 1);
            keep[at..at + t.drop_run].iter_mut().for_each(|k| *k = false);
        }
        for k in keep.iter_mut().take(n_b - 1).skip(1) {
            if trng.gen_range(0.0..1.0) < t.drops {
                *k = false;
            }
        }
        let kept: Vec<usize> = (0..n_b).filter(|&k| keep[k]).collect();
        b = b
            .resample(&kept)?
            .with_times(kept.iter().map(|&k| tb0 + b_clock[k] / fb).collect())?;
        // The scene as B's file holds it: the dropped frames gone.
        clean[1] = kept
            .iter()
            .flat_map(|&k| clean[1][k * np..(k + 1) * np].to_vec())
            .collect();
        depth[1] = kept
            .iter()
            .flat_map(|&k| depth[1][k * np..(k + 1) * np].to_vec())
            .collect();
        // The truth in B's frames as the file numbers them (its clock through the kept frames).
        let kc: Vec<f64> = kept.iter().map(|&k| b_clock[k]).collect();
        let frame_of = |c: f64| {
            let j = kc.partition_point(|&x| x <= c).clamp(1, kc.len() - 1);
            (j - 1) as f64 + (c - kc[j - 1]) / (kc[j] - kc[j - 1])
        };
        truth.frame_b = truth.frame_b.iter().map(|&c| frame_of(c)).collect();
        // time_b = tb0 + (offset + rate·(ta − ta0)·fa) / fb.
        let rate_s = rate * fa / fb;
        seconds = Some((tb0 + (offset - rate * ta0 * fa) / fb, rate_s));
    }
    Ok(SynthCase {
        fps: affine.map(|_| fps_ab),
        affine,
        seconds,
        a,
        b,
        anchors: Anchors::new(an_a, an_b)?,
        truth,
        view_angle_deg: angle,
        noise_px: (sa, sb),
        excerpt: opts.excerpt.map(|_| (start, start + span)),
        pause_frames,
        scene: Scene {
            cameras: [cam_a, cam_b],
            clean,
            depth,
            floor_z: lo[2],
            points: np,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warp_is_monotone_bounded_and_spanning() {
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let h = random_warp(&mut rng, 149.0, 200, seed % 2 == 0);
            assert!((h[0]).abs() < 1e-12 && (h.last().unwrap() - 149.0).abs() < 1e-9);
            for w in h.windows(2) {
                let speed = (w[1] - w[0]) * WARP_SUBSTEPS as f64;
                assert!(speed > 0.04 && speed < 2.05, "speed {speed}");
            }
            // The inverse is the inverse.
            for t in [0.0, 10.5, 77.0, 149.0] {
                let u = invert_warp(&h, t);
                let k = (u * WARP_SUBSTEPS as f64).round() as usize;
                assert!((h[k.min(h.len() - 1)] - t).abs() < 0.2, "t {t} u {u}");
            }
        }
    }

    /// An affine case: B's true times are `offset + rate · frame_a`, the rate a ratio of
    /// frame rates within the drift, and the overlap partial at both ends.
    #[test]
    fn affine_cases_overlap_partially_on_a_line() {
        for seed in 0..6 {
            let opts = SynthOptions {
                affine: true,
                continuous_rate: false,
                rate: None,
                ..SynthOptions::new(Source::Curve { frames: CURVE_FRAMES }, seed, 0.0)
            };
            let c = synthesize(&opts).unwrap();
            let (offset, rate) = c.affine.unwrap();
            let nominal = AFFINE_FPS
                .iter()
                .flat_map(|a| AFFINE_FPS.iter().map(move |b| b / a))
                .any(|r| (rate / r - 1.0).abs() <= AFFINE_DRIFT);
            assert!(
                nominal && (AFFINE_RATES.0 - 1e-3..=AFFINE_RATES.1 + 1e-3).contains(&rate),
                "rate {rate}"
            );
            for (fa, tb) in c.truth.frame_a.iter().zip(&c.truth.frame_b) {
                assert!((tb - (offset + rate * *fa as f64)).abs() < 1e-9);
                assert!(*tb >= -1e-9 && *tb <= (c.b.len() - 1) as f64 + 1e-9);
            }
            // B starts after A (A's first frames have no match), A stops before B.
            assert!(c.truth.frame_a[0] > 0, "seed {seed}");
            let last = *c.truth.frame_a.last().unwrap() as usize;
            assert_eq!(last, c.a.len() - 1);
            assert!(offset + rate * last as f64 <= (c.b.len() - 2) as f64, "seed {seed}");
        }
        let bad = SynthOptions {
            affine: true,
            continuous_rate: false,
            rate: None,
            pause: true,
            ..SynthOptions::new(Source::Curve { frames: CURVE_FRAMES }, 1, 0.0)
        };
        assert!(synthesize(&bad).is_err());
    }

    #[test]
    fn cases_are_reproducible_and_in_view() {
        let opts = SynthOptions {
            source: Source::Curve { frames: CURVE_FRAMES },
            seed: 7,
            noise: 1.0,
            noise_units: NoiseUnits::Pixels,
            anchors: 8,
            pause: true,
            excerpt: None,
            glitches: (0.0, 0.0),
            focal_scale: 1.0,
            deviation: None,
            affine: false,
            continuous_rate: false,
            rate: None,
            timing: Timing::default(),
        };
        let c1 = synthesize(&opts).unwrap();
        let c2 = synthesize(&opts).unwrap();
        assert_eq!(c1.a, c2.a);
        assert_eq!(c1.b, c2.b);
        assert!(c1.view_angle_deg >= 30.0 && c1.view_angle_deg <= 120.0);
        let ratio = c1.b.len() as f64 / c1.a.len() as f64;
        assert!((1.0 / 1.5 - 0.01..=1.5 + 0.01).contains(&ratio));
        for p in
            c1.a.coords
                .iter()
                .chain(&c1.b.coords)
                .chain(&c1.anchors.a)
                .chain(&c1.anchors.b)
        {
            assert!(
                p[0] > -5.0 && p[0] < 645.0 && p[1] > -5.0 && p[1] < 485.0,
                "{p:?} out of the image"
            );
        }
        assert_eq!(c1.truth.frame_b[0], 0.0);
        assert!((c1.truth.frame_b.last().unwrap() - (c1.b.len() - 1) as f64).abs() < 1e-6);
    }
}
