//! PC2/PC16 through files and the facade: round trips, streaming, random
//! access, corruption, atomicity.

use std::path::Path;

use c3d::glam::Vec3;
use c3d::io::{f16_error_bound, ErrorKind, PointCache, PointCacheReader, PointCacheWriter, Precision, Range};
use proptest::prelude::*;

/// A cache of 1..40 points and 0..8 samples with values in [-lim, lim].
fn cache(lim: f32) -> impl Strategy<Value = PointCache> {
    (1usize..40, 0usize..8).prop_flat_map(move |(points, samples)| {
        prop::collection::vec(prop::array::uniform3(-lim..=lim), points * samples)
            .prop_map(move |v| PointCache::from_frames(points, v.into_iter().map(Vec3::from_array).collect()).unwrap())
    })
}

fn f16_round(v: Vec3) -> Vec3 {
    Vec3::from_array(v.to_array().map(|c| half::f16::from_f32(c).to_f32()))
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn f32_round_trip_is_exact(c in cache(1000.0)) {
        let back = PointCache::decode(&c.encode(Precision::F32).unwrap(), Precision::F32).unwrap();
        prop_assert_eq!(back, c);
    }

    #[test]
    fn f16_round_trip_is_rounding_within_bound(c in cache(2.0)) {
        let bytes = c.encode(Precision::F16).unwrap();
        let back = PointCache::decode(&bytes, Precision::F16).unwrap();
        prop_assert_eq!(back.encode(Precision::F16).unwrap(), bytes, "f16 re-encode is stable");
        let bound = f16_error_bound(Range::of(c.positions()).max_abs);
        for (p, q) in c.positions().iter().zip(back.positions()) {
            prop_assert_eq!(*q, f16_round(*p));
            prop_assert!((*p - *q).abs().max_element() <= bound);
        }
    }

    #[test]
    fn conversion_error_within_2_pow_minus_11_on_unit_interval(c in cache(1.0)) {
        let back = PointCache::decode(&c.encode(Precision::F16).unwrap(), Precision::F16).unwrap();
        let worst = c.positions().iter().zip(back.positions())
            .fold(0.0f32, |m, (p, q)| m.max((*p - *q).abs().max_element()));
        prop_assert!(worst <= 2f32.powi(-11), "worst {worst}");
    }

    #[test]
    fn files_streaming_and_random_access_agree(c in cache(2.0), chunk in 1usize..4) {
        let dir = tempfile::tempdir().unwrap();
        for precision in [Precision::F32, Precision::F16] {
            let whole = dir.path().join(format!("whole.{}", precision.extension()));
            let streamed = dir.path().join(format!("streamed.{}", precision.extension()));
            c.write(&whole).unwrap();
            let mut w = PointCacheWriter::create(&streamed, c.points()).unwrap();
            for frames in c.positions().chunks(chunk * c.points()) {
                w.append(frames).unwrap();
            }
            prop_assert_eq!(w.finish().unwrap().samples as usize, c.samples());
            prop_assert_eq!(std::fs::read(&whole).unwrap(), std::fs::read(&streamed).unwrap());

            let all = PointCache::read(&whole).unwrap();
            let mut r = PointCacheReader::open(&whole).unwrap();
            for k in 0..c.samples() {
                prop_assert_eq!(r.read_frame(k).unwrap(), all.frame(k).unwrap().to_vec());
            }
            prop_assert!(r.read_frame(c.samples()).is_err());
        }
        let mut names = leftovers(dir.path());
        names.sort();
        prop_assert_eq!(names, ["streamed.pc16", "streamed.pc2", "whole.pc16", "whole.pc2"]);
    }

    /// Random corruption and truncation give errors or valid caches, never a panic.
    #[test]
    fn corruption_never_panics(
        c in cache(2.0),
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        for precision in [Precision::F32, Precision::F16] {
            let mut bytes = c.encode(precision).unwrap();
            for (at, value) in &flips {
                let i = at.index(bytes.len());
                bytes[i] = *value;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            if let Ok(back) = PointCache::decode(&bytes, precision) {
                prop_assert_eq!(back.header().unwrap().file_size(precision), bytes.len() as u64);
            }
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join(format!("x.{}", precision.extension()));
            std::fs::write(&path, &bytes).unwrap();
            if let Ok(mut r) = PointCacheReader::open(&path) {
                for k in 0..=r.header().samples as usize {
                    let _ = r.read_frame(k);
                }
            }
            if let Ok(mut w) = PointCacheWriter::append_to(&path) {
                let _ = w.append(&vec![Vec3::ONE; c.points()]);
            }
        }
    }
}

#[test]
fn errors_name_the_file_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let c = PointCache::from_frames(3, vec![Vec3::splat(0.5); 6]).unwrap();
    let good = dir.path().join("good.pc16");
    c.write(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();

    let cut = dir.path().join("cut.pc16");
    std::fs::write(&cut, &bytes[..bytes.len() - 1]).unwrap();
    let e = PointCache::read(&cut).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: truncated payload", cut.display())), "{e}");

    let renamed = dir.path().join("renamed.pc2");
    std::fs::copy(&good, &renamed).unwrap();
    let e = PointCache::read(&renamed).unwrap_err().to_string();
    assert!(e.contains("fits a PC16 (f16) payload"), "{e}");

    let e = PointCache::read(dir.path().join("a.txt")).unwrap_err().to_string();
    assert!(e.contains("unknown point-cache extension"), "{e}");
    let e = PointCache::read(dir.path().join("missing.pc16")).unwrap_err().to_string();
    assert!(e.contains("missing.pc16: "), "{e}");
}

#[test]
fn append_checks_counts_and_values_and_leaves_file_intact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("anim.pc16");
    PointCache::from_frames(2, vec![Vec3::ZERO; 4]).unwrap().write(&path).unwrap();
    let before = std::fs::read(&path).unwrap();

    let mut w = PointCacheWriter::append_to(&path).unwrap();
    assert!(matches!(w.append(&[Vec3::ZERO; 3]).unwrap_err().kind, ErrorKind::PartialFrame { got: 3, points: 2 }));
    let e = w.append(&[Vec3::ZERO, Vec3::new(0.0, f32::NAN, 0.0)]).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::NonFiniteValue { frame: 2, vertex: 1, .. }), "{e}");
    let e = w.append(&[Vec3::ZERO, Vec3::splat(1e6)]).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::F16Overflow { frame: 2, vertex: 1, .. }), "{e}");
    drop(w);
    assert_eq!(std::fs::read(&path).unwrap(), before);

    let mut w = PointCacheWriter::append_to(&path).unwrap();
    w.append(&[Vec3::ONE, Vec3::ONE]).unwrap();
    assert_eq!(w.finish().unwrap().samples, 3);
    let c = PointCache::read(&path).unwrap();
    assert_eq!(c.frame(2).unwrap(), &[Vec3::ONE, Vec3::ONE]);
}

#[test]
fn failed_writes_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let bad = PointCache::from_frames(1, vec![Vec3::new(f32::INFINITY, 0.0, 0.0)]).unwrap();
    assert!(bad.write(dir.path().join("bad.pc2")).is_err());
    let w = PointCacheWriter::create(dir.path().join("abandoned.pc16"), 10).unwrap();
    assert_eq!(leftovers(dir.path()).len(), 1, "the temp file exists while writing");
    drop(w);
    assert!(leftovers(dir.path()).is_empty(), "{:?}", leftovers(dir.path()));
}

#[test]
fn obj_round_trip_keeps_vertex_order_and_rejects_nan() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = c3d::TriMesh {
        positions: vec![Vec3::new(0.1, 0.2, 0.3), Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 1.0 / 3.0)],
        faces: vec![[3, 1, 2], [0, 1, 2]],
        uvs: vec![c3d::glam::Vec2::ZERO, c3d::glam::Vec2::ONE],
        uv_faces: vec![[0, 1, 1], [1, 0, 0]],
    };
    let path = dir.path().join("Tshirt.obj");
    c3d::io::write_obj(&path, &mesh).unwrap();
    assert_eq!(c3d::io::read_obj(&path).unwrap(), mesh);

    let mut nan = mesh.clone();
    nan.positions[2].x = f32::NAN;
    let e = c3d::io::write_obj(dir.path().join("nan.obj"), &nan).unwrap_err().to_string();
    assert!(e.contains("nan.obj: vertex 2 has a non-finite coordinate"), "{e}");
    std::fs::write(dir.path().join("nan2.obj"), "v 0 0 0\nv 0 inf 0\n").unwrap();
    let e = c3d::io::read_obj(dir.path().join("nan2.obj")).unwrap_err().to_string();
    assert!(e.contains("nan2.obj: line 2: vertex 1 has a non-finite coordinate (inf)"), "{e}");
}
