//! A self-contained sample for trying the file formats before the simulator
//! exists: a 1 m × 1 m sheet carrying a travelling wave.
//!
//! The motion is analytic, not simulated: z = A·sin(2π(x/λ − f·t))·(0.5 + y),
//! so the files can be checked by hand.

use std::path::{Path, PathBuf};

use c3d_core::glam::{Vec2, Vec3};
use c3d_core::TriMesh;
use c3d_io::PointCacheWriter;

/// Frames per second of the demo animation, as CLOTH3D's 30 fps.
pub const FPS: f32 = 30.0;

/// Shape of the demo sheet and its motion.
#[derive(Clone, Copy, Debug)]
pub struct WaveSheet {
    /// Vertices along each side.
    pub grid: usize,
    /// Frames to write.
    pub frames: usize,
    /// Wave amplitude, m.
    pub amplitude: f32,
    /// Wavelength, m.
    pub wavelength: f32,
    /// Wave frequency, Hz.
    pub frequency: f32,
}

impl Default for WaveSheet {
    fn default() -> Self {
        // 2.5 cm spacing, two seconds at 30 fps.
        WaveSheet { grid: 41, frames: 60, amplitude: 0.05, wavelength: 0.5, frequency: 1.0 }
    }
}

impl WaveSheet {
    /// The flat sheet in the XY plane, centred at the origin, with UVs.
    pub fn rest_mesh(&self) -> TriMesh {
        let n = self.grid.max(2);
        let step = 1.0 / (n - 1) as f32;
        let mut mesh = TriMesh::default();
        for j in 0..n {
            for i in 0..n {
                let uv = Vec2::new(i as f32 * step, j as f32 * step);
                mesh.positions.push((uv - 0.5).extend(0.0));
                mesh.uvs.push(uv);
            }
        }
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                let (b, c, d) = (a + 1, a + 1 + n as u32, a + n as u32);
                mesh.faces.extend([[a, b, c], [a, c, d]]);
            }
        }
        mesh.uv_faces = mesh.faces.clone();
        mesh
    }

    /// The sheet's vertices at time `t` seconds.
    pub fn frame(&self, rest: &[Vec3], t: f32) -> Vec<Vec3> {
        let tau = std::f32::consts::TAU;
        rest.iter()
            .map(|p| {
                let phase = tau * (p.x / self.wavelength - self.frequency * t);
                Vec3::new(p.x, p.y, self.amplitude * phase.sin() * (1.0 + p.y))
            })
            .collect()
    }

    /// Writes `Sheet.obj` and `Sheet.pc16` into `dir` (created if needed),
    /// streaming one frame at a time. Returns the two paths.
    pub fn write(&self, dir: &Path) -> c3d_io::Result<(PathBuf, PathBuf)> {
        std::fs::create_dir_all(dir).map_err(|e| c3d_io::Error::new(dir, e))?;
        let (obj, pc16) = (dir.join("Sheet.obj"), dir.join("Sheet.pc16"));
        let rest = self.rest_mesh();
        let mut writer = PointCacheWriter::create(&pc16, rest.positions.len())?;
        for k in 0..self.frames {
            writer.append(&self.frame(&rest.positions, k as f32 / FPS))?;
        }
        writer.finish()?;
        c3d_io::write_obj(&obj, &rest)?;
        Ok((obj, pc16))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_is_a_valid_unit_square_and_moves() {
        let s = WaveSheet::default();
        let m = s.rest_mesh();
        assert_eq!(m.validate(), Ok(()));
        assert_eq!(m.positions.len(), 41 * 41);
        assert!((m.area() - 1.0).abs() < 1e-4);
        let f = s.frame(&m.positions, 0.25);
        let zmax = f.iter().fold(0.0f32, |a, p| a.max(p.z.abs()));
        assert!(zmax > 0.05 && zmax <= 0.05 * 1.5 + 1e-6, "{zmax}");
    }
}
