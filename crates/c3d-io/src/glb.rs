//! Animated meshes as binary glTF 2.0 (`.glb`), for Blender and three.js.
//!
//! Each mesh is one node. Its first frame is the base shape; every later
//! frame is a morph target (the displacement from the first), and one
//! animation switches the targets' weights on frame by frame, with STEP
//! interpolation. Blender imports that as shape keys driven by an action;
//! three.js as morph targets with an `AnimationClip`. The JSON is built with
//! serde_json and checked, in the tests, by the `gltf` crate's reader.

use std::path::Path;

use c3d_core::glam::Vec3;
use serde_json::{json, Value};

use crate::atomic;
use crate::error::{AtPath, ErrorKind, Result};

/// One mesh and its frames (absolute positions, each as many as the first).
pub struct Animated<'a> {
    pub name: &'a str,
    pub faces: &'a [[u32; 3]],
    pub frames: &'a [Vec<Vec3>],
    /// Linear RGB in 0..1.
    pub colour: [f32; 3],
}

struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    /// Appends `data` as a buffer view and an accessor; returns its index.
    fn push(
        &mut self,
        data: &[u8],
        count: usize,
        component: u32,
        kind: &str,
        minmax: Option<(Vec<f32>, Vec<f32>)>,
        target: Option<u32>,
    ) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut view = json!({ "buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(view);
        let mut acc =
            json!({ "bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": kind });
        if let Some((lo, hi)) = minmax {
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn vec3s(&mut self, v: &[Vec3]) -> usize {
        let lo = v.iter().fold(Vec3::splat(f32::INFINITY), |a, p| a.min(*p));
        let hi = v.iter().fold(Vec3::splat(f32::NEG_INFINITY), |a, p| a.max(*p));
        let bytes: Vec<u8> = v.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect();
        self.push(
            &bytes,
            v.len(),
            FLOAT,
            "VEC3",
            Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
            Some(ARRAY_BUFFER),
        )
    }
}

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// The bytes of a `.glb` holding `meshes`, animated at `fps`.
pub fn encode(meshes: &[Animated], fps: f32) -> std::result::Result<Vec<u8>, ErrorKind> {
    let mut bin = Bin { bytes: Vec::new(), views: Vec::new(), accessors: Vec::new() };
    let (mut gl_meshes, mut nodes, mut materials, mut channels, mut samplers) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (m, mesh) in meshes.iter().enumerate() {
        let Some(first) = mesh.frames.first() else {
            return Err(ErrorKind::Format(format!("{}: no frames", mesh.name)));
        };
        if let Some((k, f)) = mesh.frames.iter().enumerate().find(|(_, f)| f.len() != first.len()) {
            return Err(ErrorKind::Format(format!(
                "{}: frame {k} has {} points, frame 0 {}",
                mesh.name,
                f.len(),
                first.len()
            )));
        }
        if let Some(f) = mesh.faces.iter().find(|f| f.iter().any(|&v| v as usize >= first.len())) {
            return Err(ErrorKind::Format(format!("{}: face {f:?} past {} vertices", mesh.name, first.len())));
        }
        if mesh.frames.iter().flatten().any(|p| !p.is_finite()) {
            return Err(ErrorKind::Format(format!("{}: a non-finite position", mesh.name)));
        }
        let position = bin.vec3s(first);
        let index_bytes: Vec<u8> = mesh.faces.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let indices =
            bin.push(&index_bytes, mesh.faces.len() * 3, UNSIGNED_INT, "SCALAR", None, Some(ELEMENT_ARRAY_BUFFER));
        let targets: Vec<Value> = mesh.frames[1..]
            .iter()
            .map(|f| {
                let d: Vec<Vec3> = f.iter().zip(first).map(|(a, b)| *a - *b).collect();
                json!({ "POSITION": bin.vec3s(&d) })
            })
            .collect();
        materials.push(json!({
            "name": mesh.name,
            "doubleSided": true,
            "pbrMetallicRoughness": {
                "baseColorFactor": [mesh.colour[0], mesh.colour[1], mesh.colour[2], 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.9
            }
        }));
        let n_targets = targets.len();
        let mut primitive =
            json!({ "attributes": { "POSITION": position }, "indices": indices, "material": m, "mode": 4 });
        if n_targets > 0 {
            primitive["targets"] = json!(targets);
        }
        let mut gl_mesh = json!({ "name": mesh.name, "primitives": [primitive] });
        if n_targets > 0 {
            gl_mesh["weights"] = json!(vec![0.0; n_targets]);
            // Frame k shows target k − 1 alone; frame 0 none.
            let frames = mesh.frames.len();
            let times: Vec<f32> = (0..frames).map(|k| k as f32 / fps).collect();
            let tb: Vec<u8> = times.iter().flat_map(|t| t.to_le_bytes()).collect();
            let input =
                bin.push(&tb, frames, FLOAT, "SCALAR", Some((vec![0.0], vec![*times.last().expect("frames")])), None);
            let mut w = vec![0f32; frames * n_targets];
            for k in 1..frames {
                w[k * n_targets + (k - 1)] = 1.0;
            }
            let wb: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).collect();
            let output = bin.push(&wb, w.len(), FLOAT, "SCALAR", None, None);
            samplers.push(json!({ "input": input, "output": output, "interpolation": "STEP" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": m, "path": "weights" } }));
        }
        gl_meshes.push(gl_mesh);
        nodes.push(json!({ "name": mesh.name, "mesh": m }));
    }
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": format!("c3d {}", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": (0..meshes.len()).collect::<Vec<_>>() }],
        "nodes": nodes,
        "meshes": gl_meshes,
        "materials": materials,
        "accessors": bin.accessors,
        "bufferViews": bin.views,
        "buffers": [{ "byteLength": bin.bytes.len() }],
    });
    if !channels.is_empty() {
        doc["animations"] = json!([{ "name": "frames", "channels": channels, "samplers": samplers }]);
    }
    let mut text = serde_json::to_vec(&doc).map_err(|e| ErrorKind::Format(e.to_string()))?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    while !bin.bytes.len().is_multiple_of(4) {
        bin.bytes.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.bytes.len();
    let total = u32::try_from(total).map_err(|_| ErrorKind::Format(format!("{total} bytes: past glTF's 4 GiB")))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin.bytes);
    Ok(out)
}

/// Writes `meshes` to `path` as a `.glb`, atomically.
pub fn write_glb(path: impl AsRef<Path>, meshes: &[Animated], fps: f32) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode(meshes, fps).at(path)?;
    atomic::write(path, |w| std::io::Write::write_all(w, &bytes).map_err(ErrorKind::from))
}
