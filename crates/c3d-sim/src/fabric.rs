//! Fabrics in resolution-independent physical units, mapped from Blender's
//! cloth presets (`shared/reference/blender-cloth.md`).
//!
//! Blender's numbers are per vertex and per mean edge length, so its presets
//! change behaviour with resolution. c3d keeps Blender's ratios between
//! presets and states each in physical units; `cloth.rs` turns them into
//! per-vertex masses and per-constraint compliances from the mesh's areas and
//! lengths, so the same fabric behaves the same at 0.5 cm and 2 cm.

use std::path::Path;

/// Membrane stretch stiffness per Blender tension unit, N/m.
pub const STRETCH_PER_TENSION: f32 = 100.0;
/// Bending rigidity per Blender bending unit, N·m.
pub const BENDING_PER_UNIT: f32 = 2.0e-6;
/// Velocity damping rate per Blender tension-damping unit, 1/s.
pub const DAMPING_PER_UNIT: f32 = 0.02;
/// Air drag per Blender air-damping unit and per kg/m², 1/s.
pub const DRAG_PER_UNIT: f32 = 0.05;

/// A fabric's physical parameters. Every field is documented with its unit;
/// a test checks the presets against the table in `blender-cloth.md`.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Fabric {
    pub name: String,
    /// Areal density, kg/m².
    pub density: f32,
    /// Membrane stretch (and shear) stiffness: force per unit width per unit strain, N/m.
    pub stretch: f32,
    /// Bending rigidity, N·m.
    pub bending: f32,
    /// Velocity damping rate, 1/s.
    pub damping: f32,
    /// Air drag rate, 1/s (already divided by the density).
    pub drag: f32,
    /// Coulomb friction coefficient against the body.
    pub friction: f32,
}

/// Blender preset numbers: (name, tension, bending, tension damping, air, density kg/m²).
/// Density is not Blender's per-vertex mass but the physical reference for
/// the same cloth (cotton 0.2, denim 0.4, leather 0.6, silk 0.1 kg/m²; rubber
/// sheet 1 mm ≈ 1.2 kg/m²), so that ordering matches Blender's masses.
const PRESETS: [(&str, f32, f32, f32, f32, f32); 5] = [
    ("cotton", 15.0, 0.5, 5.0, 1.0, 0.2),
    ("denim", 40.0, 10.0, 25.0, 1.0, 0.4),
    ("leather", 80.0, 150.0, 25.0, 1.0, 0.6),
    ("rubber", 15.0, 25.0, 25.0, 1.0, 1.2),
    ("silk", 5.0, 0.05, 0.0, 1.0, 0.1),
];

#[derive(Debug, thiserror::Error)]
pub enum FabricError {
    #[error("unknown fabric {0:?}; fabrics: cotton, denim, leather, rubber, silk")]
    Unknown(String),
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
}

impl Fabric {
    /// The preset of this name.
    pub fn preset(name: &str) -> Result<Fabric, FabricError> {
        let p = PRESETS
            .iter()
            .find(|p| p.0 == name.to_ascii_lowercase())
            .ok_or_else(|| FabricError::Unknown(name.into()))?;
        let (name, tension, bending, damping, air, density) = *p;
        Ok(Fabric {
            name: name.to_string(),
            density,
            stretch: tension * STRETCH_PER_TENSION,
            bending: bending * BENDING_PER_UNIT,
            damping: damping * DAMPING_PER_UNIT,
            drag: air * DRAG_PER_UNIT / density,
            friction: 0.5,
        })
    }

    pub fn names() -> Vec<&'static str> {
        PRESETS.iter().map(|p| p.0).collect()
    }

    /// A custom fabric from a TOML file with the fields of [`Fabric`].
    pub fn from_toml_file(path: &Path) -> Result<Fabric, FabricError> {
        let err = |reason: String| FabricError::File { path: path.display().to_string(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let f: Fabric = toml::from_str(&text).map_err(|e| err(e.message().to_string()))?;
        let positive = [("density", f.density), ("stretch", f.stretch)];
        let non_negative = [("bending", f.bending), ("damping", f.damping), ("drag", f.drag), ("friction", f.friction)];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(format!("{k} must be positive, got {v}")));
            }
        }
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(format!("{k} must be non-negative, got {v}")));
            }
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_keep_blenders_order_and_plausible_densities() {
        let f = |n| Fabric::preset(n).unwrap();
        let (silk, cotton, denim, leather) = (f("silk"), f("cotton"), f("denim"), f("leather"));
        assert_eq!([silk.density, cotton.density, denim.density, leather.density], [0.1, 0.2, 0.4, 0.6]);
        assert!(silk.stretch < cotton.stretch && cotton.stretch < denim.stretch && denim.stretch < leather.stretch);
        assert!(silk.bending < cotton.bending && cotton.bending < denim.bending && denim.bending < leather.bending);
        assert_eq!(cotton.stretch, 1500.0);
        assert!(Fabric::preset("Denim").is_ok());
        let e = Fabric::preset("tweed").unwrap_err().to_string();
        assert!(e.contains("tweed") && e.contains("cotton, denim, leather, rubber, silk"), "{e}");
    }
}
