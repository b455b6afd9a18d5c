//! `c3d dataset` end to end, through the binary on lavapipe: generate,
//! verify, refuse a full folder, shards merged equal the unsharded run
//! (which is also the determinism check: separate processes, same seed,
//! identical bytes), and a SIGKILLed run resumed to the same dataset.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use assert_cmd::Command;
use predicates::prelude::*;

fn c3d() -> Command {
    Command::cargo_bin("c3d").unwrap()
}

/// A few frames at the default substeps: small, and still converged
/// enough to pass the quality thresholds.
const ARGS: [&str; 7] = ["--sequences", "3", "--frames", "2", "--seed", "5", "--quiet"];

fn generate(out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    c3d().args(["dataset", "generate", "--out"]).arg(out).args(ARGS).args(extra).assert()
}

/// Every file under `dir`'s train/ and test/, by relative path, with its
/// bytes.
fn samples(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for split in ["train", "test"] {
        let Ok(entries) = std::fs::read_dir(dir.join(split)) else { continue };
        for s in entries.flatten() {
            for f in std::fs::read_dir(s.path()).unwrap().flatten() {
                let rel = f.path().strip_prefix(dir).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(f.path()).unwrap());
            }
        }
    }
    out
}

/// The manifest's lines, sorted (jobs finish in any order).
/// A JSON file c3d wrote.
fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn manifest(dir: &Path) -> Vec<String> {
    let mut lines: Vec<String> =
        std::fs::read_to_string(dir.join("manifest.jsonl")).unwrap().lines().map(str::to_string).collect();
    lines.sort();
    lines
}

fn same_dataset(a: &Path, b: &Path) {
    let (sa, sb) = (samples(a), samples(b));
    assert_eq!(sa.keys().collect::<Vec<_>>(), sb.keys().collect::<Vec<_>>(), "{} vs {}", a.display(), b.display());
    for (k, v) in &sa {
        assert!(sb[k] == *v, "{} differs between {} and {}", k.display(), a.display(), b.display());
    }
    assert_eq!(manifest(a), manifest(b));
}

#[test]
fn generate_verify_shard_merge_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    generate(&whole, &[])
        .success()
        .stdout(predicate::str::contains("made 3 samples").and(predicate::str::contains("c3d dataset verify")));
    let files = samples(&whole);
    let objs = files.keys().filter(|k| k.extension().is_some_and(|e| e == "obj")).count();
    let mats = files.keys().filter(|k| k.file_name().is_some_and(|n| n == "info.mat")).count();
    assert_eq!(mats, 3, "one info.mat per sample: {:?}", files.keys().collect::<Vec<_>>());
    assert!(objs >= 3, "garments: {objs}");
    for name in ["info.json", "quality.json", "preview.png"] {
        assert_eq!(files.keys().filter(|k| k.file_name().is_some_and(|n| n == name)).count(), 3, "{name}");
    }
    // verify also prints the acceptance table: every draw, drawn and kept.
    c3d().args(["dataset", "verify"]).arg(&whole).assert().success().stdout(
        predicate::str::contains("3 samples")
            .and(predicate::str::contains("draws: "))
            .and(predicate::str::contains("largest shift from the drawn mix")),
    );
    exports_as_gltf(&whole, tmp.path());
    renders_as_the_kit_reads(&whole, tmp.path());
    exports_training_data(&whole, tmp.path());
    verify_finds_each_break_of_cloth3d_conventions(&whole, tmp.path());
    draws_again_what_each_sample_was_made_from(&whole);

    // A full folder without --resume is refused, and nothing changes.
    generate(&whole, &[]).failure().stderr(predicate::str::contains("not empty; pass --resume"));
    assert_eq!(samples(&whole), files);

    // Shards 0/2 and 1/2, merged, equal the unsharded run byte for byte.
    let (p0, p1, merged) = (tmp.path().join("p0"), tmp.path().join("p1"), tmp.path().join("merged"));
    generate(&p0, &["--shard", "0/2"]).success();
    generate(&p1, &["--shard", "1/2", "--jobs", "2"]).success();
    c3d().args(["dataset", "merge"]).arg(&p0).arg(&p1).arg("--out").arg(&merged).assert().success();
    c3d().args(["dataset", "verify"]).arg(&merged).assert().success();
    same_dataset(&whole, &merged);
    // Merging an incomplete set of shards is refused.
    c3d()
        .args(["dataset", "merge"])
        .arg(&p0)
        .arg("--out")
        .arg(tmp.path().join("half"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("are not 0/2"));

    // SIGKILL after the first finished sample, then --resume.
    let killed = tmp.path().join("killed");
    let bin = assert_cmd::cargo::cargo_bin("c3d");
    let mut child = std::process::Command::new(&bin)
        .args(["dataset", "generate", "--out"])
        .arg(&killed)
        .args(ARGS)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        let done = std::fs::read_to_string(killed.join("manifest.jsonl"))
            .map(|t| t.lines().filter(|l| l.contains("\"done\"")).count())
            .unwrap_or(0);
        if done >= 1 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(900), "no sample finished in 15 minutes");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let partial = samples(&killed);
    assert!(partial.len() < files.len(), "killed before the end");
    for (k, v) in &partial {
        assert!(files.get(k) == Some(v), "{} is a partial or different file after the kill", k.display());
    }
    generate(&killed, &["--resume"]).success();
    c3d().args(["dataset", "verify"]).arg(&killed).assert().success();
    same_dataset(&whole, &killed);

    // A manifest cut inside its last line (as a kill mid-write leaves it),
    // resumed twice: the fragment is dropped and said so, the lost slot
    // redone, and the second resume finds nothing to do. Cut mid-line, and
    // just before the final newline (a whole JSON object without its end).
    let text = std::fs::read(whole.join("manifest.jsonl")).unwrap();
    let last = text[..text.len() - 1].iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    for (k, cut) in [(last + text.len()) / 2, text.len() - 1].into_iter().enumerate() {
        let dir = tmp.path().join(format!("cut{k}"));
        copy_dir(&whole, &dir);
        std::fs::write(dir.join("manifest.jsonl"), &text[..cut]).unwrap();
        let dropped = format!("dropped a {}-byte line cut by a kill", cut - last);
        generate(&dir, &["--resume"]).success().stdout(predicate::str::contains(dropped));
        generate(&dir, &["--resume"]).success().stdout(predicate::str::contains("made 0 samples"));
        c3d().args(["dataset", "verify"]).arg(&dir).assert().success();
        same_dataset(&whole, &dir);
    }
}

/// `dataset draw` gives every accepted sample's draw as its info.json
/// records it (the outfit's seed, the motion's), and the commands that make
/// it again; a slot past the plan is an error naming dataset.json.
fn draws_again_what_each_sample_was_made_from(dataset: &Path) {
    for line in manifest(dataset) {
        let e: serde_json::Value = serde_json::from_str(&line).unwrap();
        if e["status"] != "done" {
            continue;
        }
        let info_path =
            dataset.join(e["split"].as_str().unwrap()).join(e["sample"].as_str().unwrap()).join("info.json");
        let info = read_json(&info_path);
        let (slot, attempt) = (e["slot"].to_string(), e["attempt"].to_string());
        let out = c3d()
            .args(["dataset", "draw"])
            .arg(dataset)
            .args(["--slot", &slot, "--attempt", &attempt])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8(out.stdout).unwrap();
        let outfit = format!("c3d outfit sample --seed {} ", info["sampled"]["seed"]);
        let motion = format!("--seed {} ", info["motion"]["seed"]);
        assert!(text.contains(&outfit) && text.contains(&motion), "{slot}/{attempt}: {text}");
        assert!(text.contains(&format!("--motion {} ", info["motion"]["name"].as_str().unwrap())), "{text}");
    }
    makes_a_sample_again(dataset);
    c3d()
        .args(["dataset", "draw"])
        .arg(dataset)
        .args(["--slot", "99"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dataset.json: slot 99 is past the plan's"));
}

/// The commands `dataset draw` prints for the first accepted sample make
/// it again: each garment's PC16, byte for byte. (They once left out the
/// body's self-collision solving, so a rejection traced with them did not
/// happen again.)
fn makes_a_sample_again(dataset: &Path) {
    let first = manifest(dataset)
        .into_iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(&l).unwrap())
        .find(|e| e["status"] == "done")
        .expect("an accepted sample");
    let sample = dataset.join(first["split"].as_str().unwrap()).join(first["sample"].as_str().unwrap());
    let (slot, attempt) = (first["slot"].to_string(), first["attempt"].to_string());
    let out =
        c3d().args(["dataset", "draw"]).arg(dataset).args(["--slot", &slot, "--attempt", &attempt]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let work = tempfile::tempdir().unwrap();
    let commands: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("  c3d ")).collect();
    assert_eq!(commands.len(), 2, "an outfit and a simulation: {text}");
    for command in &commands {
        c3d().current_dir(work.path()).args(command.split_whitespace()).assert().success();
    }
    let sim = work.path().join(format!("draw-{slot}-{attempt}")).join("sim");
    let mut garments = 0;
    for f in std::fs::read_dir(&sample).unwrap().flatten() {
        let name = f.file_name().into_string().unwrap();
        if name.ends_with(".pc16") {
            garments += 1;
            let again = std::fs::read(sim.join(&name)).unwrap_or_else(|e| panic!("{}: {e}", sim.join(&name).display()));
            assert!(again == std::fs::read(f.path()).unwrap(), "{name} made again differs from {}", sample.display());
        }
    }
    assert!(garments > 0, "no garment cache in {}", sample.display());
}

/// The first sample folder of `dataset`.
fn first_sample(dataset: &Path) -> PathBuf {
    ["train", "test"]
        .iter()
        .filter_map(|s| std::fs::read_dir(dataset.join(s)).ok())
        .flatten()
        .flatten()
        .next()
        .expect("a sample")
        .path()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.path().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// `c3d export gltf` on one sample, read back with the `gltf` crate: the
/// body and every garment, one morph target per frame after the first, an
/// animation over the frames, and garment positions at frame 0 equal to
/// formats.md's world = Rz(zrot) (pc16[0] + trans[:, 0]).
fn exports_as_gltf(dataset: &Path, tmp: &Path) {
    use c3d::io::mat::MatValue;
    let sample = first_sample(dataset);
    let glb = tmp.join("sample.glb");
    c3d().args(["export", "gltf"]).arg(&sample).arg("--out").arg(&glb).assert().success();
    let g = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).expect("a valid glTF");
    let blob = g.blob.as_deref().expect("a GLB binary chunk");
    let vars = c3d::io::mat::read_mat(sample.join("info.mat")).unwrap();
    let get = |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1.clone()).unwrap();
    let MatValue::Struct(outfit) = get("outfit") else { panic!("outfit") };
    let MatValue::Double { data: trans, dims } = get("trans") else { panic!("trans") };
    let frames = dims[1];
    let MatValue::Double { data: zrot, .. } = get("zrot") else { panic!("zrot") };
    let rz = c3d::glam::Mat3::from_rotation_z(zrot[0] as f32);
    let names: Vec<String> = g.meshes().map(|m| m.name().unwrap().to_string()).collect();
    assert_eq!(names[0], "Body");
    assert_eq!(names[1..], outfit.iter().map(|f| f.0.clone()).collect::<Vec<_>>()[..]);
    assert_eq!(g.animations().count(), 1);
    assert_eq!(g.animations().next().unwrap().channels().count(), names.len());
    for m in g.meshes() {
        let p = m.primitives().next().unwrap();
        assert_eq!(p.morph_targets().count(), frames - 1, "{:?}", m.name());
        if m.name() == Some("Body") {
            continue;
        }
        let name = m.name().unwrap();
        let cache = c3d::io::PointCache::read(sample.join(format!("{name}.pc16"))).unwrap();
        let reader = p.reader(|_| Some(blob));
        let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(base.len(), cache.points());
        let root = c3d::glam::Vec3::new(trans[0] as f32, trans[1] as f32, trans[2] as f32);
        let worst = base
            .iter()
            .zip(cache.frame(0).unwrap())
            .map(|(b, q)| c3d::glam::Vec3::from(*b).distance(rz * (*q + root)))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "{name}: frame 0 is {worst} m off");
    }
}

/// A CPU z-buffer projection of triangles with the kit's camera: the label
/// of the nearest surface at each pixel's centre (0 for none).
/// A surface for [`project_labels`]: triangles, points, label.
type Labelled<'a> = (&'a [[u32; 3]], &'a [c3d::glam::Vec3], u8);

fn project_labels(cam: c3d::glam::Vec3, surfaces: &[Labelled]) -> Vec<u8> {
    use c3d::camera::{project, HEIGHT, WIDTH};
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    let (mut depth, mut label) = (vec![f32::MAX; w * h], vec![0u8; w * h]);
    for (faces, points, l) in surfaces {
        let px: Vec<Option<(c3d::glam::Vec2, f32)>> = points.iter().map(|p| project(cam, *p)).collect();
        for f in faces.iter() {
            let [Some(a), Some(b), Some(c)] = f.map(|i| px[i as usize]) else { continue };
            let edge = |p: c3d::glam::Vec2, q: c3d::glam::Vec2, r: c3d::glam::Vec2| {
                (q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x)
            };
            let area = edge(a.0, b.0, c.0);
            if area.abs() < 1e-12 {
                continue;
            }
            let lo = a.0.min(b.0).min(c.0).max(c3d::glam::Vec2::ZERO);
            let hi = a.0.max(b.0).max(c.0).min(c3d::glam::Vec2::new(w as f32 - 1.0, h as f32 - 1.0));
            for y in lo.y.floor() as usize..=hi.y.ceil().min(h as f32 - 1.0) as usize {
                for x in lo.x.floor() as usize..=hi.x.ceil().min(w as f32 - 1.0) as usize {
                    let p = c3d::glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let (u, v, t) = (edge(b.0, c.0, p) / area, edge(c.0, a.0, p) / area, edge(a.0, b.0, p) / area);
                    if u < 0.0 || v < 0.0 || t < 0.0 {
                        continue;
                    }
                    // Depth is linear in screen space as its reciprocal.
                    let z = 1.0 / (u / a.1 + v / b.1 + t / c.1);
                    if z < depth[y * w + x] {
                        depth[y * w + x] = z;
                        label[y * w + x] = *l;
                    }
                }
            }
        }
    }
    label
}

/// `c3d render` on a two-garment sample, read back as CLOTH3D's kit reads
/// it: ffmpeg extracts each video's frames to PNGs (`ffmpeg -r 30 -i
/// <sample>.mkv -r 30 <dir>/%4d.png`). The segmentation video holds exactly
/// the labels (background, body, each garment) and equals the PNG path's
/// frames; where its labels differ from a CPU projection of the body and
/// garments, the pixel is on a silhouette's edge, and each label's count is
/// within its edge pixels of the projection's; the RGB video equals the PNG
/// path's frames up to H.264's loss.
fn renders_as_the_kit_reads(dataset: &Path, tmp: &Path) {
    use c3d::camera::{HEIGHT, WIDTH};
    let sample = ["train", "test"]
        .iter()
        .filter_map(|s| std::fs::read_dir(dataset.join(s)).ok())
        .flatten()
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            std::fs::read_dir(p)
                .unwrap()
                .flatten()
                .filter(|e| e.path().extension().is_some_and(|x| x == "pc16"))
                .count()
                == 2
        })
        .expect("a two-garment sample");
    let name = sample.file_name().unwrap().to_string_lossy().into_owned();
    let (video, pngs) = (tmp.join("render_video"), tmp.join("render_png"));
    c3d().arg("render").arg(&sample).arg("--out").arg(&video).assert().success().stdout(
        predicate::str::contains(format!("{name}.mkv")).and(predicate::str::contains("labels: 0 background, 1 Body")),
    );
    c3d().arg("render").arg(&sample).args(["--no-video", "--modes", "segm,rgb", "--out"]).arg(&pngs).assert().success();
    // The same sample renders to the same bytes (bit-exact muxing, fixed encoder threads).
    let again = tmp.join("render_again");
    c3d().arg("render").arg(&sample).arg("--out").arg(&again).assert().success();
    for file in [format!("{name}.mkv"), format!("{name}_segm.mkv")] {
        assert!(std::fs::read(video.join(&file)).unwrap() == std::fs::read(again.join(&file)).unwrap(), "{file}");
    }
    for (file, dir) in [(format!("{name}.mkv"), "kit_rgb"), (format!("{name}_segm.mkv"), "kit_segm")] {
        std::fs::create_dir_all(tmp.join(dir)).unwrap();
        let out = std::process::Command::new("ffmpeg")
            .args(["-loglevel", "error", "-r", "30", "-i"])
            .arg(video.join(file))
            .args(["-r", "30"])
            .arg(tmp.join(dir).join("%4d.png"))
            .output()
            .expect("ffmpeg runs (tools/test.sh installs it)");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let info = c3d::export::read_info(&sample).unwrap();
    let model = c3d::io::default_model(info.gender);
    let body = c3d::export::body_frames(&info, model).unwrap();
    let garments = c3d::export::garment_frames(&sample, &info).unwrap();
    let cam = info.cam_loc.unwrap();
    let read = |p: PathBuf| c3d::io::preview::read_png_pixels(p).unwrap();
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    for (f, body) in body.iter().enumerate() {
        let png = format!("{:04}.png", f + 1);
        let (_, _, ch, kit) = read(tmp.join("kit_segm").join(&png));
        let (_, _, _, ours) = read(pngs.join("segm").join(&png));
        assert_eq!(ch, 1, "a grey label per pixel");
        assert_eq!(kit, ours, "frame {f}: the video's labels are the PNG path's");
        let mut seen: Vec<u16> = kit.clone();
        seen.sort();
        seen.dedup();
        assert_eq!(seen, [0, 1, 2, 3], "frame {f}: background, body and both garments");
        let mut surfaces = vec![(&model.faces[..], &body[..], 1u8)];
        for (k, g) in garments.iter().enumerate() {
            surfaces.push((&g.mesh.faces[..], &g.world[f][..], k as u8 + 2));
        }
        let cpu = project_labels(cam, &surfaces);
        let edge = |i: usize| {
            let (x, y) = (i % w, i / w);
            (y.saturating_sub(1)..(y + 2).min(h))
                .any(|b| (x.saturating_sub(1)..(x + 2).min(w)).any(|a| cpu[b * w + a] != cpu[i]))
        };
        let off_edge = (0..w * h).filter(|&i| u16::from(cpu[i]) != kit[i] && !edge(i)).count();
        let covered = cpu.iter().filter(|l| **l > 0).count();
        assert!(off_edge * 1000 <= covered, "frame {f}: {off_edge} of {covered} pixels differ off the edges");
        for label in 0..4u8 {
            let count = |v: &dyn Fn(usize) -> bool| (0..w * h).filter(|&i| v(i)).count();
            let (gpu_n, cpu_n) = (count(&|i| kit[i] == u16::from(label)), count(&|i| cpu[i] == label));
            let edges = count(&|i| edge(i) && (cpu[i] == label || kit[i] == u16::from(label)));
            assert!(
                gpu_n.abs_diff(cpu_n) <= edges,
                "frame {f}, label {label}: {gpu_n} pixels, CPU {cpu_n}, edges {edges}"
            );
        }
        let (_, _, ch, kit_rgb) = read(tmp.join("kit_rgb").join(&png));
        let (_, _, _, our_rgb) = read(pngs.join("rgb").join(&png));
        assert_eq!((ch, kit_rgb.len()), (3, our_rgb.len()));
        let mean = kit_rgb.iter().zip(&our_rgb).map(|(a, b)| a.abs_diff(*b) as f64).sum::<f64>() / our_rgb.len() as f64;
        assert!(mean < 1.5, "frame {f}: the RGB video is {mean:.2} levels off the PNGs on average");
    }
    // Without ffmpeg, a clear error and no video, half-written or whole.
    let empty = tmp.join("no_tools");
    std::fs::create_dir_all(&empty).unwrap();
    let bare = tmp.join("render_bare");
    c3d()
        .env("PATH", &empty)
        .arg("render")
        .arg(&sample)
        .arg("--out")
        .arg(&bare)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("ffmpeg was not found").and(predicate::str::contains("--no-video")));
    let left: Vec<_> =
        std::fs::read_dir(&bare).map(|d| d.flatten().map(|e| e.file_name()).collect()).unwrap_or_default();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// `c3d model export-data`: one static row per garment of each sample and
/// one dynamic row per garment and frame, on one body graph; the rest
/// garments rebuild from their offsets within a few millimetres (their
/// registration's own error); a folder that is not a dataset is an error
/// naming the file it lacks, and writes nothing.
fn exports_training_data(dataset: &Path, tmp: &Path) {
    let out = tmp.join("training.npz");
    c3d()
        .args(["model", "export-data"])
        .arg(dataset)
        .arg("--out")
        .arg(&out)
        .args(["--every", "1"])
        .assert()
        .success()
        .stdout(predicate::str::contains("3 samples").and(predicate::str::contains("registration error")));
    let mut npz = c3d::io::npz::Npz::new(std::fs::File::open(&out).unwrap()).unwrap();
    let (mut garments, mut frames) = (0, 0);
    for sample in samples(dataset).keys().filter(|k| k.file_name().is_some_and(|n| n == "info.mat")) {
        let vars = c3d::io::mat::read_mat(dataset.join(sample)).unwrap();
        let get = |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1.clone()).unwrap();
        let c3d::io::mat::MatValue::Struct(outfit) = get("outfit") else { panic!("outfit") };
        let c3d::io::mat::MatValue::Double { dims, .. } = get("poses") else { panic!("poses") };
        garments += outfit.len();
        frames += outfit.len() * dims[1];
    }
    let n = npz.i64("graph_vertices").unwrap().data.len();
    assert!(n > 4000, "{n} graph vertices");
    assert_eq!(npz.f32("offsets").unwrap().shape, [garments, n, 3]);
    assert_eq!(npz.i64("mask").unwrap().shape, [garments, n]);
    assert_eq!(npz.f32("frame_offsets").unwrap().shape, [frames, n, 3]);
    assert_eq!(npz.f32("frame_pose").unwrap().shape, [frames, 72]);
    // DVAE's clip: θ of the frames 9, 6, 3 and 0 back, clamped at the
    // first; its last is the row's own pose, and at a motion's second
    // frame (--every 1) the first three are the first frame's.
    let clip = npz.f32("frame_clip_pose").unwrap();
    assert_eq!(clip.shape, [frames, 4, 72]);
    let pose = npz.f32("frame_pose").unwrap().data;
    let index = npz.i64("frame_index").unwrap().data;
    for row in 0..frames {
        assert_eq!(clip.data[(row * 4 + 3) * 72..(row * 4 + 4) * 72], pose[row * 72..(row + 1) * 72]);
        if index[row] == 1 {
            assert_eq!(clip.data[row * 4 * 72..(row * 4 + 1) * 72], pose[(row - 1) * 72..row * 72]);
        }
    }
    let mask = npz.i64("mask").unwrap().data;
    let kinds = npz.i64("garment").unwrap().data;
    let errors = npz.f32("registration_error_mm").unwrap().data;
    let topology = npz.i64("topology").unwrap().data;
    for (row, (&kind, &e)) in kinds.iter().zip(&errors).enumerate() {
        let covered = mask[row * n..(row + 1) * n].iter().filter(|&&m| m == 1).count();
        assert!(covered > 300, "row {row}: {covered} graph vertices covered");
        // Skirts and dresses register on the skirt topology (the legs
        // bridged), where their panel between the legs is further out.
        let skirt = kind == 3 || kind == 5;
        assert_eq!(topology[row], i64::from(skirt), "row {row} (garment {kind})");
        assert!(e < if skirt { 10.0 } else { 5.0 }, "row {row} (garment {kind}): registration error {e} mm");
    }
    // Tab. 4 for the committed DVAE on these frames, through the CLI: its
    // "all" row is the library's evaluation, beside the body alone.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let (dvae, svae) = (models.join("dvae_decoder.onnx"), models.join("svae_encoder.onnx"));
    let (text, all) =
        model_eval(&["--every".as_ref(), "1".as_ref(), "--svae-encoder".as_ref(), svae.as_os_str()], &dvae, dataset);
    let e = c3d::evaluate::evaluate_dynamic(
        &models.join("dvae_decoder.onnx"),
        &models.join("dvae_encoder.onnx"),
        &models.join("svae_encoder.onnx"),
        Some(&ort_library()),
        dataset,
        1,
    )
    .unwrap();
    let v: Vec<f64> = all.split_whitespace().skip(1).take(5).map(|x| x.parse().unwrap()).collect();
    assert_eq!(v[0] as usize, e.all.0, "{text}");
    assert!((v[1] - e.all.1.surface_mm).abs() < 0.05 && (v[4] - e.body_alone_mm["all"]).abs() < 0.05, "{text}");
    assert!(e.all.0 > 0 && e.all.0 <= frames && e.all.1.surface_mm > 0.0 && e.all.1.mask_iou.is_nan(), "{text}");
    let bad = tmp.join("not-a-dataset");
    std::fs::create_dir_all(&bad).unwrap();
    c3d()
        .args(["model", "export-data"])
        .arg(&bad)
        .arg("--out")
        .arg(tmp.join("x.npz"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not-a-dataset/dataset.json"));
    assert!(!tmp.join("x.npz").exists());
}

/// A sample of `dataset` copied and broken in one of CLOTH3D's conventions
/// at a time (formats.md, "Conventions seen in real samples"): `verify`
/// names each break and fails.
fn verify_finds_each_break_of_cloth3d_conventions(dataset: &Path, tmp: &Path) {
    use c3d::io::mat::MatValue;
    let sample = first_sample(dataset);
    let vars = c3d::io::mat::read_mat(sample.join("info.mat")).unwrap();
    let MatValue::Struct(outfit) = &vars.iter().find(|v| v.0 == "outfit").unwrap().1 else { panic!("outfit") };
    let garment = outfit[0].0.clone();
    type Break = Box<dyn Fn(&Path, &mut Vec<(String, MatValue)>)>;
    let set = |vars: &mut Vec<(String, MatValue)>, name: &str, v: MatValue| {
        vars.iter_mut().find(|x| x.0 == name).unwrap().1 = v;
    };
    let obj = sample.join(format!("{garment}.obj"));
    let mesh = c3d::io::read_obj(&obj).unwrap();
    let g = garment.clone();
    let breaks: Vec<(&str, Break)> = vec![
        ("gender is not an integer", Box::new(move |_, v| set(v, "gender", MatValue::scalar(0.0)))),
        ("outside (-π, π]", Box::new(move |_, v| set(v, "zrot", MatValue::scalar(4.0)))),
        ("the kit's camera", Box::new(move |_, v| set(v, "camLoc", MatValue::row(&[0.0, -4.0, 1.3])))),
        ("not in the PC16's frame", {
            let (mesh, g) = (mesh.clone(), g.clone());
            Box::new(move |dir, _| {
                let r = c3d::glam::Mat3::from_rotation_z(1.2);
                let turned =
                    c3d::TriMesh { positions: mesh.positions.iter().map(|p| r * *p).collect(), ..mesh.clone() };
                c3d::io::write_obj(dir.join(format!("{g}.obj")), &turned).unwrap();
            })
        }),
        ("no per-corner UVs", {
            let (mesh, g) = (mesh.clone(), g.clone());
            Box::new(move |dir, _| {
                let bare = c3d::TriMesh { uvs: Vec::new(), uv_faces: Vec::new(), ..mesh.clone() };
                c3d::io::write_obj(dir.join(format!("{g}.obj")), &bare).unwrap();
            })
        }),
        ("the pattern image does not read", {
            let g = g.clone();
            Box::new(move |dir, v| {
                let _ = std::fs::remove_file(dir.join(format!("{g}.png")));
                let MatValue::Struct(outfit) = &mut v.iter_mut().find(|x| x.0 == "outfit").unwrap().1 else {
                    panic!("outfit")
                };
                let MatValue::Struct(fields) = &mut outfit[0].1 else { panic!("garment") };
                fields.iter_mut().find(|f| f.0 == "texture").unwrap().1 =
                    MatValue::Struct(vec![("type".into(), MatValue::Char("pattern".into()))]);
            })
        }),
    ];
    for (k, (want, apply)) in breaks.iter().enumerate() {
        let root = tmp.join(format!("broken{k}"));
        let dir = root.join("train").join(sample.file_name().unwrap());
        std::fs::create_dir_all(&dir).unwrap();
        for f in std::fs::read_dir(&sample).unwrap().flatten() {
            std::fs::copy(f.path(), dir.join(f.file_name())).unwrap();
        }
        let mut v = vars.clone();
        apply(&dir, &mut v);
        let named: Vec<(&str, MatValue)> = v.iter().map(|(n, x)| (n.as_str(), x.clone())).collect();
        c3d::io::mat::write_mat(dir.join("info.mat"), &named).unwrap();
        c3d().args(["dataset", "verify"]).arg(&root).assert().code(1).stdout(predicate::str::contains(*want));
    }
}

#[test]
fn unreadable_motions_are_skipped_and_named() {
    let tmp = tempfile::tempdir().unwrap();
    let motions = tmp.path().join("motions");
    std::fs::create_dir_all(&motions).unwrap();
    let bad = motions.join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  CHANNELS 1 Wobble\n").unwrap();
    // Only unreadable motions: refused, naming the folder; the manifest
    // names the file and why.
    let out = tmp.path().join("out");
    c3d()
        .args(["dataset", "generate", "--out"])
        .arg(&out)
        .arg("--motions")
        .arg(&motions)
        .args(["--sequences", "1", "--frames", "2", "--quiet"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("no readable .npz or .bvh motion"));
    let text = std::fs::read_to_string(out.join("manifest.jsonl")).unwrap();
    let line: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(line["status"], "skipped");
    assert_eq!(line["file"], bad.to_str().unwrap());
    assert!(line["reason"].as_str().unwrap().contains("unknown channel"), "{line}");
    // verify on a folder with no samples fails.
    c3d().args(["dataset", "verify"]).arg(&out).assert().failure().stdout(predicate::str::contains("no samples"));
    // Bad flags are usage errors.
    c3d().args(["dataset", "generate", "--shard", "2/2"]).assert().code(2);
}

/// `--static` (issue 13): one frame per sample, the outfit draped in the
/// rest pose after the shape transition, the body held still; it draws
/// the same bodies and outfits as the dynamic run of its seed, and
/// verify and export-data take it as any dataset.
/// `dataset generate --renders`: each sample is rendered inside its atomic
/// folder (the videos under the sample's own name, not the temporary
/// folder's), and the dataset still verifies.
#[test]
fn renders_each_sample_inside_its_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    c3d()
        .args(["dataset", "generate", "--static", "--sequences", "1", "--seed", "5", "--quiet"])
        .args(["--renders", "segm,rgb,depth", "--out"])
        .arg(&out)
        .assert()
        .success();
    let sample = first_sample(&out);
    let name = sample.file_name().unwrap().to_string_lossy().into_owned();
    let mut files: Vec<String> =
        std::fs::read_dir(&sample).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    files.sort();
    for want in
        [format!("{name}.mkv"), format!("{name}_segm.mkv"), "depth".into(), "depth_view".into(), "render.json".into()]
    {
        assert!(files.contains(&want), "{want} missing from {files:?}");
    }
    assert!(files.iter().all(|f| !f.starts_with('.')), "temporary files left: {files:?}");
    assert!(sample.join("depth/0001.png").is_file());
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(sample.join("render.json")).unwrap()).unwrap();
    assert_eq!(json["modes"], serde_json::json!(["rgb", "segm", "depth"]));
    assert_eq!(json["labels"][0], serde_json::json!(["Body", 1]));
    c3d().args(["dataset", "verify"]).arg(&out).assert().success();
    // verify checks what render.json lists.
    std::fs::remove_file(sample.join("depth/0001.png")).unwrap();
    std::fs::write(sample.join(format!("{name}_segm.mkv")), b"").unwrap();
    c3d().args(["dataset", "verify"]).arg(&out).assert().code(1).stdout(
        predicate::str::contains("0 PNGs for 1 rendered frames").and(predicate::str::contains("missing or empty")),
    );
    let record: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(record["plan"]["renders"], serde_json::json!(["rgb", "segm", "depth"]));
    // An unknown mode is refused before anything is made.
    let bad = tmp.path().join("bad");
    c3d()
        .args(["dataset", "generate", "--sequences", "1", "--renders", "rgb,albedo", "--out"])
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown render mode \"albedo\""));
    assert!(!bad.exists());
}

#[test]
fn static_samples_hold_the_rest_pose() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("static");
    c3d()
        .args(["dataset", "generate", "--static", "--sequences", "1", "--seed", "5", "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let sample = first_sample(&out);
    assert_eq!(sample.file_name().unwrap(), "rest00000_s0");
    let vars = c3d::io::mat::read_mat(sample.join("info.mat")).unwrap();
    let get = |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1.clone()).unwrap();
    let c3d::io::mat::MatValue::Double { dims, data } = get("poses") else { panic!("poses") };
    assert_eq!(dims, [72, 1]);
    let rest: Vec<f64> = c3d::motion::rest_pose().iter().flat_map(|v| v.to_array()).map(f64::from).collect();
    let off = data.iter().zip(&rest).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(off < 1e-6, "poses differ from the rest pose by {off}");
    // The same body as the dynamic draw of slot 0 at seed 5.
    let c3d::io::mat::MatValue::Double { data: shape, .. } = get("shape") else { panic!("shape") };
    let plan = c3d::dataset::Plan {
        seed: 5,
        sequences: 1,
        frames: 300,
        motions: None,
        substeps: c3d::sim::solver::Config::default().substeps,
        cg_iterations: c3d::sim::solver::Config::default().cg_iterations,
        body_models: None,
        still: false,
        renders: Vec::new(),
    };
    let dynamic = c3d::dataset::draw_builtin(&plan, 0, 0);
    let drawn: Vec<f64> = dynamic.shape.iter().map(|&b| f64::from(b)).collect();
    assert!(shape.iter().zip(&drawn).all(|(a, b)| (a - b).abs() < 1e-6), "{shape:?} vs {drawn:?}");
    let (_, again) = c3d::dataset::redraw(&out, 0, 0).unwrap();
    assert_eq!((again.outfit.seed, again.gender), (dynamic.outfit.seed, dynamic.gender));
    assert!(matches!(&dynamic.motion, c3d::dataset::MotionSource::Builtin { name, .. } if name != "rest"));
    // One settled frame per garment.
    let quality = read_json(&sample.join("quality.json"));
    let frames = quality["quality"].as_array().unwrap();
    assert_eq!(frames.len(), 1);
    // Settled: under 1 mJ, as if an outfit of half a kilogram moved at
    // 6 cm/s. (Its fastest vertex is not a measure: where the outer
    // garment rests on the inner one, a few vertices jitter at 0.2–0.6 m/s
    // on a still body, with 0.01–0.07 mJ in all, for seconds on end.)
    let energy = frames[0]["kinetic_energy"].as_f64().unwrap();
    assert!(energy < 1e-3, "kinetic energy {energy} J");
    for e in std::fs::read_dir(&sample).unwrap().flatten() {
        if e.path().extension().is_some_and(|x| x == "pc16") {
            assert_eq!(c3d::io::PointCache::read(e.path()).unwrap().samples(), 1, "{}", e.path().display());
        }
    }
    let json = read_json(&out.join("dataset.json"));
    assert_eq!(json["plan"]["static"], true, "{json}");
    c3d().args(["dataset", "verify"]).arg(&out).assert().success().stdout(predicate::str::contains("0 problems"));
    c3d().args(["model", "export-data"]).arg(&out).arg("--out").arg(tmp.path().join("static.npz")).assert().success();
    // The committed SVAE evaluates on it (Tab. 3: one row per garment, all
    // measures finite) and generates a garment that follows a walk, which
    // export gltf reads as a sample.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/svae_decoder.onnx");
    let (text, all) = model_eval(&[], &model, &out);
    let v: Vec<f64> = all.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
    assert!(
        v.len() == 6 && v[0] >= 1.0 && v[1..].iter().all(|x| x.is_finite()) && (0.0..=1.0).contains(&v[3]),
        "{text}"
    );
    let gen = tmp.path().join("gen");
    c3d()
        .env("ORT_DYLIB_PATH", ort_library())
        .args(["model", "generate", "--seed", "2", "--motion", "walk", "--frames", "3", "--model"])
        .arg(&model)
        .arg("--out")
        .arg(&gen)
        .assert()
        .success()
        .stdout(predicate::str::contains("3 frames"));
    c3d().args(["export", "gltf"]).arg(&gen).arg("--out").arg(tmp.path().join("gen.glb")).assert().success();
    // On the skirt topology (skirts and dresses), recorded as such.
    let skirt = tmp.path().join("skirt");
    c3d()
        .env("ORT_DYLIB_PATH", ort_library())
        .args(["model", "generate", "--seed", "2", "--topology", "skirt", "--model"])
        .arg(&model)
        .arg("--out")
        .arg(&skirt)
        .assert()
        .success();
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(skirt.join("generated.json")).unwrap()).unwrap();
    assert_eq!(record["topology"], "skirt", "{record}");
    // Without ONNX Runtime: one line naming the variable, nothing written.
    c3d()
        .env_remove("ORT_DYLIB_PATH")
        .args(["model", "generate", "--model"])
        .arg(&model)
        .arg("--out")
        .arg(tmp.path().join("none"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("ORT_DYLIB_PATH is not set"));
    assert!(!tmp.path().join("none").exists());
    // A static run holds the rest pose, so it takes no motions.
    c3d()
        .args(["dataset", "generate", "--static", "--motions", "x", "--out"])
        .arg(tmp.path().join("no"))
        .assert()
        .code(2);
}

/// `c3d model eval --model MODEL --data DATA` with `extra` options, which
/// must succeed: its output, and the table's "all" row.
fn model_eval(extra: &[&std::ffi::OsStr], model: &Path, data: &Path) -> (String, String) {
    let out = c3d()
        .env("ORT_DYLIB_PATH", ort_library())
        .args(["model", "eval"])
        .args(extra)
        .arg("--model")
        .arg(model)
        .arg("--data")
        .arg(data)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let all = text.lines().find(|l| l.starts_with("all ")).unwrap_or_else(|| panic!("{text}")).to_string();
    (text, all)
}

/// ONNX Runtime's library: `ORT_DYLIB_PATH`, else the onnxruntime wheel in
/// the venv that `tools/test.sh` makes.
fn ort_library() -> PathBuf {
    c3d::model::env_or_venv_library(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv"))
        .expect("no ONNX Runtime: set ORT_DYLIB_PATH or run tools/test.sh")
}

/// `--cg-iterations` is a dataset setting like `--steps-per-frame`: it
/// reaches the solver (the sample differs from the default's), each
/// sample's info.json and the dataset's record keep it, a resume at another
/// cap is refused, and a record from before the setting existed reads as
/// the solver's default.
#[test]
fn the_cg_cap_is_a_dataset_setting() {
    let tmp = tempfile::tempdir().unwrap();
    let args = ["--sequences", "1", "--frames", "1", "--seed", "5", "--quiet"];
    let make = |out: &Path, extra: &[&str]| {
        c3d().args(["dataset", "generate", "--out"]).arg(out).args(args).args(extra).assert()
    };
    let (k4, k8) = (tmp.path().join("k4"), tmp.path().join("k8"));
    make(&k4, &["--cg-iterations", "4"]).success();
    make(&k8, &[]).success();
    let default = c3d::sim::solver::Config::default().cg_iterations;
    assert_ne!(default, 4);
    let (s4, s8) = (first_sample(&k4), first_sample(&k8));
    assert_eq!(s4.file_name(), s8.file_name(), "the same draw");
    assert_eq!(read_json(&s4.join("info.json"))["cg_iterations"], 4);
    assert_eq!(read_json(&s8.join("info.json"))["cg_iterations"], default);
    assert_eq!(read_json(&k4.join("dataset.json"))["plan"]["cg_iterations"], 4);
    let garment = std::fs::read_dir(&s4)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "pc16"))
        .expect("a PC16");
    let other = s8.join(garment.file_name().unwrap());
    assert_ne!(std::fs::read(&garment).unwrap(), std::fs::read(other).unwrap(), "the cap reached the solver");

    make(&k4, &["--resume"]).failure().stderr(predicate::str::contains("made with other settings"));
    // The record as c3d wrote it before the setting: no cg_iterations.
    let record = k8.join("dataset.json");
    let mut old = read_json(&record);
    old["plan"].as_object_mut().unwrap().remove("cg_iterations");
    std::fs::write(&record, serde_json::to_string_pretty(&old).unwrap()).unwrap();
    make(&k8, &["--resume"]).success().stdout(predicate::str::contains("made 0 samples"));
}
