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
    fn staged_outputs_appear_together_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        // Dropped before the commit: neither the folder nor a temporary is left.
        {
            let st = Staged::new(&out).unwrap();
            std::fs::create_dir_all(st.path().join("pairs")).unwrap();
            write_bytes(&st.path().join("pairs/a__b.csv"), b"x").unwrap();
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        // Committed into a folder that has other files: ours replaced, theirs kept.
        std::fs::create_dir_all(out.join("pairs")).unwrap();
        std::fs::write(out.join("keep.txt"), b"k").unwrap();
        std::fs::write(out.join("pairs/a__b.csv"), b"old").unwrap();
        let st = Staged::new(&out).unwrap();
        std::fs::create_dir_all(st.path().join("pairs")).unwrap();
        write_bytes(&st.path().join("pairs/a__b.csv"), b"new").unwrap();
        write_bytes(&st.path().join("offsets.csv"), b"o").unwrap();
        st.commit().unwrap();
        assert_eq!(std::fs::read(out.join("pairs/a__b.csv")).unwrap(), b"new");
        assert_eq!(std::fs::read(out.join("offsets.csv")).unwrap(), b"o");
        assert_eq!(std::fs::read(out.join("keep.txt")).unwrap(), b"k");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary left");
    }

    #[test]
    fn a_missing_folder_is_named_without_the_temporary_file() {
        let e = write_bytes(Path::new("/no/such/folder/out.csv"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/no/such/folder/out.csv: "), "{e}");
        assert!(!e.contains(".viewsync-") && !e.contains("at path"), "{e}");
    }
}

/// A folder of outputs written together: they go into a hidden temporary folder beside
/// `target`, and [`Staged::commit`] moves them into `target` (made if missing) only once all are
/// written. Dropped without a commit (a later step failed), it leaves nothing behind.
#[derive(Debug)]
pub struct Staged {
    target: std::path::PathBuf,
    tmp: tempfile::TempDir,
}

impl Staged {
    /// Starts the outputs of the folder `target`.
    pub fn new(target: &Path) -> Result<Self, IoError> {
        let parent = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::create_dir_all(parent).map_err(|e| IoError::io(parent, e))?;
        let tmp = temp_builder(true)
            .tempdir_in(parent)
            .map_err(|e| IoError::io(target, without_temp_path(e)))?;
        Ok(Self {
            target: target.to_path_buf(),
            tmp,
        })
    }

    /// Where the outputs are written until the commit.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Moves every file written into the target folder (subfolders kept, files of the same name
    /// replaced), then removes the temporary folder.
    pub fn commit(self) -> Result<(), IoError> {
        fn move_into(from: &Path, to: &Path) -> Result<(), IoError> {
            std::fs::create_dir_all(to).map_err(|e| IoError::io(to, e))?;
            for entry in std::fs::read_dir(from).map_err(|e| IoError::io(to, e))? {
                let entry = entry.map_err(|e| IoError::io(to, e))?;
                let dest = to.join(entry.file_name());
                if entry.file_type().map_err(|e| IoError::io(&dest, e))?.is_dir() {
                    move_into(&entry.path(), &dest)?;
                } else {
                    std::fs::rename(entry.path(), &dest).map_err(|e| IoError::io(&dest, e))?;
                }
            }
            Ok(())
        }
        move_into(self.tmp.path(), &self.target)
    }
}
