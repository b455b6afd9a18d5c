//! Resizing (paper §3.2, supplementary): a template made on the mean body
//! (β = 0) moves to another shape by carrying each garment vertex along
//! with the body point it came from, then smoothing that displacement field
//! so that the garment does not inherit the body's small bumps.

use c3d_core::glam::Vec3;

use crate::template::Template;

/// Laplacian passes over the displacement field.
pub const SMOOTHING: usize = 10;

/// `t` moved from the body `from` (the one it was made on) to `to` (the
/// same body, same pose, another shape): vertex displacement = its body
/// vertex's, smoothed. `from` and `to` are vertex positions of one mesh
/// with triangles `faces`. Smoothing lets a garment dip into the new body
/// where it curves sharply (an extreme shape's thighs), so vertices are
/// then cleared of it as the template was, by `MIN_CLEARANCE`.
pub fn resize(t: &Template, from: &[Vec3], to: &[Vec3], faces: &[[u32; 3]]) -> Template {
    let mut disp: Vec<Vec3> = t.body_vertex.iter().map(|&b| to[b as usize] - from[b as usize]).collect();
    let nbrs = crate::cut::neighbours(t.mesh.positions.len(), &t.mesh.faces);
    for _ in 0..SMOOTHING {
        let d = disp.clone();
        for (v, nb) in nbrs.iter().enumerate() {
            if !nb.is_empty() {
                let mean = nb.iter().map(|&u| d[u as usize]).sum::<Vec3>() / nb.len() as f32;
                disp[v] = d[v].lerp(mean, 0.5);
            }
        }
    }
    let mut out = t.clone();
    for (p, d) in out.mesh.positions.iter_mut().zip(&disp) {
        *p += *d;
    }
    crate::template::push_out(&mut out.mesh, to, faces);
    out
}

/// The shape a garment is made for: the body's β with tightness γ added to
/// β1 and β2, so that a positive γ gives a smaller garment (the paper's
/// "a positive tightness shall produce smaller garments"). The paper
/// writes β1's sign as (−1)^(g+1) (g = 0 female, 1 male) because SMPL's
/// female β1 grows the body and its male β1 shrinks it, and adds γ2 as it
/// is because SMPL's β2 thins both genders. Each sign here is taken from
/// the model (`grow`, from `BodyModel::size_betas_grow`): that is the
/// paper's rule on SMPL, and on the open body, whose β1 and β2 both grow
/// it, γ is subtracted from both.
pub fn garment_betas(betas: &[f32], gamma: [f32; 2], grow: [bool; 2]) -> Vec<f32> {
    let mut b = betas.to_vec();
    b.resize(b.len().max(2), 0.0);
    for k in 0..2 {
        b[k] += if grow[k] { -gamma[k] } else { gamma[k] };
    }
    b
}
