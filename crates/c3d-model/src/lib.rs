//! c3d's learned garment model (pipeline stage 5, issue 13), run through
//! ONNX Runtime.
//!
//! **What exists:** the runtime. [`Model::open`] loads ONNX Runtime from a
//! library given at run time (the `onnxruntime` wheel's
//! `libonnxruntime.so`, found through [`DYLIB_VAR`]), opens an ONNX graph
//! and runs it on f32 tensors, with one-line errors that name the file.
//! `tests/model.rs` checks it against Python's onnxruntime on a graph
//! convolution and a segment pooling built from the operators the GCVAE's
//! export uses (Gather, Mul, ReduceSum, MatMul, ReduceMax;
//! `tools/gcvae/fixture.py`).
//! [`register`] puts a garment on the body graph (the open body without
//! head, hands and feet) as per-vertex offsets and a mask, defined
//! geometrically, and measures its own error as the paper's Fig. 13 does;
//! [`pool`] builds the segment-constrained pooling hierarchy; [`smooth`]
//! is the decoded garment's boundary smoothing (Eq. 6).
//! The network itself is trained in Python (`tools/gcvae/`) and run
//! through [`Model`] by the root crate's `generate` and `evaluate`.
//! Both of the paper's networks run through it: SVAE (a garment on a body)
//! and DVAE (its frames on a moving body). Skirts and dresses use the
//! paper's second topology, the inner legs joined ([`skirt`]), for
//! registration, for the networks' graph convolutions and for the faces of
//! the garment rebuilt.
//!
//! Why load at run time: Debian has no onnxruntime, and ort's default
//! build downloads a binary at build time, which a clean CI machine here
//! cannot; the wheel's library needs only glibc and libstdc++
//! (../shared/reference/toolchain.md).

pub mod pool;
pub mod register;
pub mod skirt;
pub mod smooth;

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ort::environment::Environment;
use ort::session::Session;
use ort::value::Tensor as OrtTensor;

/// The environment variable naming ONNX Runtime's library.
pub const DYLIB_VAR: &str = "ORT_DYLIB_PATH";

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(
        "{DYLIB_VAR} is not set: point it at ONNX Runtime's library, e.g. the onnxruntime wheel's \
         (pip install onnxruntime==1.32.0; then site-packages/onnxruntime/capi/libonnxruntime.so.1.32.0)"
    )]
    NoLibrary,
    #[error("{path}: cannot load ONNX Runtime: {reason}")]
    Library { path: String, reason: String },
    #[error("{path}: {reason}")]
    Model { path: String, reason: String },
}

/// A dense f32 tensor, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

impl Tensor {
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Tensor {
        Tensor { shape, data }
    }
}

/// ONNX Runtime's messages span lines ("...for the following indices\n
/// index: 1 Got: 4 Expected: 3\n Please fix..."); c3d's errors are one line.
fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}

/// ONNX Runtime's library: the one given, else [`DYLIB_VAR`]'s (`var`).
pub fn library_path(given: Option<&Path>, var: Option<OsString>) -> Result<PathBuf, ModelError> {
    let path = match (given, var) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(v)) if !v.is_empty() => PathBuf::from(v),
        _ => return Err(ModelError::NoLibrary),
    };
    if !path.is_file() {
        return Err(ModelError::Library { path: path.display().to_string(), reason: "no such file".into() });
    }
    Ok(path)
}

/// The onnxruntime wheel's library inside the Python venv at `venv` (as
/// `tools/test.sh` makes it: `lib/python3*/site-packages/onnxruntime/capi/
/// libonnxruntime.so.*`), if there is one.
pub fn venv_library(venv: &Path) -> Option<PathBuf> {
    std::fs::read_dir(venv.join("lib")).ok()?.flatten().find_map(|py| {
        let capi = py.path().join("site-packages/onnxruntime/capi");
        std::fs::read_dir(capi)
            .ok()?
            .flatten()
            .map(|f| f.path())
            .find(|f| f.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("libonnxruntime.so.")))
    })
}

/// ONNX Runtime's library for the tests and benches: [`DYLIB_VAR`]'s, else
/// the onnxruntime wheel in the venv at `venv` ([`venv_library`]).
pub fn env_or_venv_library(venv: &Path) -> Option<PathBuf> {
    match std::env::var_os(DYLIB_VAR).filter(|p| !p.is_empty()) {
        Some(p) => Some(PathBuf::from(p)),
        None => venv_library(venv),
    }
}

/// The process's one ONNX Runtime environment. ort loads the library once
/// per process; a later call reuses it whatever path it is given.
fn environment(library: &Path) -> Result<Environment, ModelError> {
    static ENV: Mutex<Option<Environment>> = Mutex::new(None);
    let mut env = ENV.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(e) = env.as_ref() {
        return Ok(e.clone());
    }
    let fail = |reason: String| ModelError::Library { path: library.display().to_string(), reason: one_line(reason) };
    let built = ort::init_from(library).map_err(|e| fail(e.to_string()))?.build().map_err(|e| fail(e.to_string()))?;
    *env = Some(built.clone());
    Ok(built)
}

/// An ONNX graph opened for inference.
pub struct Model {
    session: Session,
    path: PathBuf,
    inputs: Vec<String>,
    outputs: Vec<String>,
}

impl Model {
    /// Opens `path` with ONNX Runtime from `library`, or from
    /// [`DYLIB_VAR`] when none is given.
    pub fn open(path: &Path, library: Option<&Path>) -> Result<Model, ModelError> {
        let library = library_path(library, std::env::var_os(DYLIB_VAR))?;
        let fail = |reason: String| ModelError::Model { path: path.display().to_string(), reason: one_line(reason) };
        if !path.is_file() {
            return Err(fail("no such file".into()));
        }
        let env = environment(&library)?;
        let session = Session::builder(&env)
            .and_then(|mut b| b.commit_from_file(path))
            .map_err(|e| fail(format!("not a model ONNX Runtime can run: {e}")))?;
        let inputs = session.inputs().iter().map(|o| o.name().to_string()).collect();
        let outputs = session.outputs().iter().map(|o| o.name().to_string()).collect();
        Ok(Model { session, path: path.to_path_buf(), inputs, outputs })
    }

    pub fn input_names(&self) -> &[String] {
        &self.inputs
    }

    pub fn output_names(&self) -> &[String] {
        &self.outputs
    }

    /// Runs the graph on every input by name; returns every output, in the
    /// graph's order.
    pub fn run(&mut self, inputs: &[(&str, &Tensor)]) -> Result<Vec<(String, Tensor)>, ModelError> {
        let path = self.path.display().to_string();
        let fail = |reason: String| ModelError::Model { path: path.clone(), reason: one_line(reason) };
        for want in &self.inputs {
            if !inputs.iter().any(|(n, _)| n == want) {
                return Err(fail(format!("input {want:?} is missing (the model takes {:?})", self.inputs)));
            }
        }
        let mut values = Vec::with_capacity(inputs.len());
        for (name, t) in inputs {
            if !self.inputs.iter().any(|n| n == name) {
                return Err(fail(format!("the model has no input {name:?} (it takes {:?})", self.inputs)));
            }
            if t.shape.iter().product::<usize>() != t.data.len() {
                return Err(fail(format!("input {name:?}: shape {:?} but {} values", t.shape, t.data.len())));
            }
            let v = OrtTensor::from_array((t.shape.clone(), t.data.clone()))
                .map_err(|e| fail(format!("input {name:?}: {e}")))?;
            values.push((name.to_string(), v));
        }
        let out = self.session.run(values).map_err(|e| fail(e.to_string()))?;
        self.outputs
            .iter()
            .map(|name| {
                let (shape, data) = out[name.as_str()]
                    .try_extract_tensor::<f32>()
                    .map_err(|e| fail(format!("output {name:?}: {e}")))?;
                let shape = shape.iter().map(|&d| d.max(0) as usize).collect();
                Ok((name.clone(), Tensor { shape, data: data.to_vec() }))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_library_comes_from_the_argument_then_the_variable() {
        let e = library_path(None, None).unwrap_err().to_string();
        assert!(e.starts_with("ORT_DYLIB_PATH is not set"), "{e}");
        assert!(matches!(library_path(None, Some("".into())), Err(ModelError::NoLibrary)));
        let e = library_path(Some(Path::new("/nonexistent/libonnxruntime.so")), None).unwrap_err().to_string();
        assert_eq!(e, "/nonexistent/libonnxruntime.so: cannot load ONNX Runtime: no such file");
        let here = std::env::current_exe().unwrap();
        assert_eq!(library_path(None, Some(here.clone().into_os_string())).unwrap(), here);
        assert_eq!(library_path(Some(&here), Some("/elsewhere".into())).unwrap(), here);
    }
}
