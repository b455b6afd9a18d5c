//! The learned model's runtime (`c3d-model`) against Python's onnxruntime:
//! `tests/data/model/graph_conv.onnx` is a graph convolution and a segment
//! max-pool built by `tools/gcvae/fixture.py` from the operators the GCVAE
//! export uses; `graph_conv.json` holds onnxruntime's outputs for one input.

use std::path::{Path, PathBuf};

use c3d::model::{Model, Tensor, DYLIB_VAR};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model").join(name)
}

/// ONNX Runtime's library: `ORT_DYLIB_PATH`, else the onnxruntime wheel in
/// the test venv that `tools/test.sh` makes.
fn library() -> PathBuf {
    if let Some(p) = std::env::var_os(DYLIB_VAR).filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    let lib = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/lib");
    let found = std::fs::read_dir(&lib).ok().into_iter().flatten().flatten().find_map(|py| {
        let capi = py.path().join("site-packages/onnxruntime/capi");
        std::fs::read_dir(capi)
            .ok()?
            .flatten()
            .map(|f| f.path())
            .find(|f| f.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("libonnxruntime.so.")))
    });
    found.unwrap_or_else(|| panic!("no ONNX Runtime: set {DYLIB_VAR} or run tools/test.sh, which installs the wheel"))
}

fn tensor(v: &serde_json::Value) -> Tensor {
    let shape = v["shape"].as_array().unwrap().iter().map(|d| d.as_u64().unwrap() as usize).collect();
    let data = v["data"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
    Tensor::new(shape, data)
}

#[test]
fn graph_conv_and_pooling_match_python_onnxruntime() {
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("graph_conv.json")).unwrap()).unwrap();
    let mut model = Model::open(&data("graph_conv.onnx"), Some(&library())).unwrap();
    assert_eq!(model.input_names(), ["x"]);
    assert_eq!(model.output_names(), ["features", "pooled"]);
    let out = model.run(&[("x", &tensor(&reference["x"]))]).unwrap();
    for (name, got) in &out {
        let want = tensor(&reference[name.as_str()]);
        assert_eq!(got.shape, want.shape, "{name}");
        let worst = got.data.iter().zip(&want.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "{name}: differs from onnxruntime's by {worst}");
    }
    // The pooling is not trivial: some features are zeroed by the ReLU and
    // each segment's maximum differs from its first member's.
    let features = &out[0].1.data;
    assert!(features.contains(&0.0) && features.iter().any(|&f| f > 0.0));
}

#[test]
fn bad_models_and_inputs_get_one_line_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.onnx");
    std::fs::write(&junk, b"not a protobuf at all").unwrap();
    let e = Model::open(&junk, Some(&library())).err().unwrap().to_string();
    assert!(e.starts_with(&format!("{}: not a model ONNX Runtime can run", junk.display())), "{e}");
    let missing = dir.path().join("missing.onnx");
    let e = Model::open(&missing, Some(&library())).err().unwrap().to_string();
    assert_eq!(e, format!("{}: no such file", missing.display()));

    let path = data("graph_conv.onnx");
    let mut model = Model::open(&path, Some(&library())).unwrap();
    let e = model.run(&[("y", &Tensor::new(vec![12, 3], vec![0.0; 36]))]).unwrap_err().to_string();
    assert_eq!(e, format!("{}: input \"x\" is missing (the model takes [\"x\"])", path.display()));
    let e = model.run(&[("x", &Tensor::new(vec![12, 3], vec![0.0; 35]))]).unwrap_err().to_string();
    assert_eq!(e, format!("{}: input \"x\": shape [12, 3] but 35 values", path.display()));
    let e = model.run(&[("x", &Tensor::new(vec![12, 4], vec![0.0; 48]))]).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: ", path.display())) && !e.contains('\n'), "{e}");
}

/// c3d's own templates on the open body's rest pose, registered onto the
/// body graph and rebuilt from the offsets: the paper's Fig. 13 round trip.
/// Upper garments and trousers follow the body, so they rebuild within a
/// few millimetres; the skirt's panel between the legs has no graph vertex
/// under it (the paper's joined-legs topology is not built), so its error
/// is larger and only bounded.
#[test]
fn templates_round_trip_through_the_body_graph() {
    use c3d::garment::Kind;
    use c3d::model::register::{register, BodyGraph};
    use c3d::{glam::Vec3, motion::rest_pose, Gender};
    for gender in [Gender::Female, Gender::Male] {
        let model = c3d::io::smpl::default_model(gender);
        let body = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap().vertices;
        let graph = BodyGraph::new(model);
        let mut parts = [0usize; 24];
        model.parts.iter().for_each(|&p| parts[p as usize] += 1);
        eprintln!("{gender:?}: graph {} of {} vertices; per part {parts:?}", graph.len(), model.vertex_count());
        // The open body spends most of its vertices on the head, hands and
        // feet (MakeHuman's), which the graph leaves out.
        let dropped: usize = c3d::model::register::DROPPED_PARTS.iter().map(|&p| parts[p as usize]).sum();
        assert_eq!(graph.len(), model.vertex_count() - dropped);
        assert!(graph.faces.len() > graph.len(), "{} faces", graph.faces.len());
        let templates = c3d::outfit::templates(model, &Kind::ALL).unwrap();
        for t in &templates {
            let reg = register(&body, &graph, &t.mesh);
            let e = reg.error(&body, &graph, &t.mesh).unwrap();
            eprintln!(
                "{gender:?} {:?}: {} of {} graph vertices covered; error mean {:.2} mm, p95 {:.2} mm, max {:.1} mm",
                t.kind,
                reg.covered(),
                graph.len(),
                e.mean * 1e3,
                e.p95 * 1e3,
                e.max * 1e3
            );
            if t.kind == Kind::Skirt {
                // Above the crotch the skirt lies on the hips and registers
                // as the others do; below it, it bridges the legs.
                let d = reg.distances(&body, &graph, &t.mesh).unwrap();
                let hips: Vec<f32> = d.iter().zip(&t.x).filter(|(_, &x)| x < 0.05).map(|(d, _)| *d).collect();
                let mean = hips.iter().sum::<f32>() / hips.len() as f32;
                eprintln!("  its {} vertices within 5 cm of the hip joints: mean {:.2} mm", hips.len(), mean * 1e3);
                assert!(hips.len() > 100 && mean < 3e-3, "{mean}");
                assert!(e.mean > 0.02, "the skirt now registers between the legs: tighten this test");
            } else {
                assert!(e.mean < 2.5e-3 && e.p95 < 0.015 && e.max < 0.05, "{e:?}");
                assert!(reg.covered() > 1000, "{}", reg.covered());
            }
        }
    }
}

/// The pooling hierarchy on the open body's graph: 21 segments, none
/// empty; six levels (4,728 → 1,189 → 308 → 82 → 29 → 21), ending with
/// one node per segment as the paper's does; no node pools across a
/// segment.
#[test]
fn the_body_graph_pools_down_to_one_node_per_segment() {
    use c3d::model::pool::{hierarchy, segments, SEGMENTS};
    use c3d::model::register::BodyGraph;
    use c3d::{glam::Vec3, motion::rest_pose, Gender};
    let model = c3d::io::smpl::default_model(Gender::Female);
    let rest = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
    let graph = BodyGraph::new(model);
    let seg = segments(model, &graph, &rest.vertices, rest.joints[0]);
    let mut count = [0usize; SEGMENTS];
    seg.iter().for_each(|&s| count[s as usize] += 1);
    eprintln!("vertices per segment: {count:?}");
    assert!(count.iter().all(|&c| c > 0), "{count:?}");
    let h = hierarchy(&graph.positions(&rest.vertices), &graph.faces, &seg, 6);
    let sizes: Vec<usize> = h.levels.iter().map(|l| l.positions.len()).collect();
    eprintln!("level sizes: {sizes:?}");
    assert_eq!(sizes[0], graph.len());
    assert_eq!(*sizes.last().unwrap(), SEGMENTS);
    // A quarter per level until the small segments (the collars: 37
    // vertices) reach one node; the paper's last steps shrink less too
    // (226 → 56 → 21).
    for (k, w) in sizes.windows(2).enumerate() {
        let ratio = w[0] as f32 / w[1] as f32;
        let want = if k < 3 { 3.5..4.5 } else { 1.3..4.5 };
        assert!(want.contains(&ratio), "{sizes:?}");
    }
    for (l, parent) in h.parent.iter().enumerate() {
        for (i, &p) in parent.iter().enumerate() {
            assert_eq!(h.levels[l].segment[i], h.levels[l + 1].segment[p as usize]);
        }
        let (_, width, _) = h.pool_table(l);
        let mut sz = vec![0usize; h.levels[l + 1].positions.len()];
        parent.iter().for_each(|&p| sz[p as usize] += 1);
        sz.sort();
        eprintln!("level {l} -> {}: pool width {width}, sizes {:?}", l + 1, &sz[sz.len().saturating_sub(8)..]);
    }
}
