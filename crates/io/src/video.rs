//! Video in and out, through the `ffmpeg` and `ffprobe` programs over rawvideo pipes, or a
//! folder of PNG/JPEG frames (no ffmpeg needed).
//!
//! Decoding runs `ffmpeg -nostdin -loglevel error -i FILE -f rawvideo -pix_fmt rgb24 -`: any
//! container and codec ffmpeg reads arrives as packed RGB, one frame after another. Encoding runs
//! the reverse pipe into H.264 yuv420p MP4 (plays in browsers); odd sizes are padded to even ones,
//! as yuv420p requires. ffmpeg's stderr is drained on a thread (a full pipe would stall it) and
//! its own message is reported when it fails. Outputs go to a temporary file (or folder) beside
//! the target and are renamed into place only when complete.
//!
//! ```no_run
//! use viewsync_io::video::{VideoReader, VideoWriter};
//! let mut input = VideoReader::open("in.mp4".as_ref()).unwrap();
//! let info = input.info().clone();
//! let mut out = VideoWriter::create("out.mp4".as_ref(), info.width, info.height, info.fps).unwrap();
//! while let Some(frame) = input.next_frame().unwrap() {
//!     out.write(&frame).unwrap();
//! }
//! out.finish().unwrap();
//! ```
use crate::IoError;
use image::RgbImage;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::thread::JoinHandle;

/// Frame rate assumed for a folder of frames (it has none of its own).
pub const FOLDER_FPS: f64 = 30.0;

/// A frame as H.264 holds it: 8-bit planar YUV 4:2:0 (ffmpeg's `yuv420p`), the Y plane then
/// the U and V planes at half the width and height; even sizes only. Decoding to it and
/// encoding from it skip two colour conversions in ffmpeg (a 1080×1920 camera decoded to
/// 404×720 in 3.5 s of CPU per 600 frames against 4.4 s to RGB; a 808×1440 mosaic encoded in
/// 3.6 s against 7.6 s).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Yuv420 {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

/// BT.601 studio-swing RGB → YCbCr, as ffmpeg's `rgb24` → `yuv420p` conversion (per pixel,
/// before chroma subsampling).
pub fn rgb_to_yuv([r, g, b]: [u8; 3]) -> [u8; 3] {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    let y = 16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
    let u = 128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
    let v = 128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
    [y, u, v].map(|c| c.round().clamp(0.0, 255.0) as u8)
}

/// The inverse of [`rgb_to_yuv`].
pub fn yuv_to_rgb([y, u, v]: [u8; 3]) -> [u8; 3] {
    let (y, u, v) = (1.164_383_56 * (y as f64 - 16.0), u as f64 - 128.0, v as f64 - 128.0);
    let r = y + 1.596_026_79 * v;
    let g = y - 0.391_762_29 * u - 0.812_967_65 * v;
    let b = y + 2.017_232_14 * u;
    [r, g, b].map(|c| c.round().clamp(0.0, 255.0) as u8)
}

impl Yuv420 {
    /// A frame of one colour (`[y, u, v]`); `None` for an odd or zero size.
    pub fn filled(width: u32, height: u32, [y, u, v]: [u8; 3]) -> Option<Self> {
        if width == 0 || height == 0 || width % 2 == 1 || height % 2 == 1 {
            return None;
        }
        let (luma, chroma) = ((width * height) as usize, (width * height / 4) as usize);
        let mut data = vec![y; luma + 2 * chroma];
        data[luma..luma + chroma].fill(u);
        data[luma + chroma..].fill(v);
        Some(Self { width, height, data })
    }

    /// Black (studio swing: Y 16, chroma 128).
    pub fn black(width: u32, height: u32) -> Option<Self> {
        Self::filled(width, height, [16, 128, 128])
    }

    /// Width and height.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The three planes, mutable: Y (`width × height`), U and V (`width/2 × height/2` each).
    pub fn planes_mut(&mut self) -> [&mut [u8]; 3] {
        let luma = (self.width * self.height) as usize;
        let (y, uv) = self.data.split_at_mut(luma);
        let (u, v) = uv.split_at_mut(luma / 4);
        [y, u, v]
    }

    /// The three planes.
    pub fn planes(&self) -> [&[u8]; 3] {
        let luma = (self.width * self.height) as usize;
        let (y, uv) = self.data.split_at(luma);
        let (u, v) = uv.split_at(luma / 4);
        [y, u, v]
    }

    /// The bytes as `yuv420p` rawvideo holds them.
    pub fn as_bytes(&self) -> &[u8] {
        &self.data
    }

    /// From RGB (even sizes): each 2×2 block's chroma the mean of its pixels'.
    pub fn from_rgb(img: &RgbImage) -> Option<Self> {
        let (w, h) = img.dimensions();
        let mut out = Self::black(w, h)?;
        let cw = (w / 2) as usize;
        let [yp, up, vp] = out.planes_mut();
        for y in 0..h {
            for x in 0..w {
                let [l, _, _] = rgb_to_yuv(img.get_pixel(x, y).0);
                yp[(y * w + x) as usize] = l;
            }
        }
        for cy in 0..(h / 2) {
            for cx in 0..(w / 2) {
                let (mut su, mut sv) = (0u32, 0u32);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let [_, u, v] = rgb_to_yuv(img.get_pixel(2 * cx + dx, 2 * cy + dy).0);
                    su += u as u32;
                    sv += v as u32;
                }
                up[cy as usize * cw + cx as usize] = ((su + 2) / 4) as u8;
                vp[cy as usize * cw + cx as usize] = ((sv + 2) / 4) as u8;
            }
        }
        Some(out)
    }

    /// To RGB, each pixel with its 2×2 block's chroma.
    pub fn to_rgb(&self) -> RgbImage {
        let (w, h) = (self.width, self.height);
        let [yp, up, vp] = self.planes();
        let cw = (w / 2) as usize;
        RgbImage::from_fn(w, h, |x, y| {
            let c = (y / 2) as usize * cw + (x / 2) as usize;
            image::Rgb(yuv_to_rgb([yp[(y * w + x) as usize], up[c], vp[c]]))
        })
    }
}
/// x264 quality of written videos: visually lossless for our overlays and test scenes, at a
/// fraction of the size of lossless coding.
pub const H264_CRF: u32 = 18;
/// How much of ffmpeg's stderr is kept for the error message.
const STDERR_KEEP: usize = 4096;

/// What a video is.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoInfo {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Frames per second ([`FOLDER_FPS`] where nothing says: see `fps_known`).
    pub fps: f64,
    /// Whether `fps` is the container's own (not assumed for a folder or a stream without one).
    pub fps_known: bool,
    /// Number of frames, when the container tells (or the folder holds).
    pub frames: Option<usize>,
}

/// Whether `path` names a folder of frames rather than a video file.
pub fn is_frame_folder(path: &Path) -> bool {
    path.is_dir()
}

/// The frames of a folder: `.png`, `.jpg`, `.jpeg` files in natural order (`f2` before `f10`).
pub fn folder_frames(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IoError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort_by_key(|p| natural_key(&p.file_name().unwrap_or_default().to_string_lossy()));
    if files.is_empty() {
        return Err(IoError::file(
            &dir.display().to_string(),
            "the folder holds no .png or .jpg frames",
        ));
    }
    Ok(files)
}

/// Sort key that orders digit runs by value.
fn natural_key(s: &str) -> Vec<(u8, u64, String)> {
    let mut key = Vec::new();
    let mut chars = s.chars().peekable();
    while let Some(&c) = chars.peek() {
        let mut run = String::new();
        let digit = c.is_ascii_digit();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() != digit {
                break;
            }
            run.push(d);
            chars.next();
        }
        if digit {
            key.push((0, run.parse().unwrap_or(u64::MAX), run));
        } else {
            key.push((1, 0, run));
        }
    }
    key
}

fn missing_ffmpeg(file: &Path, program: &str) -> IoError {
    IoError::ToolMissing {
        file: file.display().to_string(),
        program: program.to_string(),
    }
}

fn spawn(cmd: &mut Command, file: &Path, program: &str) -> Result<Child, IoError> {
    cmd.spawn().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            missing_ffmpeg(file, program)
        } else {
            IoError::io(file, e)
        }
    })
}

/// Checks that `ffmpeg` can be run (for a command about to write videos, before it writes
/// anything else); `for_file` names the output in the error.
pub fn require_ffmpeg(for_file: &Path) -> Result<(), IoError> {
    Command::new("ffmpeg")
        .args(["-hide_banner", "-version"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map_err(|_| missing_ffmpeg(for_file, "ffmpeg"))
        .and_then(|st| {
            if st.success() {
                Ok(())
            } else {
                Err(missing_ffmpeg(for_file, "ffmpeg"))
            }
        })
}

/// The last lines of a program's stderr, as one line.
fn tail(stderr: &str) -> String {
    let lines: Vec<&str> = stderr.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    let keep = &lines[lines.len().saturating_sub(3)..];
    if keep.is_empty() {
        "(no message)".into()
    } else {
        keep.join(" | ")
    }
}

/// ffprobe's output for the first video stream of `path`: `entries` (`-show_entries`) in
/// `format` (`-of`); a file it cannot read is refused with its message.
fn ffprobe(path: &Path, entries: &str, format: &str) -> Result<Vec<u8>, IoError> {
    let out = spawn(
        Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-select_streams",
                "v:0",
                "-show_entries",
                entries,
                "-of",
                format,
            ])
            .arg(path)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
        path,
        "ffprobe",
    )?
    .wait_with_output()
    .map_err(|e| IoError::io(path, e))?;
    if !out.status.success() {
        return Err(IoError::file(
            &path.display().to_string(),
            format!("not a readable video: {}", tail(&String::from_utf8_lossy(&out.stderr))),
        ));
    }
    Ok(out.stdout)
}

/// Reads a video's size, rate and frame count with ffprobe (or from a folder's first frame).
pub fn probe(path: &Path) -> Result<VideoInfo, IoError> {
    let name = path.display().to_string();
    if is_frame_folder(path) {
        let files = folder_frames(path)?;
        let (width, height) = image::image_dimensions(&files[0])
            .map_err(|e| IoError::file(&files[0].display().to_string(), e.to_string()))?;
        return Ok(VideoInfo {
            width,
            height,
            fps: FOLDER_FPS,
            fps_known: false,
            frames: Some(files.len()),
        });
    }
    // The OS's own error (its wording, "No such file or directory"), not a bare kind's.
    if let Err(e) = std::fs::metadata(path) {
        return Err(IoError::io(path, e));
    }
    let out = ffprobe(
        path,
        "stream=width,height,r_frame_rate,avg_frame_rate,nb_frames",
        "json",
    )?;
    let json: serde_json::Value =
        serde_json::from_slice(&out).map_err(|e| IoError::file(&name, format!("unexpected ffprobe output: {e}")))?;
    let stream = json["streams"]
        .get(0)
        .ok_or_else(|| IoError::file(&name, "no video stream in the file"))?;
    let dim = |k: &str| stream[k].as_u64().filter(|&v| v > 0 && v < 1 << 16).map(|v| v as u32);
    let (width, height) = match (dim("width"), dim("height")) {
        (Some(w), Some(h)) => (w, h),
        _ => return Err(IoError::file(&name, "the video stream has no frame size")),
    };
    let rate = |k: &str| -> Option<f64> {
        let s = stream[k].as_str()?;
        let (n, d) = s.split_once('/').unwrap_or((s, "1"));
        let v = n.parse::<f64>().ok()? / d.parse::<f64>().ok()?;
        (v.is_finite() && v > 0.0).then_some(v)
    };
    let container_fps = rate("avg_frame_rate").or_else(|| rate("r_frame_rate"));
    let fps = container_fps.unwrap_or(FOLDER_FPS);
    let mut frames = stream["nb_frames"].as_str().and_then(|s| s.parse::<usize>().ok());
    if frames.is_none() {
        // Containers such as Matroska do not store a count; counting packets needs no decoding.
        let out = Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-select_streams",
                "v:0",
                "-count_packets",
                "-show_entries",
            ])
            .args(["stream=nb_read_packets", "-of", "csv=p=0"])
            .arg(path)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| IoError::io(path, e))?;
        frames = String::from_utf8_lossy(&out.stdout).trim().parse().ok();
    }
    Ok(VideoInfo {
        width,
        height,
        fps,
        fps_known: container_fps.is_some(),
        frames,
    })
}

/// Every frame's presentation time in seconds, in presentation order, read from the container
/// without decoding (ffprobe's packets): variable frame rates and dropped frames as recorded.
/// `None` for a folder of frames or a stream without timestamps. Refused when the decoding
/// timestamps go backwards or two frames share a time (a broken or concatenated file: frame
/// order and time disagree).
pub fn frame_times(path: &Path) -> Result<Option<Vec<f64>>, IoError> {
    if is_frame_folder(path) {
        return Ok(None);
    }
    let out = ffprobe(path, "stream=time_base:packet=pts,dts,flags", "compact")?;
    parse_packet_times(&String::from_utf8_lossy(&out), &path.display().to_string())
}

/// [`frame_times`] from ffprobe's compact lines: `packet|pts=P|dts=D|flags=F` in decoding
/// order (timestamps in ticks) and `stream|time_base=N/D` (seconds per tick).
fn parse_packet_times(text: &str, name: &str) -> Result<Option<Vec<f64>>, IoError> {
    let field = |line: &str, key: &str| -> Option<String> {
        line.split('|').find_map(|kv| {
            kv.strip_prefix(key)
                .and_then(|v| v.strip_prefix('='))
                .map(str::to_string)
        })
    };
    let Some(base) = text
        .lines()
        .filter(|l| l.starts_with("stream|"))
        .find_map(|l| field(l, "time_base"))
    else {
        return Ok(None);
    };
    let (n, d) = base.split_once('/').unwrap_or((&base, "1"));
    let tick = match (n.parse::<f64>(), d.parse::<f64>()) {
        (Ok(n), Ok(d)) if n > 0.0 && d > 0.0 => n / d,
        _ => return Ok(None),
    };
    let mut pts: Vec<i64> = Vec::new();
    let mut last_dts: Option<(i64, usize)> = None;
    for (k, line) in text.lines().filter(|l| l.starts_with("packet|")).enumerate() {
        if field(line, "flags").is_some_and(|f| f.contains('D')) {
            continue; // a packet the decoder discards is no frame
        }
        let Some(p) = field(line, "pts").and_then(|v| v.parse::<i64>().ok()) else {
            return Ok(None); // no timestamps (a raw elementary stream): frames are all there is
        };
        if let Some(d) = field(line, "dts").and_then(|v| v.parse::<i64>().ok()) {
            if let Some((prev, at)) = last_dts {
                if d <= prev {
                    return Err(IoError::file(
                        name,
                        format!(
                            "timestamps go backwards: packet {} is decoded at {} s after packet {} at {} s (a broken or concatenated file; re-mux it)",
                            k + 1,
                            d as f64 * tick,
                            at + 1,
                            prev as f64 * tick
                        ),
                    ));
                }
            }
            last_dts = Some((d, k));
        }
        pts.push(p);
    }
    if pts.is_empty() {
        return Ok(None);
    }
    pts.sort_unstable();
    if let Some(w) = pts.windows(2).find(|w| w[1] == w[0]) {
        return Err(IoError::file(
            name,
            format!(
                "two frames have the same presentation time {} s: frame order and time disagree",
                w[0] as f64 * tick
            ),
        ));
    }
    Ok(Some(pts.into_iter().map(|p| p as f64 * tick).collect()))
}

/// A running ffmpeg whose stderr is collected on a thread.
struct Ffmpeg {
    child: Child,
    stderr: Option<JoinHandle<String>>,
}

impl Ffmpeg {
    fn start(mut cmd: Command, file: &Path) -> Result<Self, IoError> {
        cmd.stderr(Stdio::piped());
        let mut child = spawn(&mut cmd, file, "ffmpeg")?;
        let mut err = child.stderr.take().expect("stderr is piped");
        let stderr = std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = err.read_to_end(&mut buf);
            let s = String::from_utf8_lossy(&buf).into_owned();
            let cut = s.len().saturating_sub(STDERR_KEEP);
            s[s.ceil_char_boundary_compat(cut)..].to_string()
        });
        Ok(Self {
            child,
            stderr: Some(stderr),
        })
    }

    /// Waits for the end; ffmpeg's own message when it failed.
    fn finish(&mut self, file: &Path, what: &str) -> Result<(), IoError> {
        let status = self.child.wait().map_err(|e| IoError::io(file, e))?;
        let msg = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        if status.success() {
            Ok(())
        } else {
            Err(IoError::file(
                &file.display().to_string(),
                format!("ffmpeg failed to {what}: {}", tail(&msg)),
            ))
        }
    }
}

impl Drop for Ffmpeg {
    fn drop(&mut self) {
        if self.stderr.is_some() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// `str::ceil_char_boundary` is not stable on our minimum Rust.
trait CeilBoundary {
    fn ceil_char_boundary_compat(&self, i: usize) -> usize;
}

impl CeilBoundary for str {
    fn ceil_char_boundary_compat(&self, mut i: usize) -> usize {
        while i < self.len() && !self.is_char_boundary(i) {
            i += 1;
        }
        i.min(self.len())
    }
}

enum Source {
    Pipe { ff: Ffmpeg, out: ChildStdout },
    Folder { files: Vec<PathBuf>, next: usize },
}

/// Decodes a video (or a frame folder) frame by frame, in order.
pub struct VideoReader {
    path: PathBuf,
    info: VideoInfo,
    /// The size frames are returned at: the video's own, or the one [`VideoReader::open_scaled`]
    /// was given.
    size: (u32, u32),
    source: Source,
    decoded: usize,
    done: bool,
    /// Frames come as [`Yuv420`] ([`VideoReader::open_scaled_yuv`]), not RGB.
    yuv: bool,
}

impl VideoReader {
    /// Opens `path`: a video file (through ffmpeg) or a folder of PNG/JPEG frames.
    pub fn open(path: &Path) -> Result<Self, IoError> {
        Self::open_as(path, probe(path)?, None, false)
    }

    /// Opens `path` to return every frame scaled to `width × height` (bilinear): ffmpeg scales a
    /// video file as it decodes, in its own single-threaded process (the caller decodes several
    /// at once), so a small preview of a large video costs little more than the decoding; a frame
    /// folder's frames are scaled here.
    ///
    /// `info` is the video's [`probe`], which the caller has made already.
    pub fn open_scaled(path: &Path, info: VideoInfo, width: u32, height: u32) -> Result<Self, IoError> {
        if width == 0 || height == 0 {
            return Err(IoError::file(
                &path.display().to_string(),
                "cannot scale frames to a size of 0",
            ));
        }
        Self::open_as(path, info, Some((width, height)), false)
    }

    /// [`VideoReader::open_scaled`] returning [`Yuv420`] frames ([`VideoReader::read_yuv_into`]):
    /// the decoder's own planes scaled, no conversion to RGB. Even sizes only.
    pub fn open_scaled_yuv(path: &Path, info: VideoInfo, width: u32, height: u32) -> Result<Self, IoError> {
        if width == 0 || height == 0 || width % 2 == 1 || height % 2 == 1 {
            return Err(IoError::file(
                &path.display().to_string(),
                format!("cannot decode YUV 4:2:0 frames at {width}×{height} (even sizes only)"),
            ));
        }
        Self::open_as(path, info, Some((width, height)), true)
    }

    fn open_as(path: &Path, info: VideoInfo, scaled: Option<(u32, u32)>, yuv: bool) -> Result<Self, IoError> {
        let size = scaled.unwrap_or((info.width, info.height));
        let source = if is_frame_folder(path) {
            Source::Folder {
                files: folder_frames(path)?,
                next: 0,
            }
        } else {
            let mut cmd = Command::new("ffmpeg");
            cmd.args(["-nostdin", "-loglevel", "error"]);
            if scaled.is_some() {
                // Scaled readers decode several videos at once (a mosaic): one thread each
                // spends a quarter less time than ffmpeg's frame threads.
                cmd.args(["-threads", "1"]);
            }
            // Every frame the stream holds, once: no frame repeated or dropped to a constant rate.
            cmd.arg("-i")
                .arg(path)
                .args(["-map", "0:v:0", "-fps_mode", "passthrough"]);
            if size != (info.width, info.height) {
                cmd.args(["-vf", &format!("scale={}:{}:flags=fast_bilinear", size.0, size.1)]);
            }
            cmd.args(["-f", "rawvideo", "-pix_fmt", if yuv { "yuv420p" } else { "rgb24" }, "-"])
                .stdin(Stdio::null())
                .stdout(Stdio::piped());
            let mut ff = Ffmpeg::start(cmd, path)?;
            let out = ff.child.stdout.take().expect("stdout is piped");
            Source::Pipe { ff, out }
        };
        Ok(Self {
            path: path.to_path_buf(),
            info,
            size,
            source,
            decoded: 0,
            done: false,
            yuv,
        })
    }

    /// The size frames are returned at (`info()` has the video's own).
    pub fn frame_size(&self) -> (u32, u32) {
        self.size
    }

    /// Size, rate and (when known) length.
    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    /// Frames returned so far.
    pub fn position(&self) -> usize {
        self.decoded
    }

    /// The next frame, or `None` at the end.
    pub fn next_frame(&mut self) -> Result<Option<RgbImage>, IoError> {
        let mut img = RgbImage::new(self.size.0, self.size.1);
        Ok(self.read_into(&mut img)?.then_some(img))
    }

    /// Decodes the next frame into `frame` (reused between calls; a reader of
    /// [`VideoReader::open_scaled_yuv`]); `false` at the end.
    pub fn read_yuv_into(&mut self, frame: &mut Yuv420) -> Result<bool, IoError> {
        if !self.yuv {
            return Err(IoError::file(
                &self.path.display().to_string(),
                "internal: a YUV frame read from an RGB reader",
            ));
        }
        if frame.dimensions() != self.size {
            *frame = Yuv420::black(self.size.0, self.size.1).expect("checked even at opening");
        }
        if matches!(self.source, Source::Folder { .. }) {
            let mut rgb = RgbImage::new(self.size.0, self.size.1);
            let got = self.read_frame(&mut rgb)?;
            if got {
                *frame = Yuv420::from_rgb(&rgb).expect("checked even at opening");
            }
            return Ok(got);
        }
        self.read_raw(&mut frame.data)
    }

    /// Decodes the next frame into `img` (reused between calls); `false` at the end.
    pub fn read_into(&mut self, img: &mut RgbImage) -> Result<bool, IoError> {
        if self.yuv {
            return Err(IoError::file(
                &self.path.display().to_string(),
                "internal: an RGB frame read from a YUV reader",
            ));
        }
        self.read_frame(img)
    }

    /// The next frame's bytes from the decoder's pipe into `buf` (its size the frame's).
    fn read_raw(&mut self, buf: &mut [u8]) -> Result<bool, IoError> {
        if self.done {
            return Ok(false);
        }
        let Source::Pipe { ff, out } = &mut self.source else {
            return Ok(false);
        };
        let mut filled = 0;
        while filled < buf.len() {
            match out.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(k) => filled += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(IoError::io(&self.path, e)),
            }
        }
        if filled == 0 {
            ff.finish(&self.path, "decode the video")?;
            self.done = true;
            Ok(false)
        } else if filled < buf.len() {
            ff.finish(&self.path, "decode the video")?;
            Err(IoError::file(
                &self.path.display().to_string(),
                format!("frame {} is truncated", self.decoded),
            ))
        } else {
            self.decoded += 1;
            Ok(true)
        }
    }

    fn read_frame(&mut self, img: &mut RgbImage) -> Result<bool, IoError> {
        if self.done {
            return Ok(false);
        }
        let got = match &mut self.source {
            Source::Folder { files, next } => {
                if *next >= files.len() {
                    false
                } else {
                    let f = &files[*next];
                    let frame = image::open(f)
                        .map_err(|e| IoError::file(&f.display().to_string(), format!("not a readable image: {e}")))?
                        .into_rgb8();
                    if frame.dimensions() != (self.info.width, self.info.height) {
                        return Err(IoError::file(
                            &f.display().to_string(),
                            format!(
                                "frame is {}×{}, the folder's first frame is {}×{}",
                                frame.width(),
                                frame.height(),
                                self.info.width,
                                self.info.height
                            ),
                        ));
                    }
                    *img = if self.size == frame.dimensions() {
                        frame
                    } else {
                        image::imageops::resize(&frame, self.size.0, self.size.1, image::imageops::FilterType::Triangle)
                    };
                    *next += 1;
                    true
                }
            }
            Source::Pipe { .. } => {
                if img.dimensions() != self.size {
                    *img = RgbImage::new(self.size.0, self.size.1);
                }
                return self.read_raw(img);
            }
        };
        if got {
            self.decoded += 1;
        } else {
            self.done = true;
        }
        Ok(got)
    }

    /// Skips frames until the next one returned is frame `index` (0-based).
    pub fn seek_forward(&mut self, index: usize, scratch: &mut RgbImage) -> Result<(), IoError> {
        while self.decoded < index {
            if !self.read_into(scratch)? {
                return Err(IoError::file(
                    &self.path.display().to_string(),
                    format!("the video ends at frame {}, before frame {index}", self.decoded),
                ));
            }
        }
        Ok(())
    }
}

enum Sink {
    Pipe {
        ff: Ffmpeg,
        input: Option<ChildStdin>,
        tmp: tempfile::NamedTempFile,
    },
    Folder {
        tmp: tempfile::TempDir,
    },
}

/// Encodes frames to an H.264 MP4 (or another container ffmpeg infers from the extension), or to
/// a folder of PNG frames when the target has no extension or ends in `/`.
pub struct VideoWriter {
    path: PathBuf,
    size: (u32, u32),
    sink: Sink,
    written: usize,
    /// Frames come as [`Yuv420`] ([`VideoWriter::create_yuv`]), not RGB.
    yuv: bool,
}

/// How an H.264 file is encoded: the trade of encoding time for file size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Encoding {
    /// x264's `veryfast` (the default).
    #[default]
    Balanced,
    /// x264's `ultrafast`: a 808×1440 mosaic encodes in 57 % of `veryfast`'s time, the file
    /// about three times larger (a preview to look at, not to keep).
    Fastest,
}

impl Encoding {
    fn preset(self) -> &'static str {
        match self {
            Encoding::Balanced => "veryfast",
            Encoding::Fastest => "ultrafast",
        }
    }
}

/// Whether an output path means a frame folder.
pub fn wants_folder(path: &Path) -> bool {
    path.as_os_str().to_string_lossy().ends_with('/') || path.is_dir() || path.extension().is_none()
}

impl VideoWriter {
    /// Starts writing `width × height` frames at `fps` to `path` (H.264 at x264's `veryfast`).
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, IoError> {
        Self::create_with(path, width, height, fps, Encoding::Balanced)
    }

    /// [`VideoWriter::create`] with the encoder's trade of speed for size.
    pub fn create_with(path: &Path, width: u32, height: u32, fps: f64, encoding: Encoding) -> Result<Self, IoError> {
        Self::create_as(path, width, height, fps, encoding, false)
    }

    /// [`VideoWriter::create_with`] taking [`Yuv420`] frames ([`VideoWriter::write_yuv`]): given
    /// to the encoder as they are (even sizes only).
    pub fn create_yuv(path: &Path, width: u32, height: u32, fps: f64, encoding: Encoding) -> Result<Self, IoError> {
        if width % 2 == 1 || height % 2 == 1 {
            return Err(IoError::file(
                &path.display().to_string(),
                format!("cannot write YUV 4:2:0 frames of {width}×{height} (even sizes only)"),
            ));
        }
        Self::create_as(path, width, height, fps, encoding, true)
    }

    fn create_as(
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
        encoding: Encoding,
        yuv: bool,
    ) -> Result<Self, IoError> {
        let name = path.display().to_string();
        if width == 0 || height == 0 {
            return Err(IoError::file(&name, "cannot write a video of size 0"));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(IoError::file(&name, format!("invalid frame rate {fps}")));
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let sink = if wants_folder(path) {
            if path.is_dir()
                && std::fs::read_dir(path)
                    .map_err(|e| IoError::io(path, e))?
                    .next()
                    .is_some()
            {
                return Err(IoError::file(&name, "the output folder exists and is not empty"));
            }
            let tmp = crate::atomic::temp_builder(true)
                .tempdir_in(&dir)
                .map_err(|e| IoError::io(path, crate::atomic::without_temp_path(e)))?;
            Sink::Folder { tmp }
        } else {
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("mp4").to_string();
            let tmp = crate::atomic::temp_builder(false)
                .suffix(&format!(".{ext}"))
                .tempfile_in(&dir)
                .map_err(|e| IoError::io(path, crate::atomic::without_temp_path(e)))?;
            let mut cmd = Command::new("ffmpeg");
            cmd.args([
                "-nostdin",
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                if yuv { "yuv420p" } else { "rgb24" },
            ])
            .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}"), "-i", "-"])
            .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
            .args([
                "-c:v",
                "libx264",
                "-preset",
                encoding.preset(),
                "-crf",
                &H264_CRF.to_string(),
            ])
            .args(["-pix_fmt", "yuv420p", "-movflags", "+faststart"])
            .arg(tmp.path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null());
            let mut ff = Ffmpeg::start(cmd, path)?;
            let input = ff.child.stdin.take();
            Sink::Pipe { ff, input, tmp }
        };
        Ok(Self {
            path: path.to_path_buf(),
            size: (width, height),
            sink,
            written: 0,
            yuv,
        })
    }

    /// Appends a frame (same size as every other) to a writer of [`VideoWriter::create_yuv`].
    pub fn write_yuv(&mut self, frame: &Yuv420) -> Result<(), IoError> {
        if !self.yuv || frame.dimensions() != self.size {
            return Err(IoError::file(
                &self.path.display().to_string(),
                format!(
                    "internal: a YUV frame of {}×{} written to a {}×{} {} video",
                    frame.width,
                    frame.height,
                    self.size.0,
                    self.size.1,
                    if self.yuv { "YUV" } else { "RGB" }
                ),
            ));
        }
        match &self.sink {
            Sink::Folder { .. } => self.write_png(&frame.to_rgb())?,
            Sink::Pipe { .. } => self.write_bytes(frame.as_bytes())?,
        }
        self.written += 1;
        Ok(())
    }

    /// One frame of a frame folder, numbered by the frames written so far.
    fn write_png(&self, frame: &RgbImage) -> Result<(), IoError> {
        if let Sink::Folder { tmp } = &self.sink {
            let f = tmp.path().join(format!("frame_{:06}.png", self.written));
            frame
                .save(&f)
                .map_err(|e| IoError::file(&self.path.display().to_string(), e.to_string()))?;
        }
        Ok(())
    }

    /// The bytes of one frame to the encoder.
    fn write_bytes(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        if let Sink::Pipe { ff, input, .. } = &mut self.sink {
            let w = input.as_mut().expect("open until finish");
            if let Err(e) = w.write_all(bytes) {
                // ffmpeg quit: its message says why.
                drop(input.take());
                ff.finish(&self.path, "encode the video")?;
                return Err(IoError::io(&self.path, e));
            }
        }
        Ok(())
    }

    /// Appends a frame (same size as every other).
    pub fn write(&mut self, frame: &RgbImage) -> Result<(), IoError> {
        if self.yuv || frame.dimensions() != self.size {
            return Err(IoError::file(
                &self.path.display().to_string(),
                format!(
                    "internal: frame of {}×{} written to a {}×{} video",
                    frame.width(),
                    frame.height(),
                    self.size.0,
                    self.size.1
                ),
            ));
        }
        match &self.sink {
            Sink::Folder { .. } => self.write_png(frame)?,
            Sink::Pipe { .. } => self.write_bytes(frame.as_raw())?,
        }
        self.written += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.written
    }

    /// Completes the file and moves it into place.
    pub fn finish(self) -> Result<PathBuf, IoError> {
        let path = self.path;
        match self.sink {
            Sink::Folder { tmp } => {
                if path.is_dir() {
                    // Checked empty at creation; rename cannot replace a folder.
                    std::fs::remove_dir(&path).map_err(|e| IoError::io(&path, e))?;
                }
                let kept = tmp.keep();
                std::fs::rename(&kept, &path).map_err(|e| {
                    let _ = std::fs::remove_dir_all(&kept);
                    IoError::io(&path, e)
                })?;
            }
            Sink::Pipe { mut ff, input, tmp } => {
                drop(input);
                ff.finish(&path, "encode the video")?;
                tmp.persist(&path).map_err(|e| IoError::io(&path, e.error))?;
            }
        }
        Ok(path)
    }
}

/// Writes one image (PNG or JPEG by extension) atomically.
pub fn write_image(path: &Path, img: &RgbImage) -> Result<(), IoError> {
    let name = path.display().to_string();
    let format = match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("png") => image::ImageFormat::Png,
        Some("jpg" | "jpeg") => image::ImageFormat::Jpeg,
        _ => return Err(IoError::file(&name, "the image file must end in .png or .jpg")),
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, format)
        .map_err(|e| IoError::file(&name, e.to_string()))?;
    crate::atomic::write_bytes(path, bytes.get_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuv_and_rgb_convert_both_ways() {
        // Every colour of a coarse cube there and back within two levels (studio swing keeps
        // 219 and 224 levels of 256).
        for r in (0..=255).step_by(15) {
            for g in (0..=255).step_by(15) {
                for b in (0..=255).step_by(15) {
                    let back = yuv_to_rgb(rgb_to_yuv([r, g, b]));
                    for (x, y) in back.iter().zip([r, g, b]) {
                        assert!((*x as i32 - y as i32).abs() <= 2, "{:?} → {back:?}", [r, g, b]);
                    }
                }
            }
        }
        assert_eq!(rgb_to_yuv([0, 0, 0]), [16, 128, 128]);
        assert_eq!(rgb_to_yuv([255, 255, 255]), [235, 128, 128]);
        // A frame of 2×2 blocks of one colour each: its planes and back, each block's colour.
        let img = RgbImage::from_fn(6, 4, |x, y| image::Rgb([(x / 2 * 90) as u8, (y / 2 * 200) as u8, 77]));
        let f = Yuv420::from_rgb(&img).unwrap();
        assert_eq!(f.dimensions(), (6, 4));
        assert_eq!(f.as_bytes().len(), 6 * 4 * 3 / 2);
        for (p, q) in f.to_rgb().pixels().zip(img.pixels()) {
            assert!(
                p.0.iter().zip(q.0).all(|(a, b)| (*a as i32 - b as i32).abs() <= 1),
                "{p:?} {q:?}"
            );
        }
        assert!(Yuv420::black(5, 4).is_none() && Yuv420::black(4, 0).is_none());
    }

    #[test]
    fn packet_times_are_put_in_presentation_order_and_checked() {
        // B-frames: decoded 0, 3, 1, 2 (by dts), shown 0, 1, 2, 3; a discarded packet is no frame.
        let p = |pts: &str, dts: &str, flags: &str| format!("packet|pts={pts}|dts={dts}|flags={flags}\n");
        let base = "stream|time_base=1/4\n";
        let text = [
            p("0", "-1", "K_"),
            p("3", "0", "__"),
            p("1", "1", "__"),
            p("90", "2", "_D"),
            p("2", "3", "__"),
        ]
        .concat();
        assert_eq!(
            parse_packet_times(&(text + base), "v.mp4").unwrap(),
            Some(vec![0.0, 0.25, 0.5, 0.75])
        );
        assert_eq!(
            parse_packet_times(&(p("N/A", "N/A", "K_") + base), "v.h264").unwrap(),
            None
        );
        let back = [p("0", "0", "K_"), p("1", "1", "__"), p("0", "0", "K_")].concat() + base;
        let back = parse_packet_times(&back, "v.ts").unwrap_err().to_string();
        assert!(back.starts_with("v.ts: timestamps go backwards: packet 3"), "{back}");
        let same = [p("0", "0", "K_"), p("0", "1", "__")].concat() + base;
        let same = parse_packet_times(&same, "v.mp4").unwrap_err().to_string();
        assert!(same.contains("same presentation time"), "{same}");
    }

    #[test]
    fn a_variable_frame_rate_video_gives_its_frames_times() {
        if Command::new("ffmpeg").arg("-version").output().is_err() {
            return; // the decoding tests need ffmpeg; CI installs it
        }
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("vfr.mp4");
        // 20 frames, every 4th interval twice as long (a dropped frame), as a phone writes them.
        let ok = Command::new("ffmpeg")
            .args([
                "-nostdin",
                "-loglevel",
                "error",
                "-f",
                "lavfi",
                "-i",
                "testsrc=size=64x48:rate=30:duration=1",
            ])
            .args([
                "-vf",
                "select='lt(n,20)',setpts='(N+floor(N/4))/(30*TB)'",
                "-fps_mode",
                "passthrough",
            ])
            .args([
                "-c:v",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                "-video_track_timescale",
                "90000",
            ])
            .arg(&out)
            .status()
            .unwrap()
            .success();
        assert!(ok);
        let t = frame_times(&out).unwrap().unwrap();
        assert_eq!(t.len(), 20);
        for (n, s) in t.iter().enumerate() {
            let want = (n + n / 4) as f64 / 30.0;
            assert!((s - t[0] - want).abs() < 1e-4, "frame {n}: {s} vs {want}");
        }
        // Decoding gives each of them once (no frame repeated to a constant rate).
        let mut r = VideoReader::open(&out).unwrap();
        let mut n = 0;
        while r.next_frame().unwrap().is_some() {
            n += 1;
        }
        assert_eq!(n, 20);
    }

    #[test]
    fn natural_order() {
        let mut v = vec!["f10.png", "f2.png", "f1.png"];
        v.sort_by_key(|s| natural_key(s));
        assert_eq!(v, ["f1.png", "f2.png", "f10.png"]);
    }

    #[test]
    fn folder_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("frames");
        let mut w = VideoWriter::create(&out, 6, 4, 25.0).unwrap();
        for k in 0..3u8 {
            w.write(&RgbImage::from_pixel(6, 4, image::Rgb([k * 50, 0, 0])))
                .unwrap();
        }
        w.finish().unwrap();
        let mut r = VideoReader::open(&out).unwrap();
        assert_eq!(r.info().frames, Some(3));
        let mut n = 0;
        while let Some(f) = r.next_frame().unwrap() {
            assert_eq!(f.get_pixel(2, 2)[0], n * 50);
            n += 1;
        }
        assert_eq!(n, 3);
    }

    #[test]
    fn folder_output_refuses_non_empty() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("x.txt"), "x").unwrap();
        let err = VideoWriter::create(dir.path(), 4, 4, 30.0).err().unwrap().to_string();
        assert!(err.contains("not empty"), "{err}");
    }

    #[test]
    fn missing_file_is_named() {
        let err = probe(Path::new("/no/such/video.mp4")).unwrap_err().to_string();
        assert!(err.contains("/no/such/video.mp4"), "{err}");
    }
}
