//! Drives the real `c3d` binary: output, exit codes, one-line errors.

use std::path::{Path, PathBuf};
use std::process::Stdio;

use assert_cmd::Command;
use c3d::glam::Vec3;
use c3d::io::PointCache;
use predicates::prelude::*;

fn c3d() -> Command {
    let mut c = Command::cargo_bin("c3d").unwrap();
    c.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    c
}

/// A cache of `points` points over `samples` frames with values up to `scale`.
fn write_cache(path: &Path, points: usize, samples: usize, scale: f32) -> PointCache {
    let data = (0..points * samples)
        .map(|i| {
            let t = i as f32 * 0.618;
            Vec3::new(t.sin(), t.cos(), (2.0 * t).sin()) * scale
        })
        .collect();
    let c = PointCache::from_frames(points, data).unwrap();
    c.write(path).unwrap();
    c
}

/// The command failed with exactly one `error: <path>: …` line and no panic.
fn one_line_error(path: &Path, reason: &str) -> impl Predicate<str> {
    let prefix = format!("error: {}: ", path.display());
    let reason = reason.to_string();
    predicate::function(move |s: &str| {
        s.lines().count() == 1 && s.starts_with(&prefix) && s.contains(&reason) && !s.contains("panicked")
    })
}

#[test]
fn demo_writes_obj_and_pc16_and_inspects_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    c3d().args(["pc16", "demo"]).arg(&out).assert().success().stdout(
        predicate::str::contains("points       1681")
            .and(predicate::str::contains("samples      60"))
            .and(predicate::str::contains("size         605192 bytes (expected 605192)")),
    );
    let mesh = c3d::io::read_obj(out.join("Sheet.obj")).unwrap();
    let cache = PointCache::read(out.join("Sheet.pc16")).unwrap();
    assert_eq!(mesh.positions.len(), cache.points());
}

#[test]
fn inspect_json_reports_header_range_and_bound() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.pc16");
    write_cache(&f, 5, 3, 1.5);
    let out = c3d().args(["pc16", "inspect", "--json"]).arg(&f).assert().success().get_output().stdout.clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["format"], "pc16");
    assert_eq!((v["points"].as_u64(), v["samples"].as_u64(), v["version"].as_i64()), (Some(5), Some(3), Some(1)));
    assert_eq!(v["expected_bytes"], 32 + 5 * 3 * 6);
    assert_eq!(v["actual_bytes"], v["expected_bytes"]);
    assert!(v["max_abs"].as_f64().unwrap() <= 1.5);
    assert_eq!(v["f16_error_bound"].as_f64().unwrap(), 2f64.powi(-11));
    assert_eq!(v["within_safe_range"], true);
    assert_eq!(v["min"].as_array().unwrap().len(), 3);
}

#[test]
fn inspect_warns_outside_safe_range_and_reads_pc2() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("world.pc2");
    write_cache(&f, 4, 2, 3.0);
    c3d()
        .args(["pc16", "inspect"])
        .arg(&f)
        .assert()
        .success()
        .stdout(predicate::str::contains("PC2 (f32)").and(predicate::str::contains("warning: values leave [-2, 2]")));
}

#[test]
fn convert_round_trip_reports_error_within_bound() {
    let dir = tempfile::tempdir().unwrap();
    let (pc2, pc16, back) = (dir.path().join("a.pc2"), dir.path().join("a.pc16"), dir.path().join("b.pc2"));
    let original = write_cache(&pc2, 50, 4, 1.0);
    let out = c3d().args(["pc16", "convert"]).arg(&pc2).arg(&pc16).assert().success().get_output().stdout.clone();
    let text = String::from_utf8(out).unwrap();
    let err: f32 = text.lines().last().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
    assert!(err > 0.0 && err <= 2f32.powi(-11), "{text}");
    c3d().args(["pc16", "convert"]).arg(&pc16).arg(&back).assert().success().stdout(predicate::str::ends_with("0e0\n"));
    let restored = PointCache::read(&back).unwrap();
    assert_eq!(restored.points(), original.points());
}

#[test]
fn convert_refuses_values_beyond_f16_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (pc2, pc16) = (dir.path().join("big.pc2"), dir.path().join("big.pc16"));
    write_cache(&pc2, 3, 2, 1e5);
    c3d()
        .args(["pc16", "convert"])
        .arg(&pc2)
        .arg(&pc16)
        .assert()
        .code(2)
        .stderr(one_line_error(&pc16, "beyond f16's finite range"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no output or temp file left");
}

#[test]
fn diff_exit_codes_follow_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.pc2"), dir.path().join("b.pc16"));
    write_cache(&a, 20, 3, 1.0);
    c3d().args(["pc16", "convert"]).arg(&a).arg(&b).assert().success();
    c3d().args(["pc16", "diff"]).arg(&a).arg(&a).assert().success().stdout(predicate::str::contains("  all "));
    c3d().args(["pc16", "diff"]).arg(&a).arg(&b).assert().code(1).stderr(one_line_error(&b, "differs from"));
    c3d().args(["pc16", "diff", "--tol", "0.001"]).arg(&a).arg(&b).assert().success();
    let out = c3d().args(["pc16", "diff", "--json"]).arg(&a).arg(&b).assert().code(1).get_output().stdout.clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["frames"].as_array().unwrap().len(), 3);
    assert!(v["max"].as_f64().unwrap() > 0.0 && v["differ"] == true);

    let c = dir.path().join("c.pc2");
    write_cache(&c, 21, 3, 1.0);
    c3d().args(["pc16", "diff"]).arg(&a).arg(&c).assert().code(2).stderr(one_line_error(&c, "vertex count mismatch"));
}

#[test]
fn malformed_files_get_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.pc16");
    write_cache(&good, 10, 2, 1.0);
    let bytes = std::fs::read(&good).unwrap();
    let case = |name: &str, data: &[u8], reason: &str| {
        let p: PathBuf = dir.path().join(name);
        std::fs::write(&p, data).unwrap();
        c3d().args(["pc16", "inspect"]).arg(&p).assert().code(2).stderr(one_line_error(&p, reason));
    };
    case("cut.pc16", &bytes[..bytes.len() - 7], "truncated payload");
    case("short.pc16", &bytes[..10], "truncated header");
    let mut bad = bytes.clone();
    bad[0] = b'X';
    case("sig.pc16", &bad, "bad signature");
    let mut neg = bytes.clone();
    neg[16..20].copy_from_slice(&(-1i32).to_le_bytes());
    case("neg.pc16", &neg, "negative point count");
    case("mislabelled.pc2", &bytes, "fits a PC16 (f16) payload");
    let mut long = bytes.clone();
    long.extend([0u8; 5]);
    case("long.pc16", &long, "matches neither precision");
    case("a.txt", &bytes, "unknown point-cache extension");
    let missing = dir.path().join("missing.pc16");
    c3d().args(["pc16", "inspect"]).arg(&missing).assert().code(2).stderr(one_line_error(&missing, ""));
    // Garbage of every length up to 100 bytes: errors, never panics.
    for n in 0..100 {
        let garbage: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
        let p = dir.path().join(format!("g{n}.pc2"));
        std::fs::write(&p, &garbage).unwrap();
        c3d().args(["pc16", "inspect"]).arg(&p).assert().code(2).stderr(one_line_error(&p, ""));
    }
}

#[test]
fn usage_errors_exit_2_and_help_has_examples() {
    c3d().args(["pc16", "inspect"]).assert().code(2);
    c3d().args(["pc16", "frobnicate"]).assert().code(2);
    c3d().args(["pc16", "diff", "a.pc2", "b.pc2", "--tol", "-1"]).assert().code(2);
    for sub in ["inspect", "convert", "diff", "demo"] {
        c3d().args(["pc16", sub, "--help"]).assert().success().stdout(predicate::str::contains("Example"));
    }
    for args in
        [&["device"][..], &["body"], &["simulate"], &["motion", "list"], &["motion", "show"], &["motion", "export"]]
    {
        c3d().args(args).arg("--help").assert().success().stdout(predicate::str::contains("Example"));
    }
}

#[test]
fn closed_stdout_is_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.pc2");
    write_cache(&a, 10, 20_000, 1.0);
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("c3d"))
        .args(["pc16", "diff"])
        .arg(&a)
        .arg(&a)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn device_reports_the_adapter() {
    c3d().arg("device").assert().success().stdout(predicate::str::starts_with("adapter: "));
    let out = c3d().args(["device", "--json"]).assert().success().get_output().stdout.clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert!(v["name"].as_str().is_some_and(|n| !n.is_empty()));
}

#[test]
fn body_writes_a_standing_obj_and_a_posed_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (rest, walk) = (dir.path().join("rest.obj"), dir.path().join("walk.obj"));
    c3d().args(["body", "--gender", "male", "--shape", "1,-0.5", "--out"]).arg(&rest).assert().success().stdout(
        predicate::str::contains("male, rest pose, 13380 vertices").and(predicate::str::contains("feet at z = 0.000")),
    );
    let mesh = c3d::io::read_obj(&rest).unwrap();
    assert_eq!((mesh.positions.len(), mesh.faces.len()), (13_380, 26_756));
    c3d()
        .args(["body", "--motion", "walk", "--frame", "30", "--out"])
        .arg(&walk)
        .assert()
        .success()
        .stdout(predicate::str::contains("walk frame 30 of 301").and(predicate::str::contains("self-collision:")));
    let posed = c3d::io::read_obj(&walk).unwrap();
    let moved =
        posed.positions.iter().zip(&c3d::io::read_obj(&rest).unwrap().positions).any(|(a, b)| a.distance(*b) > 0.1);
    assert!(moved);
}

#[test]
fn body_and_motion_bad_input_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.obj");
    let fails = |args: &[&str], reason: &str| {
        let a = c3d().args(args).arg("--out").arg(&out).assert().code(2);
        let err = String::from_utf8(a.get_output().stderr.clone()).unwrap();
        assert!(err.lines().count() == 1 && err.starts_with("error: ") && err.contains(reason), "{err}");
    };
    fails(&["body", "--shape", "1,2,3,4,5,6,7,8,9,10,11"], "--shape: 11 values");
    fails(&["body", "--motion", "moonwalk"], "unknown motion \"moonwalk\"; built-in motions: walk");
    fails(&["body", "--motion", "walk", "--frame", "999"], "frame 999 out of range");
    fails(&["body", "--motion", "walk", "--speed", "9"], "speed 9 is outside");
    let npz = dir.path().join("bad.npz");
    std::fs::write(&npz, b"not a zip").unwrap();
    fails(&["body", "--body-model", npz.to_str().unwrap()], &format!("{}: not an npz", npz.display()));
    fails(&["body", "--motion", npz.to_str().unwrap()], &format!("{}: not an npz", npz.display()));
    let bvh = dir.path().join("bad.bvh");
    std::fs::write(&bvh, "HIERARCHY\nROOT Hips\n{\n  CHANNELS 1 Wobble\n").unwrap();
    fails(&["body", "--motion", bvh.to_str().unwrap()], &format!("{}: line 4: unknown channel", bvh.display()));
    assert!(!out.exists(), "nothing written on error");
    c3d().args(["body", "--gender", "robot", "--out"]).arg(&out).assert().code(2);
}

#[test]
fn motion_list_show_and_export() {
    let out = c3d().args(["motion", "list"]).assert().success().get_output().stdout.clone();
    let text = String::from_utf8(out).unwrap();
    for name in ["walk", "run", "jump", "turn", "wave", "squat", "arms_raise", "dance"] {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name} missing from\n{text}");
    }
    c3d().args(["motion", "show", "jump", "--seconds", "2"]).assert().success().stdout(
        predicate::str::contains("frames    61 at 30 fps (2.00 s)")
            .and(predicate::str::contains("left_knee"))
            .and(predicate::str::contains("self-collision (female):")),
    );
    let dir = tempfile::tempdir().unwrap();
    let pc2 = dir.path().join("walk.pc2");
    c3d().args(["motion", "export", "walk", "--seconds", "1", "--out"]).arg(&pc2).assert().success();
    let cache = PointCache::read(&pc2).unwrap();
    let obj = c3d::io::read_obj(dir.path().join("walk.obj")).unwrap();
    assert_eq!((cache.points(), cache.samples()), (obj.positions.len(), 31));
    let pc16 = dir.path().join("walk.pc16");
    c3d()
        .args(["motion", "export", "walk", "--seconds", "3", "--out"])
        .arg(&pc16)
        .assert()
        .success()
        .stdout(predicate::str::contains("warning: world positions"));
}

/// `--backend auto` runs the CPU twin where the only adapter is software
/// (lavapipe: the twin is about 3x faster there), and the GPU elsewhere.
#[test]
fn auto_backend_skips_a_software_adapter() {
    let out = c3d().args(["device", "--json"]).assert().success().get_output().stdout.clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let software = v["device_type"] == "Cpu";
    let dir = tempfile::tempdir().unwrap();
    let run = c3d()
        .args(["simulate", "--frames", "1", "--steps-per-frame", "2", "--out"])
        .arg(dir.path().join("s"))
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&run.get_output().stdout).to_string();
    if software {
        assert!(stdout.contains("is software; the CPU twin is faster") && stdout.contains("backend: cpu"), "{stdout}");
    } else {
        assert!(stdout.starts_with("adapter: "), "{stdout}");
    }
}

/// `--record-transitions` records from the first simulated frame (the pose
/// transition here), the body's cache beside the garment's, frame for frame.
#[test]
fn simulate_can_record_the_transitions() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sample");
    c3d()
        .args(["simulate", "--frames", "4", "--steps-per-frame", "10", "--record-transitions", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("simulated 4 frames (4 recorded)"));
    let cache = PointCache::read(out.join("Skirt.pc16")).unwrap();
    let body = PointCache::read(out.join("Body.pc16")).unwrap();
    assert_eq!((cache.samples(), body.samples()), (4, 4));
    let q: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("quality.json")).unwrap()).unwrap();
    // The first recorded frame is the skirt barely moved from rest.
    let p99 = q["quality"][0]["garments"][0]["p99_strain"].as_f64().unwrap();
    assert!(p99 < 0.05, "frame 0's p99 strain {p99}");
}

#[test]
fn simulate_writes_a_sample_blender_can_load() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sample");
    c3d()
        .args([
            "simulate",
            "--fabric",
            "denim",
            "--frames",
            "3",
            "--steps-per-frame",
            "10",
            "--backend",
            "gpu",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("adapter: ").and(predicate::str::contains("simulated 33 frames (3 recorded)")),
        );
    let garment = c3d::io::read_obj(out.join("Skirt.obj")).unwrap();
    let cache = PointCache::read(out.join("Skirt.pc16")).unwrap();
    assert_eq!((cache.points(), cache.samples()), (garment.positions.len(), 3));
    let body = PointCache::read(out.join("Body.pc16")).unwrap();
    assert_eq!(body.points(), c3d::io::read_obj(out.join("Body.obj")).unwrap().positions.len());
    let q: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("quality.json")).unwrap()).unwrap();
    assert_eq!(q["quality"].as_array().unwrap().len(), 3);
    assert!(q["quality"][0]["max_strain"].as_f64().is_some() && q["quality"][0]["inside_body"].as_u64().is_some());
    // Relative to the root joint: inside f16's safe range.
    assert!(c3d::io::Range::of(cache.positions()).max_abs < 2.0);
    // Blender's route: PC16 -> PC2.
    c3d().args(["pc16", "convert"]).arg(out.join("Skirt.pc16")).arg(out.join("Skirt.pc2")).assert().success();
    // An existing, non-empty output is refused.
    c3d()
        .args(["simulate", "--frames", "1", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not empty"));
}

#[test]
fn simulate_bad_input_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let e =
        c3d().args(["simulate", "--fabric", "tweed", "--out"]).arg(&out).assert().code(2).get_output().stderr.clone();
    let e = String::from_utf8(e).unwrap();
    assert!(e.lines().count() == 1 && e.contains("unknown fabric \"tweed\"; fabrics: cotton, denim"), "{e}");
    let toml = dir.path().join("bad.toml");
    std::fs::write(
        &toml,
        "name = \"x\"\ndensity = -1\nstretch = 10\nbending = 0\ndamping = 0\ndrag = 0\nfriction = 0\n",
    )
    .unwrap();
    c3d()
        .args(["simulate", "--fabric-file"])
        .arg(&toml)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(one_line_error(&toml, "density must be positive"));
    let obj = dir.path().join("c.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let pc2 = dir.path().join("c.pc2");
    PointCache::from_frames(4, vec![Vec3::ZERO; 8]).unwrap().write(&pc2).unwrap();
    let e = c3d()
        .args(["simulate", "--garment-obj"])
        .arg(&obj)
        .arg("--collider-obj")
        .arg(&obj)
        .arg("--collider-cache")
        .arg(&pc2)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    assert!(String::from_utf8(e).unwrap().contains("vertex count mismatch: 4 points"));
    assert!(!out.exists());
}

/// `c3d outfit sample` writes rest-pose OBJs and outfit.json; the same seed
/// gives the same bytes; `c3d outfit templates` writes the four templates.
#[test]
fn outfit_sample_is_deterministic_and_templates_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for out in [&a, &b] {
        c3d().args(["outfit", "sample", "--seed", "1", "--out"]).arg(out).assert().success();
    }
    let mut names: Vec<String> =
        std::fs::read_dir(&a).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert!(names.contains(&"outfit.json".to_string()), "{names:?}");
    assert!(names.iter().any(|n| n.ends_with(".obj")), "{names:?}");
    for n in &names {
        assert_eq!(std::fs::read(a.join(n)).unwrap(), std::fs::read(b.join(n)).unwrap(), "{n} differs");
    }
    // `c3d simulate --outfit` writes the same rest garments, in the same
    // frame (relative to the rest body's root joint), as `outfit sample`.
    let sim = dir.path().join("sim");
    c3d()
        .args(["simulate", "--frames", "1", "--steps-per-frame", "2", "--outfit"])
        .arg(&a)
        .arg("--out")
        .arg(&sim)
        .assert()
        .success();
    for n in names.iter().filter(|n| n.ends_with(".obj")) {
        let (x, y) = (c3d::io::read_obj(a.join(n)).unwrap(), c3d::io::read_obj(sim.join(n)).unwrap());
        assert_eq!((x.faces.len(), x.uv_faces.len()), (y.faces.len(), y.uv_faces.len()), "{n}");
        let off = x.positions.iter().zip(&y.positions).map(|(p, q)| p.distance(*q)).fold(0.0f32, f32::max);
        assert!(off < 1e-5, "{n}: {off} m apart");
        let centre = x.positions.iter().sum::<Vec3>() / x.positions.len() as f32;
        assert!(centre.length() < 0.6, "{n}: relative to the root joint, not the world ({centre})");
    }
    c3d()
        .args(["outfit", "sample", "--tightness", "3,0", "--out"])
        .arg(dir.path().join("c"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("--tightness"));
    let t = dir.path().join("t");
    c3d().args(["outfit", "templates", "--out"]).arg(&t).assert().success();
    for g in ["Tshirt", "Top", "Trousers", "Skirt"] {
        assert!(t.join(format!("{g}.obj")).exists(), "{g}.obj");
    }
}
