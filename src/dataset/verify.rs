//! `c3d dataset verify`: every sample's files, counts, values and
//! CLOTH3D's conventions.

use super::*;

/// One thing `verify` found wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub path: PathBuf,
    pub what: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.what)
    }
}

/// What `verify` looked at.
#[derive(Debug, Default)]
pub struct Verified {
    pub samples: usize,
    pub frames: usize,
    pub garments: usize,
    pub problems: Vec<Problem>,
}

/// The sample folders of a dataset: (split, name, path), sorted.
pub(super) fn samples_of(dir: &Path) -> Result<Vec<(String, String, PathBuf)>, DatasetError> {
    let mut out = Vec::new();
    for split in ["train", "test"] {
        let d = dir.join(split);
        if !d.exists() {
            continue;
        }
        for e in std::fs::read_dir(&d).map_err(io_err(&d))?.flatten() {
            if e.path().is_dir() {
                out.push((split.to_string(), e.file_name().to_string_lossy().into_owned(), e.path()));
            }
        }
    }
    out.sort();
    Ok(out)
}

pub(super) fn mat_dims(v: Option<&MatValue>) -> Option<(Vec<usize>, Vec<f64>)> {
    v.and_then(MatValue::numbers).map(|(dims, data)| (dims.to_vec(), data))
}

/// How far `b` is turned about Z from `a` (the same points, moved), by
/// the least-squares rotation of their centred xy, and how far apart their
/// centres are (m).
pub(super) fn turn_between(a: &[Vec3], b: &[Vec3]) -> (f32, f32) {
    let n = a.len().max(1) as f32;
    let (ca, cb) = (a.iter().sum::<Vec3>() / n, b.iter().sum::<Vec3>() / n);
    let (mut cross, mut dot) = (0.0f32, 0.0f32);
    for (p, q) in a.iter().zip(b) {
        let (p, q) = (*p - ca, *q - cb);
        cross += p.x * q.y - p.y * q.x;
        dot += p.x * q.x + p.y * q.y;
    }
    (cross.atan2(dot), ca.distance(cb))
}

/// How far frame 0 of a garment's cache is turned about Z from its rest
/// OBJ (`turn_between`), from the vertices within [`TORSO_BAND`] of the
/// root's height at rest (all of them if fewer than 50 are): the hips and
/// waist turn with the root, while limbs in a stride do not. From every
/// vertex, the trousers of a walk's first frame, one leg forward on the
/// left and one back on the right, read as turned 28°.
pub(super) fn frame_turn(rest: &[Vec3], first: &[Vec3]) -> (f32, f32) {
    let band: Vec<usize> = (0..rest.len().min(first.len())).filter(|&k| rest[k].z.abs() < TORSO_BAND).collect();
    if band.len() < 50 {
        return turn_between(rest, first);
    }
    let pick = |p: &[Vec3]| band.iter().map(|&k| p[k]).collect::<Vec<_>>();
    turn_between(&pick(rest), &pick(first))
}

/// Half the height of the band `frame_turn` reads, about the root, m.
const TORSO_BAND: f32 = 0.15;

/// Checks one sample folder; returns its sequence name and frame count.
pub(super) fn verify_sample(dir: &Path, v: &mut Verified) -> Option<(String, usize)> {
    let mut problem = |path: &Path, what: String| v.problems.push(Problem { path: path.to_path_buf(), what });
    let mat_path = dir.join("info.mat");
    let vars = match c3d_io::mat::read_mat(&mat_path) {
        Ok(vars) => vars,
        Err(e) => {
            problem(&e.path, format!("does not parse: {}", e.kind));
            return None;
        }
    };
    let get = |name: &str| vars.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    let frames = match mat_dims(get("poses")) {
        Some((dims, _)) if dims.len() == 2 && dims[0] == 72 => dims[1],
        other => {
            problem(&mat_path, format!("poses is {:?}, not 72 × N", other.map(|o| o.0)));
            return None;
        }
    };
    for (name, want) in [("shape", 10usize), ("tightness", 2), ("gender", 1), ("zrot", 1), ("camLoc", 3)] {
        if !mat_dims(get(name)).is_some_and(|(_, data)| data.len() == want && data.iter().all(|x| x.is_finite())) {
            problem(&mat_path, format!("{name} is missing or not {want} finite values"));
        }
    }
    match mat_dims(get("trans")) {
        Some((dims, data)) if dims == [3, frames] && data.iter().all(|x| x.is_finite()) => {}
        other => problem(&mat_path, format!("trans is {:?}, not 3 × {frames} finite values", other.map(|o| o.0))),
    }
    if !matches!(get("lights"), Some(MatValue::Struct(_))) {
        problem(&mat_path, "lights is missing or not a struct".into());
    }
    // CLOTH3D's conventions (formats.md, "Conventions seen in real samples").
    match get("gender") {
        Some(MatValue::Int64 { data, .. }) if data.len() == 1 && (0..=1).contains(&data[0]) => {}
        _ => problem(&mat_path, "gender is not an integer 0 or 1 (CLOTH3D's is int64: 0 female, 1 male)".into()),
    }
    let scalar = |name: &str| mat_dims(get(name)).and_then(|(_, d)| d.first().copied());
    let zrot = scalar("zrot").unwrap_or(0.0);
    if !(zrot > -std::f64::consts::PI && zrot <= std::f64::consts::PI) {
        problem(&mat_path, format!("zrot {zrot} is outside (-π, π], CLOTH3D's range"));
    }
    let rz = rz(zrot as f32);
    let roots: Vec<Vec3> = match mat_dims(get("trans")) {
        Some((_, t)) if t.len() == 3 * frames => {
            t.chunks_exact(3).map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)).collect()
        }
        _ => vec![Vec3::ZERO; frames],
    };
    let cam = match mat_dims(get("camLoc")) {
        Some((_, c)) if c.len() == 3 => Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
        _ => Vec3::ZERO,
    };
    // The rest OBJ is in the PC16's frame: its first frame is the rest
    // garment turned only by the root's heading between the rest pose and
    // the first pose.
    let heading = mat_dims(get("poses"))
        .filter(|(_, p)| p.len() >= 3)
        .map(|(_, p)| {
            let root = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            let turn = c3d_core::glam::Quat::from_scaled_axis(root)
                * c3d_core::glam::Quat::from_scaled_axis(c3d_core::motion::rest_pose()[0]).inverse();
            let front = turn * Vec3::NEG_Y;
            front.x.atan2(-front.y)
        })
        .unwrap_or(0.0);
    let Some(MatValue::Struct(outfit)) = get("outfit") else {
        problem(&mat_path, "outfit is missing or not a struct".into());
        return None;
    };
    for (garment, g) in outfit {
        if !matches!(g.field("fabric"), Some(MatValue::Char(f)) if ["cotton", "silk", "denim", "leather"].contains(&f.as_str()))
        {
            problem(&mat_path, format!("outfit.{garment}.fabric is not cotton, silk, denim or leather"));
        }
        let texture = g.field("texture");
        match texture.and_then(|t| t.field("type")) {
            Some(MatValue::Char(t)) if t == "color" => {}
            Some(MatValue::Char(t)) if t == "pattern" => {
                if texture.and_then(|t| t.field("data")).is_some() {
                    problem(&mat_path, format!("outfit.{garment}.texture is a pattern with a data field"));
                }
                let png = dir.join(format!("{garment}.png"));
                if let Err(e) = c3d_io::preview::read_png(&png) {
                    problem(&png, format!("the pattern image does not read: {}", e.kind));
                }
            }
            _ => problem(&mat_path, format!("outfit.{garment}.texture.type is not color or pattern")),
        }
        v.garments += 1;
        let (obj_path, pc_path) = (dir.join(format!("{garment}.obj")), dir.join(format!("{garment}.pc16")));
        let mesh = match c3d_io::read_obj(&obj_path) {
            Ok(m) => m,
            Err(e) => {
                problem(&e.path, e.kind.to_string());
                continue;
            }
        };
        let cache = match c3d_io::PointCache::read(&pc_path) {
            Ok(c) => c,
            Err(e) => {
                problem(&e.path, e.kind.to_string());
                continue;
            }
        };
        if cache.points() != mesh.positions.len() {
            problem(
                &pc_path,
                format!("{} points, but {} has {} vertices", cache.points(), obj_path.display(), mesh.positions.len()),
            );
        }
        if cache.samples() != frames {
            problem(&pc_path, format!("{} frames, but info.mat's poses has {frames} columns", cache.samples()));
        }
        if let Some((k, p)) = cache.positions().iter().enumerate().find(|(_, p)| !p.is_finite()) {
            problem(
                &pc_path,
                format!(
                    "a non-finite value {p} at frame {}, vertex {}",
                    k / cache.points().max(1),
                    k % cache.points().max(1)
                ),
            );
        }
        if mesh.uv_faces.is_empty()
            || mesh.uvs.iter().any(|t| !(0.0..=1.0).contains(&t.x) || !(0.0..=1.0).contains(&t.y))
        {
            problem(&obj_path, "no per-corner UVs in [0, 1] (f v/vt), as CLOTH3D's OBJs have".into());
        }
        if let (true, Ok(first)) = (cache.points() == mesh.positions.len(), cache.frame(0)) {
            let (turn, apart) = frame_turn(&mesh.positions, first);
            let off = (turn - heading + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
            if off.abs() > 25f32.to_radians() || apart > 0.3 {
                problem(
                    &obj_path,
                    format!(
                        "not in the PC16's frame (relative to the root, before zrot): frame 0 is turned {:.0}° \
                         and {apart:.2} m away from it, where the root's heading is {:.0}°",
                        turn.to_degrees(),
                        heading.to_degrees()
                    ),
                );
            }
        }
        if let Some((f, out)) = cache.frames().zip(&roots).enumerate().find_map(|(f, (p, root))| {
            let seen = |q: Vec3| {
                c3d_core::camera::project(cam, rz * q).is_some_and(|(px, _)| {
                    (0.0..c3d_core::camera::WIDTH as f32).contains(&px.x)
                        && (0.0..c3d_core::camera::HEIGHT as f32).contains(&px.y)
                })
            };
            let out = p.iter().filter(|q| !seen(**q + *root)).count() + usize::from(!seen(*root));
            (out > 0).then_some((f, out))
        }) {
            problem(
                &mat_path,
                format!(
                    "camLoc {cam}: the kit's camera (looking along -X) sees {out} of {garment}'s points and the root \
                     outside its 640 × 480 frame at frame {f}"
                ),
            );
        }
        let far = cache.positions().iter().map(|p| p.abs().max_element()).fold(0.0f32, f32::max);
        if far > 2.0 {
            problem(&pc_path, format!("a value of {far:.2} m, outside [-2, 2] where f16 keeps 1 mm precision"));
        }
    }
    verify_renders(dir, frames, &mut problem);
    let sequence = std::fs::read_to_string(dir.join("info.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| j.get("sequence").and_then(|s| s.as_str()).map(str::to_string))
        .unwrap_or_else(|| {
            let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            name.rsplit_once("_s").map_or(name.clone(), |(a, _)| a.to_string())
        });
    Some((sequence, frames))
}

/// Checks every sample of the dataset at `dir` (see `c3d dataset verify`).
pub fn verify(dir: &Path) -> Result<Verified, DatasetError> {
    if !dir.is_dir() {
        return Err(DatasetError::Input(format!("{}: not a folder", dir.display())));
    }
    let mut v = Verified::default();
    let samples = samples_of(dir)?;
    if samples.is_empty() {
        v.problems.push(Problem { path: dir.to_path_buf(), what: "no samples under train/ or test/".into() });
    }
    let mut by_split: BTreeMap<String, std::collections::BTreeSet<String>> = BTreeMap::new();
    for (split, _, path) in &samples {
        if let Some((sequence, frames)) = verify_sample(path, &mut v) {
            v.samples += 1;
            v.frames += frames;
            by_split.entry(split.clone()).or_default().insert(sequence);
        }
    }
    if let (Some(train), Some(test)) = (by_split.get("train"), by_split.get("test")) {
        for s in train.intersection(test) {
            v.problems
                .push(Problem { path: dir.to_path_buf(), what: format!("sequence {s} is in both train and test") });
        }
    }
    for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
        if e.file_name().to_string_lossy().starts_with(".tmp-") {
            v.problems
                .push(Problem { path: e.path(), what: "an unfinished sample (run with --resume to clean up)".into() });
        }
    }
    let manifest = dir.join("manifest.jsonl");
    if manifest.exists() {
        let entries = read_manifest(&manifest)?;
        let done: Vec<(String, String)> = entries
            .iter()
            .filter(|e| e.status == Status::Done)
            .filter_map(|e| Some((e.split.clone()?, e.sample.clone()?)))
            .collect();
        for (split, sample) in &done {
            if !samples.iter().any(|(sp, n, _)| sp == split && n == sample) {
                v.problems
                    .push(Problem { path: manifest.clone(), what: format!("{split}/{sample} is done but missing") });
            }
        }
        for (split, name, path) in &samples {
            let count = done.iter().filter(|(sp, n)| sp == split && n == name).count();
            if count != 1 {
                v.problems.push(Problem {
                    path: path.clone(),
                    what: format!("listed as done {count} times in the manifest"),
                });
            }
        }
    }
    Ok(v)
}

/// A rendered sample (`render.json`, from `c3d render` or `--renders`):
/// every file it lists is there and not empty, and each PNG sequence holds
/// one image per rendered frame.
fn verify_renders(dir: &Path, frames: usize, problem: &mut impl FnMut(&Path, String)) {
    let path = dir.join("render.json");
    let Ok(text) = std::fs::read_to_string(&path) else { return };
    let json: serde_json::Value = match serde_json::from_str(&text) {
        Ok(j) => j,
        Err(e) => return problem(&path, format!("does not parse: {e}")),
    };
    let range = json["frames"].as_array().and_then(|r| Some((r.first()?.as_u64()?, r.get(1)?.as_u64()?)));
    let Some((a, b)) = range.filter(|(a, b)| a < b && *b as usize <= frames) else {
        return problem(&path, format!("frames is not a range within the sample's 0..{frames}"));
    };
    for name in json["files"].as_array().into_iter().flatten().filter_map(|f| f.as_str()) {
        let file = dir.join(name);
        if file.is_dir() {
            let pngs = std::fs::read_dir(&file)
                .map(|d| d.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "png")).count())
                .unwrap_or(0);
            if pngs as u64 != b - a {
                problem(&file, format!("{pngs} PNGs for {} rendered frames", b - a));
            }
        } else if std::fs::metadata(&file).map(|m| m.len() == 0).unwrap_or(true) {
            problem(&file, "listed in render.json but missing or empty".into());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Trousers-like points: a hip band at the root's height and two legs
    /// below it. Their first frame swings the legs in a stride (the left
    /// forward, the right back) and turns everything by `turn` about Z.
    fn stride(turn: f32) -> (Vec<Vec3>, Vec<Vec3>) {
        let (mut rest, mut first) = (Vec::new(), Vec::new());
        let rz = c3d_core::glam::Quat::from_rotation_z(turn);
        for k in 0..400 {
            let a = k as f32 / 400.0 * std::f32::consts::TAU;
            for z in [0.1f32, 0.0, -0.1] {
                let p = Vec3::new(0.18 * a.cos(), 0.12 * a.sin(), z);
                rest.push(p);
                first.push(rz * p);
            }
            for side in [-1.0f32, 1.0] {
                for z in [-0.3f32, -0.5, -0.7] {
                    let hip = Vec3::new(0.09 * side, 0.0, -0.15);
                    let p = hip + Vec3::new(0.06 * a.cos(), 0.06 * a.sin(), z + 0.15);
                    // The stride: each leg swings 35° about the hip's X axis.
                    let swing = c3d_core::glam::Quat::from_rotation_x(0.6 * side);
                    rest.push(p);
                    first.push(rz * (hip + swing * (p - hip)));
                }
            }
        }
        (rest, first)
    }

    #[test]
    fn a_stride_is_not_a_turn_but_a_turn_is() {
        let (rest, first) = stride(0.0);
        let (all, _) = turn_between(&rest, &first);
        let (band, _) = frame_turn(&rest, &first);
        assert!(all.abs() > 5f32.to_radians(), "the legs alone read as a turn of {}°", all.to_degrees());
        assert!(band.abs() < 1e-3, "the hips say {}°", band.to_degrees());
        let (rest, first) = stride(1.2);
        let (band, _) = frame_turn(&rest, &first);
        assert!((band - 1.2).abs() < 1e-3, "turned 1.2 rad, read {band}");
    }
}
