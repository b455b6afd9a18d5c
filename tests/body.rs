//! The embedded open body model: shape space, posing, geometry.

use c3d::body::{vertex_normals, Theta, JOINTS, UPRIGHT};
use c3d::glam::{Quat, Vec3};
use c3d::io::default_model;
use c3d::Gender;

fn upright() -> Theta {
    let mut t = [Vec3::ZERO; JOINTS];
    t[0] = UPRIGHT;
    t
}

fn height(v: &[Vec3]) -> f32 {
    let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p.z), hi.max(p.z)));
    hi - lo
}

fn volume(v: &[Vec3], f: &[[u32; 3]]) -> f32 {
    f.iter().map(|t| v[t[0] as usize].dot(v[t[1] as usize].cross(v[t[2] as usize])) / 6.0).sum()
}

#[test]
fn default_bodies_stand_1_5_to_1_95_m_tall_in_z_up() {
    for g in [Gender::Female, Gender::Male] {
        let m = default_model(g);
        let p = m.pose(&[], &upright(), Vec3::ZERO).unwrap();
        let h = height(&p.vertices);
        assert!((1.5..=1.95).contains(&h), "{g:?} is {h} m");
        // Head above pelvis above ankles, in world Z.
        assert!(p.joints[15].z > p.joints[0].z && p.joints[0].z > p.joints[7].z);
        // Facing -Y: the nose (front-most head vertex) has negative Y relative to the head joint.
        let front = p.vertices.iter().map(|v| v.y).fold(f32::MAX, f32::min);
        assert!(front < p.joints[0].y - 0.05);
        // The left hand is at +X (the body's left when facing -Y is the viewer's right).
        assert!(p.joints[22].x > 0.5 && p.joints[23].x < -0.5, "T-pose arms");
    }
}

#[test]
fn beta1_is_size_and_beta2_is_fatness() {
    let m = default_model(Gender::Female);
    let pose = |b: &[f32]| m.pose(b, &upright(), Vec3::ZERO).unwrap().vertices;
    let (small, big) = (pose(&[-2.0]), pose(&[2.0]));
    assert!(height(&big) > height(&small) + 0.2, "{} vs {}", height(&big), height(&small));
    assert!(volume(&big, &m.faces) > volume(&small, &m.faces));
    let (thin, fat) = (pose(&[0.0, -2.0]), pose(&[0.0, 2.0]));
    assert!(volume(&fat, &m.faces) > 1.2 * volume(&thin, &m.faces));
    assert!((height(&fat) - height(&thin)).abs() < 0.05, "beta2 barely changes height");
}

#[test]
fn surface_is_closed_and_outward() {
    let m = default_model(Gender::Male);
    let mut edges = std::collections::HashMap::new();
    for f in &m.faces {
        for k in 0..3 {
            *edges.entry((f[k], f[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    assert!(edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)), "closed, oriented");
    let volume_l = volume(&m.template, &m.faces) * 1000.0;
    assert!((40.0..120.0).contains(&volume_l), "{volume_l} L, positive means outward normals");
}

#[test]
fn joints_follow_the_regressor_and_rotation_rotates_everything() {
    let m = default_model(Gender::Female);
    let betas = [1.0, -0.5, 0.3];
    let shaped = m.shape(&betas).unwrap();
    let rest = m.pose_shaped(&shaped, &[Vec3::ZERO; JOINTS], Vec3::ZERO).unwrap();
    let worst = rest.vertices.iter().zip(&shaped.vertices).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
    assert!(worst < 1e-5, "zero pose is the shaped template (off by {worst} m)");
    let regressed = m.regress(&shaped.vertices);
    for (a, b) in rest.joints.iter().zip(&regressed) {
        assert!(a.abs_diff_eq(*b, 1e-5));
    }
    let mut theta = [Vec3::ZERO; JOINTS];
    let axis_angle = Vec3::new(0.3, -1.1, 0.4);
    theta[0] = axis_angle;
    let rotated = m.pose_shaped(&shaped, &theta, Vec3::new(0.1, 0.2, 0.3)).unwrap();
    let q = Quat::from_scaled_axis(axis_angle);
    let root = shaped.joints[0];
    for (p, r) in rotated.vertices.iter().zip(&shaped.vertices) {
        let expect = q * (*r - root) + root + Vec3::new(0.1, 0.2, 0.3);
        assert!(p.abs_diff_eq(expect, 1e-4), "{p} vs {expect}");
    }
}

#[test]
fn normals_point_outward() {
    let m = default_model(Gender::Female);
    let n = vertex_normals(&m.template, &m.faces);
    // At the extreme vertex along each axis the normal points further along it.
    for axis in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z] {
        let far = (0..m.template.len()).max_by(|&a, &b| m.template[a].dot(axis).total_cmp(&m.template[b].dot(axis)));
        let far = far.unwrap();
        assert!(n[far].dot(axis) > 0.5, "{axis}: {}", n[far]);
    }
}

/// Feet don't visibly slide: each foot stands still (horizontal speed under
/// 15% of the body's) for a stance phase of every gait cycle, while the body
/// keeps moving. A foot that slides never stands still.
#[test]
fn feet_stand_still_while_walking_and_running() {
    use c3d::motion::procedural::{generate, Params};
    let m = default_model(Gender::Female);
    for (name, min_share) in [("walk", 0.4), ("run", 0.25)] {
        let motion = generate(name, &Params { seconds: 4.0, ..Default::default() }).unwrap();
        let posed = m.pose_motion(&[], &motion).unwrap();
        let dt = 1.0 / motion.fps;
        let flat = |v: Vec3| Vec3::new(v.x, v.y, 0.0);
        let steps = posed.frames.len() - 1;
        let body = posed.frames.windows(2).map(|w| flat(w[1].joints[0] - w[0].joints[0]).length() / dt).sum::<f32>()
            / steps as f32;
        for ankle in [7, 8] {
            let still = posed
                .frames
                .windows(2)
                .filter(|w| flat(w[1].joints[ankle] - w[0].joints[ankle]).length() / dt < 0.15 * body)
                .count();
            let share = still as f32 / steps as f32;
            eprintln!("{name}: body {body:.2} m/s, ankle {ankle} still in {:.0}% of frames", share * 100.0);
            assert!(share >= min_share, "{name}: ankle {ankle} stands still in only {:.0}% of frames", share * 100.0);
        }
        assert!(body > 0.8, "{name} moves forward ({body} m/s)");
    }
}

/// θ with both upper arms lowered by `down` from the T-pose (past 90°
/// pushes them into the body) and elbows flexed by `elbow`.
fn arms_down(down: f32, elbow: f32) -> Theta {
    let mut t = upright();
    t[16] = Vec3::new(0.0, 0.0, -down);
    t[17] = Vec3::new(0.0, 0.0, down);
    t[18] = Vec3::new(0.0, -elbow, 0.0);
    t[19] = Vec3::new(0.0, elbow, 0.0);
    t
}

#[test]
fn arms_pressed_into_the_torso_are_separated() {
    use c3d::selfcollision::{FrameClass, SelfCollision};
    for g in [Gender::Female, Gender::Male] {
        let m = default_model(g);
        let sc = SelfCollision::new(m);
        let mut v = m.pose(&[0.0, 1.0], &arms_down(1.65, 1.57), Vec3::ZERO).unwrap().vertices;
        let before = sc.count_intersections(&v);
        assert!(before > 0, "{g:?}: the crafted pose must intersect");
        let class = sc.solve(&mut v);
        assert!(matches!(class, FrameClass::Solved { .. }), "{g:?}: {class:?}");
        assert_eq!(sc.count_intersections(&v), 0, "{g:?}: intersections left after solving ({before} before)");
    }
}

/// Knees turned in until the shins cross: the shins (and thighs) are
/// pushed apart, leaving at least the separation (room for two layers of
/// cloth) between the two shins' vertices.
#[test]
fn crossed_shins_are_separated_with_room_for_cloth() {
    use c3d::selfcollision::{FrameClass, SelfCollision, SEPARATION};
    let m = default_model(Gender::Female);
    let sc = SelfCollision::new(m);
    let mut t = upright();
    // Hips adducted and turned in, knees bent: the shins meet.
    t[1] = Vec3::new(0.0, 0.35, -0.16);
    t[2] = Vec3::new(0.0, -0.35, 0.16);
    t[4] = Vec3::new(0.35, 0.0, 0.0);
    t[5] = Vec3::new(0.35, 0.0, 0.0);
    let mut v = m.pose(&[0.0, 1.5], &t, Vec3::ZERO).unwrap().vertices;
    let pairs = sc.intersections_by_pair(&v);
    assert!(
        pairs.iter().any(|(n, _)| n == "left shin / right shin"),
        "the crafted pose must cross the shins: {pairs:?}"
    );
    let class = sc.solve(&mut v);
    assert!(matches!(class, FrameClass::Solved { .. }), "{class:?}");
    assert_eq!(sc.count_intersections(&v), 0);
    let shin = |j: u8| (0..v.len()).filter(|&i| m.parts[i] == j).map(|i| v[i]).collect::<Vec<_>>();
    let (left, right) = (shin(4), shin(5));
    let gap = left.iter().flat_map(|a| right.iter().map(move |b| a.distance(*b))).fold(f32::MAX, f32::min);
    assert!(gap >= 0.9 * SEPARATION, "the shins are {:.1} mm apart", gap * 1000.0);
}

#[test]
fn hand_through_thigh_is_rejected() {
    use c3d::selfcollision::{FrameClass, SelfCollision};
    let m = default_model(Gender::Female);
    let sc = SelfCollision::new(m);
    let mut v = m.pose(&[], &arms_down(1.85, 0.0), Vec3::ZERO).unwrap().vertices;
    match sc.solve(&mut v) {
        FrameClass::Unsolvable { reason } => assert!(reason.contains("thigh"), "{reason}"),
        other => panic!("expected a rejection, got {other:?}"),
    }
}

#[test]
fn rest_pose_is_clean() {
    use c3d::selfcollision::{FrameClass, SelfCollision};
    let m = default_model(Gender::Male);
    let mut v = m.pose(&[], &c3d::motion::rest_pose(), Vec3::ZERO).unwrap().vertices;
    assert_eq!(SelfCollision::new(m).solve(&mut v), FrameClass::Clean);
}

/// Walking with hanging arms squeezes the armpits; every frame is solvable.
#[test]
fn walking_frames_are_all_solvable() {
    use c3d::motion::procedural::{generate, Params};
    use c3d::selfcollision::SelfCollision;
    let m = default_model(Gender::Female);
    let motion = generate("walk", &Params { seconds: 2.0, ..Default::default() }).unwrap();
    let mut posed = m.pose_motion(&[], &motion).unwrap();
    let sc = SelfCollision::new(m);
    let (_, report) = sc.solve_frames(&mut posed.frames);
    assert_eq!(report.unsolvable, 0, "{report:?}");
    assert!(posed.frames.iter().all(|f| sc.count_intersections(&f.vertices) == 0));
}

/// The quality report's penetration measure (fast winding number over a BVH)
/// against the brute-force sum over every triangle, on the posed body:
/// points 3 mm inside and outside the surface along its normals, in the
/// armpits and between the thighs, and scattered through the body's box.
#[test]
fn fast_winding_number_agrees_with_brute_force_on_the_body() {
    use c3d::sim::measure::{exact_winding, Inside};
    let m = default_model(Gender::Male);
    let v = m.pose(&[0.0, 0.0], &arms_down(1.2, 0.3), Vec3::ZERO).unwrap().vertices;
    let n = vertex_normals(&v, &m.faces);
    let inside = Inside::new(&v, &m.faces);
    let tris: Vec<[Vec3; 3]> = m.faces.iter().map(|f| f.map(|i| v[i as usize])).collect();
    let (lo, hi) = v.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), p| (a.min(*p), b.max(*p)));
    let mut points: Vec<Vec3> =
        (0..v.len()).step_by(37).flat_map(|i| [v[i] - 0.003 * n[i], v[i] + 0.003 * n[i]]).collect();
    points.extend((0..300).map(|k| {
        let t = Vec3::new((k as f32 * 0.618).fract(), (k as f32 * 0.414).fract(), (k as f32 * 0.732).fract());
        lo + (hi - lo) * t
    }));
    let (mut worst, mut found) = (0.0f32, 0);
    for &q in &points {
        let (fast, exact) = (inside.winding(q), exact_winding(q, &tris));
        worst = worst.max((fast - exact).abs());
        assert_eq!(inside.depth(q).is_some(), exact.abs() > 0.5, "{q}: fast {fast}, exact {exact}");
        found += usize::from(exact.abs() > 0.5);
    }
    eprintln!("{} points, {found} inside; fast winding within {worst} of brute force", points.len());
    assert!(found > points.len() / 4, "the points must test the inside too");
    assert!(worst < 0.15, "fast winding strays {worst}");
}

/// Inside or outside by the angle-weighted pseudo-normal at the nearest
/// point of the whole body (what the collision kernel decides with among
/// its candidates) agrees with the winding number, on the posed body.
#[test]
fn pseudo_normals_agree_with_the_winding_number_on_the_body() {
    use c3d::geometry::{closest_feature, edge_neighbours, pseudo_normals, EDGE, FACE};
    use c3d::sim::measure::Inside;
    let m = default_model(Gender::Female);
    // A pose whose surface doesn't cross itself: where two parts overlap, the
    // nearest surface to a point inside one can be the other's, and only the
    // winding number still tells (why the quality measure uses it).
    let v = m.pose(&[0.0, 0.0], &arms_down(0.7, 0.3), Vec3::ZERO).unwrap().vertices;
    assert_eq!(c3d::selfcollision::SelfCollision::new(m).count_intersections(&v), 0);
    let n = vertex_normals(&v, &m.faces);
    let (vn, en) = pseudo_normals(&v, &m.faces, &edge_neighbours(&m.faces));
    let inside = Inside::new(&v, &m.faces);
    let (mut checked, mut disagree) = (0, 0);
    for i in (0..v.len()).step_by(23) {
        for q in [v[i] - 0.004 * n[i], v[i] + 0.004 * n[i], v[i] - 0.012 * n[i]] {
            let mut best = (f32::INFINITY, 0.0f32);
            for (t, f) in m.faces.iter().enumerate() {
                let tri = f.map(|k| v[k as usize]);
                let (p, feature) = closest_feature(q, tri);
                let d = q.distance_squared(p);
                if d < best.0 {
                    let normal = match feature {
                        FACE => (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize(),
                        e if e >= EDGE => en[t][(e - EDGE) as usize],
                        c => vn[f[c as usize] as usize],
                    };
                    best = (d, (q - p).dot(normal));
                }
            }
            if (best.1 < 0.0) != (inside.winding(q) > 0.5) {
                eprintln!("{q} (vertex {i}, part {}): side {}, winding {}", m.parts[i], best.1, inside.winding(q));
                disagree += 1;
            }
            checked += 1;
        }
    }
    // The few that differ lie in the toes, whose surface folds through
    // itself: there only the winding number is right.
    eprintln!("{disagree} of {checked} points disagree");
    assert!(disagree * 200 <= checked, "{disagree} of {checked} points disagree");
}

/// Issue 12's first goal, for the body stage alone (no cloth): over 48
/// slots of a default dataset, the draws the body stage rejects (an
/// unsolvable self-collision) and the motions they take with them.
#[test]
fn the_body_stage_keeps_the_drawn_motion_mix() {
    let plan = c3d::dataset::Plan {
        seed: 0,
        sequences: 48,
        frames: 300,
        motions: None,
        substeps: c3d::sim::solver::Config::default().substeps,
        cg_iterations: c3d::sim::solver::Config::default().cg_iterations,
        body_models: None,
        still: false,
        renders: Vec::new(),
    };
    let mut by_motion: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    let mut reasons = Vec::new();
    for slot in 0..plan.sequences {
        let (motion, rejected) = c3d::dataset::body_stage(&plan, slot, 0).unwrap();
        let e = by_motion.entry(motion.clone()).or_default();
        e.0 += 1;
        if let Some(r) = rejected {
            e.1 += 1;
            reasons.push(format!("slot {slot} {motion}: {r}"));
        }
    }
    let rejected: usize = by_motion.values().map(|v| v.1).sum();
    eprintln!(
        "body stage: {rejected} of {} draws rejected; by motion (drawn, rejected): {by_motion:?}",
        plan.sequences
    );
    for r in &reasons {
        eprintln!("  {r}");
    }
    assert!(rejected * 10 <= plan.sequences, "{rejected} of {} rejected: {reasons:#?}", plan.sequences);
    for (m, (drawn, rej)) in &by_motion {
        assert!(rej * 5 <= *drawn, "{m}: {rej} of {drawn} rejected");
    }
}

/// Vertices of the parts garments cover (the body stage's fold smoothing;
/// head, hands and feet excluded) and their one-ring.
fn near_covered(m: &c3d::body::BodyModel) -> Vec<bool> {
    let covered = |i: usize| ![7, 8, 10, 11, 15, 20, 21, 22, 23].contains(&m.parts[i]);
    let mut near = vec![false; m.template.len()];
    for f in &m.faces {
        if f.iter().any(|&i| covered(i as usize)) {
            f.iter().for_each(|&i| near[i as usize] = true);
        }
    }
    near
}

/// A thigh swung forward (hip flexed, as a running stride does) folds the
/// groin's skin over itself: neighbouring faces that the template has at an
/// open angle end back to back, and the inverted sheet makes the crease
/// between thigh and pelvis count as inside the body for the independent
/// winding-number measure, so cloth lying in the crease read 9.4 mm deep
/// (`run`'s trousers, issue 11). Solving smooths folds out, moving
/// only vertices of the parts garments cover (here the groin and the bent
/// knee) and their neighbours, by at most a couple of centimetres.
#[test]
fn a_forward_thigh_leaves_no_fold_in_the_groin() {
    use c3d::selfcollision::SelfCollision;
    for g in [Gender::Female, Gender::Male] {
        let m = default_model(g);
        let sc = SelfCollision::new(m);
        assert_eq!(sc.folds(&m.template), 0, "{g:?}: the template has no fold");
        let mut t = upright();
        t[2] = Vec3::new(-1.0, 0.0, 0.0);
        t[5] = Vec3::new(0.9, 0.0, 0.0);
        let posed = m.pose(&[1.7, 2.3], &t, Vec3::ZERO).unwrap().vertices;
        let before = sc.folds(&posed);
        assert!(before > 0, "{g:?}: the crafted stride must fold the groin");
        let mut solved = posed.clone();
        let class = sc.solve(&mut solved);
        assert!(matches!(class, c3d::selfcollision::FrameClass::Solved { .. }), "{g:?}: {class:?}");
        assert!(sc.folds(&solved) < before, "{g:?}: solving left {} of {before} folds", sc.folds(&solved));
        // The unfolding alone moves only where garments go.
        let mut v = posed.clone();
        assert!(sc.unfold(&mut v) > 0);
        // Jacobi passes do not flatten every fold within their budget: at
        // this stride the fat female body keeps 1 of 7, the male 5 of 12.
        let after = sc.folds(&v);
        assert!(after < before, "{g:?}: {before} folds, {after} left");
        let near = near_covered(m);
        for (i, (a, b)) in posed.iter().zip(&v).enumerate() {
            if a != b {
                assert!(near[i], "{g:?}: vertex {i} of part {} moved", m.parts[i]);
                assert!(a.distance(*b) < 0.025, "{g:?}: vertex {i} moved {} m", a.distance(*b));
            }
        }
    }
}

/// A running arm swung down and back folds the armpit's skin as a thigh
/// folds the groin's: a T-shirt's vertex lying in the crease read 5.4 mm
/// inside the body (issue 11's five-motion check, `run`, seed 5). Judged as
/// the quality measure judges cloth: a point 1 mm out along the skin's
/// normal at an upper arm's or the chest's vertex must not have the body's
/// winding number of inside. Over a second of `run`, the posed body has
/// such points; the body as the dataset solves it (`solve_frames`:
/// self-collisions, then the folds smoothed and faded over frames) has at
/// most a tenth as many. And solving does not make the skin jump: the
/// most a vertex's motion between two frames differs from the posed
/// body's is at most half what solving each frame alone gives (38 mm at an
/// upper arm, 17.7 mm faded).
#[test]
fn a_running_arm_leaves_no_fold_in_the_armpit() {
    use c3d::measure::Inside;
    use c3d::motion::procedural::{generate, Params};
    use c3d::selfcollision::{FrameClass, SelfCollision};
    let m = default_model(Gender::Female);
    let motion = generate("run", &Params { seconds: 1.0, ..Default::default() }).unwrap();
    let posed = m.pose_motion(&[], &motion).unwrap();
    let sc = SelfCollision::new(m);
    let mut solved = posed.frames.clone();
    let (classes, _) = sc.solve_frames(&mut solved);
    // Upper arms (16, 17) and the chest and collars (6, 9, 13, 14).
    let armpit: Vec<usize> = (0..m.template.len()).filter(|&i| [6, 9, 13, 14, 16, 17].contains(&m.parts[i])).collect();
    let inverted = |v: &[Vec3]| {
        let inside = Inside::new(v, &m.faces);
        let n = vertex_normals(v, &m.faces);
        armpit.iter().filter(|&&i| inside.winding(v[i] + 0.001 * n[i]) > 0.5).count()
    };
    // (Frames whose arm and torso stay intersected are rejected by the
    // dataset, not smoothed; they are left out.)
    let ok = |f: usize| !matches!(classes[f], FrameClass::Unsolvable { .. });
    let frames = posed.frames.len();
    // Each frame solved on its own, for the jump it makes.
    let alone: Vec<Vec<Vec3>> = posed
        .frames
        .iter()
        .map(|f| {
            let mut v = f.vertices.clone();
            sc.solve(&mut v);
            v
        })
        .collect();
    let (mut before, mut after, mut jump, mut jump_alone) = (0, 0, 0.0f32, 0.0f32);
    for f in (0..frames).filter(|&f| ok(f)) {
        before += inverted(&posed.frames[f].vertices);
        after += inverted(&solved[f].vertices);
        if f + 1 < frames && ok(f + 1) {
            let (p0, p1) = (&posed.frames[f].vertices, &posed.frames[f + 1].vertices);
            let extra = |s0: &[Vec3], s1: &[Vec3]| {
                (0..p0.len()).map(|i| ((s1[i] - s0[i]) - (p1[i] - p0[i])).length()).fold(0.0f32, f32::max)
            };
            jump = jump.max(extra(&solved[f].vertices, &solved[f + 1].vertices));
            jump_alone = jump_alone.max(extra(&alone[f], &alone[f + 1]));
        }
    }
    let solvable = (0..frames).filter(|&f| ok(f)).count();
    eprintln!(
        "points 1 mm outside the armpits that read inside, over {solvable} of {frames} frames: posed {before}, \
         solved {after}; largest extra jump of the skin between frames {:.1} mm ({:.1} mm each frame solved alone)",
        jump * 1e3,
        jump_alone * 1e3
    );
    assert!(solvable * 2 >= frames, "only {solvable} of {frames} frames solvable");
    assert!(before > 0, "the run must fold the armpits");
    assert!(after * 10 <= before, "solved: {after} of the posed body's {before}");
    assert!(
        jump * 2.0 <= jump_alone,
        "the skin jumps {:.1} mm between frames, {:.1} mm solved alone",
        jump * 1e3,
        jump_alone * 1e3
    );
}
