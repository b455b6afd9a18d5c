//! One dataset sample end to end through `c3d::dataset::generate`, the real
//! path: draw, body posing and self-collision, outfit building, the shape
//! and pose transitions and 30 recorded frames at the default 30 substeps,
//! and writing the sample. The slot's first draw passes the thresholds, so
//! each iteration is one accepted sample. On lavapipe, or the GPU the
//! machine has.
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
    let gpu = Gpu::new().ok();
    let plan = Plan { seed: 3, sequences: 1, frames: 30, motions: None, substeps: Config::default().substeps };
    let run = |out: &std::path::Path| {
        let opts = Options {
            out,
            plan: plan.clone(),
            shard: (0, 1),
            jobs: 1,
            resume: false,
            thresholds: Thresholds::default(),
        };
        generate(&opts, gpu.as_ref(), &|_| {}).unwrap()
    };
    // Which seed's slot 0 passes on the first draw is checked, not assumed.
    let probe = tempfile::tempdir().unwrap();
    let entries = run(&probe.path().join("d"));
    assert!(
        entries.iter().any(|e| e.status == "done" && e.attempt == Some(0)),
        "slot 0 of seed 3 was rejected on its first draw: {entries:?}"
    );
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
