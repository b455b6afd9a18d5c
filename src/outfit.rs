//! Stage 2 (paper §3.2) joined to the body: an outfit's sampled parameters
//! applied to the templates (shaping, cuts, necklines, resizing), placed on
//! the body and sewn into a jumpsuit or dress where asked, ready for the
//! solver.

use std::path::Path;

use c3d_core::body::BodyModel;
use c3d_core::glam::Vec3;
use c3d_core::motion::rest_pose;
use c3d_core::TriMesh;
use c3d_garment::{template, Kind, LoopName, Template, TemplateError};
use c3d_sim::cloth::ClothSpec;

/// The templates of `kinds` on `model`'s mean body in the rest pose.
pub fn templates(model: &BodyModel, kinds: &[Kind]) -> Result<Vec<Template>, TemplateError> {
    let body = model.pose(&[], &rest_pose(), Vec3::ZERO).map_err(|e| TemplateError::Body(e.to_string()))?;
    kinds.iter().map(|&k| template(k, &body.vertices, &model.faces, &model.parts, &body.joints)).collect()
}

/// The template of `kind` on a posed rest body (`vertices`, e.g. frame 0 of
/// a simulation), its joints regressed from them.
pub fn template_on(model: &BodyModel, vertices: &[Vec3], kind: Kind) -> Result<Template, TemplateError> {
    let joints = model.regress(vertices);
    template(kind, vertices, &model.faces, &model.parts, &joints)
}

/// What the solver needs beyond the mesh: a lower garment's waist loop is
/// attached to the nearest body vertices (a waistband's grip; elastics come
/// with outfit sampling).
pub fn cloth_spec(t: &Template, body: &[Vec3]) -> ClothSpec {
    let mut spec = ClothSpec::default();
    for (name, l) in &t.loops {
        if *name != LoopName::Waist {
            continue;
        }
        for &v in l {
            let p = t.mesh.positions[v as usize];
            let (b, q) = body
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
                .expect("the body has vertices");
            spec.attach.push((v, b as u32, p - *q));
        }
    }
    spec
}

#[derive(serde::Serialize)]
struct TemplateInfo {
    garment: &'static str,
    vertices: usize,
    faces: usize,
    loops: Vec<(LoopName, usize)>,
    regions: Vec<(c3d_garment::Region, usize)>,
}

/// Writes `<dir>/<Garment>.obj` per template and `templates.json`
/// (loops, regions), atomically: a temporary folder renamed into place.
pub fn write_templates(dir: &Path, templates: &[Template]) -> Result<(), c3d_io::Error> {
    c3d_io::atomic::write_dir(dir, None, c3d_io::atomic::Existing::RefuseUnlessEmpty, |tmp| {
        let mut info = Vec::new();
        for t in templates {
            c3d_io::write_obj(tmp.join(format!("{}.obj", t.kind.name())), &t.mesh)?;
            let mut regions: Vec<(c3d_garment::Region, usize)> = Vec::new();
            for r in &t.region {
                match regions.iter_mut().find(|(q, _)| q == r) {
                    Some(e) => e.1 += 1,
                    None => regions.push((*r, 1)),
                }
            }
            info.push(TemplateInfo {
                garment: t.kind.name(),
                vertices: t.mesh.positions.len(),
                faces: t.mesh.faces.len(),
                loops: t.loops.iter().map(|(n, l)| (*n, l.len())).collect(),
                regions,
            });
        }
        let json = serde_json::to_string_pretty(&info)
            .map_err(|e| c3d_io::Error::new(dir, c3d_io::ErrorKind::Format(e.to_string())))?;
        std::fs::write(tmp.join("templates.json"), json).map_err(|e| c3d_io::Error::new(dir, e))?;
        Ok(())
    })
}

/// One garment ready for the solver, in the coordinates of the body it was
/// placed on.
pub struct Built {
    pub name: String,
    pub mesh: c3d_core::TriMesh,
    pub spec: ClothSpec,
    pub fabric: String,
}

/// Builds `params`' garments: templates on `model`'s mean body, Eq. 1
/// shaping, cuts, resizing to the garment shape (β + γ), then placed on
/// `target` (the body at β + γ in the rest pose, in the simulation's
/// coordinates). A jumpsuit or dress is the upper garment cut at the waist
/// and sewn to the lower one with sewing springs.
pub fn build(
    model: &BodyModel,
    garment_betas: &[f32],
    params: &c3d_garment::outfit::OutfitParams,
    target: &[Vec3],
) -> Result<Vec<Built>, TemplateError> {
    use c3d_garment::{cut_to, resize, shape, CutPart};
    let pose = |b: &[f32]| model.pose(b, &rest_pose(), Vec3::ZERO).map_err(|e| TemplateError::Body(e.to_string()));
    let mean = pose(&[])?;
    let sized = pose(garment_betas)?;
    // The simulation's body differs from `sized` by a translation (grounding),
    // bar the few vertices its self-collision solving moved: the median
    // difference, per axis, is that translation.
    let shift = median_offset(target, &sized.vertices);
    let mut made = Vec::new();
    for (k, g) in params.garments.iter().enumerate() {
        let mut t = template(g.kind, &mean.vertices, &model.faces, &model.parts, &mean.joints)?;
        let part_of = |r: c3d_garment::Region| match r {
            c3d_garment::Region::LeftSleeve | c3d_garment::Region::RightSleeve => CutPart::Sleeves,
            c3d_garment::Region::Torso => CutPart::Torso,
            c3d_garment::Region::LeftLeg | c3d_garment::Region::RightLeg => CutPart::Legs,
            c3d_garment::Region::Skirt => CutPart::Skirt,
        };
        let shaping = |r| g.shaping.iter().find(|(p, _)| *p == part_of(r)).map(|(_, s)| *s);
        t = shape(&t, shaping, &mean.vertices, &model.faces);
        for &(part, x) in &g.cuts {
            // A full-body garment's upper half ends at the waist.
            let x = if params.whole.is_some() && k == 0 && part == CutPart::Torso {
                let waist = 0.5 * (mean.joints[0].z + mean.joints[3].z) + 0.04;
                0.5 * (mean.joints[16].z + mean.joints[17].z) - waist
            } else {
                x
            };
            t = cut_to(&t, part, x)?;
        }
        t = c3d_garment::cut_neckline(&t, g.neckline, g.neck_depth)?;
        if g.open_front {
            t = c3d_garment::open_front(&t)?;
        }
        made.push(resize(&t, &mean.vertices, &sized.vertices, &model.faces));
    }
    // Cuts and necklines leave slivers where they pass near a vertex; the
    // pieces of a sewn garment are measured against their common mean edge,
    // with 10 % to spare (the mean grows as the slivers go).
    let (sum, count) = made.iter().fold((0.0, 0usize), |(s, n), t| {
        let k = t.mesh.faces.len();
        (s + c3d_garment::remesh::mean_edge(&t.mesh.positions, &t.mesh.faces) * k as f32, n + k)
    });
    for t in &mut made {
        let mean = if params.whole.is_some() {
            sum / count.max(1) as f32
        } else {
            c3d_garment::remesh::mean_edge(&t.mesh.positions, &t.mesh.faces)
        };
        *t = c3d_garment::remesh::collapse_shorter_than(t, 1.1 * c3d_garment::template::SLIVER * mean);
    }
    if params.whole.is_none() && made.len() > 1 {
        // The upper garment is the outer one (see below): it starts outside
        // the lower one's waist, as the solver's layering needs. (An
        // outfit.json edited down to one garment has nothing to clear.)
        let (upper, lower) = made.split_at_mut(1);
        c3d_garment::layer::clear_of(&mut upper[0].mesh, &lower[0].mesh);
    }
    let mut out = Vec::new();
    let elastic_of = |t: &Template, names: &[LoopName]| {
        let mut e = vec![false; t.mesh.positions.len()];
        for (name, l) in &t.loops {
            if names.contains(name) {
                for &v in l {
                    e[v as usize] = true;
                }
            }
        }
        e
    };
    let ends = |g: &c3d_garment::outfit::GarmentParams| -> Vec<LoopName> {
        if g.elastic_ends {
            vec![LoopName::LeftCuff, LoopName::RightCuff, LoopName::LeftAnkle, LoopName::RightAnkle]
        } else {
            Vec::new()
        }
    };
    match params.whole {
        None => {
            // Inner to outer, as the solver layers them: the lower garment
            // first, so the upper one's hem hangs over its waist.
            for (t, g) in made.iter().zip(&params.garments).rev() {
                let mut spec = cloth_spec(t, &sized.vertices);
                spec.elastic = elastic_of(t, &ends(g));
                out.push(Built { name: t.kind.name().into(), mesh: t.mesh.clone(), spec, fabric: g.fabric.clone() });
            }
        }
        Some(whole) => {
            let (up, low) = (&made[0], &made[1]);
            let hem = &up.loops.iter().find(|l| l.0 == LoopName::Hem).expect("an upper garment has a hem").1;
            let waist = &low.loops.iter().find(|l| l.0 == LoopName::Waist).expect("a lower garment has a waist").1;
            let base = up.mesh.positions.len() as u32;
            let mut mesh = up.mesh.clone();
            mesh.positions.extend(&low.mesh.positions);
            mesh.faces.extend(low.mesh.faces.iter().map(|f| f.map(|v| v + base)));
            mesh.uvs.extend(&low.mesh.uvs);
            let uv_base = up.mesh.uvs.len() as u32;
            mesh.uv_faces.extend(low.mesh.uv_faces.iter().map(|f| f.map(|v| v + uv_base)));
            // Hem and waist sewn one to one along their arc length.
            let hem_at: Vec<Vec3> = hem.iter().map(|&v| up.mesh.positions[v as usize]).collect();
            let waist_at: Vec<Vec3> = waist.iter().map(|&v| low.mesh.positions[v as usize]).collect();
            let sewing: Vec<(u32, u32)> = c3d_garment::sew::sew_loops(&hem_at, &waist_at)
                .into_iter()
                .map(|(h, w)| (hem[h], waist[w] + base))
                .collect();
            // The seam closed in the rest shape: each pair meets at its mean.
            // Left open (the hem at the upper garment's ease, the waist at
            // the lower one's), the rest-length-0 sewing springs snapped it
            // shut on the first substep, a p99 strain of 5 % on a rest dress.
            close_seam(&mut mesh.positions, &sewing);
            let mut elastic = elastic_of(up, &ends(&params.garments[0]));
            elastic.extend(elastic_of(low, &ends(&params.garments[1])));
            if params.elastic_waist {
                for &(h, w) in &sewing {
                    elastic[h as usize] = true;
                    elastic[w as usize] = true;
                }
            }
            let name = match whole {
                c3d_garment::outfit::Whole::Jumpsuit => "Jumpsuit",
                c3d_garment::outfit::Whole::Dress => "Dress",
            };
            let spec = ClothSpec { elastic, sewing, ..Default::default() };
            out.push(Built { name: name.into(), mesh, spec, fabric: params.garments[0].fabric.clone() });
        }
    }
    // Per-corner UVs around the hips, as CLOTH3D's OBJs have; then onto the
    // simulation's body. (Everything before is in the model's frame, so an
    // outfit comes out the same, bar this translation, on any placement.)
    let hips = 0.5 * (sized.joints[1] + sized.joints[2]);
    for b in &mut out {
        c3d_garment::uv::wrap(&mut b.mesh, hips);
        for p in &mut b.mesh.positions {
            *p += shift;
        }
    }
    Ok(out)
}

/// Moves each sewn pair `(i, j)` of `positions` to where its members meet:
/// the mean of every position sewn to the vertex, itself included.
fn close_seam(positions: &mut [Vec3], sewing: &[(u32, u32)]) {
    let mut sum: std::collections::BTreeMap<u32, (Vec3, f32)> = Default::default();
    for &(i, j) in sewing {
        let mid = 0.5 * (positions[i as usize] + positions[j as usize]);
        for v in [i, j] {
            let e = sum.entry(v).or_insert((Vec3::ZERO, 0.0));
            e.0 += mid;
            e.1 += 1.0;
        }
    }
    for (v, (s, n)) in sum {
        positions[v as usize] = s / n;
    }
}

/// The per-axis median of `a[k] − b[k]`.
fn median_offset(a: &[Vec3], b: &[Vec3]) -> Vec3 {
    let d: Vec<Vec3> = a.iter().zip(b).map(|(p, q)| *p - *q).collect();
    if d.is_empty() {
        return Vec3::ZERO;
    }
    let median = |axis: usize| {
        let mut v: Vec<f32> = d.iter().map(|p| p[axis]).collect();
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f32::total_cmp).1
    };
    Vec3::new(median(0), median(1), median(2))
}

/// `outfit.json`: everything needed to rebuild an outfit.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct OutfitFile {
    pub c3d_version: String,
    pub gender: String,
    /// The body's β.
    pub shape: Vec<f32>,
    /// The garments' shape, β + γ.
    pub garment_shape: Vec<f32>,
    pub outfit: c3d_garment::outfit::OutfitParams,
    /// The physical values of each garment's fabric, as the solver uses
    /// them (informational: rebuilding reads the names in `outfit`).
    #[serde(default)]
    pub fabrics: Vec<c3d_sim::Fabric>,
}

/// A garment's colour in previews: its texture's colour, or a fixed grey
/// blue for a pattern.
pub fn preview_colour(texture: &c3d_garment::outfit::Texture) -> [f32; 3] {
    match texture {
        c3d_garment::outfit::Texture::Color(c) => *c,
        c3d_garment::outfit::Texture::Pattern => PALETTE[0],
    }
}

/// Garment colours in previews where no texture gives one, inner to outer.
pub const PALETTE: [[f32; 3]; 3] = [[0.35, 0.45, 0.7], [0.75, 0.45, 0.3], [0.4, 0.65, 0.4]];

/// A front, side and back view of a body (`faces` over `body`) in grey with
/// `garments` over it.
pub fn preview(
    faces: &[[u32; 3]],
    body: &[Vec3],
    garments: &[(&c3d_core::TriMesh, [f32; 3])],
) -> c3d_io::preview::Image {
    use c3d_io::preview::{render, Layer, View};
    let mut layers = vec![Layer { positions: body, faces, colour: [0.6, 0.6, 0.6] }];
    for (m, colour) in garments {
        layers.push(Layer { positions: &m.positions, faces: &m.faces, colour: *colour });
    }
    render(
        &layers,
        &[View::Front, View::Side, View::Back],
        std::env::var("C3D_PREVIEW_SIZE").ok().and_then(|s| s.parse().ok()).unwrap_or(256),
    )
}

/// Samples an outfit for `seed` on `model` (of `gender`) with shape
/// `betas`, builds it on the body at β + γ in the rest pose, and writes
/// `<dir>/<Garment>.obj`, `outfit.json` and `preview.png` atomically.
pub fn sample_to(
    dir: &Path,
    model: &BodyModel,
    gender: c3d_core::body::Gender,
    betas: &[f32],
    seed: u64,
    tightness: Option<[f32; 2]>,
) -> Result<(OutfitFile, Vec<Built>), c3d_io::Error> {
    let male = gender == c3d_core::body::Gender::Male;
    let params = c3d_garment::outfit::sample(seed, male, tightness);
    let garment_shape = c3d_garment::garment_betas(betas, params.tightness, model.size_betas_grow());
    let fail = |e: String| c3d_io::Error::new(dir, c3d_io::ErrorKind::Format(e));
    let body = model.pose(&garment_shape, &rest_pose(), Vec3::ZERO).map_err(|e| fail(e.to_string()))?;
    let built = build(model, &garment_shape, &params, &body.vertices).map_err(|e| fail(e.to_string()))?;
    let fabrics = params
        .garments
        .iter()
        .map(|g| c3d_sim::Fabric::preset(&g.fabric).map_err(|e| fail(e.to_string())))
        .collect::<Result<_, _>>()?;
    let colours: Vec<[f32; 3]> = match params.whole {
        Some(_) => vec![preview_colour(&params.garments[0].texture)],
        None => params.garments.iter().map(|g| preview_colour(&g.texture)).collect(),
    };
    let file = OutfitFile {
        c3d_version: env!("CARGO_PKG_VERSION").into(),
        gender: gender.name().into(),
        shape: betas.to_vec(),
        garment_shape,
        outfit: params,
        fabrics,
    };
    c3d_io::atomic::write_dir(dir, None, c3d_io::atomic::Existing::RefuseUnlessEmpty, |tmp| {
        for b in &built {
            c3d_io::write_obj(tmp.join(format!("{}.obj", b.name)), &at_root(&b.mesh, body.joints[0]))?;
        }
        let json = serde_json::to_string_pretty(&file).map_err(|e| fail(e.to_string()))?;
        std::fs::write(tmp.join("outfit.json"), json).map_err(|e| c3d_io::Error::new(dir, e))?;
        let shown: Vec<_> = built.iter().map(|b| &b.mesh).zip(colours).collect();
        c3d_io::preview::write_png(tmp.join("preview.png"), &preview(&model.faces, &body.vertices, &shown))
    })?;
    Ok((file, built))
}

/// `mesh` in the frame every rest OBJ is written in, CLOTH3D's: relative to
/// the root joint of the rest body it is fitted to, before zrot (the frame
/// of the `.pc16` values).
pub fn at_root(mesh: &TriMesh, root: Vec3) -> TriMesh {
    TriMesh { positions: mesh.positions.iter().map(|p| *p - root).collect(), ..mesh.clone() }
}

/// Reads `<dir>/outfit.json`.
pub fn read_outfit(dir: &Path) -> Result<OutfitFile, c3d_io::Error> {
    let path = dir.join("outfit.json");
    let text = std::fs::read_to_string(&path).map_err(|e| c3d_io::Error::new(&path, e))?;
    serde_json::from_str(&text).map_err(|e| c3d_io::Error::new(&path, c3d_io::ErrorKind::Format(e.to_string())))
}
