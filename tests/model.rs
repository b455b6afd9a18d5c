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
