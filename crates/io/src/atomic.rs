//! Atomic output: write to a temporary file beside the target, then rename.
use crate::IoError;
use std::io::Write;
use std::path::Path;

/// Writes `path` by calling `fill` on a temporary file in the same folder and renaming it into
/// place only when `fill` succeeds: readers never see half a file, and a failure leaves none.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".viewsync-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| IoError::io(path, e))?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w).map_err(|e| IoError::io(path, e))?;
        w.flush().map_err(|e| IoError::io(path, e))?;
    }
    tmp.persist(path).map_err(|e| IoError::io(path, e.error))?;
    Ok(())
}

/// Writes bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |w| w.write_all(bytes))
}
