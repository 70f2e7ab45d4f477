//! Alignment CSV (`frame_a,frame_b,cost`), ground truth (`frame_a,frame_b_true`) and sub-frame
//! mapping (`frame_a,frame_b`).
use crate::atomic::write_atomic;
use crate::error::{csv_error, IoError};
use std::io::Read;
use std::path::Path;
pub use viewsync_types::{Mapping, PathRow};

/// Writes an alignment, atomically.
pub fn write_alignment(path: &Path, rows: &[PathRow]) -> Result<(), IoError> {
    write_atomic(path, |w| {
        writeln!(w, "frame_a,frame_b,cost")?;
        for r in rows {
            writeln!(w, "{},{},{:.9e}", r.frame_a, r.frame_b, r.cost)?;
        }
        Ok(())
    })
}

fn columns(file: &str, headers: &csv::StringRecord, want: &[&str]) -> Result<Vec<usize>, IoError> {
    want.iter()
        .map(|n| {
            headers
                .iter()
                .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(n))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            let found = headers.iter().collect::<Vec<_>>().join(",");
            let found = if found.is_empty() {
                "an empty file".to_string()
            } else {
                format!("`{found}`")
            };
            IoError::at(
                file,
                Some(1),
                format!("header must be `{}`, found {found}", want.join(",")),
            )
        })
}

/// Reads rows of numeric columns `want`; the first `int_cols` are frame numbers (integers ≥ 0).
fn read_table(
    reader: impl Read,
    file: &str,
    want: &[&str],
    int_cols: usize,
    optional_last: bool,
) -> Result<Vec<(u64, Vec<f64>)>, IoError> {
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(file, e))?.clone();
    let (cols, has_last) = match columns(file, &headers, want) {
        Ok(c) => (c, true),
        Err(e) if optional_last => match columns(file, &headers, &want[..want.len() - 1]) {
            Ok(c) => (c, false),
            Err(_) => return Err(e),
        },
        Err(e) => return Err(e),
    };
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(file, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut vals = Vec::with_capacity(want.len());
        for (k, &c) in cols.iter().enumerate() {
            let s = rec.get(c).unwrap_or("");
            let v = s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                IoError::at(
                    file,
                    Some(line),
                    format!("{} value '{s}' is not a finite number", want[k]),
                )
            })?;
            if k < int_cols && (v.fract() != 0.0 || v < 0.0) {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!("{} value '{s}' is not a non-negative integer frame", want[k]),
                ));
            }
            vals.push(v);
        }
        if !has_last {
            vals.push(0.0);
        }
        out.push((line, vals));
    }
    if out.is_empty() {
        return Err(IoError::file(file, "no data rows after the header"));
    }
    Ok(out)
}

/// Reads an alignment (the `cost` column may be absent). Checks the path's steps: each is
/// `(1,0)`, `(0,1)` or `(1,1)` in frame numbers (FORMATS.md): a track's skipped frame numbers
/// are missing frames, which a path steps through one by one.
pub fn parse_alignment(reader: impl Read, file: &str) -> Result<Vec<PathRow>, IoError> {
    let rows = read_table(reader, file, &["frame_a", "frame_b", "cost"], 2, true)?;
    let mut out: Vec<PathRow> = Vec::with_capacity(rows.len());
    for (line, v) in rows {
        let r = PathRow {
            frame_a: v[0] as i64,
            frame_b: v[1] as i64,
            cost: v[2],
        };
        if let Some(p) = out.last() {
            let (da, db) = (r.frame_a - p.frame_a, r.frame_b - p.frame_b);
            if da < 0 || db < 0 || (da, db) == (0, 0) || da > 1 || db > 1 {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!(
                        "invalid path: step from ({}, {}) to ({}, {}) {}",
                        p.frame_a,
                        p.frame_b,
                        r.frame_a,
                        r.frame_b,
                        if (da, db) == (0, 0) {
                            "repeats a pair"
                        } else if da < 0 || db < 0 {
                            "goes back (a path is monotone)"
                        } else {
                            "skips frames (each step advances A, B or both by one frame)"
                        }
                    ),
                ));
            }
        }
        out.push(r);
    }
    Ok(out)
}

/// Reads an alignment file.
pub fn load_alignment(path: &Path) -> Result<Vec<PathRow>, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_alignment(std::io::BufReader::new(f), &path.display().to_string())
}

fn parse_mapping(reader: impl Read, file: &str, col: &str) -> Result<Mapping, IoError> {
    let rows = read_table(reader, file, &["frame_a", col], 1, false)?;
    let mut m = Mapping::default();
    for (line, v) in rows {
        let fa = v[0] as i64;
        if let Some(&last) = m.frame_a.last() {
            if fa <= last {
                return Err(IoError::at(
                    file,
                    Some(line),
                    format!("frame_a {fa} does not come after {last}"),
                ));
            }
        }
        m.frame_a.push(fa);
        m.frame_b.push(v[1]);
    }
    Ok(m)
}

/// Reads a ground-truth file (`frame_a,frame_b_true`).
pub fn load_ground_truth(path: &Path) -> Result<Mapping, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_mapping(std::io::BufReader::new(f), &path.display().to_string(), "frame_b_true")
}

/// Parses ground truth from text.
pub fn parse_ground_truth(reader: impl Read, file: &str) -> Result<Mapping, IoError> {
    parse_mapping(reader, file, "frame_b_true")
}

/// Reads a sub-frame mapping file (`frame_a,frame_b`).
pub fn load_mapping(path: &Path) -> Result<Mapping, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_mapping(std::io::BufReader::new(f), &path.display().to_string(), "frame_b")
}

fn write_mapping_as(path: &Path, m: &Mapping, col: &str) -> Result<(), IoError> {
    write_atomic(path, |w| {
        writeln!(w, "frame_a,{col}")?;
        for (a, b) in m.frame_a.iter().zip(&m.frame_b) {
            writeln!(w, "{a},{b:.4}")?;
        }
        Ok(())
    })
}

/// Writes ground truth, atomically.
pub fn write_ground_truth(path: &Path, m: &Mapping) -> Result<(), IoError> {
    write_mapping_as(path, m, "frame_b_true")
}

/// Writes a sub-frame mapping, atomically.
pub fn write_mapping(path: &Path, m: &Mapping) -> Result<(), IoError> {
    write_mapping_as(path, m, "frame_b")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_parse_and_errors() {
        let p = parse_alignment(
            "frame_a,frame_b,cost\n0,0,0.1\n1,0,0\n1,1,0\n2,2,0\n".as_bytes(),
            "p.csv",
        )
        .unwrap();
        assert_eq!(p.len(), 4);
        let p = parse_alignment("frame_a,frame_b\n0,0\n1,1\n".as_bytes(), "p.csv").unwrap();
        assert_eq!(p[1].frame_b, 1);
        for (bad, what) in [
            ("0,0,0\n1,0,0\n0,1,0\n", "goes back"),
            ("0,0,0\n1,1,0\n1,1,0\n", "repeats a pair"),
            ("0,0,0\n1,1,0\n4,2,0\n", "skips frames"),
        ] {
            let e = parse_alignment(format!("frame_a,frame_b,cost\n{bad}").as_bytes(), "p.csv")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("p.csv:4: invalid path") && e.contains(what), "{e}");
        }
        let e = parse_alignment("frame_a,frame_b,cost\n0,0,0\n0,-1,0\n".as_bytes(), "p.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:3: frame_b value '-1'"), "{e}");
        let e = parse_alignment("a,b\n".as_bytes(), "p.csv").unwrap_err().to_string();
        assert!(e.starts_with("p.csv:1: header must be"), "{e}");
    }

    #[test]
    fn ground_truth_parse() {
        let g = parse_ground_truth("frame_a,frame_b_true\n0,0.0\n1,1.37\n".as_bytes(), "g.csv").unwrap();
        assert_eq!(g.frame_b, vec![0.0, 1.37]);
        let e = parse_ground_truth("frame_a,frame_b_true\n1,0.0\n1,1.37\n".as_bytes(), "g.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("g.csv:3:"), "{e}");
    }
}
