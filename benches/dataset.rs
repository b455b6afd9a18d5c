//! One dataset sample end to end through `c3d::dataset::generate`, the real
//! path: draw, body posing and self-collision, outfit building, the shape
//! and pose transitions and 30 recorded frames at the default 30 substeps,
//! and writing the sample, with whatever draws the thresholds reject
//! first: each iteration is one accepted sample, as a dataset pays for it.
//! On lavapipe, or the GPU the machine has. Under `cargo test` (no
//! `--bench`) it only says so: one iteration takes minutes.
//!
//!     cargo bench --bench dataset
//!
//! Sequences per hour at the default 300 frames come from the CLI, which
//! prints the time by stage (see README, Figures):
//!
//!     c3d dataset generate --out /tmp/bench --sequences 4 --seed 11

use c3d::dataset::{generate, Options, Plan, Thresholds};
use c3d::sim::{Config, Gpu};
use criterion::{criterion_group, criterion_main, Criterion};

fn dataset(c: &mut Criterion) {
    if !std::env::args().any(|a| a == "--bench") {
        eprintln!("dataset bench: skipped outside `cargo bench` (an iteration takes minutes)");
        return;
    }
    let gpu = Gpu::new().ok().filter(|g| g.check_solver().is_ok());
    let plan = Plan {
        seed: 3,
        sequences: 1,
        frames: 30,
        motions: None,
        substeps: Config::default().substeps,
        cg_iterations: Config::default().cg_iterations,
        body_models: None,
        still: false,
        renders: Vec::new(),
    };
    let run = |out: &std::path::Path| {
        let opts = Options {
            out,
            plan: plan.clone(),
            shard: (0, 1),
            jobs: 1,
            resume: false,
            thresholds: Thresholds::default(),
            render_gpu: None,
        };
        generate(&opts, gpu.as_ref(), &|_| {}).unwrap()
    };
    let probe = tempfile::tempdir().unwrap();
    let entries = run(&probe.path().join("d"));
    let rejected = entries.iter().filter(|e| e.status == c3d::dataset::Status::Rejected).count();
    eprintln!("seed {}: slot 0 takes {} draws ({rejected} rejected)", plan.seed, rejected + 1);
    let mut group = c.benchmark_group("dataset");
    group.sample_size(10);
    group.bench_function("one_sample_30_frames", |b| {
        b.iter_batched(
            || tempfile::tempdir().unwrap(),
            |dir| {
                run(&dir.path().join("d"));
                dir
            },
            criterion::BatchSize::PerIteration,
        )
    });
    group.finish();
}

criterion_group!(benches, dataset);
criterion_main!(benches);
