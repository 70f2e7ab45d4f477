//! Folders of inputs: a recognition library laid out as `DIR/<label>/<file>`, and a folder of
//! motion clips. Entries are listed in name order, so results do not depend on the file system.
use crate::IoError;
use std::path::{Path, PathBuf};

fn entries(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IoError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    v.sort();
    Ok(v)
}

/// `(label, file)` for every track file of a library `DIR/<label>/*.csv` (or `*.json`, or an
/// OpenPose folder), labels and files in name order.
pub fn library_files(dir: &Path) -> Result<Vec<(String, PathBuf)>, IoError> {
    let mut out = Vec::new();
    for l in entries(dir)?.into_iter().filter(|p| p.is_dir()) {
        let label = l
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        for f in entries(&l)? {
            if f.is_dir() || f.extension().is_some_and(|x| x == "csv" || x == "json") {
                out.push((label.clone(), f));
            }
        }
    }
    Ok(out)
}

/// `(name, file)` for every `*.csv` of a folder, the name being the file stem.
pub fn csv_files(dir: &Path) -> Result<Vec<(String, PathBuf)>, IoError> {
    Ok(entries(dir)?
        .into_iter()
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .map(|p| {
            (
                p.file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default(),
                p,
            )
        })
        .collect())
}

/// The queries of a folder, in name order: `(None, file)` for each track file in it (`*.csv`,
/// `*.json`), and `(Some(label), file)` for each in a subfolder `DIR/<label>/` (queries whose
/// action is known, as a library is laid out).
pub fn query_files(dir: &Path) -> Result<Vec<(Option<String>, PathBuf)>, IoError> {
    let track = |f: &Path| f.extension().is_some_and(|x| x == "csv" || x == "json");
    let mut out = Vec::new();
    for f in entries(dir)? {
        if f.is_dir() {
            let label = f.file_name().map(|s| s.to_string_lossy().to_string());
            for g in entries(&f)?.into_iter().filter(|g| g.is_file() && track(g)) {
                out.push((label.clone(), g));
            }
        } else if track(&f) {
            out.push((None, f));
        }
    }
    Ok(out)
}
