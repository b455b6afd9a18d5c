//! The render passes on the adapter `Gpu::new` picks (lavapipe in CI),
//! against analytic scenes: a tilted plane's depth, a sphere's normals and
//! a moving sphere's velocity, each from the ray through every pixel's
//! centre with the kit's camera.

use c3d::camera::{focal_px, HEIGHT, WIDTH};
use c3d::glam::Vec3;
use c3d::render::{Frame, Light, Look, Mode, Renderer, Surface};
use c3d::TriMesh;

use crate::cloth::sphere;
use crate::gpu::gpu;

const CAM: Vec3 = Vec3::new(5.0, 0.0, 1.0);
const SUN: Light = Light { toward: Vec3::Z, power: 3.0 };

fn surface(m: &TriMesh, label: u8) -> Surface {
    Surface { faces: m.faces.clone(), uvs: vec![], uv_faces: vec![], label, look: Look::Colour([0.5, 0.5, 0.5]) }
}

/// The world direction of the ray through pixel (u, v)'s centre, scaled
/// so that its component along the view axis is 1.
fn ray(u: usize, v: usize) -> Vec3 {
    let f = focal_px();
    let (x, y) = ((u as f32 + 0.5 - WIDTH as f32 / 2.0) / f, (v as f32 + 0.5 - HEIGHT as f32 / 2.0) / f);
    // Camera (right, down, forward) = world (y, −z, −x).
    Vec3::new(-1.0, x, -y)
}

fn render(surfaces: Vec<Surface>, frames: &[&[Vec3]], velocities: &[&[Vec3]], mode: Mode) -> Frame {
    let r = Renderer::new(gpu(), surfaces, CAM, SUN).unwrap();
    r.frame(frames, velocities, mode).unwrap()
}

/// A plane through (0, 0, 1) tilted toward the camera, as a 4 × 4 grid of
/// quads 3 m across.
fn tilted_plane(n: Vec3) -> TriMesh {
    let (a, b) = (n.any_orthonormal_vector(), n.cross(n.any_orthonormal_vector()));
    let mut m = TriMesh::default();
    for i in 0..=4 {
        for j in 0..=4 {
            let (s, t) = (i as f32 * 0.75 - 1.5, j as f32 * 0.75 - 1.5);
            m.positions.push(Vec3::new(0.0, 0.0, 1.0) + s * a + t * b);
        }
    }
    for i in 0..4u32 {
        for j in 0..4u32 {
            let k = i * 5 + j;
            m.faces.extend([[k, k + 5, k + 6], [k, k + 6, k + 1]]);
        }
    }
    m
}

#[test]
fn a_plane_renders_its_depth() {
    let n = Vec3::new(1.0, 0.6, 0.3).normalize();
    let plane = tilted_plane(n);
    let still = vec![Vec3::ZERO; plane.positions.len()];
    let Frame::Depth(depth) = render(vec![surface(&plane, 2)], &[&plane.positions], &[&still], Mode::Depth) else {
        panic!("not a depth frame")
    };
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    let mut checked = 0;
    let mut worst = 0.0f32;
    for v in 1..h - 1 {
        for u in 1..w - 1 {
            // Inside the plane's image, away from its edges.
            if [(u, v), (u - 1, v), (u + 1, v), (u, v - 1), (u, v + 1)].iter().any(|&(a, b)| depth[b * w + a] == 0.0) {
                continue;
            }
            let d = ray(u, v);
            let t = n.dot(Vec3::new(0.0, 0.0, 1.0) - CAM) / n.dot(d);
            worst = worst.max((depth[v * w + u] - t).abs());
            checked += 1;
        }
    }
    assert!(checked > 50_000, "the plane covers {checked} pixels");
    assert!(worst < 1e-5, "depth is {worst} m off the analytic plane's");
    let mm = c3d::render::depth_mm(&depth);
    assert!(mm.iter().zip(&depth).all(|(m, d)| (*m == 0) == (*d == 0.0)));
    let centre = (h / 2) * w + w / 2;
    assert!((i32::from(mm[centre]) - (depth[centre] * 1000.0).round() as i32).abs() <= 1);
}

#[test]
fn a_sphere_renders_its_analytic_normals() {
    let (c, r) = (Vec3::new(0.0, 0.0, 1.0), 0.6);
    let ball = sphere(c, r, 48, 96);
    let still = vec![Vec3::ZERO; ball.positions.len()];
    let Frame::Normals(rgb) = render(vec![surface(&ball, 2)], &[&ball.positions], &[&still], Mode::Normals) else {
        panic!("not a normals frame")
    };
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    let mut errors = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let px = &rgb[3 * (v * w + u)..3 * (v * w + u) + 3];
            // The ray through the pixel's centre against the true sphere.
            let (o, d) = (CAM, ray(u, v));
            let (b, cc) = (d.dot(o - c), (o - c).length_squared() - r * r);
            let disc = b * b - d.length_squared() * cc;
            if disc <= 0.0 {
                continue;
            }
            let t = (-b - disc.sqrt()) / d.length_squared();
            let nw = (o + t * d - c) / r;
            // The view frame: x right, y up, z toward the camera.
            let nv = Vec3::new(nw.y, nw.z, nw.x);
            if nv.z < 0.3 || px == [0, 0, 0] {
                continue;
            }
            let got = Vec3::new(px[0] as f32, px[1] as f32, px[2] as f32) / 255.0 * 2.0 - Vec3::ONE;
            errors.push(got.normalize().angle_between(nv).to_degrees());
        }
    }
    errors.sort_by(f32::total_cmp);
    assert!(errors.len() > 10_000, "{} pixels", errors.len());
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    let p99 = errors[errors.len() * 99 / 100];
    assert!(mean < 0.4 && p99 < 1.0, "normals off by {mean:.2}° on average, {p99:.2}° at p99");
}

#[test]
fn a_still_frame_has_zero_velocity_and_a_moving_one_its_speed() {
    let ball = sphere(Vec3::new(0.0, 0.0, 1.0), 0.4, 16, 32);
    let still: Vec<Vec<Vec3>> = vec![ball.positions.clone(); 3];
    let zero = c3d::render::sample::velocity(&still, 1);
    let Frame::Velocity(v) = render(vec![surface(&ball, 2)], &[&still[1]], &[&zero], Mode::Velocity) else {
        panic!("not a velocity frame")
    };
    let hit: Vec<Vec3> = v.iter().flatten().copied().collect();
    assert!(hit.len() > 5_000, "{} pixels", hit.len());
    assert!(hit.iter().all(|p| *p == Vec3::ZERO), "a still sphere moves");
    // 1 m/s along +Y, the camera's right (30 fps frames).
    let moving: Vec<Vec<Vec3>> =
        (0..3).map(|f| ball.positions.iter().map(|p| *p + Vec3::Y * (f as f32 / c3d::motion::FPS)).collect()).collect();
    let speed = c3d::render::sample::velocity(&moving, 1);
    let Frame::Velocity(v) = render(vec![surface(&ball, 2)], &[&moving[1]], &[&speed], Mode::Velocity) else {
        panic!("not a velocity frame")
    };
    let worst = v.iter().flatten().map(|p| p.distance(Vec3::X)).fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "velocity off by {worst} m/s");
}

/// A nearer surface hides a farther one, and labels land where the CPU
/// projection of each sphere says.
#[test]
fn labels_follow_depth_order() {
    let far = sphere(Vec3::new(-1.0, 0.0, 1.0), 0.5, 16, 32);
    let near = sphere(Vec3::new(0.0, 0.3, 1.0), 0.2, 16, 32);
    let z = |m: &TriMesh| vec![Vec3::ZERO; m.positions.len()];
    let Frame::Segm(labels) = render(
        vec![surface(&far, 1), surface(&near, 2)],
        &[&far.positions, &near.positions],
        &[&z(&far), &z(&near)],
        Mode::Segm,
    ) else {
        panic!("not a segmentation frame")
    };
    let at = |p: Vec3| {
        let (px, _) = c3d::camera::project(CAM, p).unwrap();
        labels[px.y as usize * WIDTH as usize + px.x as usize]
    };
    assert_eq!(at(Vec3::new(0.2, 0.3, 1.0)), 2, "the near sphere's centre");
    assert_eq!(at(Vec3::new(-0.5, -0.3, 1.0)), 1, "the far sphere beside it");
    assert_eq!(at(Vec3::new(0.0, 2.0, 2.5)), 0, "the background");
}

/// The RGB pass: a grey sphere under a sun straight above is lit by
/// Lambert's law over the ambient term (0.35 + 0.25·power·cos), and a
/// patterned plane shows its image through its UVs.
#[test]
fn rgb_follows_the_light_and_the_pattern() {
    let ball = sphere(Vec3::new(0.0, 0.0, 1.0), 0.5, 48, 96);
    let still = vec![Vec3::ZERO; ball.positions.len()];
    let Frame::Rgb(rgb) = render(vec![surface(&ball, 2)], &[&ball.positions], &[&still], Mode::Rgb) else {
        panic!("not an RGB frame")
    };
    let at = |p: Vec3| {
        let (px, _) = c3d::camera::project(CAM, p).unwrap();
        let i = 3 * (px.y as usize * WIDTH as usize + px.x as usize);
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    let level = |lit: f32| (0.5 * lit * 255.0).round() as i32;
    // Facing the camera the normal is horizontal: ambient only.
    let front = at(Vec3::new(0.5, 0.0, 1.0));
    assert!((i32::from(front[0]) - level(0.35)).abs() <= 2, "{front:?}");
    // 45° up: cos 45°.
    let s = std::f32::consts::FRAC_1_SQRT_2 * 0.5;
    let up = at(Vec3::new(s, 0.0, 1.0 + s));
    let want = level(0.35 + 0.75 * std::f32::consts::FRAC_1_SQRT_2);
    assert!((i32::from(up[0]) - want).abs() <= 3, "{up:?} against {want}");
    assert_eq!(at(Vec3::new(0.0, 2.0, 2.5)), [128, 128, 128], "the background");
    // A plane facing the camera, its left half red and right half blue in
    // the pattern (u < 0.5 red).
    let mut plane = TriMesh::default();
    for (y, z) in [(-0.5f32, 0.5f32), (0.5, 0.5), (0.5, 1.5), (-0.5, 1.5)] {
        plane.positions.push(Vec3::new(0.0, y, z));
    }
    plane.faces = vec![[0, 1, 2], [0, 2, 3]];
    let uvs = vec![
        c3d::glam::Vec2::new(0.0, 0.0),
        c3d::glam::Vec2::new(1.0, 0.0),
        c3d::glam::Vec2::new(1.0, 1.0),
        c3d::glam::Vec2::new(0.0, 1.0),
    ];
    let image: Vec<u8> = (0..16 * 16).flat_map(|i| if i % 16 < 8 { [255, 0, 0] } else { [0, 0, 255] }).collect();
    let surface = Surface {
        faces: plane.faces.clone(),
        uvs,
        uv_faces: plane.faces.clone(),
        label: 2,
        look: Look::Pattern { width: 16, height: 16, rgb: image },
    };
    let still = vec![Vec3::ZERO; 4];
    let Frame::Rgb(rgb) = render(vec![surface], &[&plane.positions], &[&still], Mode::Rgb) else {
        panic!("not an RGB frame")
    };
    let at = |p: Vec3| {
        let (px, _) = c3d::camera::project(CAM, p).unwrap();
        let i = 3 * (px.y as usize * WIDTH as usize + px.x as usize);
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    };
    // The camera's left is world −Y: u = 0 there.
    let (left, right) = (at(Vec3::new(0.0, -0.25, 1.0)), at(Vec3::new(0.0, 0.25, 1.0)));
    let lit = level(0.35) as u8 * 2;
    assert_eq!((left[1], left[2], right[0], right[1]), (0, 0, 0, 0), "{left:?} {right:?}");
    assert!(left[0].abs_diff(lit) <= 2 && right[2].abs_diff(lit) <= 2, "{left:?} {right:?} against {lit}");
}
