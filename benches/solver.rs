//! Solver throughput in vertex-substeps/s: a hanging sheet of 5k, 20k and
//! 80k vertices draped against a collider, on the GPU path (whatever adapter
//! `Gpu::new` picks: lavapipe here) and on the CPU twin; and the same with
//! collision off, to show what proximity costs. One iteration = one frame
//! (30 substeps, the default), proximity included.
//!
//!     cargo bench --bench solver

use c3d::glam::Vec3;
use c3d::sim::cloth::grid;
use c3d::sim::{Cloth, ClothSpec, Config, Fabric, Gpu, Solver};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn ball(r: f32, rings: usize, segments: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    // A latitude-longitude sphere, as in tests/cloth.rs.
    let mut v = vec![Vec3::Z * r];
    for i in 1..rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let ph = std::f32::consts::TAU * j as f32 / segments as f32;
            v.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * r);
        }
    }
    v.push(-Vec3::Z * r);
    let s = segments as u32;
    let mut f = Vec::new();
    for j in 0..s {
        f.push([0, 1 + j, 1 + (j + 1) % s]);
    }
    for i in 0..rings as u32 - 2 {
        for j in 0..s {
            let (a, b) = (1 + i * s + j, 1 + i * s + (j + 1) % s);
            f.extend([[a, a + s, b + s], [a, b + s, b]]);
        }
    }
    let last = 1 + (rings as u32 - 2) * s;
    let bottom = v.len() as u32 - 1;
    for j in 0..s {
        f.push([last + j, bottom, last + (j + 1) % s]);
    }
    (v, f)
}

fn solver(c: &mut Criterion) {
    let gpu = Gpu::new().expect("the solver bench needs a GPU adapter (lavapipe works)");
    gpu.check_solver().unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.adapter);
    // A body-sized collider: 13k triangles, like the open body.
    let (bv, bf) = ball(0.3, 80, 84);
    let mut group = c.benchmark_group("solver");
    group.sample_size(10);
    for (label, side) in [("5k", 71usize), ("20k", 141), ("80k", 283)] {
        let spacing = 1.0 / (side - 1) as f32;
        let mut mesh = grid(1.0, 1.0, spacing, 1.0);
        // Lay it over the ball so every vertex has candidates.
        for p in &mut mesh.positions {
            *p = Vec3::new(p.x, p.z - 0.5, 0.31);
        }
        let n = mesh.positions.len();
        let fabric = Fabric::preset("cotton").unwrap();
        let config = Config::default();
        group.throughput(Throughput::Elements(n as u64 * u64::from(config.substeps)));
        for (backend, with_body) in [("gpu", true), ("gpu_no_collision", false), ("cpu", true)] {
            if backend == "cpu" && side > 141 {
                continue; // 80k on the CPU twin takes minutes per sample
            }
            let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
            let (faces, count): (&[[u32; 3]], usize) = if with_body { (&bf, bv.len()) } else { (&[], 0) };
            let g = (backend != "cpu").then_some(&gpu);
            let mut s = Solver::new(g, cloth, fabric.clone(), config.clone(), faces, count);
            let body: &[Vec3] = if with_body { &bv } else { &[] };
            group.bench_function(BenchmarkId::new(backend, label), |b| b.iter(|| s.step_frame(body, body).unwrap()));
        }
    }
    group.finish();
}

criterion_group!(benches, solver);
criterion_main!(benches);
