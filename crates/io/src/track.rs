//! Track CSV: `frame,point,x,y[,confidence]` (long form) or `frame,x,y` (short form).
use crate::atomic::write_atomic;
use crate::error::{csv_error, IoError};
use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;
pub use viewsync_types::Track;

/// Interpolating across more missing frames than this is guessing: a tracker that lost the
/// target for a third of a second at 30 fps should be re-run, not papered over.
pub const DEFAULT_MAX_GAP: usize = 10;

/// The name given to the point of a short-form (`frame,x,y`) track.
pub const SHORT_FORM_POINT: &str = "point";

/// A frame number this far past the previous one is not a recording's (a 60 fps camera would
/// have run for more than four hours in between): a typo or a foreign column, refused.
pub const MAX_FRAME_JUMP: i64 = 1_000_000;

/// What to do with missing values while reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Gaps {
    /// Missing stays missing (the default method weighs each frame by what it observes): only
    /// skipped frame numbers are turned into missing frames.
    Keep,
    /// Runs of at most `max_gap` missing frames filled by linear interpolation (the nearest
    /// value at the ends), longer ones refused: for methods that need complete frames.
    Fill {
        /// The longest run filled.
        max_gap: usize,
    },
}

/// How to read a track.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrackOptions {
    /// Missing values kept, or filled (see [`Gaps`]).
    pub gaps: Gaps,
}

impl TrackOptions {
    /// Missing values kept as missing.
    pub fn keep() -> Self {
        Self { gaps: Gaps::Keep }
    }

    /// Runs of at most `max_gap` missing frames filled, longer ones refused.
    pub fn fill(max_gap: usize) -> Self {
        Self {
            gaps: Gaps::Fill { max_gap },
        }
    }
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self::fill(DEFAULT_MAX_GAP)
    }
}

/// A gap that was filled while reading.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FilledGap {
    /// The point.
    pub point: String,
    /// First missing frame number.
    pub first_frame: i64,
    /// Last missing frame number.
    pub last_frame: i64,
}

/// A track as read, with what was interpolated.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTrack {
    /// The track, gaps filled.
    pub track: Track,
    /// The gaps that were filled.
    pub filled: Vec<FilledGap>,
}

fn parse_value(file: &str, line: u64, col: &str, s: &str) -> Result<f64, IoError> {
    if s.is_empty() || s.eq_ignore_ascii_case("nan") {
        return Ok(f64::NAN);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(IoError::at(
            file,
            Some(line),
            format!("{col} value '{s}' is not finite"),
        )),
        Err(_) => Err(IoError::at(
            file,
            Some(line),
            format!("{col} value '{s}' is not a number"),
        )),
    }
}

/// The path that names standard input for [`load_track`].
pub const STDIN_PATH: &str = "-";

/// The longest header echoed in an error: a header of megabytes is cut here.
pub const MAX_ECHOED_HEADER: usize = 120;

/// The longest point name echoed in an error.
pub const MAX_ECHOED_NAME: usize = 60;

/// `text` cut to `max` characters, with an ellipsis and the full length when cut.
/// Line breaks are shown escaped, so that the message stays on one line.
pub fn cut_for_message(text: &str, max: usize) -> String {
    let one_line = |t: &str| t.replace('\n', "\\n").replace('\r', "\\r");
    if text.chars().count() <= max {
        one_line(text)
    } else {
        let head: String = text.chars().take(max).collect();
        format!("{}… ({} characters)", one_line(&head), text.chars().count())
    }
}

/// Reads a track from CSV text; `file` names it in errors.
pub fn parse_track(reader: impl Read, file: &str, opts: &TrackOptions) -> Result<LoadedTrack, IoError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(file, e))?.clone();
    if headers.is_empty() || (headers.len() == 1 && headers[0].is_empty()) {
        return Err(IoError::at(
            file,
            Some(1),
            "empty file: expected a header `frame,point,x,y` (or `frame,x,y`)",
        ));
    }
    let find = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name))
    };
    // A column named twice would be read from its first place silently.
    for name in ["frame", "point", "x", "y", "confidence", "time"] {
        let at: Vec<usize> = headers
            .iter()
            .enumerate()
            .filter(|(_, h)| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name))
            .map(|(k, _)| k + 1)
            .collect();
        if at.len() > 1 {
            return Err(IoError::at(
                file,
                Some(1),
                format!(
                    "column `{name}` appears {} times (columns {at:?}): name each once",
                    at.len()
                ),
            ));
        }
    }
    let (Some(ci_frame), Some(ci_x), Some(ci_y)) = (find("frame"), find("x"), find("y")) else {
        return Err(IoError::at(
            file,
            Some(1),
            format!(
                "header must be `frame,point,x,y` (or `frame,x,y` for one point), found `{}`",
                cut_for_message(&headers.iter().collect::<Vec<_>>().join(","), MAX_ECHOED_HEADER)
            ),
        ));
    };
    let ci_point = find("point");
    let ci_conf = find("confidence");
    let ci_time = find("time");

    struct Sample {
        frame: i64,
        xy: [f64; 2],
        conf: f64,
        time: f64,
        line: u64,
    }
    let mut order: Vec<String> = Vec::new();
    let mut per_point: HashMap<String, Vec<Sample>> = HashMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(file, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let get = |i: usize| rec.get(i).unwrap_or("");
        let fs = get(ci_frame);
        let frame = match fs.parse::<i64>() {
            Ok(v) if v >= 0 => v,
            _ => {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!("frame '{fs}' is not a non-negative integer"),
                ));
            }
        };
        let point = match ci_point {
            Some(c) => {
                let p = get(c);
                if p.is_empty() {
                    return Err(IoError::at(file, Some(line), "empty point name"));
                }
                p.to_string()
            }
            None => SHORT_FORM_POINT.to_string(),
        };
        let x = parse_value(file, line, "x", get(ci_x))?;
        let y = parse_value(file, line, "y", get(ci_y))?;
        let conf = match ci_conf {
            Some(c) => {
                let v = parse_value(file, line, "confidence", get(c))?;
                if v.is_nan() {
                    1.0
                } else if !(0.0..=1.0).contains(&v) {
                    return Err(IoError::at(file, Some(line), format!("confidence {v} is outside 0..1")));
                } else {
                    v
                }
            }
            None => 1.0,
        };
        let time = match ci_time {
            Some(c) => {
                let v = parse_value(file, line, "time", get(c))?;
                if v.is_nan() {
                    return Err(IoError::at(
                        file,
                        Some(line),
                        "time is empty: a track with a `time` column gives every row's time",
                    ));
                }
                v
            }
            None => f64::NAN,
        };
        let xy = if x.is_nan() || y.is_nan() {
            [f64::NAN; 2]
        } else {
            [x, y]
        };
        let samples = per_point.entry(point.clone()).or_insert_with(|| {
            order.push(point.clone());
            Vec::new()
        });
        if let Some(last) = samples.last() {
            if frame <= last.frame {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!(
                        "frame {frame} of point '{}' does not come after frame {} (line {}): frames must increase",
                        cut_for_message(&point, MAX_ECHOED_NAME),
                        last.frame,
                        last.line
                    ),
                ));
            }
        }
        if let Some(last) = samples.last().filter(|_| ci_time.is_some()) {
            if time <= last.time {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!(
                        "time {time} s of frame {frame} does not come after {} s (frame {}, line {}): times must increase",
                        last.time, last.frame, last.line
                    ),
                ));
            }
        }
        samples.push(Sample {
            frame,
            xy,
            conf,
            time,
            line,
        });
    }
    if order.is_empty() {
        return Err(IoError::file(file, "no data rows after the header"));
    }
    let frames: Vec<i64> = per_point[&order[0]].iter().map(|s| s.frame).collect();
    for p in &order[1..] {
        let other: Vec<i64> = per_point[p].iter().map(|s| s.frame).collect();
        if other != frames {
            let missing = frames.iter().find(|f| !other.contains(f));
            let extra = other.iter().find(|f| !frames.contains(f));
            let detail = match (missing, extra) {
                (Some(f), _) => format!("has no row for frame {f}"),
                (_, Some(f)) => format!(
                    "has a row for frame {f} that point '{}' lacks",
                    cut_for_message(&order[0], MAX_ECHOED_NAME)
                ),
                _ => "lists its frames differently".into(),
            };
            return Err(IoError::file(
                file,
                format!(
                    "point '{}' {detail}: every point needs the same frames (write empty x,y for a missing value)",
                    cut_for_message(p, MAX_ECHOED_NAME)
                ),
            ));
        }
    }
    let np = order.len();
    let nf = frames.len();
    let mut coords = vec![[f64::NAN; 2]; nf * np];
    let mut conf = vec![1.0; nf * np];
    let mut any_conf = false;
    for (pi, p) in order.iter().enumerate() {
        for (fi, s) in per_point[p].iter().enumerate() {
            coords[fi * np + pi] = s.xy;
            conf[fi * np + pi] = s.conf;
            any_conf |= ci_conf.is_some();
        }
    }
    let lines: Vec<u64> = per_point[&order[0]].iter().map(|s| s.line).collect();
    // Every row of a frame gives that frame's one time.
    let times = match ci_time {
        Some(_) => {
            let first = &per_point[&order[0]];
            for p in &order[1..] {
                if let Some((s, t)) = per_point[p].iter().zip(first).find(|(s, t)| s.time != t.time) {
                    return Err(IoError::at(
                        file,
                        Some(s.line),
                        format!(
                            "time {} s of frame {} differs from {} s on line {}: every row of a frame has the frame's time",
                            s.time, s.frame, t.time, t.line
                        ),
                    ));
                }
            }
            Some(first.iter().map(|s| s.time).collect::<Vec<f64>>())
        }
        None => None,
    };
    let mut track =
        Track::new(frames, order, coords, any_conf.then_some(conf)).map_err(|e| IoError::file(file, e.to_string()))?;
    if let Some(times) = times {
        track = track
            .with_times(times)
            .map_err(|e| IoError::file(file, e.to_string()))?;
    }
    let mut track = track.with_missing_frames(MAX_FRAME_JUMP).map_err(|(k, jump)| {
        IoError::at(
            file,
            Some(lines[k]),
            format!("frame number jumps by {jump} (more than {MAX_FRAME_JUMP}): not one recording's frames"),
        )
    })?;
    let filled = apply_gaps(&mut track, file, opts.gaps)?;
    Ok(LoadedTrack { track, filled })
}

/// Missing values as `gaps` says: kept (a track with no value at all is refused), or filled
/// ([`fill_gaps`]).
pub fn apply_gaps(track: &mut Track, file: &str, gaps: Gaps) -> Result<Vec<FilledGap>, IoError> {
    match gaps {
        Gaps::Fill { max_gap } => fill_gaps(track, file, max_gap),
        Gaps::Keep => {
            if track.span().is_none() {
                return Err(IoError::file(file, "no point has a value at any frame"));
            }
            Ok(Vec::new())
        }
    }
}

/// Handles missing values.
///
/// * One point per frame: runs of at most `max_gap` missing values are filled by linear
///   interpolation (the nearest value at the ends); longer runs are refused.
/// * Several points: a point missing in a frame stays missing — the costs skip it for that
///   frame, which is better than inventing it — except in frames where *every* point is missing
///   (the person was not detected), which are interpolated like a single point's gaps.
pub fn fill_gaps(track: &mut Track, file: &str, max_gap: usize) -> Result<Vec<FilledGap>, IoError> {
    let np = track.points.len();
    if np <= 1 {
        return interpolate_gaps(track, file, max_gap, None);
    }
    let nf = track.frames.len();
    for p in 0..np {
        if (0..nf).all(|f| !track.coords[f * np + p][0].is_finite()) {
            return Err(IoError::file(
                file,
                format!(
                    "point '{}' has no value at any frame",
                    cut_for_message(&track.points[p], MAX_ECHOED_NAME)
                ),
            ));
        }
    }
    let empty: Vec<bool> = (0..nf)
        .map(|f| (0..np).all(|p| !track.coords[f * np + p][0].is_finite()))
        .collect();
    let mut f = 0;
    while f < nf {
        if !empty[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < nf && empty[f] {
            f += 1;
        }
        if f - start > max_gap {
            return Err(IoError::limit(
                file,
                "max_gap",
                format!(
                    "no point has a value in {} consecutive frames ({}..={}); at most {max_gap} can be interpolated",
                    f - start,
                    track.frames[start],
                    track.frames[f - 1]
                ),
            ));
        }
    }
    if !empty.iter().any(|&e| e) {
        return Ok(Vec::new());
    }
    interpolate_gaps(track, file, usize::MAX, Some(&empty))
}

/// Fills runs of at most `max_gap` missing values per point (only in frames flagged in `only`,
/// when given); refuses longer ones.
fn interpolate_gaps(
    track: &mut Track,
    file: &str,
    max_gap: usize,
    only: Option<&[bool]>,
) -> Result<Vec<FilledGap>, IoError> {
    let np = track.points.len();
    let nf = track.frames.len();
    let mut filled = Vec::new();
    for p in 0..np {
        let mut f = 0;
        while f < nf {
            if track.coords[f * np + p][0].is_finite() {
                f += 1;
                continue;
            }
            let start = f;
            while f < nf && !track.coords[f * np + p][0].is_finite() {
                f += 1;
            }
            let end = f; // exclusive
            let len = end - start;
            let name = &track.points[p];
            if only.is_some_and(|o| !o[start..end].iter().any(|&x| x)) {
                continue;
            }
            if len == nf {
                return Err(IoError::file(
                    file,
                    format!(
                        "point '{}' has no value at any frame",
                        cut_for_message(name, MAX_ECHOED_NAME)
                    ),
                ));
            }
            if len > max_gap {
                return Err(IoError::limit(
                    file,
                    "max_gap",
                    format!(
                        "point '{name}' is missing for {len} frames ({}..={}); at most {max_gap} can be interpolated",
                        track.frames[start],
                        track.frames[end - 1]
                    ),
                ));
            }
            let before = start.checked_sub(1).map(|q| track.coords[q * np + p]);
            let after = (end < nf).then(|| track.coords[end * np + p]);
            for q in start..end {
                if only.is_some_and(|o| !o[q]) {
                    continue;
                }
                track.coords[q * np + p] = match (before, after) {
                    (Some(b), Some(a)) => {
                        let u = (q + 1 - start) as f64 / (len + 1) as f64;
                        [b[0] + u * (a[0] - b[0]), b[1] + u * (a[1] - b[1])]
                    }
                    (Some(b), None) => b,
                    (None, Some(a)) => a,
                    (None, None) => unreachable!("a run shorter than the track has a neighbour"),
                };
            }
            filled.push(FilledGap {
                point: name.clone(),
                first_frame: track.frames[start],
                last_frame: track.frames[end - 1],
            });
        }
    }
    Ok(filled)
}

/// Reads a track file.
pub fn load_track(path: &Path, opts: &TrackOptions) -> Result<LoadedTrack, IoError> {
    if path == Path::new(STDIN_PATH) {
        return parse_track(std::io::stdin().lock(), "standard input", opts);
    }
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_track(std::io::BufReader::new(f), &path.display().to_string(), opts)
}

/// Writes a track in long form (with `confidence` when the track has it), atomically.
pub fn write_track(path: &Path, track: &Track) -> Result<(), IoError> {
    write_atomic(path, |w| write_track_to(w, track))
}

/// `text` as one CSV field: as it is, or quoted (inner quotes doubled) when it needs to be.
pub fn csv_field(text: &str) -> String {
    let needs = text.contains([',', '"', '\n', '\r']) || text.trim() != text;
    if needs {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Writes a track in long form to a writer.
pub fn write_track_to(w: &mut dyn Write, track: &Track) -> std::io::Result<()> {
    let np = track.points.len();
    let conf_col = if track.confidence.is_some() { ",confidence" } else { "" };
    let time_col = if track.times.is_some() { ",time" } else { "" };
    writeln!(w, "frame,point,x,y{conf_col}{time_col}")?;
    // Names as CSV fields: quoted where a comma, a quote, a line break or edge spaces (which
    // the reader trims) would otherwise change them.
    let names: Vec<String> = track.points.iter().map(|n| csv_field(n)).collect();
    for (fi, frame) in track.frames.iter().enumerate() {
        for (pi, name) in names.iter().enumerate() {
            let [x, y] = track.coords[fi * np + pi];
            let fmt = |v: f64| {
                if v.is_finite() {
                    format!("{v:.6}")
                } else {
                    String::new()
                }
            };
            write!(w, "{frame},{name},{},{}", fmt(x), fmt(y))?;
            if let Some(c) = &track.confidence {
                write!(w, ",{:.4}", c[fi * np + pi])?;
            }
            match &track.times {
                Some(t) => writeln!(w, ",{:.6}", t[fi])?,
                None => writeln!(w)?,
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<LoadedTrack, IoError> {
        parse_track(s.as_bytes(), "t.csv", &TrackOptions::default())
    }

    #[test]
    fn names_that_need_quotes_round_trip() {
        let names = ["a,b", "say \"hi\"", "two\nlines", "plain"];
        let t = Track::new(
            vec![0, 1],
            names.iter().map(|n| n.to_string()).collect(),
            vec![[1.0, 2.0]; 8],
            None,
        )
        .unwrap();
        let mut out = Vec::new();
        write_track_to(&mut out, &t).unwrap();
        let back = parse_track(out.as_slice(), "t.csv", &TrackOptions::default())
            .unwrap()
            .track;
        assert_eq!(back.points, t.points);
        assert_eq!(back.coords, t.coords);
    }

    #[test]
    fn a_column_named_twice_is_refused() {
        let e = parse("frame,point,x,x,y\n0,p,1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("column `x` appears 2 times"), "{e}");
    }

    #[test]
    fn echoed_headers_and_names_are_cut_to_one_short_line() {
        let long = format!("frame,{}\n0,1\n", "q".repeat(100_000));
        let e = parse(&long).unwrap_err().to_string();
        assert!(
            e.len() < 400 && e.contains("100006 characters"),
            "{}",
            &e[..e.len().min(400)]
        );
        let name = format!("{}\nx", "n".repeat(10_000));
        let text = format!("frame,point,x,y\n1,\"{name}\",1,2\n0,\"{name}\",1,2\n");
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.len() < 400 && e.lines().count() == 1, "{}", &e[..e.len().min(400)]);
    }

    #[test]
    fn long_and_short_forms() {
        let t = parse("frame,point,x,y,confidence\n0,a,1,2,0.5\n0,b,3,4,1\n1,a,5,6,0.9\n1,b,7,8,1\n")
            .unwrap()
            .track;
        assert_eq!(t.points, vec!["a", "b"]);
        assert_eq!(t.at(1, 1), [7.0, 8.0]);
        assert_eq!(t.confidence.unwrap()[0], 0.5);
        let t = parse("frame,x,y\n3,1,2\n4,2,3\n").unwrap().track;
        assert_eq!(t.frames, vec![3, 4]);
        assert_eq!(t.points, vec![SHORT_FORM_POINT]);
        // Extra columns are ignored, column order is free.
        let t = parse("y,x,frame,note\n2,1,0,hi\n").unwrap().track;
        assert_eq!(t.at(0, 0), [1.0, 2.0]);
    }

    #[test]
    fn gaps_are_filled_and_reported_or_refused() {
        let l = parse("frame,x,y\n0,0,0\n1,,\n2,NaN,nan\n3,3,6\n").unwrap();
        assert_eq!(l.track.at(1, 0), [1.0, 2.0]);
        assert_eq!(l.track.at(2, 0), [2.0, 4.0]);
        assert_eq!(l.filled.len(), 1);
        let long: String = std::iter::once("frame,x,y\n0,0,0\n".to_string())
            .chain((1..=12).map(|f| format!("{f},,\n")))
            .chain(std::iter::once("13,1,1\n".to_string()))
            .collect();
        let e = parse(&long).unwrap_err().to_string();
        assert!(e.contains("missing for 12 frames"), "{e}");
    }

    #[test]
    fn several_points_keep_their_missing_values() {
        let l = parse("frame,point,x,y\n0,a,0,0\n0,b,5,5\n1,a,,\n1,b,6,6\n2,a,,\n2,b,,\n3,a,3,3\n3,b,8,8\n").unwrap();
        // a is missing at frame 1 while b is there: kept missing. Frame 2 has no point: filled.
        assert!(l.track.at(1, 0)[0].is_nan());
        assert_eq!(l.track.at(1, 1), [6.0, 6.0]);
        assert_eq!(l.track.at(2, 0), [2.0, 2.0]);
        assert_eq!(l.track.at(2, 1), [7.0, 7.0]);
        let long: String = std::iter::once("frame,point,x,y\n0,a,0,0\n0,b,1,1\n".to_string())
            .chain((1..=12).map(|f| format!("{f},a,,\n{f},b,,\n")))
            .chain(std::iter::once("13,a,1,1\n13,b,2,2\n".to_string()))
            .collect();
        let e = parse(&long).unwrap_err().to_string();
        assert!(e.contains("no point has a value in 12 consecutive frames"), "{e}");
    }

    #[test]
    fn frame_times_are_read_kept_through_skipped_numbers_and_written() {
        // Frame 2 is skipped in the file: it becomes a missing frame at the time between.
        let t = parse("frame,point,x,y,time\n0,a,1,2,10.0\n1,a,3,4,10.04\n3,a,5,6,10.12\n")
            .unwrap()
            .track;
        assert_eq!(t.frames, vec![0, 1, 2, 3]);
        let times = t.times.clone().unwrap();
        assert!((times[2] - 10.08).abs() < 1e-9, "{times:?}");
        let mut buf = Vec::new();
        write_track_to(&mut buf, &t).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(
            text.starts_with("frame,point,x,y,time\n0,a,1.000000,2.000000,10.000000\n"),
            "{text}"
        );
        let back = parse(&text).unwrap().track.times.unwrap();
        assert!(back.iter().zip(&times).all(|(a, b)| (a - b).abs() < 1e-6), "{back:?}");
        // With confidence, time comes after it.
        let c = parse("frame,x,y,confidence,time\n0,1,2,0.5,0\n1,1,2,1,0.1\n")
            .unwrap()
            .track;
        let mut buf = Vec::new();
        write_track_to(&mut buf, &c).unwrap();
        assert!(String::from_utf8(buf)
            .unwrap()
            .starts_with("frame,point,x,y,confidence,time\n"));
    }

    #[test]
    fn errors_name_file_and_line() {
        let cases = [
            ("", "t.csv:1: empty file"),
            ("frame,u,v\n0,1,2\n", "t.csv:1: header must be"),
            ("frame,x,y\n0,1,abc\n", "t.csv:2: y value 'abc' is not a number"),
            ("frame,x,y\n0,1,2\n-1,1,2\n", "t.csv:3: frame '-1'"),
            (
                "frame,x,y\n1,1,2\n1,1,2\n",
                "t.csv:3: frame 1 of point 'point' does not come after",
            ),
            ("frame,x,y\n", "t.csv: no data rows"),
            ("frame,x,y\n0,1\n", "t.csv:2: expected 3 fields, found 2"),
            (
                "frame,point,x,y\n0,a,1,2\n0,b,1,2\n1,a,1,2\n",
                "t.csv: point 'b' has no row for frame 1",
            ),
            (
                "frame,x,y,confidence\n0,1,2,1.5\n",
                "t.csv:2: confidence 1.5 is outside 0..1",
            ),
            (
                "frame,x,y,time\n0,1,2,0.5\n1,1,2,0.4\n",
                "t.csv:3: time 0.4 s of frame 1 does not come after 0.5 s (frame 0, line 2): times must increase",
            ),
            (
                "frame,x,y,time\n0,1,2,0.5\n1,1,2,0.5\n",
                "t.csv:3: time 0.5 s of frame 1 does not come after 0.5 s",
            ),
            ("frame,x,y,time\n0,1,2,\n", "t.csv:2: time is empty"),
            (
                "frame,x,y,time\n0,1,2,soon\n",
                "t.csv:2: time value 'soon' is not a number",
            ),
            (
                "frame,point,x,y,time\n0,a,1,2,0.0\n0,b,1,2,0.1\n",
                "t.csv:3: time 0.1 s of frame 0 differs from 0 s on line 2",
            ),
            (
                "frame,x,y,time,time\n0,1,2,0,0\n",
                "t.csv:1: column `time` appears 2 times",
            ),
        ];
        for (text, want) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(want), "for {text:?}: got {e:?}, want {want:?}");
        }
    }

    #[test]
    fn round_trip() {
        let t = parse("frame,point,x,y\n0,a,1.5,2\n0,b,3,4\n1,a,5,6\n1,b,7,8.25\n")
            .unwrap()
            .track;
        let mut buf = Vec::new();
        write_track_to(&mut buf, &t).unwrap();
        let back = parse(std::str::from_utf8(&buf).unwrap()).unwrap().track;
        assert_eq!(back, t);
    }
}
