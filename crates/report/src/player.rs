//! The synchronized player: `OUT/player.html`, one page that works from the folder (no server,
//! no network, everything inline): every camera's video in a grid, played, paused, stepped and
//! scrubbed together on the reference's frames, the keypoints drawn over each (a toggle), the
//! confidence and consistency table, per-camera nudges (±1, ±0.1 frame) that move the view at
//! once, and a button that saves the corrected `offsets.csv`.
//!
//! `player.html#frame=K` seeks every camera to common frame K and, once every video has seeked,
//! writes `{"frame": K, "cameras": {"<name>": {"frame": f, "current_time": s}}}` into the
//! element with id `state` (FORMATS.md, "Player"): f is the camera's own frame shown (the
//! nearest to the instant), s its video's `currentTime`.
use crate::ReportError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One camera of the player.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct PlayerCamera {
    /// The camera's name (the sync's).
    pub name: String,
    /// The video, as a URL relative to the page (or absolute `file://`).
    pub video: String,
    /// Each own frame's time in seconds from the video's first frame (presentation times).
    pub times: Vec<f64>,
    /// Per common frame (the reference's frames), the camera's own fractional frame.
    pub map: Vec<f64>,
    /// `reference_frame = offset_frames + rate · frame`, when the sync has it.
    pub offset_frames: Option<f64>,
    /// See `offset_frames`.
    pub rate: Option<f64>,
    /// The sync's confidence in this camera.
    pub confidence: f64,
    /// The keypoints' names.
    pub points: Vec<String>,
    /// Per own frame, `[x, y]` per point (`null` where missing).
    pub xy: Vec<Vec<Option<[f32; 2]>>>,
}

/// Everything the player shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct PlayerData {
    /// The reference's name.
    pub reference: String,
    /// The reference's frames per second (the common frames').
    pub fps: f64,
    /// Common frames (the reference's).
    pub frames: usize,
    /// The cameras, the reference first.
    pub cameras: Vec<PlayerCamera>,
    /// Rows of the consistency table: a label and its value.
    pub table: Vec<(String, String)>,
}

impl PlayerData {
    /// The player's data.
    pub fn new(
        reference: String,
        fps: f64,
        frames: usize,
        cameras: Vec<PlayerCamera>,
        table: Vec<(String, String)>,
    ) -> Self {
        Self {
            reference,
            fps,
            frames,
            cameras,
            table,
        }
    }
}

impl PlayerCamera {
    /// A camera of the player (see the fields).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: String,
        video: String,
        times: Vec<f64>,
        map: Vec<f64>,
        line: Option<(f64, f64)>,
        confidence: f64,
        points: Vec<String>,
        xy: Vec<Vec<Option<[f32; 2]>>>,
    ) -> Self {
        Self {
            name,
            video,
            times,
            map,
            offset_frames: line.map(|l| l.0),
            rate: line.map(|l| l.1),
            confidence,
            points,
            xy,
        }
    }
}

/// The page: [`PLAYER_HTML`] with the data inline.
pub fn html(data: &PlayerData) -> Result<String, ReportError> {
    let json = serde_json::to_string(data).map_err(|e| ReportError::Invalid(format!("player data: {e}")))?;
    // Inside a <script> element the data may not close it.
    let json = json.replace("</", "<\\/");
    Ok(PLAYER_HTML.replace("/*DATA*/null", &json))
}

/// Writes `player.html` (atomically).
pub fn write(path: &Path, data: &PlayerData) -> Result<(), ReportError> {
    viewsync_io::atomic::write_bytes(path, html(data)?.as_bytes())?;
    Ok(())
}

/// The page's template; `/*DATA*/null` is replaced by the data.
pub const PLAYER_HTML: &str = r##"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>viewsync player</title>
<style>
body{font:14px system-ui,sans-serif;margin:12px;background:#f4f4f4;color:#222}
#grid{display:grid;gap:8px;grid-template-columns:repeat(auto-fit,minmax(260px,1fr))}
.cell{background:#fff;border:1px solid #ccc;padding:4px}
.wrap{position:relative}
.wrap video{width:100%;display:block;background:#000}
.wrap canvas{position:absolute;left:0;top:0;width:100%;height:100%;pointer-events:none}
.info{font:12px monospace;margin:3px 0}
button{margin:1px}
#bar{margin:8px 0}
#scrub{width:60%}
table{border-collapse:collapse;margin-top:8px;background:#fff}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}
</style></head><body>
<div id="bar"><button id="play">play</button> <button id="prev">&larr;</button> <button id="next">&rarr;</button>
<input id="scrub" type="range" min="0" value="0"> <span id="pos"></span>
<label><input id="kp" type="checkbox" checked> keypoints</label>
<button id="save">save offsets.csv</button></div>
<div id="grid"></div>
<table id="table"><tr><th>sync</th><th></th></tr></table>
<pre id="state"></pre>
<script id="data" type="application/json">/*DATA*/null</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
const cams = D.cameras.map(c => Object.assign({nudge: 0}, c));
let K = 0, playing = false, pending = 0, stateFor = null, loaded = 0, started = false;
const grid = document.getElementById("grid");
// The camera's own fractional frame at common frame k, nudged.
function own(c, k) {
  const m = c.map, i = Math.max(0, Math.min(m.length - 1, k));
  return m[i] + c.nudge;
}
// The seconds of own fractional frame f (its frames' times, interpolated; extended at the ends).
function timeOf(c, f) {
  const t = c.times, n = t.length;
  if (n < 2) return 0;
  const i = Math.max(0, Math.min(n - 2, Math.floor(f)));
  return t[i] + (f - i) * (t[i + 1] - t[i]);
}
// Where to seek to show the nearest frame: the instant itself when that frame holds it, else
// the nearest frame's start (plus a hair: a browser shows the frame whose interval holds it).
function target(c, f) {
  const n = Math.max(0, Math.min(c.times.length - 1, Math.round(f)));
  const t = n <= f ? timeOf(c, f) : c.times[n] + 1e-3;
  return {frame: n, time: Math.max(0, t)};
}
function draw(c) {
  const v = c.video_el, cv = c.canvas, g = cv.getContext("2d");
  cv.width = v.videoWidth || 1; cv.height = v.videoHeight || 1;
  g.clearRect(0, 0, cv.width, cv.height);
  if (!document.getElementById("kp").checked) return;
  const pts = c.xy[c.shown] || [];
  g.fillStyle = "#ff2d55"; g.strokeStyle = "#fff";
  const r = Math.max(3, cv.width / 160);
  for (const p of pts) { if (!p) continue; g.beginPath(); g.arc(p[0], p[1], r, 0, 7); g.fill(); g.stroke(); }
}
function show(k) {
  K = Math.max(0, Math.min(D.frames - 1, k));
  document.getElementById("scrub").value = K;
  document.getElementById("pos").textContent = "frame " + K + " / " + (D.frames - 1) + "  " + (K / D.fps).toFixed(3) + " s";
  pending = cams.length;
  for (const c of cams) {
    const t = target(c, own(c, K));
    c.shown = t.frame; c.want = t.time;
    c.info.textContent = c.name + ": frame " + t.frame + "  t " + t.time.toFixed(3) + " s" + (c.nudge ? "  nudge " + c.nudge.toFixed(1) : "");
    if (Math.abs(c.video_el.currentTime - t.time) < 1e-6 && c.video_el.readyState >= 2) { done(c); } else { c.video_el.currentTime = t.time; }
  }
}
function done(c) {
  draw(c);
  pending -= 1;
  if (pending === 0 && stateFor !== null) {
    const s = {frame: K, cameras: {}};
    for (const q of cams) s.cameras[q.name] = {frame: q.shown, current_time: q.video_el.currentTime};
    document.getElementById("state").textContent = JSON.stringify(s);
    stateFor = null;
  }
  if (pending === 0 && playing) setTimeout(() => { if (playing) show(K + 1 < D.frames ? K + 1 : 0); }, 1000 / D.fps);
}
for (const c of cams) {
  const cell = document.createElement("div"); cell.className = "cell";
  const wrap = document.createElement("div"); wrap.className = "wrap";
  const v = document.createElement("video"); v.src = c.video; v.muted = true; v.preload = "auto"; v.playsInline = true;
  const cv = document.createElement("canvas");
  wrap.append(v, cv);
  const info = document.createElement("div"); info.className = "info";
  const nud = document.createElement("div");
  for (const d of [-1, -0.1, 0.1, 1]) {
    const b = document.createElement("button"); b.textContent = (d > 0 ? "+" : "") + d;
    b.title = "nudge " + c.name + " by " + d + " frame"; b.dataset.camera = c.name; b.dataset.nudge = d;
    b.onclick = () => { c.nudge = Math.round((c.nudge + d) * 10) / 10; show(K); };
    nud.append(b);
  }
  cell.append(wrap, info, nud); grid.append(cell);
  c.video_el = v; c.canvas = cv; c.info = info;
  v.addEventListener("seeked", () => done(c));
  v.addEventListener("loadeddata", () => { loaded += 1; if (loaded === cams.length) start(); }, {once: true});
  v.addEventListener("error", () => { c.info.textContent = c.name + ": cannot play " + c.video; });
}
const tbl = document.getElementById("table");
for (const c of cams) { const r = tbl.insertRow(); r.insertCell().textContent = c.name + " confidence"; r.insertCell().textContent = c.confidence.toFixed(3); }
for (const [k, v] of D.table) { const r = tbl.insertRow(); r.insertCell().textContent = k; r.insertCell().textContent = v; }
const scrub = document.getElementById("scrub"); scrub.max = D.frames - 1;
scrub.oninput = () => show(parseInt(scrub.value, 10));
document.getElementById("prev").onclick = () => show(K - 1);
document.getElementById("next").onclick = () => show(K + 1);
document.getElementById("kp").onchange = () => cams.forEach(draw);
document.getElementById("play").onclick = () => { playing = !playing; document.getElementById("play").textContent = playing ? "pause" : "play"; if (playing) show(K + 1 < D.frames ? K + 1 : 0); };
document.addEventListener("keydown", e => {
  if (e.key === "ArrowRight") show(K + 1); else if (e.key === "ArrowLeft") show(K - 1);
  else if (e.key === " ") { e.preventDefault(); document.getElementById("play").click(); }
});
// The corrected offsets: a nudge of d own frames moves reference_frame = o + r·frame by −r·d.
function offsetsCsv() {
  let s = "name,offset_frames,rate,confidence\n";
  for (const c of cams) {
    const r = c.rate === null ? 1 : c.rate, o = c.offset_frames === null ? 0 : c.offset_frames;
    s += c.name + "," + (o - r * c.nudge).toFixed(4) + "," + r.toFixed(6) + "," + c.confidence.toFixed(3) + "\n";
  }
  return s;
}
document.getElementById("save").onclick = () => {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([offsetsCsv()], {type: "text/csv"}));
  a.download = "offsets.csv"; document.body.append(a); a.click(); a.remove();
};
// For scripts: #frame=K seeks every camera (and #nudge=name:d,… nudges first), then writes the
// state into #state; #offsets writes the corrected offsets.csv there instead.
function fromHash() {
  document.getElementById("state").textContent = "";
  const h = new URLSearchParams(location.hash.slice(1));
  for (const kv of (h.get("nudge") || "").split(",").filter(x => x)) {
    const [n, d] = kv.split(":"); const c = cams.find(q => q.name === n); if (c) c.nudge = parseFloat(d);
  }
  if (h.has("offsets")) document.getElementById("state").textContent = offsetsCsv();
  const k = parseInt(h.get("frame") || "0", 10);
  stateFor = h.has("frame") ? k : null;
  show(k);
}
// Once every video can show a frame (a seek before that may never report back).
function start() { if (started) return; started = true; window.addEventListener("hashchange", fromHash); fromHash(); }
</script></body></html>
"##;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_holds_its_data_and_needs_no_network() {
        let cam = PlayerCamera::new(
            "cam01".into(),
            "../cam01.mp4".into(),
            vec![0.0, 0.5],
            vec![0.0, 1.0],
            Some((0.0, 1.0)),
            1.0,
            vec!["nose</script>".into()],
            vec![vec![Some([1.0, 2.0])], vec![None]],
        );
        let page = html(&PlayerData::new("cam01".into(), 2.0, 2, vec![cam], vec![])).unwrap();
        assert!(page.contains("\"video\":\"../cam01.mp4\"") && page.contains("nose<\\/script>"));
        assert!(!page.contains("/*DATA*/"));
        for bad in ["src=\"http", "href=\"http", "<link", "url(http", "<script src"] {
            assert!(!page.contains(bad), "{bad}");
        }
    }
}
