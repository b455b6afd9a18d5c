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
