//! The cloth solver against physics, on the GPU (lavapipe in CI) and its CPU twin.

use c3d::glam::Vec3;
use c3d::sim::cloth::grid;
use c3d::sim::{Cloth, ClothSpec, Config, Fabric, Gpu, Solver};
use c3d::TriMesh;

use crate::gpu::gpu;

/// An equilateral triangle lattice `w` × `h` m in the XZ plane, top row at
/// z = `top` (its membrane modulus is exactly the fabric's stretch).
fn lattice(w: f32, h: f32, spacing: f32, top: f32) -> TriMesh {
    let row = spacing * 3f32.sqrt() / 2.0;
    let (nx, nz) = ((w / spacing).round() as usize + 1, (h / row).round() as usize + 1);
    let mut m = TriMesh::default();
    for r in 0..nz {
        let shift = if r % 2 == 1 { spacing / 2.0 } else { 0.0 };
        for c in 0..nx {
            m.positions.push(Vec3::new(c as f32 * spacing + shift - w / 2.0, 0.0, top - r as f32 * row));
        }
    }
    for r in 0..nz - 1 {
        for c in 0..nx - 1 {
            let (a, b) = ((r * nx + c) as u32, (r * nx + c + 1) as u32);
            let (d, e) = (a + nx as u32, b + nx as u32);
            if r % 2 == 0 {
                m.faces.extend([[a, d, b], [b, d, e]]);
            } else {
                m.faces.extend([[a, d, e], [a, e, b]]);
            }
        }
    }
    m
}

/// Pins the vertices at the top (max z).
fn pin_top(m: &TriMesh) -> ClothSpec {
    let top = m.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
    ClothSpec {
        pins: m.positions.iter().map(|p| if p.z > top - 1e-4 { 1.0 } else { 0.0 }).collect(),
        ..Default::default()
    }
}

fn soft(stretch: f32, damping: f32) -> Fabric {
    Fabric { name: "test".into(), density: 0.2, stretch, bending: 0.0, damping, drag: 0.0, friction: 0.0 }
}

fn run(
    gpu: Option<&Gpu>,
    mesh: &TriMesh,
    fabric: Fabric,
    spec: &ClothSpec,
    config: Config,
    frames: usize,
) -> Vec<Vec3> {
    let cloth = Cloth::new(mesh, &fabric, spec).unwrap();
    let mut s = Solver::new(gpu, cloth, fabric, config, &[], 0);
    for _ in 0..frames {
        s.step_frame(&[], &[]).unwrap();
    }
    s.positions()
}

/// Check 1: A hanging strip 1 m × 0.2 m at 1 cm, its top edge fixed,
/// stretches by ρ·g·H²/(2·Y) under its own weight, within 25 %, for a soft
/// test fabric (24.5 mm) and every preset (0.37 mm for leather to 3.9 mm
/// for rubber), at the default settings. The CPU twin runs it
/// (`gpu_and_cpu_solvers_agree` ties the two); the soft one also on the GPU.
#[test]
fn hanging_strip_static_stretch_matches_theory() {
    let h = 1.0;
    let mesh = lattice(0.2, h, 0.01, 1.0);
    let rest_bottom = mesh.positions.iter().map(|p| p.z).fold(f32::MAX, f32::min);
    let height = 1.0 - rest_bottom;
    let mut cases: Vec<(Option<&Gpu>, Fabric)> = vec![(Some(gpu()), soft(40.0, 5.0))];
    cases.extend(Fabric::names().into_iter().map(|n| (None, Fabric::preset(n).unwrap())));
    for (device, fabric) in cases {
        let predicted = fabric.density * 9.81 * height * height / (2.0 * fabric.stretch);
        // Damping only speeds the settling; the equilibrium is the same.
        let fabric = Fabric { damping: fabric.damping.max(5.0), ..fabric };
        let name = fabric.name.clone();
        let p = run(device, &mesh, fabric, &pin_top(&mesh), Config::default(), 90);
        let bottom: Vec<f32> =
            p.iter().zip(&mesh.positions).filter(|(_, r)| r.z < rest_bottom + 1e-4).map(|(q, _)| q.z).collect();
        let stretch = rest_bottom - bottom.iter().sum::<f32>() / bottom.len() as f32;
        eprintln!("{name}: static stretch {:.3} mm, predicted {:.3} mm", stretch * 1e3, predicted * 1e3);
        assert!((stretch - predicted).abs() < 0.25 * predicted, "{name}: stretch {stretch} vs {predicted}");
    }
}

/// Check 2: A stiff pendulum (a triangle hinged on its top edge) swings with the
/// period of a point mass at distance d, 2π·sqrt(d/g).
#[test]
fn pendulum_period_matches_theory() {
    let d = 0.5f32;
    let angle = 0.1f32;
    let mesh = TriMesh {
        positions: vec![
            Vec3::new(-0.5, 0.0, 1.0),
            Vec3::new(0.5, 0.0, 1.0),
            Vec3::new(0.0, d * angle.sin(), 1.0 - d * angle.cos()),
        ],
        faces: vec![[0, 1, 2]],
        ..Default::default()
    };
    let spec = ClothSpec { pins: vec![1.0, 1.0, 0.0], ..Default::default() };
    let fabric = soft(1.0e5, 0.0);
    let cloth = Cloth::new(&mesh, &fabric, &spec).unwrap();
    let config = Config::default();
    let mut s = Solver::new(Some(gpu()), cloth, fabric, config.clone(), &[], 0);
    let (mut last_y, mut crossings) = (s.positions()[2].y, Vec::new());
    for f in 0..300 {
        s.step_frame(&[], &[]).unwrap();
        let y = s.positions()[2].y;
        if (last_y > 0.0) != (y > 0.0) {
            // Linear interpolation of the crossing time.
            let t = (f as f32 + last_y / (last_y - y)) * config.frame_dt;
            crossings.push(t);
        }
        last_y = y;
    }
    assert!(crossings.len() >= 8, "{crossings:?}");
    let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f32;
    let theory = 2.0 * std::f32::consts::PI * (d / 9.81).sqrt();
    eprintln!("pendulum period {period:.4} s, theory {theory:.4} s");
    assert!((period - theory).abs() < 0.02 * theory, "{period} vs {theory}");
}

fn energy(p: &[Vec3], prev: &[Vec3], inv_mass: &[f32], dt: f32) -> f32 {
    p.iter()
        .zip(prev)
        .zip(inv_mass)
        .filter(|(_, &w)| w > 0.0)
        .map(|((x, x0), &w)| {
            let m = 1.0 / w;
            0.5 * m * ((*x - *x0) / dt).length_squared() + m * 9.81 * x.z
        })
        .sum()
}

/// Check 3: With no damping the energy of a swinging sheet stays bounded.
#[test]
fn undamped_energy_stays_bounded() {
    let mut mesh = lattice(0.4, 0.4, 0.04, 1.0);
    // Start tilted so it swings.
    for p in &mut mesh.positions {
        let dz = 1.0 - p.z;
        *p = Vec3::new(p.x, dz * 0.7, 1.0 - dz * 0.7);
    }
    let spec = pin_top(&mesh);
    let fabric = soft(500.0, 0.0);
    let cloth = Cloth::new(&mesh, &fabric, &spec).unwrap();
    let inv = cloth.inv_mass.clone();
    let config = Config::default();
    let dt = config.frame_dt;
    let mut s = Solver::new(Some(gpu()), cloth, fabric, config, &[], 0);
    let mut prev = s.positions();
    s.step_frame(&[], &[]).unwrap();
    let e0 = energy(&s.positions(), &prev, &inv, dt);
    let mut worst = e0;
    for _ in 0..300 {
        prev = s.positions();
        s.step_frame(&[], &[]).unwrap();
        worst = worst.max(energy(&s.positions(), &prev, &inv, dt));
    }
    let span = 9.81 * s.cloth.total_mass * 0.4;
    eprintln!("energy start {e0:.4} J, max {worst:.4} J (scale {span:.4} J)");
    assert!(worst <= e0 + 0.05 * span, "energy grew from {e0} to {worst}");
}

/// A UV sphere of radius `r` centred at `c`, outward-facing.
pub fn sphere(c: Vec3, r: f32, rings: usize, segments: usize) -> TriMesh {
    let mut m = TriMesh::default();
    m.positions.push(c + Vec3::Z * r);
    for i in 1..rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let ph = std::f32::consts::TAU * j as f32 / segments as f32;
            m.positions.push(c + Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * r);
        }
    }
    m.positions.push(c - Vec3::Z * r);
    let s = segments as u32;
    let bottom = m.positions.len() as u32 - 1;
    for j in 0..s {
        m.faces.push([0, 1 + j, 1 + (j + 1) % s]);
    }
    for i in 0..rings as u32 - 2 {
        for j in 0..s {
            let (a, b) = (1 + i * s + j, 1 + i * s + (j + 1) % s);
            let (c2, d) = (a + s, b + s);
            m.faces.extend([[a, c2, d], [a, d, b]]);
        }
    }
    let last = 1 + (rings as u32 - 2) * s;
    for j in 0..s {
        m.faces.push([last + j, bottom, last + (j + 1) % s]);
    }
    m
}

/// The smallest distance from the centre to the sphere mesh's faces.
fn inscribed(m: &TriMesh, c: Vec3) -> f32 {
    m.faces
        .iter()
        .map(|f| {
            let [a, b, d] = f.map(|i| m.positions[i as usize]);
            c3d::sim::cpu::solver::closest_on_triangle(c, [a, b, d]).distance(c)
        })
        .fold(f32::MAX, f32::min)
}

/// Check 4: Cloth dropped on a sphere comes to rest with no vertex inside it.
#[test]
fn cloth_rests_on_a_sphere_without_penetrating() {
    let ball = sphere(Vec3::ZERO, 0.25, 16, 32);
    let r_in = inscribed(&ball, Vec3::ZERO);
    let mut mesh = grid(0.8, 0.8, 0.02, 0.0);
    for p in &mut mesh.positions {
        *p = Vec3::new(p.x, p.z + 0.4, 0.3); // horizontal, 5 cm above the top
    }
    let fabric = Fabric::preset("cotton").unwrap();
    let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
    let mut s = Solver::new(Some(gpu()), cloth, fabric, Config::default(), &ball.faces, ball.positions.len());
    for _ in 0..60 {
        s.step_frame(&ball.positions, &ball.positions).unwrap();
    }
    let p = s.positions();
    let deepest = p.iter().map(|x| x.length()).fold(f32::MAX, f32::min);
    let q = s.quality();
    eprintln!(
        "closest vertex {deepest:.4} m from the centre (inscribed radius {r_in:.4}), KE {:.2e}, max strain {:.3}",
        q.kinetic_energy, q.max_strain
    );
    assert!(deepest >= r_in - 1e-3, "a vertex is {:.4} m inside the sphere", r_in - deepest);
    assert!(p.iter().any(|x| x.z < 0.0), "the cloth drapes over the sphere");
}

/// A vertex pulled off its predicted path still meets the body. Cloth at
/// rest 3.5 cm above a ball (beyond the candidates' 3 cm reach of its still
/// path) is pulled down at 90 m/s², so it falls about 5 cm within the first
/// frame: the frame is solved again with candidates along the path the
/// cloth took, and no vertex ends inside (solved once, the patch's middle
/// ended 1.4 cm inside).
#[test]
fn cloth_pulled_off_its_predicted_path_still_meets_the_body() {
    let ball = sphere(Vec3::ZERO, 0.25, 16, 32);
    let r_in = inscribed(&ball, Vec3::ZERO);
    let mut mesh = grid(0.1, 0.1, 0.02, 0.0);
    for p in &mut mesh.positions {
        *p = Vec3::new(p.x, p.z + 0.05, 0.285);
    }
    let fabric = Fabric::preset("cotton").unwrap();
    let config = Config { gravity: Vec3::new(0.0, 0.0, -90.0), ..Config::default() };
    for g in [Some(gpu()), None] {
        let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
        let mut s = Solver::new(g, cloth, fabric.clone(), config.clone(), &ball.faces, ball.positions.len());
        s.step_frame(&ball.positions, &ball.positions).unwrap();
        let p = s.positions();
        let fell = 0.285 - p.iter().map(|x| x.z).fold(f32::MAX, f32::min);
        let deepest = p.iter().map(|x| x.length()).fold(f32::MAX, f32::min);
        eprintln!(
            "{:?}: fell {fell:.4} m, closest {deepest:.4} m from the centre (inscribed {r_in:.4}), {} frames solved again",
            s.backend(),
            s.resolved_frames
        );
        assert!(fell > 0.03, "the cloth falls past its candidates' reach");
        assert_eq!(s.resolved_frames, 1, "the frame is solved again");
        assert!(deepest >= r_in - 1e-3, "a vertex is {:.4} m inside the ball", r_in - deepest);
    }
}

/// Check 5: A sphere moving at 3 m/s through hanging cloth does not tunnel:
/// it carries the cloth along, and no vertex gets more than 3 mm inside it
/// (the cloth, pinned at its top, is pulled hard over the ball; with the
/// stretch converged as the material says, one frame has two vertices
/// 2.2 mm deep, where the looser solve left 1.0 mm; the dataset allows 5).
#[test]
fn fast_sphere_does_not_tunnel_through_cloth() {
    let r = 0.12;
    let ball = sphere(Vec3::ZERO, r, 12, 24);
    let r_in = inscribed(&ball, Vec3::ZERO);
    let mesh = grid(0.8, 0.8, 0.02, 1.0);
    let fabric = Fabric::preset("cotton").unwrap();
    let cloth = Cloth::new(&mesh, &fabric, &pin_top(&mesh)).unwrap();
    let config = Config::default();
    let mut s = Solver::new(Some(gpu()), cloth, fabric, config.clone(), &ball.faces, ball.positions.len());
    let at = |t: f32| Vec3::new(0.0, -0.4 + 3.0 * t, 0.55);
    let moved = |c: Vec3| ball.positions.iter().map(|p| *p + c).collect::<Vec<_>>();
    let mut worst = f32::MAX;
    for f in 0..12 {
        let (c0, c1) = (at(f as f32 * config.frame_dt), at((f + 1) as f32 * config.frame_dt));
        s.step_frame(&moved(c0), &moved(c1)).unwrap();
        let d: Vec<f32> = s.positions().iter().map(|x| x.distance(c1)).collect();
        let inside = d.iter().filter(|&&d| d < r_in).count();
        let frame_worst = d.iter().copied().fold(f32::MAX, f32::min);
        eprintln!("frame {f}: closest {frame_worst:.4} m, {inside} vertices inside the inscribed sphere");
        worst = worst.min(frame_worst);
    }
    let pushed = s.positions().iter().map(|p| p.y).fold(f32::MIN, f32::max);
    eprintln!("closest approach {worst:.4} m (inscribed {r_in:.4}); cloth pushed to y = {pushed:.3}");
    assert!(worst >= r_in - 3e-3, "the sphere tunnelled: a vertex {:.4} m inside", r_in - worst);
    assert!(pushed > 0.2, "the sphere carries the cloth along");
}

/// Check 6: Every preset on a 1 m hanging sheet, at the defaults, stays
/// stable, and its top edges stretch as the material says: they carry the
/// sheet's whole weight, a strain of ρ·g·H/Y (0.07 % for leather to 0.78 %
/// for rubber), within 25 % after 1.5 s. (XPBD with one sweep per substep
/// gave 5–10 % for all alike; the implicit solve started from free fall
/// left up to 2×, until it started from the motion without gravity's kick.)
#[test]
fn every_preset_hangs_stably() {
    let mesh = grid(1.0, 1.0, 0.025, 1.0);
    for name in Fabric::names() {
        let fabric = Fabric::preset(name).unwrap();
        let theory = fabric.density * 9.81 * 1.0 / fabric.stretch;
        let cloth = Cloth::new(&mesh, &fabric, &pin_top(&mesh)).unwrap();
        let mut s = Solver::new(Some(gpu()), cloth, fabric, Config::default(), &[], 0);
        for _ in 0..45 {
            s.step_frame(&[], &[]).unwrap();
        }
        let q = s.quality();
        eprintln!(
            "{name}: max strain {:.5} (theory {theory:.5}), mean {:.5}, KE {:.2e}",
            q.max_strain, q.mean_strain, q.kinetic_energy
        );
        assert!((q.max_strain - theory).abs() <= 0.25 * theory, "{name}: max strain {} against {theory}", q.max_strain);
    }
}

fn bbox(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), x| (lo.min(*x), hi.max(*x)))
}

/// Check 7: The same fabric drapes the same at 1 cm and 2 cm: a sheet pinned at
/// its two top corners keeps its bounding box within 5%.
#[test]
fn drape_is_resolution_independent() {
    let mut boxes = Vec::new();
    for spacing in [0.01, 0.02] {
        let mesh = grid(0.5, 0.5, spacing, 1.0);
        let top = mesh.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        let pins =
            mesh.positions.iter().map(|p| if p.z > top - 1e-4 && p.x.abs() > 0.249 { 1.0 } else { 0.0 }).collect();
        let fabric = Fabric::preset("denim").unwrap();
        let p = run(Some(gpu()), &mesh, fabric, &ClothSpec { pins, ..Default::default() }, Config::default(), 60);
        boxes.push(bbox(&p));
    }
    let size = |b: &(Vec3, Vec3)| b.1 - b.0;
    let (a, b) = (size(&boxes[0]), size(&boxes[1]));
    eprintln!("bbox 1 cm {a:?}, 2 cm {b:?}");
    for k in [0, 2] {
        assert!((a[k] - b[k]).abs() <= 0.05 * a[k].max(b[k]), "axis {k}: {} vs {}", a[k], b[k]);
    }
}

/// Check 8: The GPU and the CPU twin agree on a sheet falling onto a sphere and
/// on a hanging sheet, within 0.1 mm.
#[test]
fn gpu_and_cpu_solvers_agree() {
    let ball = sphere(Vec3::ZERO, 0.2, 10, 20);
    let mut mesh = grid(0.5, 0.5, 0.025, 0.0);
    for p in &mut mesh.positions {
        *p = Vec3::new(p.x, p.z + 0.25, 0.22);
    }
    let fabric = Fabric::preset("silk").unwrap();
    let mut out = Vec::new();
    for g in [Some(gpu()), None] {
        let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
        let mut s = Solver::new(g, cloth, fabric.clone(), Config::default(), &ball.faces, ball.positions.len());
        for _ in 0..3 {
            s.step_frame(&ball.positions, &ball.positions).unwrap();
        }
        out.push(s.positions());
    }
    let worst = out[0].iter().zip(&out[1]).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    eprintln!("GPU vs CPU after 90 substeps with contact: {worst:.2e} m");
    assert!(worst < 1e-4, "{worst}");
    // Without contact, over 10 frames (300 substeps).
    let sheet = grid(0.5, 0.5, 0.025, 1.0);
    let cpu_run = run(None, &sheet, fabric.clone(), &pin_top(&sheet), Config::default(), 10);
    let gpu_run = run(Some(gpu()), &sheet, fabric, &pin_top(&sheet), Config::default(), 10);
    let worst = cpu_run.iter().zip(&gpu_run).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    eprintln!("GPU vs CPU after 300 substeps hanging: {worst:.2e} m");
    assert!(worst < 1e-4, "{worst}");
}

/// Check 8, kernel by kernel: each substep cut after predict, after the
/// implicit solve, after bending + collision (with body contact, layering
/// and soft pins all active), and the whole step with finalize. Every frame
/// the CPU twin starts from the GPU's state, so both apply the kernels to
/// the same input; they agree within 1e-6 m (a few float roundings at
/// 0.2 m) at every cut. Over many frames contact decisions amplify single
/// roundings; `gpu_and_cpu_solvers_agree` bounds that case.
#[test]
fn gpu_and_cpu_kernels_agree() {
    use c3d::sim::Stages;
    let ball = sphere(Vec3::ZERO, 0.2, 10, 20);
    let sheet = |size: f32, z: f32| {
        let mut m = grid(size, size, 0.025, 0.0);
        for p in &mut m.positions {
            // Off the sphere's pole, where its 20 polar triangles tie for
            // nearest and a rounding picks another face's normal.
            *p = Vec3::new(p.x + 0.0113, p.z + 0.5 * size + 0.0071, z);
        }
        m
    };
    let (inner, outer) = (sheet(0.4, 0.21), sheet(0.4, 0.214));
    let pins: Vec<f32> = (0..inner.positions.len()).map(|v| if v % 7 == 0 { 0.3 } else { 0.0 }).collect();
    let (silk, denim) = (Fabric::preset("silk").unwrap(), Fabric::preset("denim").unwrap());
    let spec_in = ClothSpec { pins, ..Default::default() };
    let spec_out = ClothSpec::default();
    for stages in [Stages::Predict, Stages::Solve, Stages::Collide, Stages::All] {
        // One substep per frame (contact starts in the second).
        let config = Config { substeps: 1, ..Default::default() };
        let solver = |g| {
            let cloth = Cloth::layered(&[(&inner, &silk, &spec_in), (&outer, &denim, &spec_out)]).unwrap();
            let mut s = Solver::new(g, cloth, silk.clone(), config.clone(), &ball.faces, ball.positions.len());
            s.stages = stages;
            s
        };
        let (mut on_gpu, mut on_cpu) = (solver(Some(gpu())), solver(None));
        let mut worst = 0.0f32;
        for _ in 0..4 {
            on_cpu.set_state(&on_gpu.positions(), &on_gpu.velocities());
            on_gpu.step_frame(&ball.positions, &ball.positions).unwrap();
            on_cpu.step_frame(&ball.positions, &ball.positions).unwrap();
            let (a, b) = (on_gpu.positions(), on_cpu.positions());
            worst = worst.max(a.iter().zip(&b).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max));
        }
        eprintln!("GPU vs CPU, substeps cut after {stages:?}: {worst:.2e} m");
        assert!(worst < 1e-6, "{stages:?}: {worst}");
    }
}

/// The strain limit, kernel against twin: a sheet of a very soft test
/// fabric (its springs barely act in one substep) whose vertices are
/// scattered by up to ±12 mm on its 25 mm grid (edges up to twice their
/// rest), one substep cut after collide, with the default passes (limit.wgsl's
/// and collide.wgsl's). The GPU and the CPU twin agree within 1e-6 m, and
/// the limit does its work: the longest edge, 2.0 × its rest, comes out
/// nearer 1.5 × than without the limit, and nearer with three passes than
/// with one.
#[test]
fn strain_limit_kernel_matches_cpu_twin() {
    use c3d::sim::Stages;
    let mesh = grid(0.3, 0.3, 0.025, 1.0);
    let mut rng = 7u64;
    let mut jitter = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((rng >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.024
    };
    let scattered: Vec<Vec3> = mesh.positions.iter().map(|p| *p + Vec3::new(jitter(), jitter(), jitter())).collect();
    let fabric = soft(1e-3, 0.0);
    let longest = |p: &[Vec3]| {
        let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
        cloth.constraints.iter().map(|c| p[c.i as usize].distance(p[c.j as usize]) / c.rest).fold(0.0, f32::max)
    };
    let step = |g: Option<&Gpu>, max_stretch: f32, passes: u32| {
        let config = Config { substeps: 1, max_stretch, strain_limit_passes: passes, ..Default::default() };
        let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
        let mut s = Solver::new(g, cloth, fabric.clone(), config, &[], 0);
        s.stages = Stages::Collide;
        s.set_positions(&scattered);
        s.step_frame(&[], &[]).unwrap();
        s.positions()
    };
    let passes = Config::default().strain_limit_passes;
    assert_eq!(passes, 3);
    let (on_gpu, on_cpu) = (step(Some(gpu()), 0.5, passes), step(None, 0.5, passes));
    let (one_pass, unlimited) = (step(None, 0.5, 1), step(None, 0.0, passes));
    let worst = on_gpu.iter().zip(&on_cpu).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    let (before, with, one, without) = (longest(&scattered), longest(&on_cpu), longest(&one_pass), longest(&unlimited));
    eprintln!(
        "strain limit: GPU vs CPU {worst:.2e} m; longest edge {before:.2} x rest, then {with:.2} ({one:.2} with one pass, {without:.2} without the limit)"
    );
    assert!(worst < 1e-6, "{worst}");
    assert!(before > 1.9 && without > 1.6, "{before} {without}");
    assert!(with < one && one < without - 0.1, "{with}, {one} against {without}");
}

/// The strain limit, analytically: an equilateral triangle of free
/// vertices, scaled to 3 × its rest about its centre, in a fabric too soft
/// for its springs to matter and without gravity. Each vertex moves by half
/// of each edge's excess over 1.5 × rest, averaged over its two edges, so
/// the triangle stays equilateral and each Jacobi pass takes its side s to
/// s − ¾ × (s − 1.5): 1.875 × rest after one pass, 1.5234375 × after the
/// default three, on the GPU and the CPU twin alike.
#[test]
fn strain_limit_shortens_a_stretched_triangle_as_jacobi_says() {
    let rest = 0.02f32;
    let corner = |k: usize| {
        let a = std::f32::consts::TAU * k as f32 / 3.0;
        Vec3::new(a.cos(), a.sin(), 0.0) * (rest / 3f32.sqrt())
    };
    let mesh = TriMesh { positions: (0..3).map(corner).collect(), faces: vec![[0, 1, 2]], ..Default::default() };
    let stretched: Vec<Vec3> = mesh.positions.iter().map(|p| *p * 3.0).collect();
    // (At one substep per frame, h²·k/m is 0.1 for a stretch of 1e-3 N/m on
    // this 2 cm triangle.)
    let fabric = soft(1e-7, 0.0);
    for (passes, want) in [(1, 1.875f32), (3, 1.5234375)] {
        for g in [Some(gpu()), None] {
            let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
            let config = Config {
                substeps: 1,
                gravity: Vec3::ZERO,
                max_stretch: 0.5,
                strain_limit_passes: passes,
                ..Default::default()
            };
            let mut s = Solver::new(g, cloth, fabric.clone(), config, &[], 0);
            s.set_positions(&stretched);
            s.step_frame(&[], &[]).unwrap();
            let p = s.positions();
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let side = p[i].distance(p[j]) / rest;
                assert!((side - want).abs() < 1e-4, "{passes} passes, {:?}: side {side} x rest", g.is_some());
            }
        }
    }
}

/// Bit-identical reruns on one device.
#[test]
fn gpu_solver_is_deterministic() {
    let mesh = grid(0.3, 0.3, 0.02, 1.0);
    let fabric = Fabric::preset("cotton").unwrap();
    let a = run(Some(gpu()), &mesh, fabric.clone(), &pin_top(&mesh), Config::default(), 5);
    let b = run(Some(gpu()), &mesh, fabric, &pin_top(&mesh), Config::default(), 5);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits)));
}
/// The built-in skirt on a walking body: it stays on (its top follows the
/// waist) and its hem stays outside the legs for nearly every vertex.
#[test]
fn standin_skirt_stays_on_a_walking_body() {
    use c3d::io::default_model;
    use c3d::motion::procedural::{generate, Params};
    let m = default_model(c3d::Gender::Female);
    let motion = generate("walk", &Params { seconds: 1.0, ..Default::default() }).unwrap();
    let posed = m.pose_motion(&[], &motion).unwrap();
    let first = &posed.frames[0];
    let s = c3d::standin::skirt(m, &first.vertices, first.joints[0], 0.42, 0.02, 0.02); // 2 cm spacing
    let fabric = Fabric::preset("cotton").unwrap();
    let spec = ClothSpec { attach: s.attach.clone(), ..Default::default() };
    let cloth = Cloth::new(&s.mesh, &fabric, &spec).unwrap();
    let mut sol = Solver::new(Some(gpu()), cloth, fabric, Config::default(), &m.faces, m.vertex_count());
    for f in 0..posed.frames.len() {
        let from = &posed.frames[f.saturating_sub(1)].vertices;
        sol.step_frame(from, &posed.frames[f].vertices).unwrap();
    }
    let last = posed.frames.last().unwrap();
    let p = sol.positions();
    let top = p[0].z - last.joints[0].z;
    assert!((0.05..0.15).contains(&top), "the waistband follows the waist ({top} m above the pelvis)");
    let mean_z = p.iter().map(|x| x.z).sum::<f32>() / p.len() as f32;
    assert!(mean_z > last.joints[0].z - 0.35, "the skirt hangs from the waist, not the floor");
    let bvh = c3d::sim::proximity::BodyBvh::new(&last.vertices, &m.faces);
    let near = bvh.candidates(&p, 0.05);
    let inside = p
        .iter()
        .zip(&near)
        .filter(|(x, c)| {
            c[0] != u32::MAX && {
                let [a, b, d] = m.faces[c[0] as usize].map(|i| last.vertices[i as usize]);
                let q = c3d::sim::cpu::solver::closest_on_triangle(**x, [a, b, d]);
                (**x - q).dot((b - a).cross(d - a).normalize()) < -0.005
            }
        })
        .count();
    eprintln!("skirt: {inside} of {} vertices more than 5 mm inside the body", p.len());
    assert!(inside * 100 <= p.len(), "{inside} vertices inside the body");
}

/// A blow-up stops the run with an error that names the frame.
#[test]
fn instability_names_the_frame() {
    let mesh = grid(0.2, 0.2, 0.05, 1.0);
    let fabric = Fabric::preset("silk").unwrap();
    let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
    // Normal gravity is fine; 1e4 m/s² passes 100 m/s within the first frame.
    let mut s = Solver::new(Some(gpu()), cloth.clone(), fabric.clone(), Config::default(), &[], 0);
    assert!(s.step_frame(&[], &[]).is_ok());
    let config = Config { gravity: Vec3::new(0.0, 0.0, -1.0e4), ..Default::default() };
    let mut s = Solver::new(Some(gpu()), cloth, fabric, config, &[], 0);
    let e = s.step_frame(&[], &[]).unwrap_err().to_string();
    assert!(e.starts_with("frame 0: the simulation became unstable (a vertex moves at"), "{e}");
}

/// The quality report's speed is a vertex's move over the frame by the
/// frame time, as the body's is, not its velocity at the frame's end: a
/// sheet falling freely from rest for one frame, each substep's position
/// x_k = g·h²·k(k+1)/2, has moved ½·g·T·(1 + 1/n) per T while it ends
/// at g·T.
#[test]
fn quality_speed_is_the_move_over_the_frame() {
    let mesh = grid(0.2, 0.2, 0.05, 1.0);
    let fabric = soft(500.0, 0.0);
    let config = Config::default();
    let (t, n) = (config.frame_dt, config.substeps as f32);
    let mut s = Solver::new(None, Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap(), fabric, config, &[], 0);
    s.step_frame(&[], &[]).unwrap();
    let q = s.quality();
    let (g, end) = (9.81, s.velocities().iter().map(|v| v.length()).fold(0.0, f32::max));
    let expected = 0.5 * g * t * (1.0 + 1.0 / n);
    eprintln!("over the frame {:.4} m/s (expected {expected:.4}), at its end {end:.4} m/s", q.max_speed);
    assert!(
        (q.max_speed - expected).abs() < 0.02 * expected,
        "{} m/s over the frame, expected {expected}",
        q.max_speed
    );
    assert!((end - g * t).abs() < 0.02 * g * t, "the end velocity {end} m/s, expected {}", g * t);
    assert_eq!(q.garments[0].max_speed, q.max_speed);
}

/// A triangle crushed flat (3 µm high, as a skirt's hem was in a dataset
/// draw) neither blows up nor stops the run, on either executor. (This
/// lattice ran before the fix too; the draw's own block, which f32 inverted
/// to infinity, is `a_block_that_cancels_is_inverted_by_its_diagonal` in
/// cpu/implicit.rs, and the bound on ∇θ is tested in cloth.rs.)
#[test]
fn a_crushed_triangle_stays_finite() {
    // Turned, so that the triangle's normal (∇θ's direction) is on no axis.
    let turn = c3d::glam::Quat::from_rotation_z(0.65) * c3d::glam::Quat::from_rotation_x(0.3);
    let mut mesh = lattice(0.1, 0.1, 0.01, 0.0);
    mesh.positions.iter_mut().for_each(|x| *x = turn * *x + Vec3::Z);
    // The first face below the top row, [a, d, b]: d onto the edge a–b.
    let [a, d, b] = mesh.faces[0].map(|v| v as usize);
    for name in ["leather", "silk"] {
        let fabric = Fabric::preset(name).unwrap();
        for gpu_or_cpu in [Some(gpu()), None] {
            let cloth = Cloth::new(&mesh, &fabric, &pin_top(&mesh)).unwrap();
            let mut s = Solver::new(gpu_or_cpu, cloth, fabric.clone(), Config::default(), &[], 0);
            let mut p = mesh.positions.clone();
            p[d] = 0.5 * (p[a] + p[b]) - turn * Vec3::new(0.0, 0.0, 3e-6);
            s.set_positions(&p);
            for f in 0..10 {
                let r = s.step_frame(&[], &[]);
                assert!(r.is_ok(), "{name} ({:?}): frame {f}: {r:?}", s.backend());
            }
            let p = s.positions();
            assert!(p.iter().all(|x| x.is_finite()));
            let sag = p.iter().map(|x| 1.0 - x.z).fold(0.0, f32::max);
            assert!(sag < 0.2, "{name}: the 10 cm patch hangs, it does not fall ({sag} m)");
        }
    }
}

/// Outer-garment vertices within 1 cm of the inner garment and behind its
/// surface (the inner one's normals point away from the body).
fn crossings(p: &[Vec3], inner_faces: &[[u32; 3]], outer: std::ops::Range<usize>) -> usize {
    let bvh = c3d::sim::proximity::BodyBvh::new(p, inner_faces);
    let near = bvh.candidates(&p[outer.clone()], 0.01);
    p[outer]
        .iter()
        .zip(&near)
        .filter(|(x, c)| {
            c[0] != u32::MAX && {
                let [a, b, d] = inner_faces[c[0] as usize].map(|i| p[i as usize]);
                let q = c3d::sim::cpu::solver::closest_on_triangle(**x, [a, b, d]);
                (**x - q).dot((b - a).cross(d - a).normalize()) < 0.0
            }
        })
        .count()
}

/// Check 9: Two layered garments on a walking body stay layered. A shorter
/// skirt 5 mm outside a longer one: the legs push both out, and without
/// layering the inner one comes through the outer one.
#[test]
fn layered_garments_stay_layered_on_a_walking_body() {
    use c3d::io::default_model;
    use c3d::motion::procedural::{generate, Params};
    let m = default_model(c3d::Gender::Female);
    let motion = generate("walk", &Params { seconds: 1.0, ..Default::default() }).unwrap();
    let posed = m.pose_motion(&[], &motion).unwrap();
    let first = &posed.frames[0];
    let root = first.joints[0];
    let inner = c3d::standin::skirt(m, &first.vertices, root, 0.42, 0.02, 0.02);
    let mut outer = c3d::standin::skirt(m, &first.vertices, root, 0.30, 0.02, 0.02);
    let out = |p: Vec3| Vec3::new(p.x - root.x, p.y - root.y, 0.0).normalize() * 0.005;
    for (c, _, offset) in &mut outer.attach {
        *offset += out(outer.mesh.positions[*c as usize]);
    }
    for p in &mut outer.mesh.positions {
        *p += out(*p);
    }
    let (cotton, denim) = (Fabric::preset("cotton").unwrap(), Fabric::preset("denim").unwrap());
    let spec_in = ClothSpec { attach: inner.attach.clone(), ..Default::default() };
    let spec_out = ClothSpec { attach: outer.attach.clone(), ..Default::default() };
    let n_in = inner.mesh.positions.len();
    let outer_range = n_in..n_in + outer.mesh.positions.len();
    let run = |layered: bool| {
        let parts = [(&inner.mesh, &cotton, &spec_in), (&outer.mesh, &denim, &spec_out)];
        let mut cloth = Cloth::layered(&parts).unwrap();
        if !layered {
            // The same two garments as one layer: no layering contact.
            cloth.layer.iter_mut().for_each(|l| *l = 0);
            cloth.parts = vec![(0, cloth.vertex_count() as u32)];
        }
        let mut sol = Solver::new(Some(gpu()), cloth, cotton.clone(), Config::default(), &m.faces, m.vertex_count());
        let (mut worst, mut reported) = (0, 0);
        for f in 0..posed.frames.len() {
            let from = &posed.frames[f.saturating_sub(1)].vertices;
            sol.step_frame(from, &posed.frames[f].vertices).unwrap();
            let p = sol.positions();
            worst = worst.max(crossings(&p, &inner.mesh.faces, outer_range.clone()));
            reported = reported.max(sol.quality().inside_inner);
        }
        (worst, reported)
    };
    let (layered, reported) = run(true);
    let (loose, _) = run(false);
    let n_out = outer_range.len();
    eprintln!(
        "outer vertices through the inner skirt: {layered} of {n_out} layered (reported {reported}), {loose} without"
    );
    assert!(loose * 20 > n_out, "the legs push the skirts together ({loose} crossings without layering)");
    // 3 of 976 here (8 with self-contact on: each skirt's own contact
    // moves its vertices after the other's layering has read them).
    assert!(layered * 50 <= n_out, "{layered} of {n_out} outer vertices came through the inner skirt");
    assert!(reported * 50 <= n_out, "the quality report counts {reported}");
}

/// A top that hugs the body just above a waistband lies inward of the
/// waistband's plane, beside its open top edge, not under it: layering
/// leaves it where it hangs (it once snapped such vertices down onto the
/// edge, and the ring above the trousers' waistband stretched 50 %). Where
/// the top does lie under the waistband's face, layering brings it out.
/// A pinned inner sheet (the waistband, normals to −y, top edge at z = 0)
/// and an outer sheet held but for its rows within 3 cm of the edge, 5 mm
/// behind the inner plane above z = 0 and `below` m in front of it beneath.
#[test]
fn layering_leaves_a_vertex_beside_the_inner_garments_open_edge() {
    let fabric = Fabric::preset("cotton").unwrap();
    let band = lattice(0.3, 0.1, 0.01, 0.0);
    let hang = |below: f32, layered: bool| {
        let mut top = lattice(0.3, 0.2, 0.01, 0.1);
        for p in &mut top.positions {
            p.y = if p.z > 0.0 { 0.005 } else { -below };
        }
        let spec_band = ClothSpec { pins: vec![1.0; band.positions.len()], ..Default::default() };
        // Held but for the rows within 3 cm of the edge.
        let spec_top = ClothSpec {
            pins: top.positions.iter().map(|p| if p.z.abs() > 0.03 { 1.0 } else { 0.0 }).collect(),
            ..Default::default()
        };
        let cloth = if layered {
            Cloth::layered(&[(&band, &fabric, &spec_band), (&top, &fabric, &spec_top)]).unwrap()
        } else {
            Cloth::new(&top, &fabric, &spec_top).unwrap()
        };
        let mut s = Solver::new(None, cloth, fabric.clone(), Config::default(), &[], 0);
        for _ in 0..10 {
            s.step_frame(&[], &[]).unwrap();
        }
        let p = s.positions();
        p[p.len() - top.positions.len()..].to_vec()
    };
    // In front of the band beneath, where layering keeps it at the gap;
    // above the edge, beside the band, layering has nothing to do.
    let (with, alone) = (hang(0.004, true), hang(0.004, false));
    let moved = with.iter().zip(&alone).filter(|(_, b)| b.z > 0.001).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    eprintln!("beside the open edge: layering moved the top by at most {:.2} mm", moved * 1e3);
    assert!(moved < 1e-3, "layering moved a vertex beside the waistband's edge by {moved} m");
    // Behind the band beneath (tucked in): brought out in front of it (the
    // ends of the shifted rows lie past the band's side edges, beside it).
    let tucked = hang(-0.003, true);
    let behind = tucked.iter().filter(|p| (-0.028..-0.005).contains(&p.z) && p.x.abs() < 0.14 && p.y > -0.001).count();
    eprintln!("under the band: {behind} vertices left behind it");
    assert_eq!(behind, 0, "{behind} vertices left behind the waistband's face");
}

/// Per-vertex pin weights: a triangle held by soft pins of weight w hangs
/// g/(w·PIN_RATE) below its goal; weight 1 holds it fixed, 0 lets it fall.
#[test]
fn soft_pins_hang_by_their_weight() {
    use c3d::sim::cloth::PIN_RATE;
    let mesh = TriMesh {
        positions: vec![Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.1, 0.0, 1.0), Vec3::new(0.0, 0.1, 1.0)],
        faces: vec![[0, 1, 2]],
        ..Default::default()
    };
    let fabric = soft(40.0, 5.0);
    for w in [0.25f32, 0.5] {
        let spec = ClothSpec { pins: vec![w; 3], ..Default::default() };
        let p = run(Some(gpu()), &mesh, fabric.clone(), &spec, Config::default(), 90);
        let sag = 1.0 - p[0].z;
        let predicted = 9.81 / (w * PIN_RATE);
        eprintln!("pin weight {w}: sag {sag:.5} m, predicted {predicted:.5} m");
        assert!((sag - predicted).abs() < 0.05 * predicted, "weight {w}: {sag} vs {predicted}");
    }
    let fixed = run(
        Some(gpu()),
        &mesh,
        fabric.clone(),
        &ClothSpec { pins: vec![1.0; 3], ..Default::default() },
        Config::default(),
        30,
    );
    assert_eq!(fixed[0], mesh.positions[0]);
    let free =
        run(Some(gpu()), &mesh, fabric, &ClothSpec { pins: vec![0.0; 3], ..Default::default() }, Config::default(), 30);
    assert!(free[0].z < 0.0, "unpinned, it falls");
}

/// A garment's contact with itself: one mesh of two patches, a fixed floor
/// and a sheet dropped onto it from 5 cm. With self-contact the sheet rests
/// on the floor; without, it falls through.
#[test]
fn self_contact_keeps_a_garment_from_passing_through_itself() {
    let patch = |z: f32, offset: u32| {
        let g = grid(0.3, 0.3, 0.02, 0.0);
        let positions: Vec<Vec3> = g.positions.iter().map(|p| Vec3::new(p.x, p.z + 0.15, z)).collect();
        let faces: Vec<[u32; 3]> = g.faces.iter().map(|f| f.map(|i| i + offset)).collect();
        (positions, faces)
    };
    let (floor, floor_faces) = patch(0.5, 0);
    let n_floor = floor.len();
    let (sheet, sheet_faces) = patch(0.55, n_floor as u32);
    let mut mesh = TriMesh { positions: floor, faces: floor_faces, ..Default::default() };
    mesh.positions.extend(sheet);
    mesh.faces.extend(sheet_faces);
    let pins: Vec<f32> = (0..mesh.positions.len()).map(|v| if v < n_floor { 1.0 } else { 0.0 }).collect();
    let spec = ClothSpec { pins, ..Default::default() };
    let fabric = Fabric::preset("cotton").unwrap();
    let lowest = |self_contact: bool| {
        let config = Config { self_contact, ..Default::default() };
        let p = run(Some(gpu()), &mesh, fabric.clone(), &spec, config, 30);
        p[n_floor..].iter().map(|x| x.z).fold(f32::MAX, f32::min)
    };
    let (with, without) = (lowest(true), lowest(false));
    eprintln!("lowest sheet vertex after 1 s: {with:.4} m with self-contact, {without:.4} m without (floor at 0.5)");
    // It rests half a layer gap (1 mm) above, without bouncing.
    assert!((0.5..0.503).contains(&with), "the sheet does not rest on the floor ({with})");
    assert!(without < 0.4, "without self-contact the sheet falls through ({without})");
}

/// A garment attached to the body (a waistband) keeps its offsets in the
/// body's own frame: on a body that turns 90° about the vertical, each
/// attached vertex ends where the turn carries it, on both executors. (A
/// world-fixed offset would leave it 1.4 cm off, pushed into the body on
/// one side.)
/// An attachment holds its vertex where the vertex starts, on the body
/// triangle beneath it, whatever offset the spec gives (one measured on
/// another body) and however the body moves elsewhere: the offset was
/// applied as given, and in the frame of one triangle at the body vertex,
/// so a waistband vertex jumped 19 mm on the first frame where the body
/// stage had moved that vertex, and swung with a neighbour the body stage
/// let go (an edge held at 2.7 × its rest for a whole sample).
#[test]
fn an_attachment_holds_its_vertex_on_the_skin_beneath_it() {
    // A flat body: 2 cm triangles in the x–z plane, facing ±y.
    let body = grid(0.1, 0.1, 0.02, 0.05);
    let faces = [7usize, 12, 21];
    let centroid = |f: usize| body.faces[f].iter().map(|&v| body.positions[v as usize]).sum::<Vec3>() / 3.0;
    let mesh = TriMesh {
        positions: faces.iter().map(|&f| centroid(f) + Vec3::Y * 0.005).collect(),
        faces: vec![[0, 1, 2]],
        ..Default::default()
    };
    let mut spec = ClothSpec::default();
    for (v, p) in mesh.positions.iter().enumerate() {
        let (b, q) = body
            .positions
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.distance_squared(*p).total_cmp(&y.1.distance_squared(*p)))
            .unwrap();
        // 1 cm off: measured on some other body.
        spec.attach.push((v as u32, b as u32, *p - *q + Vec3::X * 0.01));
    }
    // Every body vertex but the corners of the triangles beneath the cloth
    // bulges 2 cm; then the whole body moves 3 cm.
    let beneath: Vec<u32> = faces.iter().flat_map(|&f| body.faces[f]).collect();
    let bulged: Vec<Vec3> = body
        .positions
        .iter()
        .enumerate()
        .map(|(v, p)| if beneath.contains(&(v as u32)) { *p } else { *p + Vec3::Y * 0.02 })
        .collect();
    let shift = Vec3::new(0.03, 0.01, -0.02);
    let moved: Vec<Vec3> = bulged.iter().map(|p| *p + shift).collect();
    let fabric = Fabric::preset("cotton").unwrap();
    for gpu in [Some(gpu()), None] {
        let cloth = Cloth::new(&mesh, &fabric, &spec).unwrap();
        let mut s = Solver::new(gpu, cloth, fabric.clone(), Config::default(), &body.faces, body.positions.len());
        let off = |s: &Solver, at: Vec3| {
            s.positions().iter().zip(&mesh.positions).map(|(x, p)| x.distance(*p + at)).fold(0.0, f32::max)
        };
        s.step_frame(&body.positions, &bulged).unwrap();
        let still = off(&s, Vec3::ZERO);
        s.step_frame(&bulged, &moved).unwrap();
        let carried = off(&s, shift);
        eprintln!(
            "{:?}: {still:.2e} m from the start as the body bulged round, {carried:.2e} m once it moved",
            s.backend()
        );
        assert!(still < 1e-5, "an attached vertex moved {still} m from where it started");
        assert!(carried < 1e-5, "an attached vertex is {carried} m from where the body carried it");
    }
}

#[test]
fn attachments_turn_with_the_body() {
    use c3d::glam::Quat;
    let ball = sphere(Vec3::ZERO, 0.15, 12, 24);
    // A strip just outside the sphere's equator, each vertex attached 1 cm
    // out from the nearest sphere vertex.
    let mesh = grid(0.2, 0.02, 0.01, 0.0);
    let mut mesh = mesh;
    for p in &mut mesh.positions {
        let dir = Vec3::new(p.x, -0.16, p.z).normalize();
        *p = dir * 0.16;
    }
    let mut spec = ClothSpec::default();
    for (v, p) in mesh.positions.iter().enumerate() {
        let (b, q) = ball
            .positions
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.distance_squared(*p).total_cmp(&y.1.distance_squared(*p)))
            .unwrap();
        spec.attach.push((v as u32, b as u32, *p - *q));
    }
    let fabric = Fabric::preset("cotton").unwrap();
    let turn = |k: usize| Quat::from_rotation_z(std::f32::consts::FRAC_PI_2 * k as f32 / 10.0);
    let posed = |k: usize| ball.positions.iter().map(|p| turn(k) * *p).collect::<Vec<_>>();
    for gpu in [Some(gpu()), None] {
        let cloth = Cloth::new(&mesh, &fabric, &spec).unwrap();
        let mut s = Solver::new(gpu, cloth, fabric.clone(), Config::default(), &ball.faces, ball.positions.len());
        for k in 0..10 {
            s.step_frame(&posed(k), &posed(k + 1)).unwrap();
        }
        let worst =
            s.positions().iter().zip(&mesh.positions).map(|(x, p)| x.distance(turn(10) * *p)).fold(0.0, f32::max);
        eprintln!("{:?}: attached vertices at most {worst:.2e} m from where the turn carries them", s.backend());
        assert!(worst < 1e-4, "an attachment strayed {worst} m");
    }
}

/// A limb swinging relative to the body's mean: a sleeve (a cloth tube,
/// its inner edge attached) around a forearm-sized limb that swings up and
/// down about a shoulder pivot, its middle at up to 3 m/s, beside a still
/// torso. At the defaults, by the
/// independent measure (winding number of the whole body): no vertex ends
/// deeper than 5 mm inside, no edge spans the limb, and the largest strain
/// stays under 50 % (it is 19 % at the swing's reversal; with bending
/// springs that had no stiffness near flat the sleeve crumpled there, 126 %).
#[test]
fn a_sleeve_stays_on_a_limb_swinging_at_3_m_s() {
    use c3d::glam::Quat;
    // The limb: an ellipsoid 4 cm thick, 40 cm long along x, its middle
    // 0.3 m from the pivot; the torso: a sphere beside the pivot.
    let pivot = Vec3::new(0.0, 0.0, 1.2);
    let mut limb = sphere(Vec3::ZERO, 1.0, 16, 24);
    for p in &mut limb.positions {
        *p = pivot + Vec3::new(0.3 + 0.2 * p.z, 0.04 * p.x, 0.04 * p.y);
    }
    let torso = sphere(pivot - Vec3::new(0.25, 0.0, 0.0), 0.15, 16, 24);
    let mut body = limb.clone();
    let base = body.positions.len() as u32;
    body.positions.extend(&torso.positions);
    body.faces.extend(torso.faces.iter().map(|f| f.map(|v| v + base)));
    // The sleeve: a tube of radius 5 cm around the limb's middle, 1 cm apart.
    let (segments, rows) = (31u32, 17u32);
    let mut sleeve = TriMesh::default();
    for r in 0..rows {
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let x = 0.22 + 0.01 * r as f32;
            sleeve.positions.push(pivot + Vec3::new(x, 0.05 * phi.cos(), 0.05 * phi.sin()));
        }
    }
    for r in 0..rows - 1 {
        for s in 0..segments {
            let (a, b) = (r * segments + s, r * segments + (s + 1) % segments);
            let (c, d) = (a + segments, b + segments);
            sleeve.faces.extend([[a, b, d], [a, d, c]]);
        }
    }
    // Its inner edge is held on the limb (as a shoulder seam holds a
    // sleeve), attached to the nearest limb vertices.
    let mut spec = ClothSpec::default();
    for v in 0..segments {
        let p = sleeve.positions[v as usize];
        let (b, q) = limb
            .positions
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.distance_squared(p).total_cmp(&y.1.distance_squared(p)))
            .unwrap();
        spec.attach.push((v, b as u32, p - *q));
    }
    let fabric = Fabric::preset("cotton").unwrap();
    let cloth = Cloth::new(&sleeve, &fabric, &spec).unwrap();
    let config = Config::default();
    let mut s = Solver::new(Some(gpu()), cloth, fabric, config.clone(), &body.faces, body.positions.len());
    // Swing about the y axis from rest, as a running arm does (1.6 Hz):
    // angle 1.0 (1 - cos 10 t), so the middle peaks at 1.0 x 10 x 0.3 =
    // 3 m/s, accelerating at up to 30 m/s².
    let at = |f: usize| {
        let q = Quat::from_rotation_y(1.0 * (1.0 - (10.0 * f as f32 * config.frame_dt).cos()));
        let mut v: Vec<Vec3> = limb.positions.iter().map(|p| pivot + q * (*p - pivot)).collect();
        v.extend(&torso.positions);
        v
    };
    let (mut deepest, mut spanning, mut strain) = (0.0f32, 0, 0.0f32);
    for f in 0..30 {
        s.step_frame(&at(f), &at(f + 1)).unwrap();
        let q = s.quality();
        eprintln!(
            "frame {f}: {} inside (deepest {:.1} mm), {} spanning, max strain {:.1} %",
            q.inside_body,
            q.deepest_inside * 1000.0,
            q.spanning_edges,
            q.max_strain * 100.0
        );
        deepest = deepest.max(q.deepest_inside);
        spanning += q.spanning_edges;
        strain = strain.max(q.max_strain);
    }
    assert!(deepest <= 0.005, "a vertex {:.1} mm inside the limb", deepest * 1000.0);
    assert_eq!(spanning, 0, "edges span the limb");
    assert!(strain < 0.5, "max strain {:.1} %", strain * 100.0);
}

/// Fabric order: the same skirt on the same walk, at the defaults, in each
/// of Blender's presets (silk, cotton, denim, leather: each stiffer in both
/// stretch and bending than the one before).
///
/// **Bending.** The skirt's mean hinge deviation from its rest dihedral
/// angle over the walk falls from cotton to leather, and leather's is at
/// least 30 % below silk's: silk 0.2052, cotton 0.2085, denim 0.1766 and
/// leather 0.1159 rad.
/// Bending stiffness spans orders of magnitude between the presets, and
/// the softer cloth folds and ripples more. But a mesh resolves bending
/// only down to about its edge: silk's and cotton's bending lengths
/// (B/(ρg))^(1/3), 4.7 and 8.0 mm, are under half the skirt's 2 cm edge,
/// so both fold as limp cloth and follow the hips alike (3.3 % apart, silk
/// the more, at stop 38; 1.6 %, cotton the more, with the attachments on
/// the skin at stop 39). So each preset whose bending length reaches half
/// an edge (denim 17 mm, leather 37 mm) folds at least 2 % less than the
/// one before, and two below that fold within 6 % of each other.
///
/// **Stretch.** Strain at rest goes as ρ·g/Y (silk 2.0, cotton 1.3, denim
/// 1.0, leather 0.75 × 10⁻⁴: ρ·g·H/(2Y) over the 0.42 m skirt is 0.014 %
/// and less), but the skirt's mean stretch is about 0.1 %, most of it the
/// hips stretching the cloth to fit whatever its fabric. That share is
/// chaotic at the 1 % level: cotton and denim came out 3.0 % apart at
/// stop 32, out of order with a tie-break among equally near contact
/// triangles, 0.3 % apart with the contact's walk to the nearest point.
/// So only the extremes are held to the order: silk stretches at least
/// 10 % more than leather (silk 0.1060 %, cotton 0.0980 %, denim 0.0950 %,
/// leather 0.0930 % with the attachments on the skin; 0.1242, 0.1098,
/// 0.1095 and 0.1032 % before).
#[test]
fn fabrics_stretch_and_bend_in_blenders_order() {
    use c3d::io::default_model;
    use c3d::motion::procedural::{generate, Params};
    let m = default_model(c3d::Gender::Female);
    let motion = generate("walk", &Params { seconds: 0.5, ..Default::default() }).unwrap();
    let posed = m.pose_motion(&[], &motion).unwrap();
    let first = &posed.frames[0];
    let s = c3d::standin::skirt(m, &first.vertices, first.joints[0], 0.42, 0.02, 0.02); // 2 cm spacing
    let (mut stretch, mut bend) = (Vec::new(), Vec::new());
    for name in ["silk", "cotton", "denim", "leather"] {
        let fabric = Fabric::preset(name).unwrap();
        let spec = ClothSpec { attach: s.attach.clone(), ..Default::default() };
        let cloth = Cloth::new(&s.mesh, &fabric, &spec).unwrap();
        let mut sol = Solver::new(None, cloth, fabric, Config::default(), &m.faces, m.vertex_count());
        sol.set_body_parts(&m.parts);
        let (mut sum, mut folds) = (0.0f64, 0.0f64);
        for f in 0..posed.frames.len() {
            let from = &posed.frames[f.saturating_sub(1)].vertices;
            sol.step_frame(from, &posed.frames[f].vertices).unwrap();
            // Stretch only: a skirt also bunches, and how it folds is
            // bending's business, not the stretch stiffness's.
            let p = sol.positions();
            let (mut total, mut n) = (0.0f64, 0usize);
            for (c, &k) in sol.cloth.constraints.iter().zip(&sol.cloth.kinds) {
                if k == 0 {
                    total += f64::from((p[c.i as usize].distance(p[c.j as usize]) / c.rest - 1.0).max(0.0));
                    n += 1;
                }
            }
            sum += total / n as f64;
            let hinges = &sol.cloth.hinges;
            let turn: f64 = hinges
                .iter()
                .map(|h| {
                    let (angle, _) = c3d::sim::cloth::dihedral(h.v.map(|v| p[v as usize]));
                    f64::from((angle - h.rest).abs())
                })
                .sum();
            folds += turn / hinges.len() as f64;
        }
        let frames = posed.frames.len() as f64;
        let (st, bd) = (sum / frames, folds / frames);
        eprintln!("{name}: mean edge stretch {:.4} %, mean hinge turn {:.4} rad over the walk", st * 100.0, bd);
        stretch.push((name, st));
        bend.push((name, bd));
    }
    let spacing = 0.02;
    let resolved = |name: &str| {
        let f = Fabric::preset(name).unwrap();
        (f.bending / (f.density * 9.81)).cbrt() >= 0.5 * spacing
    };
    for w in bend.windows(2) {
        if resolved(w[1].0) {
            assert!(w[1].1 < 0.98 * w[0].1, "{} ({}) should bend less than {} ({})", w[1].0, w[1].1, w[0].0, w[0].1);
        } else {
            let apart = (w[1].1 / w[0].1 - 1.0).abs();
            assert!(
                apart < 0.06,
                "{} and {}, both limp at this mesh, fold {:.1} % apart",
                w[0].0,
                w[1].0,
                apart * 100.0
            );
        }
    }
    assert!(resolved("denim") && !resolved("cotton"), "the presets' bending lengths against the skirt's edge");
    assert!(bend[3].1 < 0.7 * bend[0].1, "leather ({}) should bend 30 % less than silk ({})", bend[3].1, bend[0].1);
    let (silk, leather) = (stretch[0], stretch[3]);
    assert!(leather.1 < silk.1 / 1.1, "leather ({}) should stretch 10 % less than silk ({})", leather.1, silk.1);
}

/// A strip `width` wide lying along +x in the plane z = 1, from x = −`ledge`
/// to x = `overhang`, its rows `spacing` apart; the vertices on the ledge
/// (x ≤ 0) are pinned, which holds the strip flat there as the ledge does.
fn cantilever(ledge: f32, overhang: f32, width: f32, spacing: f32) -> (TriMesh, ClothSpec) {
    let mut m = grid(width, ledge + overhang, spacing, 0.0);
    for p in &mut m.positions {
        *p = Vec3::new(-p.z - ledge, p.x, 1.0);
    }
    let pins = m.positions.iter().map(|p| if p.x <= 1e-5 { 1.0 } else { 0.0 }).collect();
    (m, ClothSpec { pins, ..Default::default() })
}

/// Peirce's cantilever: a strip pushed over a ledge by `l` droops so that the
/// chord from the ledge to its tip falls θ below horizontal, with its bending
/// length c = (B/(ρ·g))^(1/3) = l·(cos(θ/2)/(8·tan θ))^(1/3); at θ = 41.5°,
/// l ≈ 2c (the formula is within 2 % of the exact elastica there). Each
/// preset whose bending length spans at least three edges at the test's
/// spacing (silk's 4.7 mm would need 1.5 mm) is pushed out to 2c, at the
/// defaults; the bending length its droop gives lies within 20 % of the
/// material's (it is within 2 %). Damping is raised so the strip settles
/// within the test: it changes how fast the strip comes to rest, not where.
#[test]
fn cantilever_droops_as_peirce_says() {
    for (name, spacing) in [("cotton", 0.0025), ("denim", 0.005), ("rubber", 0.005), ("leather", 0.01)] {
        let fabric = Fabric { damping: 20.0, ..Fabric::preset(name).unwrap() };
        let c = (fabric.bending / (fabric.density * 9.81)).cbrt();
        assert!(c >= 3.0 * spacing, "{name}: bending length {c} m spans under three edges");
        let l = (2.0 * c / spacing).round() * spacing;
        let (mesh, spec) = cantilever(3.0 * spacing, l, 8.0 * spacing, spacing);
        let p = run(Some(gpu()), &mesh, fabric, &spec, Config::default(), 60);
        let tip: Vec<Vec3> = p.iter().zip(&mesh.positions).filter(|(_, r)| r.x > l - 1e-5).map(|(q, _)| *q).collect();
        let tip = tip.iter().sum::<Vec3>() / tip.len() as f32;
        // The hinges on the last pinned row bend over half a row on either
        // side of it (as each hinge does), so the strip is free from half a
        // row before that row: the ledge's edge is there.
        let free = l + spacing / 2.0;
        let theta = (1.0 - tip.z).atan2(tip.x + spacing / 2.0);
        let c_sim = free * ((theta / 2.0).cos() / (8.0 * theta.tan())).cbrt();
        eprintln!(
            "{name}: overhang {:.1} mm, droop {:.1}°, bending length {:.2} mm against {:.2} mm",
            free * 1e3,
            theta.to_degrees(),
            c_sim * 1e3,
            c * 1e3
        );
        assert!((c_sim - c).abs() <= 0.2 * c, "{name}: bending length {c_sim} m against {c} m");
    }
}

/// A closed cylinder of radius `r` along x from −`half` to `half`, axis
/// through `c`: `segments` around, `rings` along, capped by fans.
fn bar(c: Vec3, r: f32, half: f32, rings: u32, segments: u32) -> TriMesh {
    let mut m = TriMesh::default();
    for i in 0..rings {
        let x = -half + 2.0 * half * i as f32 / (rings - 1) as f32;
        for j in 0..segments {
            let a = std::f32::consts::TAU * j as f32 / segments as f32;
            m.positions.push(c + Vec3::new(x, r * a.cos(), r * a.sin()));
        }
    }
    let (ends, s) = (m.positions.len() as u32, segments);
    m.positions.extend([c - Vec3::X * half, c + Vec3::X * half]);
    for i in 0..rings - 1 {
        for j in 0..s {
            let (a, b) = (i * s + j, i * s + (j + 1) % s);
            m.faces.extend([[a, b, b + s], [a, b + s, a + s]]);
        }
    }
    let last = (rings - 1) * s;
    for j in 0..s {
        m.faces.push([ends, (j + 1) % s, j]);
        m.faces.push([ends + 1, last + j, last + (j + 1) % s]);
    }
    m
}

/// A towel over a bar: a strip 4 cm × 1.2 m of a soft test fabric hung
/// over a horizontal bar (radius 5 cm), both halves free, no friction, at
/// the defaults (on the CPU twin, as the hanging strip; the kernels' test
/// ties it to the GPU). At rest the tension at the bar's top is the weight of one
/// half below it, so the strip's axial strain there is ρ·g·Δz/Y, Δz the
/// height from the top down to its ends. The lattice has no edge along the
/// strip: its edges at 30° to it stretch by cos²30° − ν·sin²30° = 2/3 of
/// the axial strain (ν = 1/3 for an equilateral spring lattice). The
/// largest edge strain lies within 25 % of that, and no vertex ends inside
/// the bar. It is 17 % over (2.256 % against 1.925 %): each substep the
/// implicit solve takes up part of the tension by moving the vertices on
/// the bar into it, which contact then undoes, so the strip beside the bar
/// never takes that share. Holding those vertices along the bar's normal
/// in the solve (Baraff & Witkin's filter) gave 1.964 % against 1.958 %,
/// but on moving bodies it was worse (ARCHITECTURE.md, "Tried before").
#[test]
fn a_towel_over_a_bar_is_stretched_by_the_weight_it_holds() {
    let (centre, radius) = (Vec3::new(0.0, 0.0, 1.0), 0.05);
    let rod = bar(centre, radius, 0.1, 9, 48);
    let (length, width) = (1.2f32, 0.04f32);
    let mesh = lattice(width, length, 0.01, 0.0);
    // Laid over the bar 3 mm off it: arclength s from the strip's middle
    // follows the circle over the top, then hangs straight down (an
    // isometry of the flat strip, so it starts unstretched).
    let r = radius + 0.003;
    let quarter = std::f32::consts::FRAC_PI_2 * r;
    let laid: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| {
            let s = -p.z - 0.5 * length;
            let side = s.signum();
            let along = if s.abs() <= quarter {
                let a = s / r;
                Vec3::new(0.0, r * a.sin(), r * a.cos())
            } else {
                Vec3::new(0.0, side * r, -(s.abs() - quarter))
            };
            centre + along + Vec3::X * p.x
        })
        .collect();
    let fabric = soft(40.0, 5.0);
    let cloth = Cloth::new(&mesh, &fabric, &ClothSpec::default()).unwrap();
    let mut s = Solver::new(None, cloth.clone(), fabric.clone(), Config::default(), &rod.faces, rod.positions.len());
    s.set_positions(&laid);
    for _ in 0..60 {
        s.step_frame(&rod.positions, &rod.positions).unwrap();
    }
    let p = s.positions();
    let top = p.iter().map(|x| x.z).fold(f32::MIN, f32::max);
    let ends = p.iter().map(|x| x.z).fold(f32::MAX, f32::min);
    let theory = 2.0 / 3.0 * fabric.density * 9.81 * (top - ends) / fabric.stretch;
    let strain =
        cloth.constraints.iter().map(|c| p[c.i as usize].distance(p[c.j as usize]) / c.rest - 1.0).fold(0.0, f32::max);
    let inside = p.iter().filter(|x| Vec3::new(0.0, x.y, x.z - centre.z).length() < radius && x.x.abs() < 0.1).count();
    eprintln!(
        "max edge strain {:.3} % (theory {:.3} %), {inside} vertices inside the bar, KE {:.1e}",
        strain * 100.0,
        theory * 100.0,
        s.quality().kinetic_energy
    );
    assert!(top > centre.z + radius && ends < centre.z - 0.4, "the strip hangs over the bar: {top}, {ends}");
    assert!((strain - theory).abs() <= 0.25 * theory, "max strain {strain} against {theory}");
    assert_eq!(inside, 0);
}
