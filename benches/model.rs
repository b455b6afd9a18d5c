//! The learned garment model through `ort` on the CPU (issue 13): one
//! garment's SVAE decoder run ((z, cvar, topology) → offsets and mask on the 4,728
//! graph vertices), the encoder's run, and the whole `c3d model generate`
//! path for one static garment (open the model, decode, mask, Eq. 6
//! smoothing, write the OBJ), with the committed `assets/models`, and
//! that path from one session opened once; DVAE's decoder run (one frame
//! of a moving garment) and a 30-frame walk made by it (`generate
//! --dynamic`: per frame pose the body, decode, Eq. 6; then write).
//!
//!     cargo bench --bench model
//!
//! ONNX Runtime comes from `ORT_DYLIB_PATH`, else the wheel in `.venv`
//! (`tools/test.sh` installs it).

use std::path::{Path, PathBuf};

use c3d::model::{Model, Tensor};
use criterion::{criterion_group, criterion_main, Criterion};

fn library() -> PathBuf {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv");
    c3d::model::env_or_venv_library(&venv)
        .expect("the model bench needs ONNX Runtime: set ORT_DYLIB_PATH or run tools/test.sh")
}

fn model(c: &mut Criterion) {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models");
    let lib = library();
    let (decoder, encoder) = (models.join("svae_decoder.onnx"), models.join("svae_encoder.onnx"));
    let mut dec = Model::open(&decoder, Some(&lib)).unwrap();
    let mut enc = Model::open(&encoder, Some(&lib)).unwrap();
    let z = Tensor::new(vec![1, 128], (0..128).map(|k| ((k as f32) * 0.37).sin()).collect());
    let cvar = Tensor::new(vec![1, 13], vec![0.5, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.2]);
    // The body's topology (a skirt's takes the same work: both neighbour
    // sums are taken and blended).
    let topo = Tensor::new(vec![1, 1], vec![0.0]);
    // The encoder's inputs: a decoded garment's offsets on a body at the origin.
    let out = dec.run(&[("z", &z), ("cvar", &cvar), ("topology", &topo)]).unwrap();
    let offsets = out.iter().find(|(k, _)| k == "offsets").unwrap().1.clone();
    let n = offsets.shape[1];
    let body = Tensor::new(vec![1, n, 3], vec![0.0; n * 3]);

    let mut group = c.benchmark_group("model");
    group.sample_size(20);
    group
        .bench_function("decoder", |b| b.iter(|| dec.run(&[("z", &z), ("cvar", &cvar), ("topology", &topo)]).unwrap()));
    group.bench_function("encoder", |b| {
        b.iter(|| enc.run(&[("offsets", &offsets), ("body", &body), ("cvar", &cvar), ("topology", &topo)]).unwrap())
    });
    // `generate` writes into a new folder: each run gets its own.
    let out_dir = tempfile::tempdir().unwrap();
    let runs = std::cell::Cell::new(0u64);
    let next = || {
        runs.set(runs.get() + 1);
        out_dir.path().join(runs.get().to_string())
    };
    group.bench_function("generate_static", |b| {
        b.iter(|| c3d::generate::generate(&request(&decoder, &lib, &next())).unwrap())
    });
    // The same from one session opened once (`c3d model generate --count`).
    let mut generator = c3d::generate::Generator::open(&decoder, Some(&lib)).unwrap();
    group.bench_function("generate_static_one_session", |b| {
        b.iter(|| generator.generate(&request(&decoder, &lib, &next())).unwrap())
    });
    let dvae = models.join("dvae_decoder.onnx");
    let mut dyn_dec = Model::open(&dvae, Some(&lib)).unwrap();
    let dyn_cvar = Tensor::new(
        vec![1, c3d::generate::DVAE_CVAR],
        cvar.data
            .iter()
            .copied()
            .chain((0..c3d::generate::DVAE_CVAR - 13).map(|k| 0.1 * ((k as f32) * 0.11).sin()))
            .collect(),
    );
    group.bench_function("dvae_decoder", |b| {
        b.iter(|| dyn_dec.run(&[("z", &z), ("cvar", &dyn_cvar), ("topology", &topo)]).unwrap())
    });
    group.bench_function("generate_dynamic_walk_30_frames", |b| {
        b.iter(|| {
            let out = next();
            let req = c3d::generate::Request {
                dynamic: Some(&dvae),
                motion: Some((c3d::human::MotionRequest::new("walk"), 30)),
                ..request(&decoder, &lib, &out)
            };
            generator.generate(&req).unwrap()
        })
    });
    group.finish();
}

/// One static garment of seed 3 on a fixed body, into `out`.
fn request<'a>(decoder: &'a Path, lib: &'a Path, out: &'a Path) -> c3d::generate::Request<'a> {
    c3d::generate::Request {
        model: decoder,
        dynamic: None,
        library: Some(lib),
        gender: c3d::Gender::Female,
        shape: &[0.5, -0.3],
        tightness: [-0.5, 0.2],
        code: c3d::generate::Code::Seed(3),
        skirt: false,
        motion: None,
        name: "Garment",
        out,
    }
}

criterion_group!(benches, model);
criterion_main!(benches);
