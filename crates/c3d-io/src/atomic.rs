//! Atomic file writes: write a temporary file beside the target, flush it to
//! disk, then rename it over the target. A killed process leaves either the
//! old file or the new one, never half of one. `tempfile` names, creates and
//! (on drop) cleans up the temporary file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use tempfile::NamedTempFile;

use crate::error::{AtPath, Error, ErrorKind, Result};

/// A temporary file in `path`'s directory, hidden and named after it.
pub fn temp_beside(path: &Path) -> Result<NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    tempfile::Builder::new().prefix(&format!(".{name}.")).suffix(".tmp").tempfile_in(dir).at(path)
}

/// Syncs a finished temporary file and renames it to `path`. The file gets
/// ordinary permissions (rw-r--r-- before the umask), not the temporary
/// file's owner-only ones.
pub fn persist(temp: NamedTempFile, path: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        temp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).at(path)?;
    }
    temp.as_file().sync_all().at(path)?;
    temp.persist(path).map_err(|e| Error::new(path, e.error))?;
    Ok(())
}

/// Writes `path` atomically with `fill`; on any error the target is untouched
/// and the temporary file is removed.
pub fn write(path: &Path, fill: impl FnOnce(&mut BufWriter<&File>) -> Result<(), ErrorKind>) -> Result<()> {
    let temp = temp_beside(path)?;
    {
        let mut w = BufWriter::new(temp.as_file());
        fill(&mut w).at(path)?;
        w.flush().at(path)?;
    }
    persist(temp, path)
}

/// What [`write_dir`] does with a destination folder that already exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it unless it is empty.
    RefuseUnlessEmpty,
    /// Remove it first (a whole folder an earlier, killed run left).
    Replace,
}

/// Writes a folder atomically, the one way every c3d command does: `fill`
/// writes into a new hidden `.tmp-*` folder made in `scratch` (by default
/// `dest`'s parent), which is then renamed to `dest`. A kill leaves only
/// the temporary folder, never a partial `dest`; an error removes it.
pub fn write_dir<E: From<Error>>(
    dest: &Path,
    scratch: Option<&Path>,
    existing: Existing,
    fill: impl FnOnce(&Path) -> std::result::Result<(), E>,
) -> std::result::Result<(), E> {
    let io = |e: std::io::Error| E::from(Error::new(dest, e));
    if existing == Existing::RefuseUnlessEmpty && dest.exists() && std::fs::read_dir(dest).map_err(io)?.next().is_some()
    {
        return Err(Error::new(dest, ErrorKind::Format("the output folder exists and is not empty".into())).into());
    }
    let parent = match (scratch, dest.parent()) {
        (Some(s), _) => s.to_path_buf(),
        (None, Some(p)) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(io)?;
    if let Some(p) = dest.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(p).map_err(io)?;
    }
    let tmp = tempfile::Builder::new().prefix(".tmp-").tempdir_in(&parent).map_err(io)?;
    fill(tmp.path())?;
    if dest.exists() {
        match existing {
            Existing::RefuseUnlessEmpty => std::fs::remove_dir(dest).map_err(io)?,
            Existing::Replace => std::fs::remove_dir_all(dest).map_err(io)?,
        }
    }
    std::fs::rename(tmp.keep(), dest).map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_appears_whole_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        write_dir::<Error>(&dest, None, Existing::RefuseUnlessEmpty, |d| {
            std::fs::write(d.join("a"), b"1").map_err(|e| Error::new(d, e))
        })
        .unwrap();
        assert_eq!(std::fs::read(dest.join("a")).unwrap(), b"1");
        // A failing fill leaves nothing behind, and the old folder stands.
        let e = write_dir::<Error>(&root.path().join("x"), None, Existing::RefuseUnlessEmpty, |d| {
            std::fs::write(d.join("half"), b"").unwrap();
            Err(Error::new(d, ErrorKind::Format("stop".into())))
        });
        assert!(e.is_err());
        let left: Vec<_> = std::fs::read_dir(root.path()).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("out")]);
        // A full folder is refused, or replaced when asked.
        let refused = write_dir::<Error>(&dest, None, Existing::RefuseUnlessEmpty, |_| Ok(()));
        assert!(refused.unwrap_err().to_string().contains("not empty"));
        write_dir::<Error>(&dest, None, Existing::Replace, |d| {
            std::fs::write(d.join("b"), b"2").map_err(|e| Error::new(d, e))
        })
        .unwrap();
        assert!(!dest.join("a").exists() && dest.join("b").exists());
    }
}
