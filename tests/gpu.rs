//! GPU kernels against their CPU twins and against physics, on whatever
//! adapter `Gpu::new` picks (lavapipe in CI).

use std::sync::OnceLock;

use c3d::glam::{Vec3, Vec4, Vec4Swizzles};
use c3d::sim::{cpu, Gpu, IntegrateParams, Integrator};
use rand::{Rng, SeedableRng};

const G: Vec3 = Vec3::new(0.0, 0.0, -9.81);

pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("GPU tests need an adapter: {e}"));
        eprintln!("adapter: {}", gpu.adapter);
        gpu
    })
}

/// Random vertices in a 2 m box with velocities up to 3 m/s; every tenth is
/// pinned (inverse mass 0).
fn random_state(n: usize, seed: u64) -> (Vec<Vec4>, Vec<Vec4>) {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut v3 = |s: f32| Vec3::new(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s));
    let positions = (0..n).map(|i| v3(1.0).extend(if i % 10 == 0 { 0.0 } else { 1.0 / 0.003 })).collect();
    let velocities = (0..n).map(|_| v3(3.0).extend(0.0)).collect();
    (positions, velocities)
}

fn max_diff(a: &[Vec4], b: &[Vec4]) -> f32 {
    a.iter().zip(b).fold(0.0, |m, (p, q)| m.max((*p - *q).abs().max_element()))
}

#[test]
fn adapter_is_reported() {
    let a = &gpu().adapter;
    assert!(!a.name.is_empty());
    assert!(["Vulkan", "Metal", "Dx12", "Gl"].contains(&a.backend.as_str()), "{a}");
}

/// One substep: the GPU agrees with the CPU twin to within 2 ulp of a
/// 1 m position (fused multiply-adds may round differently).
#[test]
fn integrate_kernel_matches_cpu_twin() {
    let (n, dt) = (10_007, 1.0 / 600.0);
    let (mut x, mut v) = random_state(n, 7);
    let integrator = Integrator::new(gpu());
    let particles = integrator.upload(gpu(), &x, &v);
    integrator.run(gpu(), &particles, G, dt, 1);
    let (gx, gv) = particles.download(gpu()).unwrap();
    cpu::integrate::integrate(&IntegrateParams::new(G, dt, n as u32), &mut x, &mut v);
    let tol = 2.0 * f32::EPSILON;
    assert!(max_diff(&gx, &x) <= tol, "positions differ by {}", max_diff(&gx, &x));
    assert!(max_diff(&gv, &v) <= tol * 4.0, "velocities differ by {}", max_diff(&gv, &v));
    for i in (0..n).step_by(10) {
        assert_eq!(gx[i], x[i], "pinned vertex {i} moved");
        assert_eq!(gv[i], Vec4::ZERO);
    }
}

/// One simulated second at 600 substeps/s, the top of CLOTH3D's range:
/// free fall matches the closed form of symplectic Euler,
/// z_n = z0 + n·dt·v0 + g·dt²·n(n+1)/2, which is within g·dt·t/2 of ½gt².
/// The CPU twin stays within 1e-5 m of the GPU after all 600 substeps.
#[test]
fn free_fall_over_one_second_matches_analytic_solution() {
    let (n, steps, dt) = (2_000, 600u32, 1.0f32 / 600.0);
    let (x0, v0) = random_state(n, 11);
    let integrator = Integrator::new(gpu());
    let particles = integrator.upload(gpu(), &x0, &v0);
    integrator.run(gpu(), &particles, G, dt, steps);
    let (gx, _) = particles.download(gpu()).unwrap();

    let (mut cx, mut cv) = (x0.clone(), v0.clone());
    let params = IntegrateParams::new(G, dt, n as u32);
    for _ in 0..steps {
        cpu::integrate::integrate(&params, &mut cx, &mut cv);
    }
    assert!(max_diff(&gx, &cx) < 1e-5, "GPU vs CPU after {steps} substeps: {}", max_diff(&gx, &cx));

    let (k, t) = (steps as f64, (steps as f64) * dt as f64);
    let mut worst_discrete = 0.0f64;
    for i in 0..n {
        let (p0, u0, p) = (x0[i].xyz().as_dvec3(), v0[i].xyz().as_dvec3(), gx[i].xyz().as_dvec3());
        if x0[i].w == 0.0 {
            assert_eq!(p, p0, "pinned vertex {i} moved");
            continue;
        }
        let g = G.as_dvec3();
        let discrete = p0 + u0 * k * dt as f64 + g * (dt as f64).powi(2) * k * (k + 1.0) / 2.0;
        let continuous = p0 + u0 * t + g * t * t / 2.0;
        worst_discrete = worst_discrete.max((p - discrete).abs().max_element());
        let bound = 9.81 * dt as f64 * t / 2.0 + 1e-4;
        assert!((p - continuous).length() <= bound, "vertex {i}: {p} vs ½gt² {continuous}");
    }
    assert!(worst_discrete < 1e-4, "symplectic Euler closed form off by {worst_discrete} m");
}

/// Same device, same input: bit-identical output.
#[test]
fn integrate_is_deterministic() {
    let (x, v) = random_state(5_000, 3);
    let integrator = Integrator::new(gpu());
    let run = || {
        let p = integrator.upload(gpu(), &x, &v);
        integrator.run(gpu(), &p, G, 1.0 / 420.0, 50);
        p.download(gpu()).unwrap()
    };
    let (a, b) = (run(), run());
    assert!(a.0.iter().zip(&b.0).all(|(p, q)| p.to_array().map(f32::to_bits) == q.to_array().map(f32::to_bits)));
}

#[test]
fn empty_particle_set_is_fine() {
    let integrator = Integrator::new(gpu());
    let p = integrator.upload(gpu(), &[], &[]);
    integrator.run(gpu(), &p, G, 0.01, 3);
    assert_eq!(p.download(gpu()).unwrap(), (vec![], vec![]));
}
