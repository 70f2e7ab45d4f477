//! Test videos with known truth (`viewsync synth --video`): each view of a synthetic case
//! rendered as frames — a textured static scene (a tiled floor under a mottled sky, seen through
//! the view's own camera) with one coloured marker per tracked point at its noise-free projected
//! position, nearer markers drawn over farther ones, sized by depth.
//!
//! The markers are saturated colours and the scene is muted, so a colour tracker can tell them
//! apart, as with the painted markers or gloves of real motion studies; compression (H.264
//! yuv420p halves the colour resolution) is the tracker's noise.
//!
//! ```
//! use viewsync_synth::scene::{background, render_frame};
//! use viewsync_synth::case::{synthesize, Source, SynthOptions, CURVE_FRAMES};
//! let case = synthesize(&SynthOptions::new(Source::Curve { frames: CURVE_FRAMES }, 1, 0.0)).unwrap();
//! let bg = background(&case.scene, 0);
//! let frame = render_frame(&case.scene, 0, 0, &bg).unwrap();
//! let p = case.scene.clean[0][0];
//! let px = frame.get_pixel(p[0].round() as u32, p[1].round() as u32);
//! assert_eq!(px.0, viewsync_synth::scene::PALETTE[0]);
//! ```
use crate::case::{Scene, IMAGE_SIZE};
use crate::SynthError as AppError;
use image::{Rgb, RgbImage};

/// Marker colours, one per point: the product's point colours (the render overlay uses the
/// same), chosen for the tracker (see [`viewsync_vision::render::POINT_COLOURS`]).
pub use viewsync_vision::render::POINT_COLOURS as PALETTE;
/// Physical marker radius (metres): a painted ball on a joint.
pub const MARKER_RADIUS_M: f64 = 0.05;
/// Marker radius bounds in pixels: visible far away, not a blob up close.
pub const MARKER_RADIUS_PX: (f64, f64) = (4.0, 8.0);
/// Floor tiles (metres).
const TILE_M: f64 = 0.5;
/// Fine texture cells on the floor (metres).
const GRAIN_M: f64 = 0.05;

/// A hash of integer cell coordinates to [0, 1): deterministic texture without a noise library.
fn hash(a: i64, b: i64, salt: u64) -> f64 {
    let mut h = (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ salt.wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

fn shade(c: [f64; 3]) -> Rgb<u8> {
    Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8))
}

/// The static scene of `view` (0 = A, 1 = B), rendered once and reused under every frame.
pub fn background(scene: &Scene, view: usize) -> RgbImage {
    let cam = &scene.cameras[view];
    let (w, h) = (IMAGE_SIZE.0 as u32, IMAGE_SIZE.1 as u32);
    let floor = scene.floor_z - 0.02;
    let above = cam.center[2] > floor;
    RgbImage::from_fn(w, h, |u, v| {
        let d = cam.ray(u as f64, v as f64);
        let t = (floor - cam.center[2]) / d[2];
        if above && d[2] < 0.0 && t > 0.0 {
            let (x, y) = (cam.center[0] + t * d[0], cam.center[1] + t * d[1]);
            let (tx, ty) = ((x / TILE_M).floor() as i64, (y / TILE_M).floor() as i64);
            let base = if (tx + ty) % 2 == 0 {
                [142.0, 134.0, 120.0]
            } else {
                [104.0, 100.0, 95.0]
            };
            let grain = hash((x / GRAIN_M).floor() as i64, (y / GRAIN_M).floor() as i64, 1) - 0.5;
            let tile = hash(tx, ty, 2) - 0.5;
            // Far floor fades into the haze, as real floors lose contrast.
            let dist = (t * d.norm()).max(0.0);
            let haze = (dist / 40.0).min(0.7);
            let c = base.map(|b| (b + 16.0 * grain + 10.0 * tile) * (1.0 - haze) + 160.0 * haze);
            shade(c)
        } else {
            let n = d.normalize();
            let elev = n[2].clamp(-1.0, 1.0);
            let az = n[1].atan2(n[0]);
            let mottle = hash((az * 40.0).floor() as i64, (elev * 40.0).floor() as i64, 3) - 0.5;
            let c = [
                165.0 - 45.0 * elev + 8.0 * mottle,
                175.0 - 35.0 * elev + 8.0 * mottle,
                185.0 - 15.0 * elev + 8.0 * mottle,
            ];
            shade(c)
        }
    })
}

/// Frame `frame` of `view`: the background with the markers drawn over it.
pub fn render_frame(scene: &Scene, view: usize, frame: usize, background: &RgbImage) -> Result<RgbImage, AppError> {
    let clean = &scene.clean[view];
    let depth = &scene.depth[view];
    let total = clean.len();
    let np = scene.points;
    if np > PALETTE.len() {
        return Err(AppError::options(
            "points",
            format!(
                "a video can show at most {} markers, the case has {np} points",
                PALETTE.len()
            ),
        ));
    }
    if np == 0 || (frame + 1) * np > total {
        return Err(AppError::Internal(format!(
            "internal: frame {frame} is outside view {view}"
        )));
    }
    let mut img = background.clone();
    let f = scene.cameras[view].focal;
    let mut order: Vec<usize> = (0..np).collect();
    // Painter's order: far markers first.
    order.sort_by(|&a, &b| depth[frame * np + b].total_cmp(&depth[frame * np + a]));
    for p in order {
        let c = clean[frame * np + p];
        let z = depth[frame * np + p];
        if !(c[0].is_finite() && c[1].is_finite() && z > 0.0) {
            continue;
        }
        let r = (MARKER_RADIUS_M * f / z).clamp(MARKER_RADIUS_PX.0, MARKER_RADIUS_PX.1);
        disc(&mut img, c, r, PALETTE[p]);
    }
    Ok(img)
}

/// An anti-aliased filled disc (coverage of each pixel by the disc, pixel centres at integers).
pub fn disc(img: &mut RgbImage, c: [f64; 2], r: f64, colour: [u8; 3]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let x0 = ((c[0] - r - 1.0).floor() as i64).max(0);
    let x1 = ((c[0] + r + 1.0).ceil() as i64).min(w - 1);
    let y0 = ((c[1] - r - 1.0).floor() as i64).max(0);
    let y1 = ((c[1] + r + 1.0).ceil() as i64).min(h - 1);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
            let cover = (r + 0.5 - d).clamp(0.0, 1.0);
            if cover > 0.0 {
                let px = img.get_pixel_mut(x as u32, y as u32);
                for k in 0..3 {
                    px.0[k] = (px.0[k] as f64 * (1.0 - cover) + colour[k] as f64 * cover).round() as u8;
                }
            }
        }
    }
}
