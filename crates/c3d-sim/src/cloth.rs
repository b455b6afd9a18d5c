//! A garment mesh turned into what the solver needs: per-vertex inverse
//! masses and springs with compliances (inverse stiffnesses), listed per
//! vertex for the implicit solve's gathers.
//!
//! **Model.** Stretch (and shear: Blender's presets set them equal) are
//! springs on mesh edges, solved implicitly (shaders/implicit.wgsl). Bending
//! acts on the dihedral angle θ of each interior edge (a hinge), with energy
//! ½·κ·(θ − θ̄)² about its rest angle θ̄ (discrete shells, Grinspun et al.
//! 2003; forces as Bridson et al. 2003), so a curved rest garment keeps its
//! shape. Blender's "linear" springs between the two opposite vertices
//! were used before: their length changes only with θ², so they have no
//! stiffness near flat, and a cotton strip over a ledge folded straight
//! down (`cantilever_droops_as_peirce_says`). Elastic
//! bands are edges between marked vertices, with a shorter rest length and a
//! stiffer spring; sewing springs have rest length 0.
//!
//! **Units.** Vertex mass = density × a third of the adjacent triangle area.
//! An edge spring's stiffness is k = 3·Y·A_e/L² (Y = stretch, N/m; A_e = a
//! third of the adjacent area; on a regular triangle lattice this gives the
//! membrane modulus Y), a hinge's κ = B·|e|²/(A₁ + A₂) (B = bending
//! rigidity, N·m; e its edge, A₁ and A₂ its triangles' areas: on an
//! equilateral lattice bent into a cylinder of curvature k this sums to
//! ½·B·k² per unit area in every direction, the plate's energy). Both follow the mesh's own areas and
//! lengths, so a fabric behaves the same at any resolution.

use c3d_core::glam::{Vec3, Vec3A};
use c3d_core::TriMesh;

use crate::fabric::Fabric;

/// One distance constraint. Keep in sync with `Constraint` in shaders/shared/step_params.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Constraint {
    pub i: u32,
    pub j: u32,
    pub rest: f32,
    /// Compliance, m/N.
    pub compliance: f32,
}

/// One bending hinge. `v` is (edge start, edge end, the vertex opposite in
/// the triangle where the edge runs start → end, the other opposite
/// vertex). Keep in sync with `Hinge` in shaders/implicit.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Hinge {
    pub v: [u32; 4],
    /// Rest dihedral angle, radians.
    pub rest: f32,
    /// κ, N·m per radian².
    pub stiffness: f32,
    pub pad: [u32; 2],
}

/// A hinge whose triangle stands less than this over its edge, relative to
/// the edge, bends as if it stood this high. ∇θ at the far vertex is
/// 1/height, so a crushed triangle (3 µm high, seen in a skirt's hem) put a
/// term 10⁵ times the vertex's mass into its block, which f32 then inverted
/// to infinity. Where cloth crushes triangles against a contact, their
/// hinges hold its shape: in `fast_sphere_does_not_tunnel_through_cloth`,
/// dropping them let the sphere in 8.5 mm, capping at 2 % 3.3 mm, no cap
/// 2.2 mm, and this cap none.
pub const FLAT: f32 = 0.005;

/// The signed dihedral angle of hinge `x` (ordered as [`Hinge::v`]): the
/// angle from the first triangle's normal to the second's, about the edge
/// (right-handed), 0 when flat; and its gradient with respect to each of
/// the four points. The shader's `dihedral` in implicit.wgsl is the
/// same arithmetic. Degenerate triangles give a zero gradient, and flat
/// ones that of a triangle [`FLAT`] high.
pub fn dihedral(x: [Vec3; 4]) -> (f32, [Vec3; 4]) {
    let (theta, g) = dihedral_simd(x.map(Vec3A::from));
    (theta, g.map(Vec3::from))
}

/// [`dihedral`] in glam's SIMD `Vec3A`, for the solver's per-substep pass:
/// each lane's operations are Vec3's (its dot adds x, y, z in order, its
/// cross takes the same products), so the bits are the same.
pub fn dihedral_simd(x: [Vec3A; 4]) -> (f32, [Vec3A; 4]) {
    let e = x[1] - x[0];
    let len = e.length();
    let n1 = e.cross(x[2] - x[0]);
    let n2 = (x[3] - x[0]).cross(e);
    let (l1, l2) = (n1.length_squared(), n2.length_squared());
    if len < 1e-12 || l1 < 1e-24 || l2 < 1e-24 {
        return (0.0, [Vec3A::ZERO; 4]);
    }
    let u = e / len;
    let theta = atan2(n1.cross(n2).dot(u), n1.dot(n2));
    // |n| = edge × height: below FLAT × the edge, the height is taken as that.
    let cap = FLAT * e.dot(e);
    let inverse = |n: Vec3A, l: f32| if l < cap * cap { n / (l.sqrt() * cap) } else { n / l };
    let (a1, a2) = (inverse(n1, l1), inverse(n2, l2));
    let g2 = -len * a1;
    let g3 = -len * a2;
    let g0 = -((x[2] - x[1]).dot(u) * a1 + (x[3] - x[1]).dot(u) * a2);
    let g1 = (x[2] - x[0]).dot(u) * a1 + (x[3] - x[0]).dot(u) * a2;
    (theta, [g0, g1, g2, g3])
}

/// atan2(y, x) within 1e-5 rad, by an odd polynomial on [0, 1] (Abramowitz
/// and Stegun 4.4.49) and the octant. Written out, not `f32::atan2`,
/// because the GPU's atan2 rounds differently (lavapipe's differs from
/// Rust's in the last bits, which flipped a contact decision 1 mm away):
/// this is the shader's `atan2_poly` operation for operation.
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let hi = ax.max(ay);
    if hi == 0.0 {
        return 0.0;
    }
    let a = ax.min(ay) / hi;
    let s = a * a;
    let mut r = a * (0.999_866 + s * (-0.330_299_5 + s * (0.180_141 + s * (-0.085_133 + s * 0.020_835_1))));
    if ay > ax {
        r = std::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = std::f32::consts::PI - r;
    }
    if y < 0.0 {
        r = -r;
    }
    r
}

/// `a` wrapped into (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    a - TAU * ((a + PI) / TAU).ceil() + TAU
}

/// What the garment stage marks on a mesh.
#[derive(Clone, Debug, Default)]
pub struct ClothSpec {
    /// Pin weight per vertex; empty = none. 0 is free, ≥ 0.999 fixed (or,
    /// for an attached vertex, carried by the body). A weight w between
    /// pulls the vertex toward its goal (its rest position, or its body
    /// attachment) with a spring of w·[`PIN_RATE`] per unit mass, as
    /// Blender's pin group with goal springs.
    pub pins: Vec<f32>,
    /// Vertices on elastic bands (cuffs, waist); empty = none.
    pub elastic: Vec<bool>,
    /// Vertex pairs sewn together.
    pub sewing: Vec<(u32, u32)>,
    /// Cloth vertices attached to the body near body vertices: (cloth
    /// vertex, body vertex, offset from it). They follow the body instead
    /// of being simulated. The solver holds each where the vertex is on the
    /// first frame, on the body triangle nearest to it within two edges of
    /// the body vertex, and moves it with that triangle; the offset, as
    /// measured by whoever made the spec (on the body the garment was
    /// shaped on, which the body stage's fold smoothing may since have
    /// moved), is not used for that.
    pub attach: Vec<(u32, u32, Vec3)>,
}

/// A weight-1 soft pin's stiffness per unit mass, 1/s² (N/m per kg): a
/// vertex with weight w hangs g/(w·PIN_RATE) below its goal (1 mm at w = 1).
/// Keep in sync with shaders/shared/step_params.wgsl.
pub const PIN_RATE: f32 = 1.0e4;

/// Elastic bands: rest-length factor and stiffness factor.
pub const ELASTIC_REST: f32 = 0.85;
pub const ELASTIC_STIFFNESS: f32 = 4.0;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ClothError {
    #[error("the garment mesh is invalid: {0}")]
    Mesh(#[from] c3d_core::MeshError),
    #[error("the garment mesh has no triangles")]
    Empty,
    #[error("{what} has {got} entries for {vertices} vertices")]
    Length { what: &'static str, got: usize, vertices: usize },
    #[error("sewing pair ({0}, {1}) is out of range")]
    Sewing(u32, u32),
    #[error("attachment ({0}, {1}) is out of range")]
    Attach(u32, u32),
}

/// The solver's view of one cloth.
#[derive(Clone, Debug)]
pub struct Cloth {
    pub rest: Vec<Vec3>,
    pub inv_mass: Vec<f32>,
    /// Stretch, elastic and sewing springs, each once (edges in order, then
    /// sewing).
    pub constraints: Vec<Constraint>,
    /// Bending hinges, each once (at least one: a degenerate one with
    /// stiffness 0 when the mesh has none, as GPU bindings can't be empty).
    pub hinges: Vec<Hinge>,
    /// The hinges by vertex (CSR): vertex i is in hinges
    /// `hinge_refs[hinge_offsets[i]..hinge_offsets[i + 1]]`, each given as
    /// 4 × hinge + the vertex's place in [`Hinge::v`].
    pub hinge_offsets: Vec<u32>,
    pub hinge_refs: Vec<u32>,
    /// The same stretch, elastic and sewing springs by vertex (CSR), each
    /// listed from both ends with that vertex as `i`: vertex i's are
    /// `springs[spring_offsets[i]..spring_offsets[i + 1]]`, in constraint
    /// order. The implicit solve (shaders/implicit.wgsl) gathers over them.
    pub spring_offsets: Vec<u32>,
    pub springs: Vec<Constraint>,
    /// The stretch edges alone by vertex (CSR), for the strain limit in
    /// shaders/collide.wgsl: vertex i's are
    /// `stretch_edges[stretch_offsets[i]..stretch_offsets[i + 1]]`, each
    /// (the other end, its rest length's bits).
    pub stretch_offsets: Vec<u32>,
    pub stretch_edges: Vec<[u32; 2]>,
    pub faces: Vec<[u32; 3]>,
    /// Kind of each constraint: 0 stretch, 2 elastic, 3 sewing.
    pub kinds: Vec<u8>,
    pub total_mass: f32,
    /// Per vertex: xyz offset, w body vertex index or -1.
    pub attach: Vec<c3d_core::glam::Vec4>,
    /// Per vertex: xyz rest position, w soft pin weight (0 = none; see
    /// [`ClothSpec::pins`]).
    pub goal: Vec<c3d_core::glam::Vec4>,
    /// Per vertex: its garment's layer, 0 = innermost (see [`Cloth::layered`]).
    pub layer: Vec<u32>,
    /// Vertex range (first, count) of each garment, inner to outer.
    pub parts: Vec<(u32, u32)>,
}

fn tri_area(p: &[Vec3], f: [u32; 3]) -> f32 {
    let [a, b, c] = f.map(|i| p[i as usize]);
    0.5 * (b - a).cross(c - a).length()
}

impl Cloth {
    pub fn new(mesh: &TriMesh, fabric: &Fabric, spec: &ClothSpec) -> Result<Cloth, ClothError> {
        Self::build(mesh, std::slice::from_ref(fabric), &vec![0; mesh.positions.len()], spec)
    }

    /// The garments of one outfit as one cloth, listed from the inner to the
    /// outer: garment k is layer k, and the solver keeps each garment's
    /// vertices outside the garment just inside it. Each keeps its own
    /// fabric's masses, stretch and bending. Damping, drag and friction are
    /// one per solver: it takes them from the fabric it is given.
    pub fn layered(parts: &[(&TriMesh, &Fabric, &ClothSpec)]) -> Result<Cloth, ClothError> {
        let mut mesh = TriMesh::default();
        let mut spec = ClothSpec::default();
        let (mut layer, mut fabrics) = (Vec::new(), Vec::new());
        for (k, (m, f, s)) in parts.iter().enumerate() {
            m.validate()?;
            let (base, n) = (mesh.positions.len() as u32, m.positions.len());
            for (what, got) in [("pins", s.pins.len()), ("elastic", s.elastic.len())] {
                if got != 0 && got != n {
                    return Err(ClothError::Length { what, got, vertices: n });
                }
            }
            mesh.positions.extend(&m.positions);
            mesh.faces.extend(m.faces.iter().map(|f| f.map(|i| i + base)));
            spec.pins.extend(if s.pins.is_empty() { vec![0.0; n] } else { s.pins.clone() });
            spec.elastic.extend(if s.elastic.is_empty() { vec![false; n] } else { s.elastic.clone() });
            spec.sewing.extend(s.sewing.iter().map(|&(i, j)| (i + base, j + base)));
            spec.attach.extend(s.attach.iter().map(|&(c, b, o)| (c + base, b, o)));
            layer.extend(std::iter::repeat_n(k as u32, n));
            fabrics.push((*f).clone());
        }
        Self::build(&mesh, &fabrics, &layer, &spec)
    }

    /// `layer[v]` is vertex v's garment, and indexes `fabrics`.
    fn build(mesh: &TriMesh, fabrics: &[Fabric], layer: &[u32], spec: &ClothSpec) -> Result<Cloth, ClothError> {
        mesh.validate()?;
        let fabric_of = |v: u32| &fabrics[layer[v as usize] as usize];
        let n = mesh.positions.len();
        if mesh.faces.is_empty() {
            return Err(ClothError::Empty);
        }
        for (what, got) in [("pins", spec.pins.len()), ("elastic", spec.elastic.len())] {
            if got != 0 && got != n {
                return Err(ClothError::Length { what, got, vertices: n });
            }
        }
        let p = &mesh.positions;
        let mut vertex_area = vec![0.0f32; n];
        // Edge → (area share, opposite vertices, the edge as the first face runs it).
        type EdgeInfo = (f32, Vec<u32>, (u32, u32));
        let mut edges: std::collections::BTreeMap<(u32, u32), EdgeInfo> = Default::default();
        for f in &mesh.faces {
            let a = tri_area(p, *f);
            for k in 0..3 {
                vertex_area[f[k] as usize] += a / 3.0;
                let (i, j, o) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                let e = edges.entry((i.min(j), i.max(j))).or_insert((0.0, Vec::new(), (i, j)));
                e.0 += a / 3.0;
                e.1.push(o);
            }
        }
        let mut attach = vec![c3d_core::glam::Vec4::new(0.0, 0.0, 0.0, -1.0); n];
        for &(c, b, offset) in &spec.attach {
            if c as usize >= n || b >= 1 << 24 {
                return Err(ClothError::Attach(c, b));
            }
            attach[c as usize] = offset.extend(b as f32);
        }
        let weight = |v: usize| spec.pins.get(v).copied().unwrap_or(0.0).clamp(0.0, 1.0);
        let soft = |v: usize| weight(v) > 0.0 && weight(v) < 0.999;
        let pinned = |v: usize| weight(v) >= 0.999 || (attach[v].w >= 0.0 && !soft(v));
        let goal = (0..n).map(|v| p[v].extend(if soft(v) { weight(v) } else { 0.0 })).collect();
        let inv_mass: Vec<f32> = (0..n)
            .map(|v| {
                let density = fabric_of(v as u32).density;
                if pinned(v) || vertex_area[v] <= 0.0 {
                    0.0
                } else {
                    1.0 / (density * vertex_area[v])
                }
            })
            .collect();
        let total_mass = vertex_area.iter().enumerate().map(|(v, a)| a * fabric_of(v as u32).density).sum();
        let elastic = |v: u32| spec.elastic.get(v as usize).copied().unwrap_or(false);
        let mut list: Vec<(Constraint, u8)> = Vec::new();
        let mut hinges = Vec::new();
        let mut by_vertex: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (&(i, j), (area, opposite, (a, b))) in &edges {
            let len = p[i as usize].distance(p[j as usize]);
            if len <= 0.0 {
                continue;
            }
            let band = elastic(i) && elastic(j);
            let fabric = fabric_of(i);
            let k = 3.0 * fabric.stretch * area / (len * len) * if band { ELASTIC_STIFFNESS } else { 1.0 };
            let rest = if band { len * ELASTIC_REST } else { len };
            list.push((Constraint { i, j, rest, compliance: 1.0 / k }, if band { 2 } else { 0 }));
            if let [c, d] = opposite[..] {
                let v = [*a, *b, c, d];
                let (rest, _) = dihedral(v.map(|k| p[k as usize]));
                // `area` is a third of the two triangles' areas.
                let stiffness = fabric.bending * len * len / (3.0 * area);
                if fabric.bending > 0.0 && stiffness.is_finite() {
                    for (role, &k) in v.iter().enumerate() {
                        by_vertex[k as usize].push(4 * hinges.len() as u32 + role as u32);
                    }
                    hinges.push(Hinge { v, rest, stiffness, pad: [0; 2] });
                }
            }
        }
        for &(i, j) in &spec.sewing {
            if i as usize >= n || j as usize >= n || i == j {
                return Err(ClothError::Sewing(i, j));
            }
            let k = 3.0 * fabric_of(i).stretch.max(fabric_of(j).stretch);
            list.push((Constraint { i, j, rest: 0.0, compliance: 1.0 / k }, 3));
        }
        let mut springs_of: Vec<Vec<Constraint>> = vec![Vec::new(); n];
        for (c, _) in &list {
            springs_of[c.i as usize].push(*c);
            springs_of[c.j as usize].push(Constraint { i: c.j, j: c.i, ..*c });
        }
        let (spring_offsets, springs) = csr(springs_of);
        let mut stretch_of: Vec<Vec<[u32; 2]>> = vec![Vec::new(); n];
        for (c, _) in list.iter().filter(|c| c.1 == 0) {
            stretch_of[c.i as usize].push([c.j, c.rest.to_bits()]);
            stretch_of[c.j as usize].push([c.i, c.rest.to_bits()]);
        }
        let (stretch_offsets, mut stretch_edges) = csr(stretch_of);
        if stretch_edges.is_empty() {
            // GPU bindings can't be empty; no offset reaches this entry.
            stretch_edges.push([0, 0]);
        }
        let (hinge_offsets, hinge_refs) = csr(by_vertex);
        if hinges.is_empty() {
            hinges.push(Hinge { v: [0; 4], rest: 0.0, stiffness: 0.0, pad: [0; 2] });
        }
        Ok(Cloth {
            spring_offsets,
            springs,
            stretch_offsets,
            stretch_edges,
            hinges,
            hinge_offsets,
            hinge_refs,
            rest: p.clone(),
            inv_mass,
            kinds: list.iter().map(|c| c.1).collect(),
            constraints: list.into_iter().map(|c| c.0).collect(),
            faces: mesh.faces.clone(),
            total_mass,
            attach,
            goal,
            parts: (0..fabrics.len() as u32)
                .map(|k| {
                    let first = layer.iter().position(|&l| l == k).unwrap_or(n) as u32;
                    (first, layer.iter().filter(|&&l| l == k).count() as u32)
                })
                .collect(),
            layer: layer.to_vec(),
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }
}

/// Lists by vertex as (offsets, entries): vertex i's are
/// `entries[offsets[i]..offsets[i + 1]]`.
fn csr<T>(lists: Vec<Vec<T>>) -> (Vec<u32>, Vec<T>) {
    let mut offsets = Vec::with_capacity(lists.len() + 1);
    offsets.push(0u32);
    for l in &lists {
        offsets.push(offsets.last().unwrap() + l.len() as u32);
    }
    (offsets, lists.into_iter().flatten().collect())
}

/// A flat rectangular grid in the XZ plane (vertical, Z up), `w` × `h`
/// metres, `spacing` apart, top edge at z = `top`: the test sheet.
pub fn grid(w: f32, h: f32, spacing: f32, top: f32) -> TriMesh {
    let (nx, nz) = ((w / spacing).round() as usize + 1, (h / spacing).round() as usize + 1);
    let mut m = TriMesh::default();
    for r in 0..nz {
        for c in 0..nx {
            m.positions.push(Vec3::new(
                c as f32 * w / (nx - 1) as f32 - w / 2.0,
                0.0,
                top - r as f32 * h / (nz - 1) as f32,
            ));
        }
    }
    for r in 0..nz - 1 {
        for c in 0..nx - 1 {
            let a = (r * nx + c) as u32;
            let (b, d, e) = (a + 1, a + nx as u32, a + nx as u32 + 1);
            // Alternate the diagonal so the sheet has no preferred shear direction.
            if (r + c) % 2 == 0 {
                m.faces.extend([[a, d, b], [b, d, e]]);
            } else {
                m.faces.extend([[a, d, e], [a, e, b]]);
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic gradient of the dihedral angle against central
    /// differences, on random hinges.
    #[test]
    fn dihedral_gradient_matches_finite_differences() {
        let mut seed = 7u32;
        let mut r = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f64 / (1u32 << 24) as f64 - 0.5
        };
        let theta = |x: [[f64; 3]; 4]| {
            let v = x.map(c3d_core::glam::DVec3::from_array);
            let e = v[1] - v[0];
            let (n1, n2) = (e.cross(v[2] - v[0]), (v[3] - v[0]).cross(e));
            n1.cross(n2).dot(e.normalize()).atan2(n1.dot(n2))
        };
        for _ in 0..20 {
            let x: [[f64; 3]; 4] = std::array::from_fn(|_| [r(), r(), r()]);
            let (t, g) = dihedral(x.map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)));
            assert!((f64::from(t) - theta(x)).abs() < 3e-5);
            for a in 0..4 {
                for k in 0..3 {
                    let (mut hi, mut lo) = (x, x);
                    hi[a][k] += 1e-6;
                    lo[a][k] -= 1e-6;
                    let fd = (theta(hi) - theta(lo)) / 2e-6;
                    assert!((f64::from(g[a][k]) - fd).abs() < 1e-3 * fd.abs().max(1.0), "{a} {k}: {} vs {fd}", g[a][k]);
                }
            }
        }
        assert!((wrap_angle(3.5) - (3.5 - std::f32::consts::TAU)).abs() < 1e-6);
        assert!((wrap_angle(-3.5) - (std::f32::consts::TAU - 3.5)).abs() < 1e-6);
        assert_eq!(wrap_angle(0.25), 0.25);
        for k in 0..1000 {
            let t = 0.999 * std::f32::consts::PI * (2.0 * k as f32 / 999.0 - 1.0);
            let (y, x) = (3.0 * t.sin(), 3.0 * t.cos());
            assert!((atan2(y, x) - y.atan2(x)).abs() < 2e-5, "{t}");
        }
    }

    /// ∇θ is 1/height at a triangle's far vertex: a hinge with a triangle
    /// lower than [`FLAT`] × its edge has the gradient of one that high, in
    /// the same direction, so no gradient exceeds 1/(FLAT · edge); one just
    /// above keeps its exact gradient.
    #[test]
    fn a_flat_triangle_has_a_bounded_bending_gradient() {
        let hinge = |h: f32| [Vec3::ZERO, Vec3::X * 0.01, Vec3::new(0.005, h, 0.0), Vec3::new(0.005, -0.004, 0.004)];
        let (_, g) = dihedral(hinge(3e-6));
        assert!((g[2].length() * FLAT * 0.01 - 1.0).abs() < 1e-3, "{}", g[2].length());
        assert!(g[2].normalize().dot(Vec3::Z) < -0.999, "{:?}", g[2]);
        let (_, g) = dihedral(hinge(0.0003));
        assert!((g[2].length() - 1.0 / 0.0003).abs() < 1.0, "{}", g[2].length());
        for h in [1e-7, 1e-6, 1e-5, 1e-4, 2e-4, 5e-4] {
            let (_, g) = dihedral(hinge(h));
            assert!(g.iter().all(|v| v.length() <= 1.0 / (FLAT * 0.01)), "{h}: {g:?}");
        }
    }

    /// The hinges' energy Σ ½·κ·(θ − θ̄)² of a flat sheet rolled onto a
    /// cylinder of curvature k is the plate's ½·B·k² per unit area.
    #[test]
    fn hinge_energy_is_the_plates_bending_energy() {
        let fabric = Fabric::preset("denim").unwrap();
        let (side, k) = (0.4, 5.0f32);
        let flat = grid(side, side, 0.01, 0.0);
        let cloth = Cloth::new(&flat, &fabric, &ClothSpec::default()).unwrap();
        let bent: Vec<Vec3> =
            flat.positions.iter().map(|p| Vec3::new((k * p.x).sin() / k, p.z, (1.0 - (k * p.x).cos()) / k)).collect();
        let energy: f32 = cloth
            .hinges
            .iter()
            .map(|h| {
                let (t, _) = dihedral(h.v.map(|i| bent[i as usize]));
                0.5 * h.stiffness * wrap_angle(t - h.rest).powi(2)
            })
            .sum();
        let plate = 0.5 * fabric.bending * k * k * side * side;
        // The hinges on the sheet's border are missing: about 1 in 40 per side.
        assert!((energy / plate - 1.0).abs() < 0.06, "hinges {energy} J against the plate's {plate} J");
    }

    #[test]
    fn springs_are_listed_from_both_ends_and_masses_sum_to_density_times_area() {
        let mesh = grid(1.0, 0.5, 0.05, 1.0);
        let f = Fabric::preset("cotton").unwrap();
        let c = Cloth::new(&mesh, &f, &ClothSpec::default()).unwrap();
        assert!((c.total_mass - 0.2 * 0.5).abs() < 1e-5);
        assert_eq!(c.springs.len(), 2 * c.constraints.len());
        for (i, w) in c.spring_offsets.windows(2).enumerate() {
            for e in &c.springs[w[0] as usize..w[1] as usize] {
                assert_eq!(e.i as usize, i);
                let back =
                    &c.springs[c.spring_offsets[e.j as usize] as usize..c.spring_offsets[e.j as usize + 1] as usize];
                assert!(back.iter().any(|b| b.j == e.i && b.rest == e.rest), "spring {i}-{} listed once", e.j);
            }
        }
        let stretch = c.kinds.iter().filter(|&&k| k == 0).count();
        assert_eq!(stretch, 21 * 10 + 20 * 11 + 20 * 10, "grid edges");
    }

    #[test]
    fn stiffness_is_resolution_independent() {
        // The summed stiffness of the horizontal edges across a 1 m wide strip,
        // in series over its height, is the same at 2 cm and 5 cm.
        let f = Fabric::preset("denim").unwrap();
        for spacing in [0.02, 0.05] {
            let c = Cloth::new(&grid(1.0, 1.0, spacing, 1.0), &f, &ClothSpec::default()).unwrap();
            let k_sum: f32 =
                c.constraints.iter().zip(&c.kinds).filter(|(_, &k)| k == 0).map(|(c, _)| 1.0 / c.compliance).sum();
            // Total edge stiffness x rest length² ≈ 3·Y·area (each edge: 3·Y·A_e).
            let e: f32 = c
                .constraints
                .iter()
                .zip(&c.kinds)
                .filter(|(_, &k)| k == 0)
                .map(|(c, _)| c.rest * c.rest / c.compliance)
                .sum();
            assert!((e - 3.0 * f.stretch * 1.0).abs() / (3.0 * f.stretch) < 0.01, "{spacing}: {e} ({k_sum})");
        }
    }
}
