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
            let shortest = edges.iter().copied().fold(f32::MAX, f32::min);
            let slivers = edges.iter().filter(|&&e| e < 0.3 * mean).count();
            eprintln!("{what}: shortest edge {:.1} % of the mean, {slivers} under 30 %", 100.0 * shortest / mean);
            assert!(slivers * 1000 <= edges.len(), "{what}: {slivers} of {} edges under 30 % of the mean", edges.len());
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
            let mut sorted = edges.clone();
            sorted.sort_by(f32::total_cmp);
            let (shortest, longest) = (sorted[sorted.len() / 100], sorted[sorted.len() - 1 - sorted.len() / 100]);
            let folds = folded_edges(&t.mesh);
            eprintln!(
                "{what}: {} vertices, edges mean {mean:.4} m, 1st–99th percentile {shortest:.4}–{longest:.4} m, \
                 {folds} folded edges, nearest to the body {closest:.4} m",
                p.len()
            );
            // The trousers keep a crease of two edges at the crotch, where
            // both thighs push the same vertices (noted in issue 5).
            assert!(folds <= 4, "{what}: {folds} folded edges");
            assert!(closest >= 0.002, "{what}: a vertex {closest} m from the body");
        }
    }
}

#[test]
fn trousers_hang_below_the_crotch() {
    // The crotch is eased and then dropped by CROTCH_DROP, so that a stride,
    // which parts the thighs and pulls the seam up, doesn't draw it into the
    // groin. Without the drop the gap is what the fit leaves of the ease:
    // 15.7 mm on the female body, 4.3 mm on the male one.
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let body = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
        let t = template(Kind::Trousers, &body.vertices, &m.faces, &m.parts, &body.joints).unwrap();
        use c3d::garment::template::crotch_apex;
        let body_apex = crotch_apex(&body.vertices, &m.faces, &body.joints).expect("the body has a crotch");
        let apex = crotch_apex(&t.mesh.positions, &t.mesh.faces, &body.joints).expect("the trousers have a crotch");
        let gap = body_apex - apex;
        eprintln!("{gender:?}: body crotch at z {body_apex:.4} m, trousers' {apex:.4} m, {gap:.4} m below");
        let drop = c3d::garment::template::CROTCH_DROP;
        assert!((drop..drop + 0.03).contains(&gap), "{gender:?}: the trousers' crotch {gap} m below the body's");
    }
}

fn short_edges(m: &c3d::TriMesh, below: f32) -> usize {
    let p = &m.positions;
    m.faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| p[f[k] as usize].distance(p[f[(k + 1) % 3] as usize])))
        .filter(|&l| l < below)
        .count()
}

fn shortest_edge(m: &c3d::TriMesh) -> f32 {
    let p = &m.positions;
    m.faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| p[f[k] as usize].distance(p[f[(k + 1) % 3] as usize])))
        .fold(f32::MAX, f32::min)
}

/// Whether `x` is inside the closed mesh: its winding number (the solid
/// angle the triangles subtend, over 4π) is 1 inside and 0 outside.
fn inside(vertices: &[Vec3], faces: &[[u32; 3]], x: Vec3) -> bool {
    let w: f64 = faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| vertices[v as usize] - x);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let num = a.dot(b.cross(c));
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            2.0 * (num as f64).atan2(den as f64)
        })
        .sum();
    w / (4.0 * std::f64::consts::PI) > 0.5
}

/// Interior edges whose two triangles face more than 90° apart: creases
/// folded back on themselves.
fn folded_edges(m: &c3d::TriMesh) -> usize {
    let p = &m.positions;
    let normal = |f: &[u32; 3]| {
        let [a, b, c] = f.map(|v| p[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    let mut by_edge = std::collections::HashMap::new();
    for f in &m.faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_insert_with(Vec::new).push(normal(f));
        }
    }
    if std::env::var("C3D_DEBUG_FOLDS").is_ok() {
        let bl: std::collections::HashSet<u32> =
            c3d::garment::cut::boundary_loops(&m.faces).into_iter().flatten().collect();
        for ((a, b), n) in &by_edge {
            if n.len() == 2 && n[0].dot(n[1]) < 0.0 {
                let mid = 0.5 * (p[*a as usize] + p[*b as usize]);
                eprintln!("fold at {mid:.3} boundary {} {}", bl.contains(a), bl.contains(b));
            }
        }
    }
    by_edge.values().filter(|n| n.len() == 2 && n[0].dot(n[1]) < 0.0).count()
}

fn tshirt() -> c3d::garment::Template {
    let (m, body) = rest_female();
    template(Kind::Tshirt, &body, &m.faces, &m.parts, &m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap().joints).unwrap()
}

/// The open female body and its rest-pose vertices.
fn rest_female() -> (&'static c3d::BodyModel, Vec<Vec3>) {
    let m = default_model(Gender::Female);
    (m, m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap().vertices)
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
    let (m, body) = rest_female();
    let s = Shaping { alpha1: -0.04, alpha2: 0.12, x_offset: 0.2 };
    let shaped = shape(&t, |r| (r == Region::LeftSleeve).then_some(s), &body, &m.faces);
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

/// A cut at x removes exactly what lies beyond it (up to the cut's snap,
/// `CUT_SNAP` of the mean edge) and leaves one new loop in place of the
/// cuff.
#[test]
fn a_sleeve_cut_removes_exactly_what_is_beyond() {
    use c3d::garment::shape::CUT_SNAP;
    use c3d::garment::{cut_to, CutPart};
    let t = tshirt();
    let at = 0.3;
    let c = cut_to(&t, CutPart::Sleeves, at).unwrap();
    let snap = CUT_SNAP * c3d::garment::remesh::mean_edge(&t.mesh.positions, &t.mesh.faces);
    let sleeve = |r: &Region| matches!(r, Region::LeftSleeve | Region::RightSleeve);
    // Vertices within the snap of the cut count as on it (no sliver edges).
    let beyond = c.x.iter().zip(&c.region).filter(|(x, r)| sleeve(r) && **x > at + snap + 1e-4).count();
    assert_eq!(beyond, 0, "sleeve vertices beyond the cut");
    let before = |t: &c3d::garment::Template| {
        t.x.iter().zip(&t.region).filter(|(x, r)| sleeve(r) && **x < at - snap - 1e-3).count()
    };
    assert_eq!(before(&c), before(&t), "every sleeve vertex before the cut stays");
    let names: Vec<LoopName> = c.loops.iter().map(|l| l.0).collect();
    assert_eq!(names, t.loops.iter().map(|l| l.0).collect::<Vec<_>>(), "the same four loops");
    for (name, l) in &c.loops {
        if matches!(name, LoopName::LeftCuff | LoopName::RightCuff) {
            let worst = l.iter().map(|&v| (c.x[v as usize] - at).abs()).fold(0.0, f32::max);
            assert!(worst < snap + 1e-3, "{name:?} is {worst} m off the cut");
        }
    }
    assert!(is_oriented_manifold(&c.mesh.faces));
    assert!(c.mesh.positions.len() < t.mesh.positions.len());
}

/// Resizing to the shape it was made on changes nothing; a larger β1 gives
/// a larger garment; over 200 random shapes (β uniform in [−3, 3]), both
/// genders and every template, no garment vertex ends up inside the body.
#[test]
fn resizing_follows_the_body() {
    use c3d::garment::resize;
    use rand::{Rng, SeedableRng};
    let m = default_model(Gender::Female);
    let pose = |b: &[f32]| m.pose(b, &rest_pose(), Vec3::ZERO).unwrap();
    let mean = pose(&[]);
    let t = template(Kind::Tshirt, &mean.vertices, &m.faces, &m.parts, &mean.joints).unwrap();
    let same = resize(&t, &mean.vertices, &mean.vertices, &m.faces);
    // Up to the clearing pass, which may finish a push the template's
    // last pass left short.
    let moved = same.mesh.positions.iter().zip(&t.mesh.positions).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    eprintln!("resizing to β = 0 moves a vertex by at most {moved:.2e} m");
    assert!(moved < 5e-4, "resizing to β = 0 moved a vertex by {moved} m");
    let girth = |t: &c3d::garment::Template| mean_radius(t, Region::Torso, 0.3);
    let big = pose(&[2.0]);
    let g0 = girth(&t);
    let g1 = girth(&resize(&t, &mean.vertices, &big.vertices, &m.faces));
    eprintln!("torso radius at x = 0.3: {g0:.4} m at β1 = 0, {g1:.4} m at β1 = 2");
    let body_g = |v: &[Vec3]| v.iter().map(|p| p.x.abs()).fold(0.0, f32::max);
    assert_eq!(g1 > g0, body_g(&big.vertices) > body_g(&mean.vertices), "the garment grows with the body");
    // 200 random shapes (β uniform in [−3, 3]), 100 per gender, cycling
    // through the four templates.
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut worst = f32::MAX;
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let mean = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
        let templates: Vec<_> =
            Kind::ALL.iter().map(|&k| template(k, &mean.vertices, &m.faces, &m.parts, &mean.joints).unwrap()).collect();
        for i in 0..100 {
            let t = &templates[i % templates.len()];
            let betas: Vec<f32> = (0..10).map(|_| rng.random_range(-3.0..3.0)).collect();
            let body = m.pose(&betas, &rest_pose(), Vec3::ZERO).unwrap();
            let r = resize(t, &mean.vertices, &body.vertices, &m.faces);
            let bvh = c3d::sim::proximity::BodyBvh::new(&body.vertices, &m.faces);
            let near = bvh.candidates(&r.mesh.positions, 0.05);
            for (x, c) in r.mesh.positions.iter().zip(&near) {
                if c[0] == u32::MAX {
                    continue;
                }
                let [a, b, d] = m.faces[c[0] as usize].map(|i| body.vertices[i as usize]);
                let q = c3d::sim::cpu::solver::closest_on_triangle(*x, [a, b, d]);
                let mut signed = (*x - q).dot((b - a).cross(d - a).normalize());
                // Behind the nearest triangle's plane is not yet inside: at
                // a concave crease (the crotch) the nearest point is on an
                // edge. The winding number decides.
                if signed <= 0.0 {
                    assert!(
                        !inside(&body.vertices, &m.faces, *x),
                        "{gender:?} {:?} at β = {betas:?}: {x} inside",
                        t.kind
                    );
                    signed = x.distance(q);
                }
                worst = worst.min(signed);
            }
        }
    }
    eprintln!("nearest resized garment vertex to the body over 200 shapes: {worst:.4} m");
    assert!(worst > 0.0, "a resized garment vertex is {worst} m inside the body");
}

/// An outfit of one garment (an outfit.json edited down to its trousers)
/// builds that garment, attached at the waist, where it panicked on the
/// layering of an upper garment over a lower one.
#[test]
fn an_outfit_of_one_garment_builds_it() {
    use c3d::garment::outfit::sample;
    let m = default_model(Gender::Male);
    let mut params = sample(0, true, None);
    params.whole = None;
    params.garments.retain(|g| matches!(g.kind, Kind::Trousers | Kind::Skirt));
    params.garments.truncate(1);
    assert_eq!(params.garments.len(), 1, "seed 0 draws a lower garment");
    let shape = c3d::garment::garment_betas(&[], params.tightness, m.size_betas_grow());
    let body = m.pose(&shape, &rest_pose(), Vec3::ZERO).unwrap();
    let built = c3d::outfit::build(m, &shape, &params, &body.vertices).unwrap();
    assert_eq!(built.len(), 1);
    assert!(is_oriented_manifold(&built[0].mesh.faces));
    assert!(!built[0].spec.attach.is_empty(), "its waist is attached to the body");
}

/// A sewn dress is manifold and holds both parts, joined by sewing springs
/// along the whole waist, its seam closed in the rest shape.
#[test]
fn a_sewn_dress_is_manifold_and_holds_both_parts() {
    use c3d::garment::outfit::{sample, Whole};
    let m = default_model(Gender::Female);
    let seed = (0..100).find(|&s| sample(s, false, None).whole == Some(Whole::Dress)).expect("a dress in 100 seeds");
    let params = sample(seed, false, None);
    let shape = c3d::garment::garment_betas(&[], params.tightness, m.size_betas_grow());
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
    // Closed in the rest shape: left open, the rest-length-0 springs
    // snapped it shut on the first substep (p99 strain 5 % on frame 0).
    let widest = gap.fold(0.0, f32::max);
    assert!(widest < 1e-6, "a seam spans {widest} m at rest");
    // One to one: no vertex in two sewing springs (several pulled onto one
    // point collapse the edges between them and stretch the next ones).
    let mut ends: Vec<u32> = d.spec.sewing.iter().flat_map(|&(a, b)| [a, b]).collect();
    ends.sort_unstable();
    let n = ends.len();
    ends.dedup();
    assert_eq!(ends.len(), n, "a vertex is in two sewing springs");
}

/// Sampled outfit `seed` (male for odd seeds) built on the rest body it is
/// sized for (β = 0 plus its drawn γ): the model, the draw, that body's
/// vertices, and the garments.
fn sampled_on_rest_body(
    seed: u64,
) -> (&'static c3d::BodyModel, c3d::garment::outfit::OutfitParams, Vec<Vec3>, Vec<c3d::outfit::Built>) {
    let male = seed % 2 == 1;
    let m = default_model(if male { Gender::Male } else { Gender::Female });
    let params = c3d::garment::outfit::sample(seed, male, None);
    let shape = c3d::garment::garment_betas(&[], params.tightness, m.size_betas_grow());
    let body = m.pose(&shape, &rest_pose(), Vec3::ZERO).unwrap().vertices;
    let built = c3d::outfit::build(m, &shape, &params, &body).unwrap();
    (m, params, body, built)
}

/// Sampled outfits, shaped, cut and resized, keep no slivers: at most one
/// edge in a thousand is shorter than 30 % of the garment's mean edge (cuts
/// and necklines leave them; `c3d::garment::remesh` collapses them), no
/// triangle is lower than 2.5 % of its longest edge (`remesh` flips or
/// clips them; a crushed hinge's gradient is capped below 0.5 %, `c3d::sim::cloth::FLAT`,
/// and a crushed 0.2 mm-high one had blown a run up: before the mending,
/// seed 0's trousers held one at 0.2 %), and each garment stays an
/// oriented manifold.
#[test]
fn sampled_outfits_have_no_slivers() {
    for seed in 0..12u64 {
        for g in sampled_on_rest_body(seed).3 {
            let p = &g.mesh.positions;
            let edges: Vec<f32> = g
                .mesh
                .faces
                .iter()
                .flat_map(|f| (0..3).map(move |k| p[f[k] as usize].distance(p[f[(k + 1) % 3] as usize])))
                .collect();
            let mean = edges.iter().sum::<f32>() / edges.len() as f32;
            let slivers = edges.iter().filter(|&&e| e < 0.3 * mean).count();
            eprintln!("seed {seed} {}: {slivers} of {} edges under 30 % of the mean", g.name, edges.len());
            assert!(slivers * 1000 <= edges.len(), "seed {seed} {}: {slivers} slivers", g.name);
            // Nor flat triangles: height over the longest edge, relative to it.
            let flat = |f: &[u32; 3]| {
                let [a, b, c] = f.map(|v| p[v as usize]);
                let longest = a.distance_squared(b).max(b.distance_squared(c)).max(c.distance_squared(a));
                (b - a).cross(c - a).length() / longest
            };
            let flattest = g.mesh.faces.iter().map(flat).fold(1.0, f32::min);
            let under = g.mesh.faces.iter().filter(|f| flat(f) < 0.025).count();
            eprintln!("seed {seed} {}: flattest triangle {flattest:.3}, {under} under 0.025", g.name);
            assert_eq!(under, 0, "seed {seed} {}: {under} triangles lower than 2.5 % of their longest edge", g.name);
            assert!(is_oriented_manifold(&g.mesh.faces), "seed {seed} {}: not an oriented manifold", g.name);
        }
    }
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
    // The variant cuts: an open t-shirt with a V neck.
    let seed = (0..200).find(|&s| sample(s, false, None).whole.is_none()).unwrap();
    let mut params = sample(seed, false, Some([0.0, 0.0]));
    let upper = &mut params.garments[0];
    upper.kind = Kind::Tshirt;
    upper.shaping.clear();
    upper.cuts = vec![(c3d::garment::CutPart::Sleeves, 0.3)];
    (upper.neckline, upper.neck_depth, upper.open_front) = (c3d::garment::Neckline::V, 0.12, true);
    let built = c3d::outfit::build(m, &[], &params, first).unwrap();
    assert_eq!(built.len(), 2);
    let shirt = built.iter().find(|b| b.name == "Tshirt").expect("the t-shirt");
    assert_eq!(built[1].name, "Tshirt", "the upper garment is the outer layer");
    check("open V-neck Tshirt".into(), &shirt.mesh, &shirt.spec);
}

/// Tightness: a positive γ1 or γ2 gives a smaller garment, for each gender
/// (the paper's sign rules, (−1)^(g+1) on β1 and + on β2, assume SMPL's
/// gender-flipped first component and its thinning second;
/// `garment_betas` takes each sign from the model instead, and this checks
/// what it does on the open body, whose β2 fattens it).
#[test]
fn positive_tightness_gives_a_smaller_garment() {
    use c3d::garment::{garment_betas, resize};
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let pose = |b: &[f32]| m.pose(b, &rest_pose(), Vec3::ZERO).unwrap();
        let mean = pose(&[]);
        let t = template(Kind::Tshirt, &mean.vertices, &m.faces, &m.parts, &mean.joints).unwrap();
        // Size as cloth area: on the open body β1 is mostly stature, so the
        // torso's girth alone hardly moves with it.
        let area = |gamma: [f32; 2]| {
            let b = garment_betas(&[], gamma, m.size_betas_grow());
            let r = resize(&t, &mean.vertices, &pose(&b).vertices, &m.faces);
            let p = &r.mesh.positions;
            r.mesh
                .faces
                .iter()
                .map(|f| {
                    0.5 * (p[f[1] as usize] - p[f[0] as usize]).cross(p[f[2] as usize] - p[f[0] as usize]).length()
                })
                .sum::<f32>()
        };
        for (k, name) in [(0, "γ1"), (1, "γ2")] {
            let at = |g: f32| {
                let mut gamma = [0.0; 2];
                gamma[k] = g;
                area(gamma)
            };
            let (tight, loose) = (at(0.5), at(-1.5));
            eprintln!("{gender:?}: t-shirt area {tight:.4} m² at {name} = 0.5, {loose:.4} m² at {name} = -1.5");
            assert!(tight < loose, "{gender:?}: a positive {name} should give the smaller garment");
        }
    }
}

/// Neckline variants: each stays an oriented manifold with one neck loop,
/// which reaches `depth` below the crew neck at the front's midline; an
/// open front joins the neck and the hem into one `Opening` loop and
/// leaves no cloth on the front's midline.
#[test]
fn necklines_and_open_fronts_cut_cleanly() {
    use c3d::garment::{cut_neckline, open_front, Neckline, NECK_DEPTH, OPENING_HALF_WIDTH};
    let m = default_model(Gender::Female);
    let body = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
    for kind in [Kind::Tshirt, Kind::Top] {
        let t = template(kind, &body.vertices, &m.faces, &m.parts, &body.joints).unwrap();
        eprintln!(
            "{kind:?} template: shortest edge {:.5} m, {} under 1 mm",
            shortest_edge(&t.mesh),
            short_edges(&t.mesh, 1e-3)
        );
        let neck = |t: &c3d::garment::Template| t.loops.iter().find(|l| l.0 == LoopName::Neck).unwrap().1.clone();
        let crew = neck(&t);
        let top_z = crew.iter().map(|&v| t.mesh.positions[v as usize].z).sum::<f32>() / crew.len() as f32;
        let cx = crew.iter().map(|&v| t.mesh.positions[v as usize].x).sum::<f32>() / crew.len() as f32;
        for (shape, (_, hi)) in NECK_DEPTH {
            if shape == Neckline::Crew {
                continue;
            }
            let c = cut_neckline(&t, shape, hi).unwrap_or_else(|e| panic!("{kind:?} {shape:?}: {e}"));
            assert!(is_oriented_manifold(&c.mesh.faces), "{kind:?} {shape:?}: not an oriented manifold");
            let names: Vec<LoopName> = c.loops.iter().map(|l| l.0).collect();
            assert_eq!(names, t.loops.iter().map(|l| l.0).collect::<Vec<_>>(), "{kind:?} {shape:?}: loops");
            // The neck loop's lowest point near the front midline.
            let p = &c.mesh.positions;
            let low = neck(&c)
                .iter()
                .map(|&v| p[v as usize])
                .filter(|q| (q.x - cx).abs() < 0.03)
                .map(|q| top_z - q.z)
                .fold(0.0, f32::max);
            eprintln!("{kind:?} {shape:?} at depth {hi}: the neck reaches {low:.3} m below the crew neck");
            assert!(low > 0.6 * hi && low < hi + 0.03, "{kind:?} {shape:?}: {low} m deep, asked {hi}");
            assert!(c.mesh.positions.len() < t.mesh.positions.len());
            // No slivers from the cut (the template's own few stay).
            let short = short_edges(&c.mesh, 1e-3);
            assert!(short <= short_edges(&t.mesh, 1e-3), "{kind:?} {shape:?}: {short} edges under 1 mm");
        }
        let o = open_front(&t).unwrap();
        let short = short_edges(&o.mesh, 1e-3);
        assert!(short <= short_edges(&t.mesh, 1e-3), "{kind:?} open: {short} edges under 1 mm");
        assert!(is_oriented_manifold(&o.mesh.faces), "{kind:?} open: not an oriented manifold");
        let names: Vec<LoopName> = o.loops.iter().map(|l| l.0).collect();
        assert_eq!(names, vec![LoopName::LeftCuff, LoopName::RightCuff, LoopName::Opening], "{kind:?} open");
        let centre_y = crew.iter().map(|&v| t.mesh.positions[v as usize].y).sum::<f32>() / crew.len() as f32;
        let on_midline = o
            .mesh
            .positions
            .iter()
            .filter(|q| q.y < centre_y && (q.x - cx).abs() < OPENING_HALF_WIDTH - 0.0021)
            .count();
        assert_eq!(on_midline, 0, "{kind:?} open: cloth left on the front's midline");
        let opening = &o.loops.iter().find(|l| l.0 == LoopName::Opening).unwrap().1;
        let zs: Vec<f32> = opening.iter().map(|&v| o.mesh.positions[v as usize].z).collect();
        let span =
            zs.iter().cloned().fold(f32::NEG_INFINITY, f32::max) - zs.iter().cloned().fold(f32::INFINITY, f32::min);
        assert!(span > 0.25, "{kind:?} open: the opening spans {span} m, not neck to hem");
    }
}

/// Eq. 1 narrowing stops at the body plus the clearance: the narrowest
/// draw on every part (α1 at its most negative, no flare) leaves the
/// sleeves and legs skin-tight over forearm and calf, never inside.
#[test]
fn narrowing_stops_at_the_body() {
    use c3d::garment::outfit::ALPHA1_NARROW;
    use c3d::garment::template::MIN_CLEARANCE;
    use c3d::garment::{shape, Shaping};
    let (m, body) = rest_female();
    let joints = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap().joints;
    let inside = c3d::measure::Inside::new(&body, &m.faces);
    let s = Shaping { alpha1: ALPHA1_NARROW.0, alpha2: 0.0, x_offset: 0.0 };
    for kind in [Kind::Tshirt, Kind::Trousers] {
        let t = template(kind, &body, &m.faces, &m.parts, &joints).unwrap();
        let shaped = shape(&t, |_| Some(s), &body, &m.faces);
        let (mut tight, mut worst) = (0, f32::INFINITY);
        for (a, b) in shaped.mesh.positions.iter().zip(&t.mesh.positions) {
            assert!(
                inside.depth(*a).is_none(),
                "{kind:?}: {a} is inside the body (from {b}: {:?} inside, {} m away)",
                inside.depth(*b),
                inside.distance(*b)
            );
            let d = inside.distance(*a);
            worst = worst.min(d);
            // Vertices that shaping moved and that now sit at the clearance.
            tight += usize::from(a.distance(*b) > 0.0 && d < MIN_CLEARANCE + 1e-3);
        }
        eprintln!("{kind:?}: {tight} vertices skin-tight, nearest {:.2} mm", worst * 1e3);
        // The template's own clearance may be less in places (push_out's
        // tangent planes); shaping never takes a vertex closer than that.
        assert!(worst > 0.5 * MIN_CLEARANCE, "{kind:?}: a vertex {worst} m from the body");
        assert!(tight > 100, "{kind:?}: only {tight} vertices reached the body; did narrowing stop early?");
    }
}

/// No sampled outfit's rest garment, shaped, cut and resized, has a vertex
/// inside the body it was sized for (β + γ in the rest pose), by the
/// winding number of the whole body. Before narrowing stopped at the body,
/// 8 of these 36 garments had up to 700 vertices inside, 3 cm deep.
#[test]
fn sampled_rest_garments_are_outside_their_body() {
    for seed in 0..24u64 {
        let (m, _, body, built) = sampled_on_rest_body(seed);
        let inside = c3d::measure::Inside::new(&body, &m.faces);
        for g in built {
            let deep: Vec<f32> = g.mesh.positions.iter().filter_map(|p| inside.depth(*p)).collect();
            let deepest = deep.iter().copied().fold(0.0, f32::max);
            eprintln!("seed {seed} {}: {} inside, deepest {:.1} mm", g.name, deep.len(), deepest * 1e3);
            assert!(
                deep.is_empty(),
                "seed {seed} {}: {} vertices inside, {:.1} mm deep",
                g.name,
                deep.len(),
                deepest * 1e3
            );
        }
    }
}

/// Issue 11's check at the defaults: every garment type (t-shirt and
/// trousers, top and skirt, jumpsuit, dress; sampled outfits on the female
/// body, fitted: γ = 0, so no shape transition; the extremes of γ are the
/// dataset's acceptance, issue 12) on `walk`, `run`, `jump`, `turn` and `dance`, 60
/// recorded frames after the pose transition. By the independent measure
/// (winding number of the whole body) no vertex is deeper than 5 mm, and
/// no garment's max strain reaches 100 %. 20 simulations: about 25 minutes
/// on 2 cores. `tools/quality/five_motions.sh OUT` runs the same 20 through
/// the CLI, each a sample to look at and replay.
#[test]
#[ignore = "passes since stop 37 (0 of 30; worst max strain 95 %, deepest 1.6 mm; stop 35: 1 of 30, stop 34: 5, on the posed body at 2fdfa8c: 8), but takes 25 min on 2 cores; tools/quality/five_motions.sh runs the same 20 through the CLI"]
fn every_garment_type_on_five_motions_at_the_defaults() {
    use c3d::garment::outfit::{sample, Whole};
    use c3d::garment::Kind;
    let pick = |want: &dyn Fn(&c3d::garment::outfit::OutfitParams) -> bool| {
        (0..500).map(|s| sample(s, false, Some([0.0, 0.0]))).find(|o| want(o)).expect("a seed draws it")
    };
    let kinds = |o: &c3d::garment::outfit::OutfitParams| o.garments.iter().map(|g| g.kind).collect::<Vec<_>>();
    let outfits = [
        pick(&|o| o.whole.is_none() && kinds(o) == [Kind::Tshirt, Kind::Trousers]),
        pick(&|o| o.whole.is_none() && kinds(o) == [Kind::Top, Kind::Skirt]),
        pick(&|o| o.whole == Some(Whole::Jumpsuit)),
        pick(&|o| o.whole == Some(Whole::Dress)),
    ];
    let out = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for motion in ["walk", "run", "jump", "turn", "dance"] {
        for outfit in &outfits {
            let req = c3d::simulate::Request {
                dressing: c3d::simulate::Dressing::Outfit(outfit.clone()),
                motion: c3d::human::MotionRequest::new(motion),
                gender: Gender::Female,
                shape: &[],
                body_model: None,
                collider: None,
                frames: Some(60),
                record_transitions: false,
                config: c3d::sim::solver::Config::default(),
                // As the dataset simulates: the body's self-collisions
                // solved and its folds smoothed (`SELF=1` in the script).
                self_collision: true,
                stop_if: None,
                slide_limit: None,
                out: out.path(),
            };
            let s = match c3d::simulate::run(&req, None, &mut |_, _| {}) {
                Ok(s) => s,
                Err(e) => {
                    failures.push(format!("{motion} (seed {}): {e}", outfit.seed));
                    continue;
                }
            };
            for (k, g) in s.garments.iter().enumerate() {
                let deepest = s.report.quality.iter().map(|f| f.q.garments[k].deepest_inside).fold(0.0, f32::max);
                let strain = s.report.quality.iter().map(|f| f.q.garments[k].max_strain).fold(0.0, f32::max);
                let what = format!("{motion} {} (seed {})", g.name, outfit.seed);
                eprintln!("{what}: deepest {:.1} mm, max strain {:.0} %", deepest * 1e3, strain * 100.0);
                if deepest > 0.005 || strain >= 1.0 {
                    failures.push(format!("{what}: {:.1} mm deep, max strain {:.0} %", deepest * 1e3, strain * 100.0));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} of 30 garment runs fail:\n{}", failures.len(), failures.join("\n"));
}

/// An outer garment starts outside the inner one: in 24 sampled two-piece
/// outfits no upper-garment vertex lies under the lower garment (behind its
/// nearest triangle within 1 cm and over it: the rule of the solver's layer
/// check, `inside_inner`). Before `layer::clear_of`, 12 of these 24 had up
/// to 684 vertices (7.5 %) under it, 1 cm deep, and the dataset rejected
/// such draws at frame 0 ("outer vertices through the inner garment").
#[test]
fn layered_rest_garments_start_outside_the_inner_one() {
    let mut outfits = 0;
    for seed in 0..40u64 {
        let (_, params, _, built) = sampled_on_rest_body(seed);
        if params.whole.is_some() {
            continue;
        }
        outfits += 1;
        let (inner, outer) = (&built[0], &built[1]);
        let near = c3d::measure::Inside::new(&inner.mesh.positions, &inner.mesh.faces);
        let under = outer
            .mesh
            .positions
            .iter()
            .filter(|o| {
                let (q, d, t) = near.closest(**o).unwrap();
                let f = near.triangle(t);
                let s = (**o - q).dot((f[1] - f[0]).cross(f[2] - f[0]).normalize_or_zero());
                d < 0.01 && s < 0.0 && s * s >= 0.25 * d * d
            })
            .count();
        eprintln!("seed {seed}: {} over {}: {under} vertices under it", outer.name, inner.name);
        assert_eq!(under, 0, "seed {seed}: {under} of the {}'s vertices under the {}", outer.name, inner.name);
    }
    assert!(outfits >= 20, "{outfits} two-piece outfits");
}

/// A template rests on what carries it: an upper garment's shoulders and a
/// lower garment's waistband sit at the clearance, not the full ease, so the
/// simulation does not open with a garment falling onto the body; elsewhere
/// it keeps its ease.
#[test]
fn templates_rest_on_the_shoulders_and_the_waist() {
    use c3d::garment::template::{CARRIED_EASE, EASE};
    for gender in [Gender::Female, Gender::Male] {
        let m = default_model(gender);
        let body = m.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
        let inside = c3d::sim::measure::Inside::new(&body.vertices, &m.faces);
        for kind in Kind::ALL {
            let t = template(kind, &body.vertices, &m.faces, &m.parts, &body.joints).unwrap();
            let p = &t.mesh.positions;
            let normals = c3d::body::vertex_normals(p, &t.mesh.faces);
            let top = p.iter().map(|x| x.z).fold(f32::MIN, f32::max);
            let (mut carried, mut free) = (Vec::new(), Vec::new());
            for (x, n) in p.iter().zip(&normals) {
                let d = inside.distance(*x);
                let upper = matches!(kind, Kind::Tshirt | Kind::Top);
                if upper && n.z > 0.7 || !upper && top - x.z < 0.01 {
                    carried.push(d);
                } else if upper && n.z.abs() < 0.3 || !upper && top - x.z > 0.15 {
                    free.push(d);
                }
            }
            let median = |v: &mut Vec<f32>| {
                v.sort_by(f32::total_cmp);
                v[v.len() / 2]
            };
            let (c, f) = (median(&mut carried), median(&mut free));
            eprintln!(
                "{gender:?} {kind:?}: median clearance {:.1} mm where carried, {:.1} mm elsewhere",
                c * 1e3,
                f * 1e3
            );
            assert!(c < CARRIED_EASE + 0.003, "{gender:?} {kind:?}: carried at {c} m");
            assert!(f > 0.6 * EASE, "{gender:?} {kind:?}: eased by {f} m");
        }
    }
}
