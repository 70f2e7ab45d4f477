//! Synchronized videos and key-frame strips (the paper's Figs. 6, 7 and 9).
//!
//! Every frame of the reference is shown beside the frame of each other video that the
//! alignment matched to it: a grid mosaic, each cell labelled with its video and frame number,
//! optionally with the tracked points drawn over it. The key-frame strip shows `N` evenly spaced
//! reference frames, one column each, with the matched frames of every video below.
//!
//! A video's correspondence comes from an alignment CSV (`frame_a,frame_b,cost`, A = the
//! reference) or a sub-frame mapping (`frame_a,frame_b`, rounded): for a reference frame matched
//! to several frames on the path, the middle one is shown.
use crate::VisionError as AppError;
use image::{imageops, Rgb, RgbImage};
use std::path::{Path, PathBuf};
use viewsync_io::path::{load_alignment, load_mapping};
use viewsync_io::video::{probe, rgb_to_yuv, write_image, Encoding, VideoInfo, VideoReader, VideoWriter, Yuv420};
use viewsync_io::IoError;
use viewsync_types::Track;

/// Marker colours, one per point, in order: saturated hues far from the scene's greys and
/// browns and from each other (at most this many points can be rendered). Channel values sit at
/// the centres of the tracker's 8-level histogram bins, so compression noise does not split a
/// marker's colour over two bins.
pub const POINT_COLOURS: [[u8; 3]; 12] = [
    [240, 16, 16],
    [16, 208, 48],
    [48, 80, 240],
    [240, 208, 16],
    [208, 16, 208],
    [16, 208, 240],
    [240, 144, 16],
    [144, 48, 208],
    [176, 240, 48],
    [240, 80, 176],
    [16, 144, 112],
    [112, 48, 16],
];

/// A mosaic wider than this is scaled down (a 1080p screen shows it whole).
pub const MAX_MOSAIC_WIDTH: u32 = 1920;
/// A preview mosaic's tiles are at most this many pixels on their long side: enough to judge the
/// sync by eye, and four 1080p cameras render faster than they play (docs/eval.md, "Mosaic").
pub const PREVIEW_TILE: u32 = 720;

/// How large the synchronized mosaic is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum MosaicSize {
    /// Each tile at most [`PREVIEW_TILE`] pixels on its long side (the default).
    #[default]
    Preview,
    /// Each tile at the reference's size, the mosaic at most [`MAX_MOSAIC_WIDTH`] wide.
    Full,
}

impl std::str::FromStr for MosaicSize {
    type Err = AppError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "preview" => Ok(Self::Preview),
            "full" => Ok(Self::Full),
            _ => Err(AppError::options(
                "mosaic_size",
                format!("'{s}' is not a mosaic size: preview or full"),
            )),
        }
    }
}
/// Height of each cell's label bar (pixels).
const LABEL_BAR: u32 = 22;
/// Width of a key-frame thumbnail (pixels).
pub const THUMB_WIDTH: u32 = 240;
/// Radius of the overlay rings drawn at tracked points.
const OVERLAY_RADIUS: f64 = 9.0;

/// One video to show beside the reference.
#[derive(Debug, Clone)]
pub struct VideoInput {
    /// The video file or frame folder.
    pub video: PathBuf,
    /// The alignment (reference = A) or mapping file.
    pub path: PathBuf,
    /// Points to draw over it.
    pub track: Option<Track>,
}

/// What to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// The reference video.
    pub reference: PathBuf,
    /// Points to draw over the reference.
    pub reference_track: Option<Track>,
    /// The other videos.
    pub videos: Vec<VideoInput>,
    /// The synchronized mosaic video (or frame folder).
    pub output: Option<PathBuf>,
    /// Key-frame strip: `(frames, PNG file)`.
    pub strip: Option<(usize, PathBuf)>,
    /// The mosaic's size.
    pub mosaic_size: MosaicSize,
}

/// What was rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSummary {
    /// Reference frames shown (first, last).
    pub reference_frames: (usize, usize),
    /// Frames written to the mosaic.
    pub frames: usize,
    /// Mosaic size.
    pub size: (u32, u32),
    /// Key frames of the strip (reference frame numbers).
    pub keyframes: Vec<usize>,
}

/// For each reference frame `first..=last`, the frame of the other video shown beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMap {
    /// First reference frame covered.
    pub first: usize,
    /// The matched frame of each reference frame from `first` on.
    pub matched: Vec<usize>,
}

impl FrameMap {
    /// Last reference frame covered.
    pub fn last(&self) -> usize {
        self.first + self.matched.len() - 1
    }

    /// The frame matched to reference frame `r`.
    pub fn at(&self, r: usize) -> Option<usize> {
        r.checked_sub(self.first).and_then(|k| self.matched.get(k).copied())
    }
}

/// Reads an alignment or mapping file as a [`FrameMap`], checked against both videos' lengths.
pub fn load_frame_map(
    path: &Path,
    ref_frames: Option<usize>,
    frames: Option<usize>,
    video: &Path,
) -> Result<FrameMap, AppError> {
    let name = path.display().to_string();
    let header = std::fs::read_to_string(path)
        .map_err(|e| IoError::io(path, e))?
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    let pairs: Vec<(i64, f64)> = if header.split(',').any(|c| c.trim() == "cost") {
        load_alignment(path)?
            .iter()
            .map(|r| (r.frame_a, r.frame_b as f64))
            .collect()
    } else {
        let m = load_mapping(path)?;
        m.frame_a.iter().copied().zip(m.frame_b.iter().copied()).collect()
    };
    if pairs.is_empty() {
        return Err(IoError::file(&name, "no rows").into());
    }
    let lo = pairs.iter().map(|p| p.0).min().unwrap_or(0);
    let hi = pairs.iter().map(|p| p.0).max().unwrap_or(0);
    if lo < 0 || pairs.iter().any(|p| p.1 < -0.5) {
        return Err(IoError::file(&name, "negative frame numbers cannot index a video").into());
    }
    if let Some(n) = ref_frames {
        if hi as usize >= n {
            return Err(IoError::file(
                &name,
                format!("frame_a reaches {hi}, but the reference video has {n} frames (0–{}): this path is for another video", n.saturating_sub(1)),
            )
            .into());
        }
    }
    let mut groups: Vec<Vec<f64>> = vec![Vec::new(); (hi - lo + 1) as usize];
    for &(a, b) in &pairs {
        groups[(a - lo) as usize].push(b);
    }
    let mut matched = Vec::with_capacity(groups.len());
    for (k, g) in groups.iter_mut().enumerate() {
        if g.is_empty() {
            return Err(IoError::file(
                &name,
                format!("reference frame {} has no match (the path has a gap)", lo + k as i64),
            )
            .into());
        }
        g.sort_by(f64::total_cmp);
        matched.push(g[(g.len() - 1) / 2].round().max(0.0) as usize);
    }
    if let Some(n) = frames {
        if let Some(&m) = matched.iter().max() {
            if m >= n {
                return Err(IoError::file(
                    &name,
                    format!(
                        "frame_b reaches {m}, but {} has {n} frames (0–{}): this path is for another video",
                        video.display(),
                        n.saturating_sub(1)
                    ),
                )
                .into());
            }
        }
    }
    if matched.windows(2).any(|w| w[1] < w[0]) {
        return Err(IoError::file(&name, "frame_b goes backwards: not a monotone alignment").into());
    }
    Ok(FrameMap {
        first: lo as usize,
        matched,
    })
}

/// Draws `text` at `(x, y)` (top-left) in white with the bundled font.
fn text(img: &mut RgbImage, x: i32, y: i32, s: &str, size: f64) {
    viewsync_report::text::draw_text(img, x, y, s, size);
}

/// Darkens a band across the top of `img` for a label.
fn bar(img: &mut RgbImage, height: u32) {
    let h = height.min(img.height());
    for y in 0..h {
        for x in 0..img.width() {
            let p = img.get_pixel_mut(x, y);
            p.0 = p.0.map(|v| (v as u32 * 2 / 7) as u8);
        }
    }
}

/// Each pixel of a `w × h` image a ring of radius `r` around `c` covers, with its cover in
/// 0..1 (antialiased: one pixel wide).
fn ring_cover(c: [f64; 2], r: f64, (w, h): (u32, u32), mut at: impl FnMut(u32, u32, f64)) {
    let (w, h) = (w as i64, h as i64);
    for y in ((c[1] - r - 2.0).floor() as i64).max(0)..=((c[1] + r + 2.0).ceil() as i64).min(h - 1) {
        for x in ((c[0] - r - 2.0).floor() as i64).max(0)..=((c[0] + r + 2.0).ceil() as i64).min(w - 1) {
            let d = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
            let cover = (1.0 - (d - r).abs()).clamp(0.0, 1.0);
            if cover > 0.0 {
                at(x as u32, y as u32, cover);
            }
        }
    }
}

/// `v` blended towards `to` by `cover`.
fn blend(v: u8, to: u8, cover: f64) -> u8 {
    (v as f64 * (1.0 - cover) + to as f64 * cover).round() as u8
}

/// A ring of radius `r` around `c`.
fn ring(img: &mut RgbImage, c: [f64; 2], r: f64, colour: [u8; 3]) {
    let size = img.dimensions();
    ring_cover(c, r, size, |x, y, cover| {
        let p = img.get_pixel_mut(x, y);
        for k in 0..3 {
            p.0[k] = blend(p.0[k], colour[k], cover);
        }
    });
}

/// Each point of a track's frame number `frame` (scaled by `scale`): its position, the ring's
/// radius and its colour.
fn track_points(track: &Track, frame: usize, scale: f64, mut draw: impl FnMut([f64; 2], f64, [u8; 3])) {
    let Ok(row) = track.frames.binary_search(&(frame as i64)) else {
        return;
    };
    for p in 0..track.points.len() {
        let c = track.at(row, p);
        if c[0].is_finite() && c[1].is_finite() {
            draw(
                [c[0] * scale, c[1] * scale],
                OVERLAY_RADIUS * scale.max(0.5),
                POINT_COLOURS[p % POINT_COLOURS.len()],
            );
        }
    }
}

/// Draws a track's points of frame number `frame` (scaled by `scale`).
fn overlay(img: &mut RgbImage, track: &Track, frame: usize, scale: f64) {
    track_points(track, frame, scale, |c, r, colour| ring(img, c, r, colour));
}

/// One labelled cell: `frame` scaled to `size`, points drawn, label bar on top. The frame may
/// come decoded at a smaller size than its video's: the track's pixels are those of the video,
/// `source_width` pixels wide.
fn cell(frame: RgbImage, size: (u32, u32), label: &str, track: Option<(&Track, usize)>, source_width: u32) -> RgbImage {
    let mut img = if frame.dimensions() == size {
        frame
    } else {
        imageops::resize(&frame, size.0, size.1, imageops::FilterType::Triangle)
    };
    if let Some((t, f)) = track {
        overlay(&mut img, t, f, size.0 as f64 / source_width.max(1) as f64);
    }
    bar(&mut img, LABEL_BAR);
    text(&mut img, 6, 3, label, 15.0);
    img
}

/// [`ring`] on the planes of a [`Yuv420`] frame: the luma at full resolution, the chroma on its
/// half-resolution grid (the ring's centre and radius halved).
fn ring_yuv(img: &mut Yuv420, c: [f64; 2], r: f64, colour: [u8; 3]) {
    let (w, h) = img.dimensions();
    let yuv = rgb_to_yuv(colour);
    let [yp, up, vp] = img.planes_mut();
    ring_cover(c, r, (w, h), |x, y, cover| {
        let p = &mut yp[(y * w + x) as usize];
        *p = blend(*p, yuv[0], cover);
    });
    // A chroma sample sits at the centre of its 2×2 block of pixels.
    let half = [(c[0] - 0.5) / 2.0, (c[1] - 0.5) / 2.0];
    ring_cover(half, r / 2.0, (w / 2, h / 2), |x, y, cover| {
        let k = (y * (w / 2) + x) as usize;
        up[k] = blend(up[k], yuv[1], cover);
        vp[k] = blend(vp[k], yuv[2], cover);
    });
}

/// [`cell`] of a [`Yuv420`] frame decoded at the cell's size: points drawn, the label bar
/// darkened and its text drawn on the planes (the text rendered on black, its brightness the
/// cover of white).
fn cell_yuv(mut img: Yuv420, label: &str, track: Option<(&Track, usize)>, source_width: u32) -> Yuv420 {
    let (w, h) = img.dimensions();
    if let Some((t, f)) = track {
        let scale = w as f64 / source_width.max(1) as f64;
        track_points(t, f, scale, |c, r, colour| ring_yuv(&mut img, c, r, colour));
    }
    // The bar: RGB times 2/7 is Y, U and V moved to their black by 2/7 of their distance.
    let bar_h = (LABEL_BAR.min(h) / 2 * 2) as usize;
    let mut lettering = RgbImage::new(w, bar_h as u32);
    text(&mut lettering, 6, 3, label, 15.0);
    let cover = |x: usize, y: usize| lettering.get_pixel(x as u32, y as u32).0[0] as u32;
    let (wu, cw) = (w as usize, w as usize / 2);
    let [yp, up, vp] = img.planes_mut();
    for y in 0..bar_h {
        for x in 0..wu {
            let p = &mut yp[y * wu + x];
            let dark = 16 + (*p as u32).saturating_sub(16) * 2 / 7;
            let a = cover(x, y);
            *p = ((dark * (255 - a) + 235 * a + 127) / 255) as u8;
        }
    }
    for cy in 0..bar_h / 2 {
        for cx in 0..cw {
            let a = (cover(2 * cx, 2 * cy)
                + cover(2 * cx + 1, 2 * cy)
                + cover(2 * cx, 2 * cy + 1)
                + cover(2 * cx + 1, 2 * cy + 1)
                + 2)
                / 4;
            for plane in [&mut *up, &mut *vp] {
                let p = &mut plane[cy * cw + cx];
                let dark = (128.0 + (*p as f64 - 128.0) * 2.0 / 7.0).round() as u32;
                *p = ((dark * (255 - a) + 128 * a + 127) / 255) as u8;
            }
        }
    }
    img
}

/// [`mosaic`] of [`Yuv420`] cells (black where there is no cell), plane by plane, a row at a
/// time.
pub fn mosaic_yuv(cells: &[Yuv420], size: (u32, u32)) -> Yuv420 {
    let (cols, rows) = grid(cells.len());
    let mut out = Yuv420::black(cols * size.0, rows * size.1).expect("cells of even sizes");
    let ow = (cols * size.0) as usize;
    let mut dst = out.planes_mut();
    for (k, c) in cells.iter().enumerate() {
        let (x0, y0) = ((k as u32 % cols) * size.0, (k as u32 / cols) * size.1);
        let (cw, ch) = c.dimensions();
        let src = c.planes();
        for (p, d) in dst.iter_mut().enumerate() {
            // The chroma planes at half the width and height.
            let sub = if p == 0 { 1 } else { 2 };
            // A cell larger than its slot is cut to it, as `replace` does.
            let (w, h) = (cw.min(size.0) as usize / sub, ch.min(size.1) as usize / sub);
            let (stride, src_stride) = (ow / sub, cw as usize / sub);
            let (x0, y0) = (x0 as usize / sub, y0 as usize / sub);
            for y in 0..h {
                let at = (y0 + y) * stride + x0;
                d[at..at + w].copy_from_slice(&src[p][y * src_stride..y * src_stride + w]);
            }
        }
    }
    out
}

/// Grid layout of `n` cells: columns, rows.
pub fn grid(n: usize) -> (u32, u32) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as u32;
    let rows = (n as u32).div_ceil(cols);
    (cols, rows)
}

/// Cell size for a mosaic of `n` videos whose reference is `w × h`.
pub fn cell_size(n: usize, w: u32, h: u32, size: MosaicSize) -> (u32, u32) {
    let (cols, _) = grid(n);
    let mut s = (MAX_MOSAIC_WIDTH as f64 / (cols * w) as f64).min(1.0);
    if size == MosaicSize::Preview {
        s = s.min(PREVIEW_TILE as f64 / w.max(h).max(1) as f64);
    }
    let even = |v: f64| ((v / 2.0).floor() as u32 * 2).max(2);
    (even(w as f64 * s), even(h as f64 * s))
}

/// Pastes cells into a grid (black where there is no cell), a row of pixels at a time: the
/// pixel-by-pixel `imageops::replace` (`mosaic_reference` in the tests) took most of a
/// preview's time.
pub fn mosaic(cells: &[RgbImage], size: (u32, u32)) -> RgbImage {
    let (cols, rows) = grid(cells.len());
    let mut out = RgbImage::new(cols * size.0, rows * size.1);
    let stride = out.width() as usize * 3;
    let buf: &mut [u8] = &mut out;
    for (k, c) in cells.iter().enumerate() {
        let (x0, y0) = ((k as u32 % cols) * size.0, (k as u32 / cols) * size.1);
        // A cell larger than its slot is cut to it, as `replace` does.
        let (w, h) = (c.width().min(size.0) as usize * 3, c.height().min(size.1) as usize);
        let src: &[u8] = c;
        let src_stride = c.width() as usize * 3;
        for y in 0..h {
            let at = (y0 as usize + y) * stride + x0 as usize * 3;
            buf[at..at + w].copy_from_slice(&src[y * src_stride..y * src_stride + w]);
        }
    }
    out
}

/// A short label for a file.
fn short(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// Frames a decoding thread may hold ahead of the mosaic: each video decodes while the others
/// and the encoder work (a pipe holds less than one frame).
const DECODE_AHEAD: usize = 4;
/// Mosaic frames waiting for the encoding thread.
const ENCODE_AHEAD: usize = 4;

/// Keeps a decoder positioned on the frame last asked for. The decoder runs on a thread of its
/// own, [`DECODE_AHEAD`] frames ahead, so that the videos decode at once.
struct Follower {
    frames: Option<std::sync::mpsc::Receiver<Result<Yuv420, IoError>>>,
    thread: Option<std::thread::JoinHandle<()>>,
    current: Yuv420,
    /// Frames received so far.
    received: usize,
    name: PathBuf,
    /// The video's own width (its tracks' pixels).
    width: u32,
}

impl Follower {
    /// Decodes `path` at the cell size, in YUV 4:2:0 as the video holds it: the scaling happens
    /// in the decoder, beside this process, and no colour is converted.
    fn open(path: &Path, info: &VideoInfo, cell: (u32, u32)) -> Result<Self, AppError> {
        let mut reader = VideoReader::open_scaled_yuv(path, info.clone(), cell.0, cell.1)?;
        let width = reader.info().width;
        let black = Yuv420::black(cell.0, cell.1).expect("cells of even sizes");
        let (tx, rx) = std::sync::mpsc::sync_channel(DECODE_AHEAD);
        let first = black.clone();
        let thread = std::thread::spawn(move || loop {
            let mut img = first.clone();
            let sent = match reader.read_yuv_into(&mut img) {
                Ok(true) => tx.send(Ok(img)),
                Ok(false) => break,
                Err(e) => {
                    let _ = tx.send(Err(e));
                    break;
                }
            };
            // The mosaic needs no more frames of this video.
            if sent.is_err() {
                break;
            }
        });
        Ok(Self {
            frames: Some(rx),
            thread: Some(thread),
            current: black,
            received: 0,
            name: path.to_path_buf(),
            width,
        })
    }

    fn goto(&mut self, k: usize) -> Result<&Yuv420, AppError> {
        while self.received <= k {
            let next = self.frames.as_ref().and_then(|rx| rx.recv().ok());
            match next {
                Some(frame) => {
                    self.current = frame?;
                    self.received += 1;
                }
                None => {
                    return Err(IoError::file(
                        &self.name.display().to_string(),
                        format!(
                            "the video ends at frame {}, but the path asks for frame {k}",
                            self.received
                        ),
                    )
                    .into())
                }
            }
        }
        Ok(&self.current)
    }
}

impl Drop for Follower {
    fn drop(&mut self) {
        // Closing the channel stops the thread at its next frame; its reader ends ffmpeg.
        self.frames = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The mosaic's encoder on a thread of its own, [`ENCODE_AHEAD`] frames behind.
struct Encoder {
    frames: Option<std::sync::mpsc::SyncSender<Yuv420>>,
    thread: Option<std::thread::JoinHandle<Result<VideoWriter, IoError>>>,
    written: usize,
}

impl Encoder {
    fn start(mut writer: VideoWriter) -> Self {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Yuv420>(ENCODE_AHEAD);
        let thread = std::thread::spawn(move || {
            for img in rx {
                writer.write_yuv(&img)?;
            }
            Ok(writer)
        });
        Self {
            frames: Some(tx),
            thread: Some(thread),
            written: 0,
        }
    }

    fn write(&mut self, img: Yuv420) -> Result<(), AppError> {
        let sent = self.frames.as_ref().is_some_and(|tx| tx.send(img).is_ok());
        if !sent {
            // The encoder stopped on an error: it is in the thread's result.
            return self.join().map(|_| ());
        }
        self.written += 1;
        Ok(())
    }

    /// Waits for every frame to be encoded; the writer, to finish.
    fn join(&mut self) -> Result<VideoWriter, AppError> {
        self.frames = None;
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(done)) => Ok(done?),
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Err(AppError::Input("the mosaic's encoder has already stopped".to_string())),
        }
    }
}

impl Drop for Encoder {
    fn drop(&mut self) {
        // On an early return the thread ends with the channel; the writer's own drop discards
        // the unfinished file.
        self.frames = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A frame to show: its label, the image, the track to draw with the frame number, and the
/// video's own width.
type Shown<'a> = (String, Yuv420, Option<(&'a Track, usize)>, u32);

/// Renders the synchronized mosaic and/or the key-frame strip; `progress(done, total)`.
pub fn render(opts: &RenderOptions, progress: &dyn Fn(u64, u64)) -> Result<RenderSummary, AppError> {
    if opts.videos.is_empty() {
        return Err(AppError::options(
            "videos",
            "at least one video to show beside the reference is needed",
        ));
    }
    if opts.output.is_none() && opts.strip.is_none() {
        return Err(AppError::options(
            "output",
            "nothing to write: neither a mosaic nor a strip is asked for",
        ));
    }
    if let Some((_, strip)) = &opts.strip {
        // Checked before any work: a bad name must not fail the command after the mosaic is written.
        let ok = strip
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"));
        if !ok {
            return Err(AppError::options(
                "strip",
                format!("{}: the strip must be a .png or .jpg file", strip.display()),
            ));
        }
    }
    // Every video probed at once (ffprobe takes a tenth of a second each).
    let infos: Vec<Result<VideoInfo, IoError>> = std::thread::scope(|scope| {
        let probes: Vec<_> = std::iter::once(&opts.reference)
            .chain(opts.videos.iter().map(|v| &v.video))
            .map(|p| scope.spawn(move || probe(p)))
            .collect();
        probes
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
            .collect()
    });
    let infos: Vec<VideoInfo> = infos.into_iter().collect::<Result<_, _>>()?;
    let ref_info = infos[0].clone();
    let mut maps = Vec::new();
    for (v, info) in opts.videos.iter().zip(&infos[1..]) {
        maps.push(load_frame_map(&v.path, ref_info.frames, info.frames, &v.video)?);
    }
    let first = maps.iter().map(|m| m.first).max().unwrap_or(0);
    let last = maps.iter().map(FrameMap::last).min().unwrap_or(0);
    if first > last {
        return Err(AppError::Input(format!(
            "the paths cover no common reference frames (they start as late as {first} and end as early as {last})"
        )));
    }
    let n = opts.videos.len() + 1;
    let size = cell_size(n, ref_info.width, ref_info.height, opts.mosaic_size);
    let keyframes: Vec<usize> = match &opts.strip {
        Some((k, _)) if *k == 0 => return Err(AppError::options("keyframes", "must be at least 1")),
        Some((k, _)) => {
            let span = (last - first) as f64;
            let mut v: Vec<usize> = (0..*k)
                .map(|i| {
                    first
                        + if *k == 1 {
                            span / 2.0
                        } else {
                            span * i as f64 / (*k - 1) as f64
                        }
                        .round() as usize
                })
                .collect();
            v.dedup();
            v
        }
        None => Vec::new(),
    };
    let thumb = (
        THUMB_WIDTH,
        ((THUMB_WIDTH as f64 * ref_info.height as f64 / ref_info.width as f64) / 2.0).round() as u32 * 2,
    );
    let mut strip_cells: Vec<Vec<RgbImage>> = vec![Vec::new(); n];
    let mut writer = match &opts.output {
        Some(p) => {
            let (cols, rows) = grid(n);
            // The preview is for the eye: encoded for speed (the full size as before).
            let encoding = match opts.mosaic_size {
                MosaicSize::Preview => Encoding::Fastest,
                _ => Encoding::Balanced,
            };
            Some(Encoder::start(VideoWriter::create_yuv(
                p,
                cols * size.0,
                rows * size.1,
                ref_info.fps,
                encoding,
            )?))
        }
        None => None,
    };
    let mut reference = Follower::open(&opts.reference, &infos[0], size)?;
    let mut others: Vec<Follower> = opts
        .videos
        .iter()
        .zip(&infos[1..])
        .map(|(v, info)| Follower::open(&v.video, info, size))
        .collect::<Result<_, _>>()?;
    let total = (last - first + 1) as u64;
    let mut out_size = (0, 0);
    // Without a mosaic only the key frames need composing.
    for r in first..=last {
        let key = keyframes.binary_search(&r).is_ok();
        if writer.is_none() && !key {
            continue;
        }
        let mut frames: Vec<Shown> = Vec::with_capacity(n);
        let rf = reference.goto(r)?.clone();
        frames.push((
            format!("reference {} · frame {r}", short(&opts.reference)),
            rf,
            opts.reference_track.as_ref().map(|t| (t, r)),
            reference.width,
        ));
        for ((v, m), f) in opts.videos.iter().zip(&maps).zip(others.iter_mut()) {
            let k = m.at(r).expect("inside the common range");
            let img = f.goto(k)?.clone();
            frames.push((
                format!("{} · frame {k}", short(&v.video)),
                img,
                v.track.as_ref().map(|t| (t, k)),
                f.width,
            ));
        }
        if let Some(w) = writer.as_mut() {
            // The decoded frames themselves become the cells, unless the strip needs them after.
            let cells: Vec<Yuv420> = if key {
                frames
                    .iter()
                    .map(|(l, f, t, w)| cell_yuv(f.clone(), l, *t, *w))
                    .collect()
            } else {
                std::mem::take(&mut frames)
                    .into_iter()
                    .map(|(l, f, t, w)| cell_yuv(f, &l, t, w))
                    .collect()
            };
            let m = mosaic_yuv(&cells, size);
            out_size = m.dimensions();
            w.write(m)?;
        }
        if key {
            for (k, (_, f, t, w)) in frames.iter().enumerate() {
                let label = if k == 0 {
                    format!("ref {r}")
                } else {
                    format!(
                        "{} {}",
                        short(&opts.videos[k - 1].video),
                        maps[k - 1].at(r).unwrap_or(0)
                    )
                };
                strip_cells[k].push(cell(f.to_rgb(), thumb, &label, *t, *w));
            }
        }
        progress(r as u64 - first as u64 + 1, total);
    }
    let frames = writer.as_ref().map_or(0, |w| w.written);
    if let Some(mut w) = writer {
        w.join()?.finish()?;
    }
    if let Some((_, path)) = &opts.strip {
        let cols = keyframes.len() as u32;
        let mut strip = RgbImage::from_pixel(cols * thumb.0, n as u32 * thumb.1, Rgb([0, 0, 0]));
        for (row, cells) in strip_cells.iter().enumerate() {
            for (col, c) in cells.iter().enumerate() {
                imageops::replace(
                    &mut strip,
                    c,
                    (col as u32 * thumb.0) as i64,
                    (row as u32 * thumb.1) as i64,
                );
            }
        }
        write_image(path, &strip)?;
    }
    Ok(RenderSummary {
        reference_frames: (first, last),
        frames,
        size: out_size,
        keyframes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_shapes() {
        assert_eq!(grid(1), (1, 1));
        assert_eq!(grid(2), (2, 1));
        assert_eq!(grid(3), (2, 2));
        assert_eq!(grid(6), (3, 2));
        let full = MosaicSize::Full;
        assert_eq!(cell_size(2, 640, 480, full), (640, 480));
        assert_eq!(cell_size(6, 640, 480, full), (640, 480));
        assert_eq!(cell_size(16, 640, 480, full), (480, 360));
        // Four portrait 1080p cameras: 960 px wide tiles in full, 720 px tall in a preview.
        assert_eq!(cell_size(4, 1080, 1920, full), (960, 1706));
        assert_eq!(cell_size(4, 1080, 1920, MosaicSize::Preview), (404, 720));
        // Small videos are never enlarged.
        assert_eq!(cell_size(3, 96, 72, MosaicSize::Preview), (96, 72));
    }

    #[test]
    fn the_yuv_mosaic_is_the_rgb_mosaic() {
        // Cells of 2×2 blocks of one colour (their chroma exact in 4:2:0), full and partial
        // grids, cells smaller and larger than their slot: pasted in YUV then shown in RGB, the
        // RGB mosaic of the cells shown in RGB, to the bit.
        for n in 1..=7usize {
            for (w, h) in [(6u32, 4u32), (8, 8), (14, 2)] {
                let cells: Vec<Yuv420> = (0..n)
                    .map(|k| {
                        let (cw, ch) = match k % 3 {
                            0 => (w, h),
                            1 => (w - 2, h),
                            _ => (w + 2, h + 2),
                        };
                        let rgb = RgbImage::from_fn(cw, ch, |x, y| {
                            Rgb([(k * 40) as u8, (x / 2 * 37) as u8, (y / 2 * 59) as u8 + 1])
                        });
                        Yuv420::from_rgb(&rgb).unwrap()
                    })
                    .collect();
                let rgb: Vec<RgbImage> = cells.iter().map(Yuv420::to_rgb).collect();
                assert_eq!(
                    mosaic_yuv(&cells, (w, h)).to_rgb(),
                    mosaic(&rgb, (w, h)),
                    "{n} cells of {w}×{h}"
                );
            }
        }
    }

    #[test]
    fn a_yuv_cell_looks_like_the_rgb_cell() {
        // A frame with points drawn, the bar and its label: made on the planes, then shown in
        // RGB, against the RGB cell of the same frame as the encoder keeps it (4:2:0): the same
        // within the rounding of the steps made on the planes.
        let (w, h) = (120u32, 90u32);
        let frame = RgbImage::from_fn(w, h, |x, y| {
            Rgb([(x * 2) as u8, (y * 2) as u8, ((x + y) % 200) as u8 + 30])
        });
        let track = Track::new(
            vec![3],
            vec!["a".into(), "b".into()],
            vec![[60.0, 120.0], [200.0, 120.0]],
            None,
        )
        .unwrap();
        // The RGB cell as the encoder stores it: in 4:2:0 too.
        let want = cell(frame.clone(), (w, h), "cam01.mp4 · frame 3", Some((&track, 3)), 2 * w);
        let want = Yuv420::from_rgb(&want).unwrap().to_rgb();
        let got = cell_yuv(
            Yuv420::from_rgb(&frame).unwrap(),
            "cam01.mp4 · frame 3",
            Some((&track, 3)),
            2 * w,
        )
        .to_rgb();
        let diffs: Vec<i32> = got
            .pixels()
            .zip(want.pixels())
            .flat_map(|(p, q)| p.0.into_iter().zip(q.0).map(|(a, b)| (a as i32 - b as i32).abs()))
            .collect();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        let mut sorted = diffs.clone();
        sorted.sort_unstable();
        let p99 = sorted[sorted.len() * 99 / 100];
        assert!(mean < 2.0 && p99 <= 32, "mean {mean:.2}, 99th percentile {p99}");
        // The ring is there (its colour at its top), and the label's letters (bright in the bar).
        // (The track's pixels are a video twice the cell's width: the point at (30, 60), its
        // ring 4.5 px, red, half covering (30, 56).)
        let (top, under, drawn) = (
            got.get_pixel(30, 56).0,
            frame.get_pixel(30, 56).0,
            want.get_pixel(30, 56).0,
        );
        assert_eq!(POINT_COLOURS[0], [240, 16, 16]);
        assert!(
            top[0] as i32 > under[0] as i32 + 40 && (top[0] as i32 - drawn[0] as i32).abs() < 60,
            "{top:?} {under:?} {drawn:?}"
        );
        assert!((0..w).any(|x| (0..LABEL_BAR).any(|y| got.get_pixel(x, y).0[0] > 200)));
    }

    /// The plain mosaic: every cell pasted pixel by pixel.
    fn mosaic_reference(cells: &[RgbImage], size: (u32, u32)) -> RgbImage {
        let (cols, rows) = grid(cells.len());
        let mut out = RgbImage::from_pixel(cols * size.0, rows * size.1, Rgb([0, 0, 0]));
        for (k, c) in cells.iter().enumerate() {
            let (x, y) = ((k as u32 % cols) * size.0, (k as u32 / cols) * size.1);
            let cut = imageops::crop_imm(c, 0, 0, c.width().min(size.0), c.height().min(size.1)).to_image();
            imageops::replace(&mut out, &cut, x as i64, y as i64);
        }
        out
    }

    #[test]
    fn mosaic_equals_its_plain_reference() {
        // Every count of cells up to 7 (full and partial grids), odd sizes, smaller and larger
        // cells than their slot.
        for n in 1..=7usize {
            for (w, h) in [(5u32, 3u32), (8, 8), (13, 2)] {
                let cells: Vec<RgbImage> = (0..n)
                    .map(|k| {
                        let (cw, ch) = match k % 3 {
                            0 => (w, h),
                            1 => (w - 1, h),
                            _ => (w + 2, h + 1),
                        };
                        RgbImage::from_fn(cw, ch, |x, y| Rgb([(k * 40) as u8, (x * 17) as u8, (y * 29) as u8 + 1]))
                    })
                    .collect();
                assert_eq!(
                    mosaic(&cells, (w, h)),
                    mosaic_reference(&cells, (w, h)),
                    "{n} cells of {w}×{h}"
                );
            }
        }
    }

    #[test]
    fn frame_map_takes_the_middle_match_and_checks_lengths() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.csv");
        std::fs::write(&p, "frame_a,frame_b,cost\n0,0,0\n1,1,0\n1,2,0\n1,3,0\n2,4,0\n").unwrap();
        let m = load_frame_map(&p, Some(3), Some(5), Path::new("v.mp4")).unwrap();
        assert_eq!(m.matched, vec![0, 2, 4]);
        let err = load_frame_map(&p, Some(3), Some(4), Path::new("v.mp4"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("p.csv") && err.contains("4 frames"), "{err}");
        let err = load_frame_map(&p, Some(2), Some(5), Path::new("v.mp4"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("reference video has 2 frames"), "{err}");
        let q = dir.path().join("m.csv");
        std::fs::write(&q, "frame_a,frame_b\n0,0.2\n1,1.6\n2,2.4\n").unwrap();
        assert_eq!(
            load_frame_map(&q, None, None, Path::new("v")).unwrap().matched,
            vec![0, 2, 2]
        );
    }
}
