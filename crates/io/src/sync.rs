//! The outputs of synchronising N recordings: `to_reference.csv` (every frame of every
//! sequence on the reference's timeline) and `consistency.csv` (every triple's composed
//! mappings against the direct one).
use crate::atomic::write_bytes;
use crate::IoError;
use std::path::Path;

/// One row of `consistency.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsistencyRow {
    /// The triple's sequence names `a, b, c`.
    pub names: [String; 3],
    /// Frames of `a` compared.
    pub frames: usize,
    /// Median |(a→b→c) − (a→c)|, frames of `c`.
    pub median_error: f64,
    /// Mean of the same.
    pub mean_error: f64,
    /// Largest.
    pub max_error: f64,
}

/// Writes `sequence,frame,reference_frame`, atomically.
pub fn write_to_reference(path: &Path, rows: &[(&str, i64, f64)]) -> Result<(), IoError> {
    let mut text = String::from("sequence,frame,reference_frame\n");
    for (s, f, t) in rows {
        text.push_str(&format!("{s},{f},{t:.4}\n"));
    }
    write_bytes(path, text.as_bytes())
}

/// Writes `a,b,c,frames,median_error,mean_error,max_error`, atomically.
pub fn write_consistency(path: &Path, rows: &[ConsistencyRow]) -> Result<(), IoError> {
    let mut text = String::from("a,b,c,frames,median_error,mean_error,max_error\n");
    for t in rows {
        text.push_str(&format!(
            "{},{},{},{},{:.4},{:.4},{:.4}\n",
            t.names[0], t.names[1], t.names[2], t.frames, t.median_error, t.mean_error, t.max_error
        ));
    }
    write_bytes(path, text.as_bytes())
}
