//! Render time per frame at 640 × 480, per mode, on whatever adapter
//! `Gpu::new` picks (lavapipe here): the open body with a t-shirt and
//! trousers (their templates, ~40k triangles in all) seen from a CLOTH3D
//! camLoc. `upload` is one frame's corners (positions, normals, velocities,
//! UVs) built and copied to the GPU, once per frame for all modes; each
//! mode is one pass and its read-back.
//!
//!     cargo bench --bench render

use c3d::glam::Vec3;
use c3d::render::{Light, Look, Mode, Renderer, Surface};
use c3d::sim::Gpu;
use criterion::{criterion_group, criterion_main, Criterion};

fn render(c: &mut Criterion) {
    let gpu = Gpu::new().expect("the render bench needs a GPU adapter (lavapipe works)");
    eprintln!("adapter: {}", gpu.adapter);
    let model = c3d::io::default_model(c3d::body::Gender::Female);
    let body = model.pose(&[], &c3d::motion::rest_pose(), Vec3::ZERO).unwrap();
    let kinds = [c3d::garment::Kind::Tshirt, c3d::garment::Kind::Trousers];
    let garments = c3d::outfit::templates(model, &kinds).unwrap();
    let mut surfaces = vec![Surface {
        faces: model.faces.clone(),
        uvs: vec![],
        uv_faces: vec![],
        label: 1,
        look: Look::Colour([0.8; 3]),
    }];
    let mut points: Vec<Vec<Vec3>> = vec![body.vertices.clone()];
    for (k, g) in garments.iter().enumerate() {
        let m = &g.mesh;
        surfaces.push(Surface {
            faces: m.faces.clone(),
            uvs: m.uvs.clone(),
            uv_faces: if m.uvs.len() == m.positions.len() { m.faces.clone() } else { vec![] },
            label: k as u8 + 2,
            look: Look::Colour([0.3, 0.4, 0.7]),
        });
        points.push(m.positions.clone());
    }
    let triangles: usize = surfaces.iter().map(|s| s.faces.len()).sum();
    eprintln!("{triangles} triangles");
    let speeds: Vec<Vec<Vec3>> = points.iter().map(|p| vec![Vec3::new(0.0, 0.5, 0.0); p.len()]).collect();
    let cam = Vec3::new(4.6, body.joints[0].y, 1.0);
    let renderer = Renderer::new(&gpu, surfaces, cam, Light { toward: Vec3::Z, power: 3.0 }).unwrap();
    let p: Vec<&[Vec3]> = points.iter().map(Vec::as_slice).collect();
    let v: Vec<&[Vec3]> = speeds.iter().map(Vec::as_slice).collect();
    let mut group = c.benchmark_group("render");
    group.sample_size(20);
    group.bench_function("upload", |b| b.iter(|| renderer.upload(&p, &v).unwrap()));
    renderer.upload(&p, &v).unwrap();
    for mode in Mode::ALL {
        group.bench_function(mode.name(), |b| b.iter(|| renderer.render(mode).unwrap()));
    }
    // preview.png, the small CPU rasteriser's three 256-pixel views, against
    // one 640 x 480 RGB frame on the GPU path from nothing (its passes
    // compiled, the scene uploaded): which one image costs less.
    let meshes: Vec<c3d::TriMesh> = garments.iter().map(|g| g.mesh.clone()).collect();
    let layers: Vec<(&c3d::TriMesh, [f32; 3])> = meshes.iter().map(|m| (m, [0.3, 0.4, 0.7])).collect();
    group.bench_function("preview_cpu", |b| b.iter(|| c3d::outfit::preview(&model.faces, &body.vertices, &layers)));
    group.bench_function("one_rgb_frame_from_nothing", |b| {
        b.iter(|| {
            let surfaces = renderer.surfaces().to_vec();
            let r = Renderer::new(&gpu, surfaces, cam, Light { toward: Vec3::Z, power: 3.0 }).unwrap();
            r.frame(&p, &v, Mode::Rgb).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
