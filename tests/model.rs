//! The learned model's runtime (`c3d-model`) against Python's onnxruntime:
//! `tests/data/model/graph_conv.onnx` is a graph convolution and a segment
//! max-pool built by `tools/gcvae/fixture.py` from the operators the GCVAE
//! export uses; `graph_conv.json` holds onnxruntime's outputs for one input.

use std::path::{Path, PathBuf};

use c3d::model::{Model, Tensor, DYLIB_VAR};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model").join(name)
}

/// ONNX Runtime's library: `ORT_DYLIB_PATH`, else the onnxruntime wheel in
/// the test venv that `tools/test.sh` makes.
fn library() -> PathBuf {
    let found = c3d::model::env_or_venv_library(&Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv"));
    found.unwrap_or_else(|| panic!("no ONNX Runtime: set {DYLIB_VAR} or run tools/test.sh, which installs the wheel"))
}

fn tensor(v: &serde_json::Value) -> Tensor {
    let shape = v["shape"].as_array().unwrap().iter().map(|d| d.as_u64().unwrap() as usize).collect();
    let data = v["data"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
    Tensor::new(shape, data)
}

#[test]
fn graph_conv_and_pooling_match_python_onnxruntime() {
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("graph_conv.json")).unwrap()).unwrap();
    let mut model = Model::open(&data("graph_conv.onnx"), Some(&library())).unwrap();
    assert_eq!(model.input_names(), ["x"]);
    assert_eq!(model.output_names(), ["features", "pooled"]);
    let out = model.run(&[("x", &tensor(&reference["x"]))]).unwrap();
    for (name, got) in &out {
        let want = tensor(&reference[name.as_str()]);
        assert_eq!(got.shape, want.shape, "{name}");
        let worst = got.data.iter().zip(&want.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "{name}: differs from onnxruntime's by {worst}");
    }
    // The pooling is not trivial: some features are zeroed by the ReLU and
    // each segment's maximum differs from its first member's.
    let features = &out[0].1.data;
    assert!(features.contains(&0.0) && features.iter().any(|&f| f > 0.0));
}

#[test]
fn bad_models_and_inputs_get_one_line_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.onnx");
    std::fs::write(&junk, b"not a protobuf at all").unwrap();
    let e = Model::open(&junk, Some(&library())).err().unwrap().to_string();
    assert!(e.starts_with(&format!("{}: not a model ONNX Runtime can run", junk.display())), "{e}");
    let missing = dir.path().join("missing.onnx");
    let e = Model::open(&missing, Some(&library())).err().unwrap().to_string();
    assert_eq!(e, format!("{}: no such file", missing.display()));

    let path = data("graph_conv.onnx");
    let mut model = Model::open(&path, Some(&library())).unwrap();
    let e = model.run(&[("y", &Tensor::new(vec![12, 3], vec![0.0; 36]))]).unwrap_err().to_string();
    assert_eq!(e, format!("{}: input \"x\" is missing (the model takes [\"x\"])", path.display()));
    let e = model.run(&[("x", &Tensor::new(vec![12, 3], vec![0.0; 35]))]).unwrap_err().to_string();
    assert_eq!(e, format!("{}: input \"x\": shape [12, 3] but 35 values", path.display()));
    let e = model.run(&[("x", &Tensor::new(vec![12, 4], vec![0.0; 48]))]).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: ", path.display())) && !e.contains('\n'), "{e}");
}

/// c3d's own templates on the open body's rest pose, registered onto the
/// body graph (the skirt onto the skirt topology) and rebuilt from the
/// offsets: the paper's Fig. 13 round trip. Every template rebuilds within
/// a few millimetres on average; on the body topology alone the skirt's
/// panel between the legs has no graph vertex under it.
#[test]
fn templates_round_trip_through_the_body_graph() {
    use c3d::garment::Kind;
    use c3d::model::register::{register, BodyGraph};
    use c3d::{glam::Vec3, motion::rest_pose, Gender};
    for gender in [Gender::Female, Gender::Male] {
        let model = c3d::io::smpl::default_model(gender);
        let body = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap().vertices;
        let graph = BodyGraph::new(model);
        let skirt = BodyGraph::skirt(model).unwrap();
        let mut parts = [0usize; 24];
        model.parts.iter().for_each(|&p| parts[p as usize] += 1);
        eprintln!("{gender:?}: graph {} of {} vertices; per part {parts:?}", graph.len(), model.vertex_count());
        // The open body spends most of its vertices on the head, hands and
        // feet (MakeHuman's), which the graph leaves out.
        let dropped: usize = c3d::model::register::DROPPED_PARTS.iter().map(|&p| parts[p as usize]).sum();
        assert_eq!(graph.len(), model.vertex_count() - dropped);
        assert!(graph.faces.len() > graph.len(), "{} faces", graph.faces.len());
        let templates = c3d::outfit::templates(model, &Kind::ALL).unwrap();
        for t in &templates {
            let on = |g: &BodyGraph| {
                let reg = register(&body, g, &t.mesh);
                let e = reg.error(&body, g, &t.mesh).unwrap();
                eprintln!(
                    "{gender:?} {:?} on the {} topology: {} of {} graph vertices covered; error mean {:.2} mm, \
                     p95 {:.2} mm, max {:.1} mm",
                    t.kind,
                    if g.skirt.is_some() { "skirt" } else { "body" },
                    reg.covered(),
                    g.len(),
                    e.mean * 1e3,
                    e.p95 * 1e3,
                    e.max * 1e3
                );
                (reg, e)
            };
            let (reg, e) = on(&graph);
            if t.kind == Kind::Skirt {
                assert!(e.mean > 0.02, "the body topology covers the skirt between the legs: {e:?}");
                let (reg2, e2) = on(&skirt);
                // On the skirt topology it rebuilds within 5 mm on average
                // (2.6 mm female, 4.0 mm male; 48 and 56 mm on the body's).
                assert!(e2.mean < 5e-3 && e2.p95 < 0.025 && e2.mean < 0.15 * e.mean, "{e2:?}");
                assert!(reg2.covered() > reg.covered(), "{} against {}", reg2.covered(), reg.covered());
            } else {
                assert!(e.mean < 2.5e-3 && e.p95 < 0.015 && e.max < 0.05, "{e:?}");
                assert!(reg.covered() > 1000, "{}", reg.covered());
            }
        }
    }
}

/// The pooling hierarchy on the open body's graph: 21 segments, none
/// empty; six levels (4,728 → 1,189 → 308 → 82 → 29 → 21), ending with
/// one node per segment as the paper's does; no node pools across a
/// segment.
#[test]
fn the_body_graph_pools_down_to_one_node_per_segment() {
    use c3d::model::pool::{hierarchy, segments, SEGMENTS};
    use c3d::model::register::BodyGraph;
    use c3d::{glam::Vec3, motion::rest_pose, Gender};
    let model = c3d::io::smpl::default_model(Gender::Female);
    let rest = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
    let graph = BodyGraph::new(model);
    let seg = segments(model, &graph, &rest.vertices, rest.joints[0]);
    let mut count = [0usize; SEGMENTS];
    seg.iter().for_each(|&s| count[s as usize] += 1);
    eprintln!("vertices per segment: {count:?}");
    assert!(count.iter().all(|&c| c > 0), "{count:?}");
    let h = hierarchy(&graph.positions(&rest.vertices), &graph.faces, &seg, 6);
    let sizes: Vec<usize> = h.levels.iter().map(|l| l.positions.len()).collect();
    eprintln!("level sizes: {sizes:?}");
    assert_eq!(sizes[0], graph.len());
    assert_eq!(*sizes.last().unwrap(), SEGMENTS);
    // A quarter per level until the small segments (the collars: 37
    // vertices) reach one node; the paper's last steps shrink less too
    // (226 → 56 → 21).
    for (k, w) in sizes.windows(2).enumerate() {
        let ratio = w[0] as f32 / w[1] as f32;
        let want = if k < 3 { 3.5..4.5 } else { 1.3..4.5 };
        assert!(want.contains(&ratio), "{sizes:?}");
    }
    for (l, parent) in h.parent.iter().enumerate() {
        for (i, &p) in parent.iter().enumerate() {
            assert_eq!(h.levels[l].segment[i], h.levels[l + 1].segment[p as usize]);
        }
        let (_, width, _) = h.pool_table(l);
        let mut sz = vec![0usize; h.levels[l + 1].positions.len()];
        parent.iter().for_each(|&p| sz[p as usize] += 1);
        sz.sort();
        eprintln!("level {l} -> {}: pool width {width}, sizes {:?}", l + 1, &sz[sz.len().saturating_sub(8)..]);
    }
}

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(name)
}

/// The topology input on the body's topology (0) or the skirt's (1).
fn topology(skirt: bool) -> Tensor {
    Tensor::new(vec![1, 1], vec![f32::from(u8::from(skirt))])
}

/// The committed SVAE decoder (assets/models, tools/gcvae/train.py) run
/// through ort equals Python onnxruntime's outputs stored beside it (on
/// the skirt topology, the path only skirts and dresses take).
#[test]
fn trained_svae_decoder_matches_python_onnxruntime() {
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(asset("svae_decoder.json")).unwrap()).unwrap();
    let mut model = Model::open(&asset("svae_decoder.onnx"), Some(&library())).unwrap();
    assert_eq!(model.input_names(), ["z", "cvar", "topology"]);
    assert_eq!(model.output_names(), ["offsets", "mask"]);
    let (z, cvar, topo) = (tensor(&reference["z"]), tensor(&reference["cvar"]), tensor(&reference["topology"]));
    assert_eq!(topo, topology(true));
    let out = model.run(&[("z", &z), ("cvar", &cvar), ("topology", &topo)]).unwrap();
    for (name, got) in &out {
        let want = tensor(&reference[name.as_str()]);
        assert_eq!(got.shape, want.shape, "{name}");
        let worst = got.data.iter().zip(&want.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "{name}: differs from onnxruntime's by {worst}");
    }
    assert_eq!(
        out[0].1.shape,
        [1, c3d::model::register::BodyGraph::new(c3d::io::default_model(c3d::Gender::Female)).len(), 3]
    );
    // The topology picks the neighbours the convolutions sum over.
    let body = model.run(&[("z", &z), ("cvar", &cvar), ("topology", &topology(false))]).unwrap();
    let moved = body[0].1.data.iter().zip(&out[0].1.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(moved > 1e-5, "the topology input changes nothing ({moved})");
}

/// The committed DVAE decoder through ort equals Python onnxruntime's
/// outputs stored beside it: (z, cvar) → offsets, cvar being β, gender, γ,
/// the 4 × 72 pose clip and z_s.
#[test]
fn trained_dvae_decoder_matches_python_onnxruntime() {
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(asset("dvae_decoder.json")).unwrap()).unwrap();
    let mut model = Model::open(&asset("dvae_decoder.onnx"), Some(&library())).unwrap();
    assert_eq!(model.input_names(), ["z", "cvar", "topology"]);
    assert_eq!(model.output_names(), ["offsets"]);
    let cvar = tensor(&reference["cvar"]);
    assert_eq!(cvar.shape, [1, c3d::generate::DVAE_CVAR]);
    let out = model.run(&[("z", &tensor(&reference["z"])), ("cvar", &cvar), ("topology", &topology(true))]).unwrap();
    let want = tensor(&reference["offsets"]);
    assert_eq!(out[0].1.shape, want.shape);
    let worst = out[0].1.data.iter().zip(&want.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst <= 1e-5, "offsets differ from onnxruntime's by {worst}");
}

/// With DVAE (`--dynamic`), each frame of the motion is DVAE's offsets
/// decoded on the body posed by that frame, conditioned on the clip of
/// poses ending there and the garment code; the SVAE's mask keeps the
/// same faces on every frame. Decoded again here, the PC16's vertices are
/// those offsets on the posed body (within the cache's f16), lifted 2 mm
/// off the skin, the rim smoothed by Eq. 6 and the body cleared; and by
/// the exact winding number, no vertex is inside deeper than the body's
/// own overlap.
#[test]
fn dynamic_frames_are_the_dvae_offsets_on_the_posed_body() {
    let tmp = tempfile::tempdir().unwrap();
    let (lib, svae, dvae) = (library(), asset("svae_decoder.onnx"), asset("dvae_decoder.onnx"));
    let (shape, frames) = (SHAPE, 14);
    let out = tmp.path().join("d");
    let walk = || Some((c3d::human::MotionRequest::new("walk"), frames));
    let seed = || c3d::generate::Code::Seed(3);
    let g = c3d::generate::generate(&request(&lib, (&svae, Some(&dvae)), seed(), walk(), &out)).unwrap();
    assert_eq!(g.frames, frames);
    let obj = c3d::io::read_obj(out.join("Garment.obj")).unwrap();
    let cache = c3d::io::PointCache::read(out.join("Garment.pc16")).unwrap();
    assert_eq!(cache.points(), obj.positions.len());
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("generated.json")).unwrap()).unwrap();
    assert!(record["frames_from"].as_str().unwrap().starts_with("DVAE"), "{record}");
    let floats = |k: &str| record[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<_>>();
    let (z, cvar) = (floats("z"), floats("cvar"));
    // The mask and the used graph vertices, in the OBJ's order.
    let body = c3d::io::default_model(c3d::Gender::Female);
    let graph = c3d::model::register::BodyGraph::new(body);
    let mut svae_model = Model::open(&svae, Some(&lib)).unwrap();
    let decoded = svae_model
        .run(&[
            ("z", &Tensor::new(vec![1, 128], z.clone())),
            ("cvar", &Tensor::new(vec![1, 13], cvar.clone())),
            ("topology", &topology(false)),
        ])
        .unwrap();
    let keep: Vec<bool> = decoded[1].1.data.iter().map(|&m| m > 0.5).collect();
    let rim = c3d::model::smooth::boundary_neighbours(&graph.faces, &keep);
    let mut used: Vec<usize> = Vec::new();
    for f in graph.faces.iter().filter(|f| f.iter().all(|&v| keep[v as usize])) {
        for &v in f {
            if !used.contains(&(v as usize)) {
                used.push(v as usize);
            }
        }
    }
    assert_eq!(used.len(), obj.positions.len());
    let motion = c3d::human::load_motion(&c3d::human::MotionRequest::new("walk")).unwrap();
    let mut model = Model::open(&dvae, Some(&lib)).unwrap();
    let (mut worst, mut moved, mut plain) = (0.0f32, 0.0f32, 0usize);
    let mut first: Option<Vec<c3d::glam::Vec3>> = None;
    for (f, frame) in cache.frames().enumerate() {
        let posed = body.pose(&shape, &motion.poses[f], motion.trans[f]).unwrap();
        let at_root: Vec<c3d::glam::Vec3> = posed.vertices.iter().map(|p| *p - posed.joints[0]).collect();
        let mut cond = cvar.clone();
        for back in c3d::dataset::CLIP {
            cond.extend(motion.poses[f.saturating_sub(back)].iter().flat_map(|t| t.to_array()));
        }
        cond.extend(&z);
        let out = model
            .run(&[
                ("z", &Tensor::new(vec![1, 128], vec![0.0; 128])),
                ("cvar", &Tensor::new(vec![1, cond.len()], cond)),
                ("topology", &topology(false)),
            ])
            .unwrap();
        let (graph_body, normals, mut placed) = placed_on(&graph, body, &at_root, &out[0].1.data);
        c3d::generate::lift_off_body(&mut placed, &graph_body, &normals);
        let smoothed =
            c3d::model::smooth::smooth_boundary(&placed, &graph.faces, &keep, c3d::model::smooth::ITERATIONS);
        let mut points: Vec<c3d::glam::Vec3> = used.iter().map(|&v| smoothed[v]).collect();
        c3d::generate::resolve_inside(&mut points, &at_root, &body.faces);
        for (k, &v) in used.iter().enumerate() {
            let want = if rim[v].is_empty() { placed[v] } else { smoothed[v] };
            if points[k] == want {
                worst = worst.max(frame[k].distance(want));
                plain += 1;
            }
            worst = worst.max(frame[k].distance(points[k]));
        }
        // Measured against the whole posed body by the exact winding number
        // (every triangle, not `resolve_inside`'s tree): nothing is deeper
        // than the LBS body's own overlap at the armpits on this walk
        // (`c3d body --shape 0.5,-0.3 --motion walk --frame 0` reports
        // self-collisions of 2.3 mm; the garment lies 2 mm off the wrong
        // one), and only a few vertices are inside at all.
        if f % 12 == 0 {
            let tris: Vec<[c3d::glam::Vec3; 3]> = body.faces.iter().map(|t| t.map(|i| at_root[i as usize])).collect();
            let inside = c3d::measure::Inside::new(&at_root, &body.faces);
            let within: Vec<f32> = frame
                .iter()
                .filter(|q| c3d::measure::exact_winding(**q, &tris).abs() > 0.5)
                .map(|q| inside.distance(*q))
                .collect();
            let deepest = within.iter().copied().fold(0.0f32, f32::max);
            assert!(deepest < 3e-3, "frame {f}: a garment vertex is {deepest} m inside the body");
            assert!(within.len() * 100 < frame.len(), "frame {f}: {} of {} vertices inside", within.len(), frame.len());
        }
        let now: Vec<c3d::glam::Vec3> = frame.to_vec();
        if let Some(first) = &first {
            moved = moved.max(now.iter().zip(first).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max));
        } else {
            first = Some(now);
        }
    }
    assert!(worst < 2e-3, "a PC16 vertex is {worst} m off DVAE's offsets on the posed body");
    // Most vertices are the decoder's offsets on the posed body as they
    // are (interior ones) or after Eq. 6 (the rim), untouched by the lift
    // and the clearing.
    assert!(plain * 10 > 9 * used.len() * frames, "{plain} of {} vertex-frames are plain decodes", used.len() * frames);
    assert!(moved > 0.05, "the garment moved only {moved} m over the walk");
    // DVAE wants a motion: refused in one line, nothing written.
    let none = tmp.path().join("none");
    let e = c3d::generate::generate(&request(&lib, (&svae, Some(&dvae)), seed(), None, &none)).unwrap_err().to_string();
    assert!(e.ends_with("a DVAE decoder makes a motion's frames: give a motion too") && !e.contains('\n'), "{e}");
    assert!(!none.exists());
}

/// The test body's shape (female; tightness (−0.5, 0.2)).
const SHAPE: [f32; 2] = [0.5, -0.3];

/// A request for one garment on the test body from the SVAE decoder
/// `svae` (and DVAE's, `dvae`, for the motion's frames).
fn request<'a>(
    lib: &'a Path,
    (svae, dvae): (&'a Path, Option<&'a Path>),
    code: c3d::generate::Code,
    motion: Option<(c3d::human::MotionRequest<'a>, usize)>,
    out: &'a Path,
) -> c3d::generate::Request<'a> {
    c3d::generate::Request {
        model: svae,
        dynamic: dvae,
        library: Some(lib),
        gender: c3d::Gender::Female,
        shape: &SHAPE,
        tightness: [-0.5, 0.2],
        code,
        skirt: false,
        motion,
        name: "Garment",
        out,
    }
}

/// Decoded `offsets` (x, y, z per graph vertex) placed on `body` (root
/// relative): the graph's body points, their normals, and the placed
/// garment before `generate`'s lift.
fn placed_on(
    graph: &c3d::model::register::BodyGraph,
    model: &c3d::body::BodyModel,
    body: &[c3d::glam::Vec3],
    offsets: &[f32],
) -> (Vec<c3d::glam::Vec3>, Vec<c3d::glam::Vec3>, Vec<c3d::glam::Vec3>) {
    let graph_body = graph.positions(body);
    let placed = graph_body
        .iter()
        .zip(offsets.chunks_exact(3))
        .map(|(p, o)| *p + c3d::glam::Vec3::new(o[0], o[1], o[2]))
        .collect();
    let normals = graph.positions(&c3d::body::vertex_normals(body, &model.faces));
    (graph_body, normals, placed)
}

fn generate_to(out: &Path, code: c3d::generate::Code, motion: Option<(&str, usize)>) -> c3d::generate::Generated {
    generate_with(None, out, code, motion)
}

/// One garment from the test body and tightness, on `generator` (opened
/// for it alone when `None`).
fn generate_with(
    generator: Option<&mut c3d::generate::Generator>,
    out: &Path,
    code: c3d::generate::Code,
    motion: Option<(&str, usize)>,
) -> c3d::generate::Generated {
    let (lib, model) = (library(), asset("svae_decoder.onnx"));
    let motion = motion.map(|(m, n)| (c3d::human::MotionRequest::new(m), n));
    let req = request(&lib, (&model, None), code, motion, out);
    match generator {
        Some(g) => g.generate(&req).unwrap(),
        None => c3d::generate::generate(&req).unwrap(),
    }
}

/// `c3d model generate`'s four steps: the OBJ's vertices are the decoder's
/// offsets on the rest body where the mask keeps them (interior ones
/// exactly; boundary ones moved only by Eq. 6); the same seed gives the
/// same bytes; on the `rest` motion the PC16's frame is the OBJ, and on a
/// walk the garment moves with the body and `export gltf` reads it.
#[test]
fn generated_garments_are_the_masked_decoder_output_and_follow_the_body() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let g = generate_to(&a, c3d::generate::Code::Seed(3), None);
    generate_to(&b, c3d::generate::Code::Seed(3), None);
    for f in ["Garment.obj", "generated.json", "preview.png"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs between runs");
    }
    let obj = c3d::io::read_obj(a.join("Garment.obj")).unwrap();
    assert_eq!(obj.positions.len(), g.vertices);
    assert!(g.vertices > 0 && g.vertices <= g.kept && g.kept < g.graph_vertices, "{g:?}");
    // Decode again here: each OBJ vertex is a kept graph vertex's rest
    // position plus its offset; off the mask's rim, exactly.
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("generated.json")).unwrap()).unwrap();
    let floats = |k: &str| record[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect::<Vec<_>>();
    let mut model = Model::open(&asset("svae_decoder.onnx"), Some(&library())).unwrap();
    let out = model
        .run(&[
            ("z", &Tensor::new(vec![1, 128], floats("z"))),
            ("cvar", &Tensor::new(vec![1, 13], floats("cvar"))),
            ("topology", &topology(false)),
        ])
        .unwrap();
    let body = c3d::io::default_model(c3d::Gender::Female);
    let graph = c3d::model::register::BodyGraph::new(body);
    let posed = body.pose(&SHAPE, &c3d::motion::rest_pose(), c3d::glam::Vec3::ZERO).unwrap();
    let rest: Vec<c3d::glam::Vec3> = posed.vertices.iter().map(|p| *p - posed.joints[0]).collect();
    let keep: Vec<bool> = out[1].1.data.iter().map(|&m| m > 0.5).collect();
    let rim = c3d::model::smooth::boundary_neighbours(&graph.faces, &keep);
    let (graph_rest, normals, mut placed) = placed_on(&graph, body, &rest, &out[0].1.data);
    let decoded = placed.clone();
    c3d::generate::lift_off_body(&mut placed, &graph_rest, &normals);
    // The lift moves only vertices nearer the body than the gap, along the
    // body normal, to exactly the gap.
    for (((p, d), b), n) in placed.iter().zip(&decoded).zip(&graph_rest).zip(&normals) {
        let h = (*d - *b).dot(*n);
        assert!(if h >= c3d::generate::GAP { p == d } else { ((*p - *b).dot(*n) - c3d::generate::GAP).abs() < 1e-6 });
    }
    // The vertices of the kept faces: the OBJ's, all of them; those off
    // the rim are in it unmoved, bit for bit.
    let mut used = vec![false; keep.len()];
    for f in graph.faces.iter().filter(|f| f.iter().all(|&v| keep[v as usize])) {
        for &v in f {
            used[v as usize] = true;
        }
    }
    assert_eq!(obj.positions.len(), used.iter().filter(|&&u| u).count());
    let interior: Vec<usize> = (0..keep.len()).filter(|&i| used[i] && rim[i].is_empty()).collect();
    let exact: std::collections::HashSet<[u32; 3]> =
        obj.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    let found = interior.iter().filter(|&&i| exact.contains(&placed[i].to_array().map(f32::to_bits))).count();
    assert!(!interior.is_empty() && found == interior.len(), "{found} of {} interior vertices unmoved", interior.len());
    // On the rest pose held, the cache's frame is the OBJ (skinning
    // reproduces the rest garment); on a walk it follows the body.
    let c = tmp.path().join("c");
    generate_to(&c, c3d::generate::Code::Seed(3), Some(("rest", 1)));
    let cache = c3d::io::PointCache::read(c.join("Garment.pc16")).unwrap();
    let frame0 = cache.frames().next().unwrap();
    let off = frame0.iter().zip(&obj.positions).map(|(p, q)| p.distance(*q)).fold(0.0f32, f32::max);
    assert!(off < 1e-3, "rest-pose frame differs from the OBJ by {off} m (f16 cache)");
    let w = tmp.path().join("w");
    let walked = generate_to(&w, c3d::generate::Code::Seed(3), Some(("walk", 5)));
    assert_eq!(walked.frames, 5);
    let (meshes, frames) = c3d::export::gltf(&w, &tmp.path().join("w.glb"), None).unwrap();
    assert_eq!((meshes, frames), (2, 5));
}

#[test]
fn generate_refuses_a_bad_code_and_a_missing_model_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = library();
    let missing = tmp.path().join("none.onnx");
    for (model, code, want) in [
        (
            asset("svae_decoder.onnx"),
            c3d::generate::Code::Given(vec![0.0; 5]),
            "garment code: 128 finite values wanted, got 5".to_string(),
        ),
        (missing.clone(), c3d::generate::Code::Seed(0), format!("{}: no such file", missing.display())),
    ] {
        let out = tmp.path().join("out");
        let req = c3d::generate::Request {
            model: &model,
            dynamic: None,
            library: Some(&lib),
            gender: c3d::Gender::Male,
            shape: &[],
            tightness: [0.0, 0.0],
            code,
            skirt: false,
            motion: None,
            name: "Garment",
            out: &out,
        };
        let e = c3d::generate::generate(&req).unwrap_err().to_string();
        assert_eq!(e, want);
        assert!(!out.exists());
    }
}

/// One opened decoder makes garment after garment with the same bytes as
/// a decoder opened for each (`c3d model generate --count`).
#[test]
fn a_reused_session_makes_the_same_garments() {
    let tmp = tempfile::tempdir().unwrap();
    let mut generator = c3d::generate::Generator::open(&asset("svae_decoder.onnx"), Some(&library())).unwrap();
    for seed in [3u64, 4] {
        let (once, reused) = (tmp.path().join(format!("once{seed}")), tmp.path().join(format!("reused{seed}")));
        generate_to(&once, c3d::generate::Code::Seed(seed), None);
        generate_with(Some(&mut generator), &reused, c3d::generate::Code::Seed(seed), None);
        for file in ["Garment.obj", "generated.json", "preview.png"] {
            assert_eq!(std::fs::read(once.join(file)).unwrap(), std::fs::read(reused.join(file)).unwrap(), "{file}");
        }
    }
}

/// Boundary loops of a triangle mesh: edges used by one face, chained.
fn boundary_loops(faces: &[[u32; 3]]) -> usize {
    let mut uses = std::collections::HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let edges: Vec<(u32, u32)> = uses.into_iter().filter(|(_, n)| *n == 1).map(|(e, _)| e).collect();
    // Union-find over the boundary vertices.
    let mut parent: std::collections::HashMap<u32, u32> = edges.iter().flat_map(|&(a, b)| [(a, a), (b, b)]).collect();
    fn find(p: &mut std::collections::HashMap<u32, u32>, x: u32) -> u32 {
        let mut r = x;
        while p[&r] != r {
            r = p[&r];
        }
        p.insert(x, r);
        r
    }
    for &(a, b) in &edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        parent.insert(ra, rb);
    }
    let keys: Vec<u32> = parent.keys().copied().collect();
    keys.into_iter().map(|k| find(&mut parent, k)).collect::<std::collections::HashSet<_>>().len()
}

/// The skirt topology (paper §4.2) on the open body: the same vertices as
/// the body graph; a manifold, consistently wound mesh in which the two
/// ankle openings have become one hem; and, smoothed, a tube around both
/// legs: points between the thighs and between the knees are inside it,
/// though outside the body.
#[test]
fn the_skirt_topology_joins_the_legs_into_one_tube() {
    use c3d::model::register::BodyGraph;
    use c3d::{glam::Vec3, measure::Inside, motion::rest_pose, Gender};
    for gender in [Gender::Female, Gender::Male] {
        let model = c3d::io::smpl::default_model(gender);
        let rest = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
        let body = BodyGraph::new(model);
        let skirt = BodyGraph::skirt(model).unwrap();
        assert_eq!(skirt.vertices, body.vertices);
        let legs = skirt.skirt.as_ref().unwrap();
        let mut directed = std::collections::HashSet::new();
        for f in &skirt.faces {
            for k in 0..3 {
                assert!(directed.insert((f[k], f[(k + 1) % 3])), "{gender:?}: edge {:?} twice in one direction", f);
            }
        }
        let (lb, ls) = (boundary_loops(&body.faces), boundary_loops(&skirt.faces));
        eprintln!(
            "{gender:?}: seam {} vertices, {} of {} faces are the bridge, {} vertices smoothed; boundary loops {lb} -> {ls}",
            legs.seam.len(),
            legs.bridge,
            skirt.faces.len(),
            legs.smoothed.len()
        );
        // Neck, wrists and ankles; then the ankles are one hem.
        assert_eq!((lb, ls), (5, 4), "{gender:?}");
        let smoothed = skirt.positions(&skirt.matching(&rest.vertices));
        let tube = Inside::new(&smoothed, &skirt.faces);
        let whole = Inside::new(&rest.vertices, &model.faces);
        // Between the legs: the midline, halfway between the hip and knee
        // joints' heights and at their depth.
        let (hip, knee) = (0.5 * (rest.joints[1] + rest.joints[2]), 0.5 * (rest.joints[4] + rest.joints[5]));
        for (what, q) in [("thighs", hip.lerp(knee, 0.5)), ("knees", knee)] {
            let (w_tube, w_body) = (tube.winding(q), whole.winding(q));
            eprintln!("  between the {what}: winding {w_tube:.2} in the tube, {w_body:.2} in the body");
            assert!(w_tube > 0.9 && w_body.abs() < 0.1, "{gender:?} {what}: {w_tube} {w_body}");
        }
    }
}

/// A skirt through the committed SVAE on the skirt topology: c3d's skirt
/// template, registered on it, encoded and decoded again (`generate
/// --topology skirt` with the encoder's mean as the garment code), comes
/// back across the gap between the legs: the decoded mask keeps most of
/// the bridge's faces, and the template's point in front of the gap is
/// nearer the skirt so generated than the one the body's topology gives.
#[test]
fn a_skirt_decoded_on_the_skirt_topology_spans_the_legs() {
    use c3d::garment::Kind;
    use c3d::model::register::{register, BodyGraph};
    use c3d::{glam::Vec3, measure::Inside, motion::rest_pose, Gender};
    let tmp = tempfile::tempdir().unwrap();
    let lib = library();
    let model = c3d::io::smpl::default_model(Gender::Female);
    let rest = model.pose(&[], &rest_pose(), Vec3::ZERO).unwrap();
    let body: Vec<Vec3> = rest.vertices.iter().map(|p| *p - rest.joints[0]).collect();
    let skirt_graph = BodyGraph::skirt(model).unwrap();
    let t = c3d::outfit::templates(model, &[Kind::Skirt]).unwrap().remove(0);
    let garment =
        c3d::TriMesh { positions: t.mesh.positions.iter().map(|p| *p - rest.joints[0]).collect(), ..t.mesh.clone() };
    let reg = register(&body, &skirt_graph, &garment);
    let mut enc = Model::open(&asset("svae_encoder.onnx"), Some(&lib)).unwrap();
    let n = skirt_graph.len();
    let flat = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let coded = enc
        .run(&[
            ("offsets", &Tensor::new(vec![1, n, 3], flat(&reg.offsets))),
            ("body", &Tensor::new(vec![1, n, 3], flat(&skirt_graph.positions(&body)))),
            ("cvar", &Tensor::new(vec![1, 13], vec![0.0; 13])),
            ("topology", &topology(true)),
        ])
        .unwrap();
    let mu = coded[0].1.data.clone();
    // In front of the gap: the template's closest point to the midline
    // point halfway down the thighs, pushed forward.
    let (hip, knee) = (0.5 * (rest.joints[1] + rest.joints[2]), 0.5 * (rest.joints[4] + rest.joints[5]));
    let gap = hip.lerp(knee, 0.5) - rest.joints[0] - 0.1 * Vec3::Y;
    let on_template = Inside::new(&garment.positions, &garment.faces).closest(gap).unwrap().0;
    let distance = |skirt: bool| {
        let out = tmp.path().join(if skirt { "skirt" } else { "body" });
        let req = c3d::generate::Request {
            model: &asset("svae_decoder.onnx"),
            dynamic: None,
            library: Some(&lib),
            gender: Gender::Female,
            shape: &[],
            tightness: [0.0, 0.0],
            code: c3d::generate::Code::Given(mu.clone()),
            skirt,
            motion: None,
            name: "Skirt",
            out: &out,
        };
        c3d::generate::generate(&req).unwrap();
        let obj = c3d::io::read_obj(out.join("Skirt.obj")).unwrap();
        Inside::new(&obj.positions, &obj.faces).distance(on_template)
    };
    let (d_skirt, d_body) = (distance(true), distance(false));
    eprintln!(
        "the template's point in front of the gap is {:.1} mm from the skirt-topology decode, {:.1} mm from the body's",
        d_skirt * 1e3,
        d_body * 1e3
    );
    assert!(d_skirt < d_body, "{d_skirt} {d_body}");
    // The decoded mask keeps the bridge between the legs: the skirt
    // topology's last faces (`SkirtLegs::bridge` of them).
    let mut dec = Model::open(&asset("svae_decoder.onnx"), Some(&lib)).unwrap();
    let out = dec
        .run(&[
            ("z", &Tensor::new(vec![1, 128], mu.clone())),
            ("cvar", &Tensor::new(vec![1, 13], vec![0.0; 13])),
            ("topology", &topology(true)),
        ])
        .unwrap();
    let keep: Vec<bool> = out[1].1.data.iter().map(|&m| m > 0.5).collect();
    let bridge = skirt_graph.skirt.as_ref().unwrap().bridge;
    let faces = &skirt_graph.faces[skirt_graph.faces.len() - bridge..];
    let kept = faces.iter().filter(|f| f.iter().all(|&v| keep[v as usize])).count();
    eprintln!("{kept} of {bridge} bridge faces kept");
    assert!(2 * kept > bridge, "{kept} of {bridge} bridge faces kept");
}
