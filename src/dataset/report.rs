//! What a run's rejections did to its mix: every draw in the manifest,
//! done or rejected, drawn again from the dataset's plan (draws are pure
//! functions of seed, slot and attempt), and counted by motion, gender and
//! garment type, drawn against accepted; rejections grouped by reason.

use super::*;

/// One row: how many draws had this value, and how many were accepted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    pub drawn: usize,
    pub accepted: usize,
}

/// A run's acceptance, from its manifest (see the module).
#[derive(Clone, Debug, Default)]
pub struct Acceptance {
    pub draws: usize,
    pub rejected: usize,
    /// Rejections by kind of reason (see [`reason_kind`]).
    pub reasons: BTreeMap<&'static str, usize>,
    pub motions: BTreeMap<String, Tally>,
    pub genders: BTreeMap<String, Tally>,
    /// Garments as written (a jumpsuit or dress is one).
    pub garments: BTreeMap<String, Tally>,
}

/// The kind of a rejection reason, for grouping.
pub fn reason_kind(reason: &str) -> &'static str {
    const KINDS: [(&str, &str); 9] = [
        ("self-collision", "body self-collision"),
        ("slid", "garment slid down the body"),
        ("through the inner garment", "layers crossed"),
        ("inside the body", "cloth inside the body"),
        ("mm inside", "cloth inside the body"),
        ("span a limb", "edge spanning a limb"),
        ("strain", "strain"),
        ("solver", "solver unstable"),
        ("m/s", "velocity spike"),
    ];
    KINDS.iter().find(|(key, _)| reason.contains(key)).map_or("other", |(_, kind)| kind)
}

fn garment_names(o: &OutfitParams) -> Vec<String> {
    match o.whole {
        Some(c3d_garment::outfit::Whole::Jumpsuit) => vec!["Jumpsuit".into()],
        Some(c3d_garment::outfit::Whole::Dress) => vec!["Dress".into()],
        None => o.garments.iter().map(|g| g.kind.name().to_string()).collect(),
    }
}

/// The run in `dir`'s `dataset.json`, and the motion chunks its draws
/// come from (none for built-in motions).
pub(super) fn read_record(dir: &Path) -> Result<(DatasetJson, Vec<Chunk>), DatasetError> {
    let path = dir.join("dataset.json");
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    let rec: DatasetJson =
        serde_json::from_str(&text).map_err(|e| DatasetError::Input(format!("{}: {e}", path.display())))?;
    let chunks = match &rec.plan.motions {
        Some(m) => read_motions(m)?.0,
        None => Vec::new(),
    };
    Ok((rec, chunks))
}

/// The plan of the run in `dir`, and its draw `attempt` of slot `slot`, drawn again from its
/// `dataset.json` (a draw is a pure function of the seed, slot and
/// attempt), so that a rejected draw can be looked at again
/// (`c3d dataset draw`).
pub fn redraw(dir: &Path, slot: usize, attempt: u32) -> Result<(Plan, Draw), DatasetError> {
    let (rec, chunks) = read_record(dir)?;
    if slot >= rec.plan.sequences {
        return Err(DatasetError::Input(format!(
            "{}: slot {slot} is past the plan's {} sequences",
            dir.join("dataset.json").display(),
            rec.plan.sequences
        )));
    }
    let d = draw(&rec.plan, &chunks, slot, attempt).0;
    Ok((rec.plan, d))
}

/// The acceptance of the run in `dir`. A run on `--motions` counts its
/// motions by source sequence, read again from the folder.
pub fn acceptance(dir: &Path) -> Result<Acceptance, DatasetError> {
    let (rec, chunks) = read_record(dir)?;
    let mut a = Acceptance::default();
    for e in read_manifest(&dir.join("manifest.jsonl"))? {
        let (Some(slot), Some(attempt)) = (e.slot, e.attempt) else { continue };
        let accepted = match e.status {
            Status::Done => true,
            Status::Rejected => false,
            Status::Failed | Status::Skipped => continue,
        };
        let (d, _) = draw(&rec.plan, &chunks, slot, attempt);
        let motion = match &d.motion {
            MotionSource::Builtin { name, .. } => name.clone(),
            MotionSource::File { .. } => d.sequence.clone(),
        };
        a.draws += 1;
        if !accepted {
            a.rejected += 1;
            *a.reasons.entry(reason_kind(e.reason.as_deref().unwrap_or(""))).or_default() += 1;
        }
        let count = |map: &mut BTreeMap<String, Tally>, key: String| {
            let t = map.entry(key).or_default();
            t.drawn += 1;
            t.accepted += usize::from(accepted);
        };
        count(&mut a.motions, motion);
        count(&mut a.genders, d.gender.name().to_string());
        for g in garment_names(&d.outfit) {
            count(&mut a.garments, g);
        }
    }
    Ok(a)
}

impl Acceptance {
    /// The largest gap, in percentage points, between a value's share of
    /// the draws and its share of the accepted ones, over motions, genders
    /// and garment types; and which value it is.
    pub fn worst_shift(&self) -> (f64, String) {
        let accepted = (self.draws - self.rejected).max(1) as f64;
        let drawn = self.draws.max(1) as f64;
        let mut worst = (0.0f64, String::new());
        for (what, map, per) in [
            ("motion", &self.motions, (drawn, accepted)),
            ("gender", &self.genders, (drawn, accepted)),
            ("garment", &self.garments, (drawn, accepted)),
        ] {
            for (k, t) in map {
                let gap = 100.0 * (t.accepted as f64 / per.1 - t.drawn as f64 / per.0).abs();
                if gap > worst.0 {
                    worst = (gap, format!("{what} {k}"));
                }
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_are_grouped_by_kind() {
        assert_eq!(reason_kind("body self-collision unsolvable at frame 3: x"), "body self-collision");
        assert_eq!(reason_kind("frame 0: 122 of 5334 outer vertices through the inner garment"), "layers crossed");
        assert_eq!(
            reason_kind("transition frame 20: the Dress slid 14 cm down the body"),
            "garment slid down the body"
        );
        assert_eq!(reason_kind("frame 8: the Tshirt: mean strain 20.7%"), "strain");
        assert_eq!(reason_kind("frame 2: the Skirt: 7 of 900 vertices inside the body"), "cloth inside the body");
        assert_eq!(
            reason_kind("solver: frame 61: the simulation became unstable (a vertex moves at 119 m/s)"),
            "solver unstable"
        );
        assert_eq!(
            reason_kind("frame 5: the Tshirt: a vertex moves at 20.6 m/s, the body at most 7.7 m/s"),
            "velocity spike"
        );
        assert_eq!(reason_kind("something new"), "other");
    }

    #[test]
    fn the_worst_shift_is_in_percentage_points() {
        let mut a = Acceptance { draws: 10, rejected: 5, ..Default::default() };
        a.motions.insert("walk".into(), Tally { drawn: 5, accepted: 5 });
        a.motions.insert("run".into(), Tally { drawn: 5, accepted: 0 });
        // walk: 50 % of draws, 100 % of the accepted: 50 points.
        let (gap, what) = a.worst_shift();
        assert!((gap - 50.0).abs() < 1e-9, "{gap}");
        assert!(what == "motion run" || what == "motion walk", "{what}");
    }
}
