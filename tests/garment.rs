//! Garment templates on the open body (issue 5: templates so far).

use c3d::garment::cut::is_oriented_manifold;
use c3d::garment::{template, Kind, LoopName, Region};
use c3d::glam::Vec3;
use c3d::io::default_model;
use c3d::motion::rest_pose;
use c3d::Gender;

#[test]
fn templates_are_manifold_named_and_outside_the_body() {
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let body = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
        let bvh = c3d::sim::proximity::BodyBvh::new(&body.vertices, &m.faces);
        for kind in Kind::ALL {
            let t = template(kind, &body.vertices, &m.faces, &m.parts, &body.joints)
                .unwrap_or_else(|e| panic!("{gender:?} {kind:?}: {e}"));
            let what = format!("{gender:?} {kind:?}");
            assert!(is_oriented_manifold(&t.mesh.faces), "{what}: not an oriented manifold");
            let names: Vec<LoopName> = t.loops.iter().map(|l| l.0).collect();
            let want = match kind {
                Kind::Tshirt | Kind::Top => {
                    vec![LoopName::Neck, LoopName::Hem, LoopName::LeftCuff, LoopName::RightCuff]
                }
                Kind::Trousers => vec![LoopName::Waist, LoopName::LeftAnkle, LoopName::RightAnkle],
                Kind::Skirt => vec![LoopName::Hem, LoopName::Waist],
            };
            let mut sorted = want.clone();
            sorted.sort_by_key(|n| *n as u8);
            assert_eq!(names, sorted, "{what}: loops");
            let p = &t.mesh.positions;
            let mut edges = Vec::new();
            for f in &t.mesh.faces {
                for k in 0..3 {
                    edges.push(p[f[k] as usize].distance(p[f[(k + 1) % 3] as usize]));
                }
            }
            let mean = edges.iter().sum::<f32>() / edges.len() as f32;
            assert!((0.005..0.02).contains(&mean), "{what}: mean edge {mean} m");
            assert_eq!(t.mesh.uvs.len(), p.len(), "{what}: UVs");
            assert!(t.x.iter().all(|&x| x >= 0.0), "{what}: axis coordinate");
            if kind == Kind::Tshirt {
                for r in [Region::Torso, Region::LeftSleeve, Region::RightSleeve] {
                    assert!(t.region.contains(&r), "{what}: no {r:?}");
                }
            }
            // Fit: outside the body by at least the solver's margin.
            let near = bvh.candidates(p, 0.05);
            let mut closest = f32::MAX;
            for (x, c) in p.iter().zip(&near) {
                if c[0] == u32::MAX {
                    continue;
                }
                let [a, b, d] = m.faces[c[0] as usize].map(|i| body.vertices[i as usize]);
                let q = c3d::sim::cpu::solver::closest_on_triangle(*x, [a, b, d]);
                let signed = (*x - q).dot((b - a).cross(d - a).normalize());
                closest = closest.min(signed);
            }
            eprintln!("{what}: {} vertices, mean edge {:.4} m, nearest to the body {closest:.4} m", p.len(), mean);
            assert!(closest >= 0.002, "{what}: a vertex {closest} m from the body");
        }
    }
}

fn tshirt() -> c3d::garment::Template {
    let m = default_model(Gender::Female);
    let body = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
    template(Kind::Tshirt, &body.vertices, &m.faces, &m.parts, &body.joints).unwrap()
}

/// Mean distance from `region`'s axis of its vertices with |x − at| < 1 cm.
fn mean_radius(t: &c3d::garment::Template, region: Region, at: f32) -> f32 {
    let a = c3d::garment::axis(region, &t.joints);
    let r: Vec<f32> = t
        .mesh
        .positions
        .iter()
        .zip(&t.region)
        .zip(&t.x)
        .filter(|((_, r), x)| **r == region && (**x - at).abs() < 0.01)
        .map(|((p, _), _)| {
            let d = *p - a.origin;
            (d - a.direction * d.dot(a.direction)).length()
        })
        .collect();
    assert!(r.len() > 10, "{region:?} at {at}: {} vertices", r.len());
    r.iter().sum::<f32>() / r.len() as f32
}

/// Eq. 1: the cross-section width changes by α1·x + α2·max(0, x − x_offset).
#[test]
fn shaping_changes_the_width_by_eq1() {
    use c3d::garment::{shape, Shaping};
    let t = tshirt();
    let s = Shaping { alpha1: -0.04, alpha2: 0.12, x_offset: 0.2 };
    let shaped = shape(&t, |r| (r == Region::LeftSleeve).then_some(s));
    for at in [0.12f32, 0.35] {
        let change = 2.0 * (mean_radius(&shaped, Region::LeftSleeve, at) - mean_radius(&t, Region::LeftSleeve, at));
        let want = s.delta_width(at);
        eprintln!("sleeve width change at x = {at}: {change:.4} m, Eq. 1 {want:.4} m");
        assert!((change - want).abs() < 0.1 * want.abs() + 5e-4, "at {at}: {change} vs {want}");
    }
    let torso = mean_radius(&shaped, Region::Torso, 0.3) - mean_radius(&t, Region::Torso, 0.3);
    assert!(torso.abs() < 1e-4, "unshaped torso moved by {torso}");
    assert!(is_oriented_manifold(&shaped.mesh.faces));
}

/// A cut at x removes exactly what lies beyond it (up to the cut's 2 mm
/// snap) and leaves one new loop in place of the cuff.
#[test]
fn a_sleeve_cut_removes_exactly_what_is_beyond() {
    use c3d::garment::{cut_to, CutPart};
    let t = tshirt();
    let at = 0.3;
    let c = cut_to(&t, CutPart::Sleeves, at).unwrap();
    let sleeve = |r: &Region| matches!(r, Region::LeftSleeve | Region::RightSleeve);
    // Vertices within 2 mm of the cut count as on it (no sliver edges).
    let beyond = c.x.iter().zip(&c.region).filter(|(x, r)| sleeve(r) && **x > at + 0.0021).count();
    assert_eq!(beyond, 0, "sleeve vertices beyond the cut");
    let before =
        |t: &c3d::garment::Template| t.x.iter().zip(&t.region).filter(|(x, r)| sleeve(r) && **x < at - 0.003).count();
    assert_eq!(before(&c), before(&t), "every sleeve vertex before the cut stays");
    let names: Vec<LoopName> = c.loops.iter().map(|l| l.0).collect();
    assert_eq!(names, t.loops.iter().map(|l| l.0).collect::<Vec<_>>(), "the same four loops");
    for (name, l) in &c.loops {
        if matches!(name, LoopName::LeftCuff | LoopName::RightCuff) {
            let worst = l.iter().map(|&v| (c.x[v as usize] - at).abs()).fold(0.0, f32::max);
            assert!(worst < 0.003, "{name:?} is {worst} m off the cut");
        }
    }
    assert!(is_oriented_manifold(&c.mesh.faces));
    assert!(c.mesh.positions.len() < t.mesh.positions.len());
}

/// Resizing to the shape it was made on changes nothing; a larger β1 gives
/// a larger garment; over 40 random shapes (β uniform in [−3, 3]) no
/// garment vertex ends up inside the body.
#[test]
fn resizing_follows_the_body() {
    use c3d::garment::resize;
    use rand::{Rng, SeedableRng};
    let m = default_model(Gender::Female);
    let pose = |b: &[f32]| m.pose(b, &rest_pose(), Vec3::ZERO).unwrap();
    let mean = pose(&[]);
    let t = template(Kind::Tshirt, &mean.vertices, &m.faces, &m.parts, &mean.joints).unwrap();
    let same = resize(&t, &mean.vertices, &mean.vertices);
    assert_eq!(same.mesh.positions, t.mesh.positions, "resizing to β = 0 is the identity");
    let girth = |t: &c3d::garment::Template| mean_radius(t, Region::Torso, 0.3);
    let big = pose(&[2.0]);
    let g0 = girth(&t);
    let g1 = girth(&resize(&t, &mean.vertices, &big.vertices));
    eprintln!("torso radius at x = 0.3: {g0:.4} m at β1 = 0, {g1:.4} m at β1 = 2");
    let body_g = |v: &[Vec3]| v.iter().map(|p| p.x.abs()).fold(0.0, f32::max);
    assert_eq!(g1 > g0, body_g(&big.vertices) > body_g(&mean.vertices), "the garment grows with the body");
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut worst = f32::MAX;
    for _ in 0..40 {
        let betas: Vec<f32> = (0..10).map(|_| rng.random_range(-3.0..3.0)).collect();
        let body = pose(&betas);
        let r = resize(&t, &mean.vertices, &body.vertices);
        let bvh = c3d::sim::proximity::BodyBvh::new(&body.vertices, &m.faces);
        let near = bvh.candidates(&r.mesh.positions, 0.05);
        for (x, c) in r.mesh.positions.iter().zip(&near) {
            if c[0] == u32::MAX {
                continue;
            }
            let [a, b, d] = m.faces[c[0] as usize].map(|i| body.vertices[i as usize]);
            let q = c3d::sim::cpu::solver::closest_on_triangle(*x, [a, b, d]);
            worst = worst.min((*x - q).dot((b - a).cross(d - a).normalize()));
        }
    }
    eprintln!("nearest resized t-shirt vertex to the body over 40 shapes: {worst:.4} m");
    assert!(worst > 0.0, "a resized garment vertex is {worst} m inside the body");
}

/// A sewn dress is manifold and holds both parts, joined by sewing springs
/// along the whole waist.
#[test]
fn a_sewn_dress_is_manifold_and_holds_both_parts() {
    use c3d::garment::outfit::{sample, Whole};
    let m = default_model(Gender::Female);
    let seed = (0..100).find(|&s| sample(s, false, None).whole == Some(Whole::Dress)).expect("a dress in 100 seeds");
    let params = sample(seed, false, None);
    let shape = c3d::garment::garment_betas(&[], params.tightness, false);
    let body = m.pose(&shape, &rest_pose(), Vec3::ZERO).unwrap();
    let built = c3d::outfit::build(m, &shape, &params, &body.vertices).unwrap();
    assert_eq!(built.len(), 1);
    let d = &built[0];
    assert_eq!(d.name, "Dress");
    assert!(is_oriented_manifold(&d.mesh.faces), "the dress is an oriented manifold");
    let loops = c3d::garment::cut::boundary_loops(&d.mesh.faces);
    // Upper: neck, hem, two cuffs; skirt: waist, hem.
    assert_eq!(loops.len(), 6, "both parts' loops");
    assert!(d.spec.sewing.len() > 50, "{} sewing springs", d.spec.sewing.len());
    let gap = d.spec.sewing.iter().map(|&(a, b)| d.mesh.positions[a as usize].distance(d.mesh.positions[b as usize]));
    let widest = gap.fold(0.0, f32::max);
    assert!(widest < 0.05, "a seam spans {widest} m");
}

/// One short simulation per garment type on lavapipe: the template on the
/// rest body, a 10-frame pose transition into the walk and 3 walking
/// frames; stable, and by the solver's quality report collision-free.
#[test]
fn every_garment_type_simulates_cleanly() {
    use c3d::garment::outfit::{sample, Whole};
    use c3d::motion::procedural::{generate, Params};
    use c3d::motion::{Motion, Schedule};
    use c3d::sim::{Cloth, ClothSpec, Config, Fabric, Solver};
    let m = default_model(Gender::Female);
    let walk = generate("walk", &Params { seconds: 0.2, ..Default::default() }).unwrap();
    let s = Schedule::new(&walk, &[], &[], 0, 10);
    let all = Motion::new("walk", 30.0, s.poses.clone(), s.trans.clone()).unwrap();
    let posed = m.pose_motion(&[], &all).unwrap();
    let first = &posed.frames[0].vertices;
    let fabric = Fabric::preset("cotton").unwrap();
    let check = |what: String, mesh: &c3d::TriMesh, spec: &ClothSpec| {
        let cloth = Cloth::new(mesh, &fabric, spec).unwrap();
        let n = cloth.vertex_count();
        let mut sol =
            Solver::new(Some(crate::gpu::gpu()), cloth, fabric.clone(), Config::default(), &m.faces, m.vertex_count());
        let mut worst = 0;
        for f in 0..posed.frames.len() {
            let from = &posed.frames[f.saturating_sub(1)].vertices;
            sol.step_frame(from, &posed.frames[f].vertices).unwrap_or_else(|e| panic!("{what}: {e}"));
            worst = worst.max(sol.quality().inside_body);
        }
        eprintln!("{what}: {n} vertices, at most {worst} inside the body over {} frames", posed.frames.len());
        assert!(worst * 100 <= n, "{what}: {worst} of {n} vertices inside the body");
    };
    for kind in Kind::ALL {
        let t = c3d::outfit::template_on(m, first, kind).unwrap();
        check(format!("{kind:?}"), &t.mesh, &c3d::outfit::cloth_spec(&t, first));
    }
    // The sewn ones, through the outfit builder (no tightness: the body is
    // already at the garment's shape).
    for whole in [Whole::Jumpsuit, Whole::Dress] {
        let seed = (0..200).find(|&s| sample(s, false, None).whole == Some(whole)).unwrap();
        let params = sample(seed, false, Some([0.0, 0.0]));
        let built = c3d::outfit::build(m, &[], &params, first).unwrap();
        check(format!("{whole:?}"), &built[0].mesh, &built[0].spec);
    }
}

/// Tightness: positive γ1 gives a smaller garment, for each gender (the
/// sign rule (−1)^(g+1) on β1 assumes SMPL's gender-flipped first
/// component; this checks what it does on the body in use).
#[test]
fn positive_tightness_gives_a_smaller_garment() {
    use c3d::garment::{garment_betas, resize};
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let pose = |b: &[f32]| m.pose(b, &rest_pose(), Vec3::ZERO).unwrap();
        let mean = pose(&[]);
        let t = template(Kind::Tshirt, &mean.vertices, &m.faces, &m.parts, &mean.joints).unwrap();
        let girth = |g: f32| {
            let b = garment_betas(&[], [g, 0.0], gender == Gender::Male);
            mean_radius(&resize(&t, &mean.vertices, &pose(&b).vertices), Region::Torso, 0.3)
        };
        let (tight, loose) = (girth(0.5), girth(-1.5));
        eprintln!("{gender:?}: torso radius {tight:.4} m at γ1 = 0.5, {loose:.4} m at γ1 = -1.5");
        assert!(tight < loose, "{gender:?}: positive tightness should give the smaller garment");
    }
}
