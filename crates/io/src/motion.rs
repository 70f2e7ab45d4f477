//! 3-D motion CSV (`frame,point,X,Y,Z`, metres), as in `shared/data/motions`.
use crate::error::{csv_error, IoError};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;
pub use viewsync_types::Motion;

/// Reads a motion; every point must have every frame `0..N`.
pub fn parse_motion(reader: impl Read, file: &str) -> Result<Motion, IoError> {
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(file, e))?.clone();
    let find = |n: &str| headers.iter().position(|h| h == n);
    let (Some(cf), Some(cp), Some(cx), Some(cy), Some(cz)) =
        (find("frame"), find("point"), find("X"), find("Y"), find("Z"))
    else {
        return Err(IoError::at(file, Some(1), "header must be `frame,point,X,Y,Z`"));
    };
    let mut points: Vec<String> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut rows: Vec<(usize, usize, [f64; 3], u64)> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(file, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let frame: usize = rec
            .get(cf)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| IoError::at(file, Some(line), "frame is not a non-negative integer"))?;
        let name = rec.get(cp).unwrap_or("").to_string();
        let p = *index.entry(name.clone()).or_insert_with(|| {
            points.push(name);
            points.len() - 1
        });
        let mut v = [0.0; 3];
        for (k, c) in [cx, cy, cz].into_iter().enumerate() {
            v[k] = rec
                .get(c)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| IoError::at(file, Some(line), "coordinate is not a finite number"))?;
        }
        rows.push((frame, p, v, line));
    }
    let np = points.len();
    let n_frames = rows.iter().map(|r| r.0 + 1).max().unwrap_or(0);
    if np == 0 || n_frames == 0 {
        return Err(IoError::file(file, "no data rows"));
    }
    let mut xyz = vec![[f64::NAN; 3]; n_frames * np];
    for (f, p, v, line) in rows {
        if xyz[f * np + p][0].is_finite() {
            return Err(IoError::at(
                file,
                Some(line),
                format!("point '{}' appears twice at frame {f}", points[p]),
            ));
        }
        xyz[f * np + p] = v;
    }
    if let Some(k) = xyz.iter().position(|v| !v[0].is_finite()) {
        return Err(IoError::file(
            file,
            format!("point '{}' has no row for frame {}", points[k % np], k / np),
        ));
    }
    Ok(Motion { n_frames, points, xyz })
}

/// Reads a motion file.
pub fn load_motion(path: &Path) -> Result<Motion, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_motion(std::io::BufReader::new(f), &path.display().to_string())
}
