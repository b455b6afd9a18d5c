//! A triangle mesh with optional per-corner UVs.

use glam::{Vec2, Vec3};

/// A triangle mesh whose vertex order is meaningful: vertex `k` is point `k`
/// of any point cache animating it (CLOTH3D's OBJ + PC16 pairing).
///
/// UVs are indexed separately from positions, as in OBJ, so that seams do not
/// duplicate vertices: `uv_faces` is either empty or has one entry per face.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
    pub uvs: Vec<Vec2>,
    pub uv_faces: Vec<[u32; 3]>,
}

/// What can be wrong with a mesh's contents.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("vertex {vertex} has a non-finite coordinate ({value})")]
    NonFinite { vertex: usize, value: f32 },
    #[error("face {face} references vertex {index}, but there are {count} vertices")]
    FaceIndexOutOfRange { face: usize, index: u32, count: usize },
    #[error("face {face} references uv {index}, but there are {count} uvs")]
    UvIndexOutOfRange { face: usize, index: u32, count: usize },
    #[error("{uv_faces} uv faces for {faces} faces (must be equal, or no uv faces)")]
    UvFaceCount { faces: usize, uv_faces: usize },
}

impl TriMesh {
    /// Checks the invariants every stage relies on: finite coordinates and
    /// in-range indices.
    pub fn validate(&self) -> Result<(), MeshError> {
        for (vertex, p) in self.positions.iter().enumerate() {
            if let Some(&value) = p.to_array().iter().find(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite { vertex, value });
            }
        }
        let count = self.positions.len();
        for (face, f) in self.faces.iter().enumerate() {
            if let Some(&index) = f.iter().find(|&&i| i as usize >= count) {
                return Err(MeshError::FaceIndexOutOfRange { face, index, count });
            }
        }
        if !self.uv_faces.is_empty() && self.uv_faces.len() != self.faces.len() {
            return Err(MeshError::UvFaceCount { faces: self.faces.len(), uv_faces: self.uv_faces.len() });
        }
        let count = self.uvs.len();
        for (face, f) in self.uv_faces.iter().enumerate() {
            if let Some(&index) = f.iter().find(|&&i| i as usize >= count) {
                return Err(MeshError::UvIndexOutOfRange { face, index, count });
            }
        }
        Ok(())
    }

    /// Total surface area in m².
    pub fn area(&self) -> f32 {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| self.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square() -> TriMesh {
        TriMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            faces: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        }
    }

    #[test]
    fn square_is_valid_with_unit_area() {
        let m = unit_square();
        assert_eq!(m.validate(), Ok(()));
        assert!((m.area() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn rejects_nan_and_bad_indices() {
        let mut m = unit_square();
        m.positions[2].y = f32::NAN;
        assert!(matches!(m.validate(), Err(MeshError::NonFinite { vertex: 2, .. })));
        let mut m = unit_square();
        m.faces[1][2] = 4;
        assert_eq!(m.validate(), Err(MeshError::FaceIndexOutOfRange { face: 1, index: 4, count: 4 }));
        let mut m = unit_square();
        m.uv_faces = vec![[0, 0, 0]];
        assert_eq!(m.validate(), Err(MeshError::UvFaceCount { faces: 2, uv_faces: 1 }));
    }
}
