//! `c3d dataset merge`: shard runs joined into one dataset.

use super::*;

/// Joins shard runs (`--shard i/n` for every i) into one dataset at `out`:
/// their samples, their manifests (sorted by slot) and one dataset.json.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<usize, DatasetError> {
    if out.exists() && std::fs::read_dir(out).map_err(io_err(out))?.next().is_some() {
        return Err(DatasetError::Input(format!("{}: the output folder is not empty", out.display())));
    }
    let mut plan: Option<Plan> = None;
    let mut shards = Vec::new();
    for p in parts {
        let path = p.join("dataset.json");
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let rec: DatasetJson =
            serde_json::from_str(&text).map_err(|e| DatasetError::Input(format!("{}: {e}", path.display())))?;
        match &plan {
            Some(pl) if *pl != rec.plan => {
                return Err(DatasetError::Input(format!(
                    "{}: made with other settings than {}",
                    path.display(),
                    parts[0].display()
                )))
            }
            _ => plan = Some(rec.plan.clone()),
        }
        shards.push(rec.shard);
    }
    let Some(plan) = plan else {
        return Err(DatasetError::Input("nothing to merge".into()));
    };
    let n = shards[0][1];
    let mut have: Vec<usize> = shards.iter().filter(|s| s[1] == n).map(|s| s[0]).collect();
    have.sort_unstable();
    if have != (0..n).collect::<Vec<_>>() || shards.len() != n {
        return Err(DatasetError::Input(format!(
            "shards {shards:?} are not 0/{n} … {}/{n}, each once",
            n.saturating_sub(1)
        )));
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mut entries = Vec::new();
    let mut count = 0;
    for p in parts {
        for (split, name, path) in samples_of(p)? {
            let dest = out.join(&split).join(&name);
            if dest.exists() {
                return Err(DatasetError::Input(format!("{}: {split}/{name} is in two parts", path.display())));
            }
            std::fs::create_dir_all(&dest).map_err(io_err(&dest))?;
            for f in std::fs::read_dir(&path).map_err(io_err(&path))?.flatten() {
                let to = dest.join(f.file_name());
                // A hard link where the parts share a file system; a copy
                // otherwise.
                if std::fs::hard_link(f.path(), &to).is_err() {
                    std::fs::copy(f.path(), &to).map_err(io_err(&to))?;
                }
            }
            count += 1;
        }
        for e in read_manifest(&p.join("manifest.jsonl"))? {
            if !entries.contains(&e) {
                entries.push(e);
            }
        }
    }
    sort_entries(&mut entries);
    let mut text = String::new();
    for e in &entries {
        text.push_str(&serde_json::to_string(e).map_err(|e| DatasetError::Input(e.to_string()))?);
        text.push('\n');
    }
    std::fs::write(out.join("manifest.jsonl"), text).map_err(io_err(out))?;
    let rec = DatasetJson { c3d_version: env!("CARGO_PKG_VERSION").into(), plan, shard: [0, 1] };
    let json = serde_json::to_string_pretty(&rec).map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(out.join("dataset.json"), json).map_err(io_err(out))?;
    Ok(count)
}
