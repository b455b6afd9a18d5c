//! The WGSL sources, embedded at build time from the top-level `shaders/`.
//!
//! Shared declarations live in `shaders/shared/NAME.wgsl` and are pulled in
//! by a line `#import NAME`, expanded by [`Shader::source`] (a plain text
//! substitution, as vello's; WGSL itself has no imports).

use std::borrow::Cow;

/// One embedded WGSL file.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    /// File name inside `shaders/`.
    pub name: &'static str,
    /// The file as written, before `#import` lines are expanded.
    pub text: &'static str,
}

/// Files under `shaders/shared/`, by import name.
pub const SHARED: &[(&str, &str)] = &[
    ("step_params", include_str!("../../../shaders/shared/step_params.wgsl")),
    ("attach", include_str!("../../../shaders/shared/attach.wgsl")),
    ("strain_limit", include_str!("../../../shaders/shared/strain_limit.wgsl")),
];

impl Shader {
    /// The WGSL with every `#import NAME` replaced by `shaders/shared/NAME.wgsl`.
    pub fn source(&self) -> Cow<'static, str> {
        expand(self.text).unwrap_or_else(|missing| panic!("{}: unknown #import {missing}", self.name))
    }
}

/// Expands `#import` lines; an unknown name is returned as the error.
pub fn expand(text: &str) -> Result<Cow<'_, str>, String> {
    if !text.contains("#import") {
        return Ok(Cow::Borrowed(text));
    }
    let mut out = String::with_capacity(text.len() + 1024);
    for line in text.lines() {
        match line.trim().strip_prefix("#import ") {
            Some(name) => {
                let (_, body) =
                    SHARED.iter().find(|(n, _)| *n == name.trim()).ok_or_else(|| name.trim().to_string())?;
                out.push_str(body);
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    Ok(Cow::Owned(out))
}

macro_rules! shader {
    ($file:literal) => {
        Shader { name: $file, text: include_str!(concat!("../../../shaders/", $file)) }
    };
}

/// The predict step: gravity and symplectic Euler.
pub const INTEGRATE: Shader = shader!("integrate.wgsl");

/// Solver substep stage 1: (finalize the previous substep and) predict.
pub const PREDICT: Shader = shader!("predict.wgsl");
/// Solver substep stage 2: springs and bending hinges by implicit Euler and PCG.
pub const IMPLICIT: Shader = shader!("implicit.wgsl");
/// Solver substep stage 3a: the strain limit's extra Jacobi passes.
pub const LIMIT: Shader = shader!("limit.wgsl");
/// Solver substep stage 3: soft pins, then body and cloth contact.
pub const COLLIDE: Shader = shader!("collide.wgsl");
/// End of a frame: velocities and damping.
pub const FINALIZE: Shader = shader!("finalize.wgsl");

/// Every shader c3d embeds; a test checks this matches `shaders/`.
pub const ALL: &[Shader] = &[INTEGRATE, PREDICT, IMPLICIT, LIMIT, COLLIDE, FINALIZE];

/// The most storage buffers one of [`ALL`] binds (implicit.wgsl and collide.wgsl): an adapter must offer this many per shader stage to run the
/// solver. llvmpipe's GL offers 16, so the solver there needs Vulkan
/// (lavapipe) or the CPU twin.
pub const STORAGE_BUFFERS: u32 = 18;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn shader_dir() -> &'static Path {
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shaders"))
    }

    /// Parses and validates WGSL, returning naga's diagnostics as text.
    fn validate(path: &str, source: &str) -> Result<naga::Module, String> {
        let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string_with_path(source, path))?;
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .map_err(|e| e.emit_to_string_with_path(source, path))?;
        Ok(module)
    }

    #[test]
    fn every_shader_file_parses_and_validates() {
        let mut failures = Vec::new();
        let mut names = Vec::new();
        for entry in std::fs::read_dir(shader_dir()).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let text = std::fs::read_to_string(&path).unwrap();
                let source = match expand(&text) {
                    Ok(s) => s.into_owned(),
                    Err(missing) => {
                        failures.push(format!("{}: unknown #import {missing}", path.display()));
                        continue;
                    }
                };
                if let Err(diagnostic) = validate(&path.display().to_string(), &source) {
                    failures.push(diagnostic);
                }
                names.push(path.file_name().unwrap().to_string_lossy().into_owned());
            }
        }
        assert!(failures.is_empty(), "invalid shaders:\n{}", failures.join("\n"));
        names.sort();
        let mut embedded: Vec<_> = ALL.iter().map(|s| s.name.to_string()).collect();
        embedded.sort();
        assert_eq!(names, embedded, "shaders/ and shaders::ALL must list the same files");
        let mut shared: Vec<String> = std::fs::read_dir(shader_dir().join("shared"))
            .unwrap()
            .map(|e| e.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        shared.sort();
        let mut listed: Vec<String> = SHARED.iter().map(|(n, _)| n.to_string()).collect();
        listed.sort();
        assert_eq!(shared, listed, "shaders/shared/ and shaders::SHARED must list the same files");
        for s in ALL {
            assert_eq!(s.source(), expand(&std::fs::read_to_string(shader_dir().join(s.name)).unwrap()).unwrap());
        }
    }

    #[test]
    fn storage_buffers_is_the_most_any_solver_shader_binds() {
        let most = ALL
            .iter()
            .map(|s| {
                let module = validate(s.name, &s.source()).unwrap();
                let storage = |g: &naga::GlobalVariable| matches!(g.space, naga::AddressSpace::Storage { .. });
                module.global_variables.iter().filter(|(_, g)| storage(g)).count() as u32
            })
            .max();
        assert_eq!(most, Some(STORAGE_BUFFERS));
    }

    #[test]
    fn diagnostics_are_readable() {
        let broken = "@compute @workgroup_size(1)\nfn main() {\n    let x: f32 = 1u;\n}\n";
        let text = validate("broken.wgsl", broken).unwrap_err();
        assert!(text.contains("broken.wgsl:3"), "{text}");
    }

    /// The Rust mirrors of WGSL structs have the sizes and offsets naga
    /// computes for the WGSL side.
    /// Member offsets and size of a struct as naga lays it out.
    fn wgsl_layout(shader: Shader, name: &str) -> (Vec<(String, u32)>, u32) {
        let module = validate(shader.name, &shader.source()).unwrap();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).unwrap();
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("not a struct") };
        (members.iter().map(|m| (m.name.clone().unwrap(), m.offset)).collect(), layouter[handle].size)
    }

    /// Asserts that WGSL struct `name` in `shader` has exactly the members
    /// `want` (name, Rust offset) and the Rust type's `size`.
    fn assert_layout(shader: Shader, name: &str, want: &[(&str, usize)], size: usize) {
        let (members, wgsl_size) = wgsl_layout(shader, name);
        let want: Vec<(String, u32)> = want.iter().map(|(n, o)| (n.to_string(), *o as u32)).collect();
        assert_eq!(members, want, "{} {name}", shader.name);
        assert_eq!(wgsl_size as usize, size, "{} {name}", shader.name);
    }

    #[test]
    fn solver_structs_match_wgsl_layout() {
        use crate::solver::{CgParams, StepParams};
        use std::mem::{offset_of, size_of};
        for shader in [PREDICT, IMPLICIT, COLLIDE, FINALIZE] {
            let want = [
                ("gravity", offset_of!(StepParams, gravity)),
                ("dt", offset_of!(StepParams, dt)),
                ("drag", offset_of!(StepParams, drag)),
                ("damping", offset_of!(StepParams, damping)),
                ("margin", offset_of!(StepParams, margin)),
                ("friction", offset_of!(StepParams, friction)),
                ("alpha", offset_of!(StepParams, alpha)),
                ("count", offset_of!(StepParams, count)),
                ("body_tris", offset_of!(StepParams, body_tris)),
                ("substeps", offset_of!(StepParams, substeps)),
                ("flags", offset_of!(StepParams, flags)),
                ("body_vertices", offset_of!(StepParams, body_vertices)),
                ("layer_gap", offset_of!(StepParams, layer_gap)),
                ("cloth_faces", offset_of!(StepParams, cloth_faces)),
                ("max_stretch", offset_of!(StepParams, max_stretch)),
                ("pad0", offset_of!(StepParams, pad0)),
                ("pad1", offset_of!(StepParams, pad1)),
                ("pad2", offset_of!(StepParams, pad2)),
            ];
            assert_layout(shader, "StepParams", &want, size_of::<StepParams>());
        }
        let want = [
            ("iter", offset_of!(CgParams, iter)),
            ("groups", offset_of!(CgParams, groups)),
            ("tolerance", offset_of!(CgParams, tolerance)),
            ("pad", offset_of!(CgParams, pad)),
        ];
        assert_layout(IMPLICIT, "CgParams", &want, size_of::<CgParams>());
        let (members, size) = wgsl_layout(IMPLICIT, "Constraint");
        assert_eq!(members.iter().map(|m| m.1).collect::<Vec<_>>(), [0, 4, 8, 12]);
        assert_eq!(size as usize, size_of::<crate::cloth::Constraint>());
        use crate::cloth::Hinge;
        let want = [
            ("v", offset_of!(Hinge, v)),
            ("rest", offset_of!(Hinge, rest)),
            ("stiffness", offset_of!(Hinge, stiffness)),
            ("pad", offset_of!(Hinge, pad)),
        ];
        assert_layout(IMPLICIT, "Hinge", &want, size_of::<Hinge>());
    }

    #[test]
    fn uniform_structs_match_wgsl_layout() {
        use crate::kernels::integrate::IntegrateParams;
        let module = validate(INTEGRATE.name, &INTEGRATE.source()).unwrap();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some("IntegrateParams")).unwrap();
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("not a struct") };
        let offsets: Vec<(String, u32)> = members.iter().map(|m| (m.name.clone().unwrap(), m.offset)).collect();
        assert_eq!(
            offsets,
            [
                ("gravity".to_string(), std::mem::offset_of!(IntegrateParams, gravity) as u32),
                ("dt".to_string(), std::mem::offset_of!(IntegrateParams, dt) as u32),
                ("count".to_string(), std::mem::offset_of!(IntegrateParams, count) as u32),
            ]
        );
        assert_eq!(layouter[handle].size as usize, std::mem::size_of::<IntegrateParams>());
    }
}
