//! Stage 2 (paper §3.2) joined to the body: garment templates on a body in
//! its rest pose, ready for the solver. Built so far: templates. Shaping,
//! cuts to length, resizing, sewing and outfit sampling are not built yet.

use std::path::Path;

use c3d_core::body::BodyModel;
use c3d_core::glam::Vec3;
use c3d_core::motion::rest_pose;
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
    let io = |e: std::io::Error| c3d_io::Error::new(dir, e);
    if dir.exists() && std::fs::read_dir(dir).map_err(io)?.next().is_some() {
        return Err(c3d_io::Error::new(
            dir,
            c3d_io::ErrorKind::Format("the output folder exists and is not empty".into()),
        ));
    }
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(io)?;
    let tmp = tempfile::Builder::new().prefix(".c3d-templates.").tempdir_in(&parent).map_err(io)?;
    let mut info = Vec::new();
    for t in templates {
        c3d_io::write_obj(tmp.path().join(format!("{}.obj", t.kind.name())), &t.mesh)?;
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
    std::fs::write(tmp.path().join("templates.json"), json).map_err(io)?;
    if dir.exists() {
        std::fs::remove_dir(dir).map_err(io)?;
    }
    std::fs::rename(tmp.keep(), dir).map_err(io)?;
    Ok(())
}
