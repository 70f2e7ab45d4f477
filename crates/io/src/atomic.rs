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
    let mut tmp = temp_builder(false)
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| IoError::io(path, without_temp_path(e)))?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w).map_err(|e| IoError::io(path, e))?;
        w.flush().map_err(|e| IoError::io(path, e))?;
    }
    tmp.persist(path).map_err(|e| IoError::io(path, e.error))?;
    Ok(())
}

/// The OS error alone: tempfile adds the temporary file's path to its errors, which names a
/// file the user never asked for (the target's path is in the message already).
pub fn without_temp_path(e: std::io::Error) -> std::io::Error {
    let text = e.to_string();
    match text.find(" at path ") {
        Some(k) => std::io::Error::new(e.kind(), text[..k].to_string()),
        None => e,
    }
}

/// Writes bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// A temporary-file builder for outputs: hidden `.viewsync-` prefix, and the permissions of an
/// ordinary output (`0644` files, `0755` folders) rather than tempfile's private `0600`, since
/// the temporary is renamed into place as the result.
pub fn temp_builder(folder: bool) -> tempfile::Builder<'static, 'static> {
    let mut b = tempfile::Builder::new();
    b.prefix(".viewsync-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(if folder { 0o755 } else { 0o644 }));
    }
    #[cfg(not(unix))]
    let _ = folder;
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_folder_is_named_without_the_temporary_file() {
        let e = write_bytes(Path::new("/no/such/folder/out.csv"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/no/such/folder/out.csv: "), "{e}");
        assert!(!e.contains(".viewsync-") && !e.contains("at path"), "{e}");
    }
}
