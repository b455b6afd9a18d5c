//! CPU twin of `shaders/integrate.wgsl`.

use c3d_core::glam::{Vec3, Vec4, Vec4Swizzles};

use crate::kernels::integrate::IntegrateParams;

/// One predict substep over every vertex, as the shader does it.
#[allow(clippy::needless_range_loop)] // kept index-based to mirror the shader
pub fn integrate(params: &IntegrateParams, positions: &mut [Vec4], velocities: &mut [Vec4]) {
    let gravity = Vec3::from_array(params.gravity);
    for i in 0..params.count as usize {
        let p = positions[i];
        if p.w == 0.0 {
            velocities[i] = Vec4::ZERO;
            continue;
        }
        let v = velocities[i].xyz() + gravity * params.dt;
        velocities[i] = v.extend(0.0);
        positions[i] = (p.xyz() + v * params.dt).extend(p.w);
    }
}
