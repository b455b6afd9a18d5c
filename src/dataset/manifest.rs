//! `manifest.jsonl`: one line per slot outcome, appended and fsynced;
//! cut back to its last whole line on `--resume`.

use super::*;

/// What became of a slot's attempt, or of a motion file.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// A sample written.
    #[default]
    Done,
    /// A draw rejected (its reason says why), replaced by the next.
    Rejected,
    /// Every attempt of the slot rejected.
    Failed,
    /// A motion file that could not be read.
    Skipped,
}

/// One line of `manifest.jsonl`.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Entry {
    pub slot: Option<usize>,
    pub attempt: Option<u32>,
    pub status: Status,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sample: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub split: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sequence: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub file: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reason: Option<String>,
}

pub(super) fn read_manifest(path: &Path) -> Result<Vec<Entry>, DatasetError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(line) {
            Ok(e) => out.push(e),
            // A line cut by a kill is the last one; anything else is damage.
            Err(_) if k + 1 == text.lines().count() => break,
            Err(e) => {
                return Err(DatasetError::Input(format!("{}: line {}: {e}", path.display(), k + 1)));
            }
        }
    }
    Ok(out)
}

/// Cuts `path` back to its last whole line (a kill can leave part of one,
/// which the next entry would fuse with), fsyncs it, and returns how many
/// bytes went.
pub(super) fn cut_to_last_line(path: &Path) -> Result<u64, DatasetError> {
    if !path.exists() {
        return Ok(0);
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    if keep == bytes.len() {
        return Ok(0);
    }
    let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io_err(path))?;
    f.set_len(keep as u64).and_then(|_| f.sync_all()).map_err(io_err(path))?;
    Ok((bytes.len() - keep) as u64)
}

/// The manifest as `--resume` continues it: cut to its last whole line,
/// then read.
pub(super) fn resume_manifest(path: &Path) -> Result<(Vec<Entry>, u64), DatasetError> {
    let cut = cut_to_last_line(path)?;
    Ok((read_manifest(path)?, cut))
}

pub(super) struct Manifest {
    pub(super) file: Mutex<std::fs::File>,
    pub(super) path: PathBuf,
}

impl Manifest {
    pub(super) fn append(&self, e: &Entry) -> Result<(), DatasetError> {
        let mut line = serde_json::to_string(e).map_err(|e| DatasetError::Input(e.to_string()))?;
        line.push('\n');
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        // One write per line, on a file opened for appending.
        f.write_all(line.as_bytes()).and_then(|_| f.sync_data()).map_err(io_err(&self.path))
    }
}

/// Manifest order independent of which job finished first: skipped files,
/// then by slot and attempt.
pub fn sort_entries(entries: &mut [Entry]) {
    entries.sort_by(|a, b| {
        (a.slot, a.attempt.map_or(u32::MAX, |x| x), &a.file).cmp(&(b.slot, b.attempt.map_or(u32::MAX, |x| x), &b.file))
    });
}

/// Reads a dataset's manifest.
pub fn manifest(dir: &Path) -> Result<Vec<Entry>, DatasetError> {
    read_manifest(&dir.join("manifest.jsonl"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A manifest cut by a kill at every byte of its last line, resumed
    /// (cut to its last whole line, the lost entry appended again, as the
    /// rerun does) and resumed a second time, ends byte-identical to the
    /// uninterrupted one. Before the cut, the appended entry fused with the
    /// fragment and the second resume called the file damaged.
    #[test]
    fn a_manifest_cut_at_any_byte_of_its_last_line_resumes_twice_to_the_same_bytes() {
        let entries = [
            Entry {
                slot: Some(0),
                attempt: Some(0),
                status: Status::Rejected,
                reason: Some("x".into()),
                ..Default::default()
            },
            Entry {
                slot: Some(0),
                attempt: Some(1),
                status: Status::Done,
                sample: Some("walk00000_s0".into()),
                ..Default::default()
            },
        ];
        let lines: Vec<String> = entries.iter().map(|e| serde_json::to_string(e).unwrap() + "\n").collect();
        let whole = lines.concat();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("manifest.jsonl");
        let start = lines[0].len();
        for cut in start..=whole.len() {
            std::fs::write(&path, &whole.as_bytes()[..cut]).unwrap();
            for _ in 0..2 {
                let before = std::fs::metadata(&path).unwrap().len();
                let (got, dropped) = resume_manifest(&path).unwrap();
                let kept = std::fs::metadata(&path).unwrap().len();
                assert_eq!(kept + dropped, before, "cut at {cut}");
                // Only whole lines survive: the first one, or both.
                assert_eq!(kept as usize, lines[..got.len()].concat().len(), "cut at {cut}");
                assert_eq!(got[..], entries[..got.len()], "cut at {cut}");
                let file = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
                let m = Manifest { file: Mutex::new(file), path: path.clone() };
                for e in &entries[got.len()..] {
                    m.append(e).unwrap();
                }
            }
            assert_eq!(std::fs::read_to_string(&path).unwrap(), whole, "cut at {cut}");
        }
    }
}
