//! Posing throughput: full-mesh linear blend skinning of a 300-frame motion
//! on the open body (13,380 vertices), in frames per second, and the cost of
//! self-collision solving per frame.
//!
//!     cargo bench --bench posing

use c3d::io::default_model;
use c3d::motion::procedural::{generate, Params};
use c3d::selfcollision::SelfCollision;
use c3d::Gender;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn posing(c: &mut Criterion) {
    let model = default_model(Gender::Female);
    let motion = generate("walk", &Params { seconds: 299.0 / 30.0, ..Default::default() }).unwrap();
    assert_eq!(motion.frames(), 300);
    let mut group = c.benchmark_group("posing");
    group.sample_size(10);
    group.throughput(Throughput::Elements(300));
    group.bench_function("lbs_300_frames", |b| b.iter(|| model.pose_motion(&[0.5, -1.0], &motion).unwrap()));
    let posed = model.pose_motion(&[0.5, -1.0], &motion).unwrap();
    let sc = SelfCollision::new(model);
    group.bench_function("self_collision_300_frames", |b| {
        b.iter_batched(
            || posed.frames.clone(),
            |mut frames| sc.solve_frames(&mut frames),
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, posing);
criterion_main!(benches);
