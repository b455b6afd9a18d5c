//! PC16/PC2 codec throughput, in coordinate values per second, on a cache the
//! size of a CLOTH3D garment sequence chunk (10k points × 300 frames).
//!
//!     cargo bench --bench pc16

use c3d::glam::Vec3;
use c3d::io::{PointCache, Precision};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn cache(points: usize, samples: usize) -> PointCache {
    let data = (0..points * samples)
        .map(|i| {
            let t = i as f32 * 0.001;
            Vec3::new(t.sin(), t.cos(), (0.5 * t).sin()) * 1.5
        })
        .collect();
    PointCache::from_frames(points, data).unwrap()
}

fn codec(c: &mut Criterion) {
    let (points, samples) = (10_000, 300);
    let cache = cache(points, samples);
    let mut group = c.benchmark_group("pointcache");
    group.throughput(Throughput::Elements((points * samples * 3) as u64));
    group.sample_size(20);
    for precision in [Precision::F16, Precision::F32] {
        let bytes = cache.encode(precision).unwrap();
        let name = precision.extension();
        group.bench_with_input(BenchmarkId::new("encode", name), &precision, |b, &p| {
            b.iter(|| cache.encode(p).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("decode", name), &bytes, |b, bytes| {
            b.iter(|| PointCache::decode(bytes, precision).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, codec);
criterion_main!(benches);
