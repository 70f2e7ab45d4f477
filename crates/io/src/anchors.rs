//! Anchors CSV: `xa,ya,xb,yb`, one static correspondence per row.
use crate::error::{csv_error, IoError};
use std::io::Read;
use std::path::Path;
pub use viewsync_types::Anchors;

/// Reads anchors (every value a finite number); `file` names them in errors. How many a method
/// needs and whether they are degenerate is checked where they are used, for the camera model
/// in use (`viewsync_pipeline::check_anchors`).
pub fn parse_anchors(reader: impl Read, file: &str) -> Result<Anchors, IoError> {
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(file, e))?.clone();
    let find = |n: &str| {
        headers
            .iter()
            .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(n))
    };
    let cols = [find("xa"), find("ya"), find("xb"), find("yb")];
    let Some(cols) = cols.iter().copied().collect::<Option<Vec<usize>>>() else {
        let found = headers.iter().collect::<Vec<_>>().join(",");
        let what = if found.is_empty() {
            "empty file".to_string()
        } else {
            format!("found `{found}`")
        };
        return Err(IoError::at(
            file,
            Some(1),
            format!("header must be `xa,ya,xb,yb`, {what}"),
        ));
    };
    let mut a = Vec::new();
    let mut b = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(file, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut v = [0.0; 4];
        for (k, &c) in cols.iter().enumerate() {
            let s = rec.get(c).unwrap_or("");
            v[k] = match s.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => {
                    let name = ["xa", "ya", "xb", "yb"][k];
                    return Err(IoError::at(
                        file,
                        Some(line),
                        format!("{name} value '{s}' is not a finite number"),
                    ));
                }
            };
        }
        a.push([v[0], v[1]]);
        b.push([v[2], v[3]]);
    }
    if a.is_empty() {
        return Err(IoError::file(
            file,
            "no anchors (one `xa,ya,xb,yb` row per correspondence)",
        ));
    }
    Anchors::new(a, b).map_err(|e| IoError::file(file, e.to_string()))
}

/// Reads an anchors file.
pub fn load_anchors(path: &Path) -> Result<Anchors, IoError> {
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    parse_anchors(std::io::BufReader::new(f), &path.display().to_string())
}

/// Writes anchors, atomically.
pub fn write_anchors(path: &Path, anchors: &Anchors) -> Result<(), IoError> {
    crate::atomic::write_atomic(path, |w| {
        writeln!(w, "xa,ya,xb,yb")?;
        for (p, q) in anchors.a.iter().zip(&anchors.b) {
            writeln!(w, "{:.6},{:.6},{:.6},{:.6}", p[0], p[1], q[0], q[1])?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors() {
        let p = |s: &str| parse_anchors(s.as_bytes(), "an.csv").unwrap_err().to_string();
        assert!(
            p("").starts_with("an.csv:1: header must be `xa,ya,xb,yb`, empty file"),
            "{}",
            p("")
        );
        assert!(p("a,b,c,d\n").starts_with("an.csv:1: header"));
        assert!(p("xa,ya,xb,yb\n1,2,3,x\n").starts_with("an.csv:2: yb value 'x'"));
        assert!(
            p("xa,ya,xb,yb\n").starts_with("an.csv: no anchors"),
            "{}",
            p("xa,ya,xb,yb\n")
        );
        let few = "xa,ya,xb,yb\n1,2,3,4\n5,6,7,9\n";
        assert_eq!(parse_anchors(few.as_bytes(), "an.csv").unwrap().len(), 2);
    }
}
