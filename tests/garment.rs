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
