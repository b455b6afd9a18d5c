//! The camera CLOTH3D's readers assume: it stands at `camLoc`, looks along
//! −X with Z up, and frames 640 × 480 pixels through a 50 mm lens on a
//! 36 mm sensor (Blender's defaults, the sensor across the width). The kit
//! builds its matrix from `camLoc` alone, so a sample's `camLoc` must be
//! placed where this camera sees the body.
//!
//! The projection is `P = K·[R | −R·camLoc]`, R taking world (x, y, z) to
//! camera (y, −z, −x): right, down, forward.

use glam::{Vec2, Vec3};

pub const WIDTH: u32 = 640;
pub const HEIGHT: u32 = 480;
/// Focal length over sensor width, Blender's defaults.
pub const LENS_MM: f32 = 50.0;
pub const SENSOR_MM: f32 = 36.0;
/// The height every c3d camera stands at, as in real CLOTH3D samples
/// (their `camLoc` is (4.4–5.8, 0, 1)).
pub const HEIGHT_M: f32 = 1.0;
/// The nearest a camera stands to the body's root, CLOTH3D's nearest.
pub const MIN_DISTANCE_M: f32 = 4.3;
/// The share of the half-frame, from the centre, where placement keeps the
/// body.
const FILL: f32 = 0.9;

/// Focal length in pixels (square pixels).
pub fn focal_px() -> f32 {
    LENS_MM / SENSOR_MM * WIDTH as f32
}

/// `p` in the camera's frame: right, down, forward (metres).
pub fn to_camera(loc: Vec3, p: Vec3) -> Vec3 {
    let d = p - loc;
    Vec3::new(d.y, -d.z, -d.x)
}

/// The pixel `p` lands on (x right, y down, from the top-left corner) and
/// its depth along the view; `None` behind the camera.
pub fn project(loc: Vec3, p: Vec3) -> Option<(Vec2, f32)> {
    let c = to_camera(loc, p);
    if c.z <= 0.0 {
        return None;
    }
    let f = focal_px();
    Some((Vec2::new(f * c.x / c.z + WIDTH as f32 / 2.0, f * c.y / c.z + HEIGHT as f32 / 2.0), c.z))
}

/// A `camLoc` that sees every point of `world` (all frames of the body, in
/// the world frame, after zrot) inside the middle 90 % of the frame: at
/// [`HEIGHT_M`], centred on the points' sideways extent, and as near as
/// that allows but no nearer than [`MIN_DISTANCE_M`] in front of `root`.
pub fn place(world: &[Vec3], root: Vec3) -> Vec3 {
    let (lo, hi) = world.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let y = if lo <= hi { 0.5 * (lo + hi) } else { root.y };
    let f = focal_px();
    let (half_w, half_h) = (FILL * WIDTH as f32 / 2.0, FILL * HEIGHT as f32 / 2.0);
    let x = world.iter().fold(root.x + MIN_DISTANCE_M, |x, p| {
        x.max(p.x + (p.y - y).abs() * f / half_w).max(p.x + (p.z - HEIGHT_M).abs() * f / half_h).max(p.x + 0.1)
    });
    Vec3::new(x, y, HEIGHT_M)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_axis_hits_the_centre_and_the_axes_point_as_the_kit_says() {
        let loc = Vec3::new(5.0, 0.0, 1.0);
        let (c, depth) = project(loc, Vec3::new(0.0, 0.0, 1.0)).unwrap();
        assert_eq!((c, depth), (Vec2::new(320.0, 240.0), 5.0));
        // +Y is to the right, +Z up (smaller pixel row).
        assert!(project(loc, Vec3::new(0.0, 0.5, 1.0)).unwrap().0.x > 320.0);
        assert!(project(loc, Vec3::new(0.0, 0.0, 1.5)).unwrap().0.y < 240.0);
        assert!(project(loc, Vec3::new(6.0, 0.0, 1.0)).is_none());
        // Horizontal field of view 2·atan(18/50).
        let edge = Vec3::new(0.0, 5.0 * 18.0 / 50.0, 1.0);
        assert!((project(loc, edge).unwrap().0.x - 640.0).abs() < 1e-3);
    }

    #[test]
    fn placement_frames_every_point_and_keeps_cloth3d_distances_for_a_standing_body() {
        // A standing body's box: feet at 0, head at 1.8 m, at the origin.
        let mut pts = Vec::new();
        for x in [-0.15f32, 0.15] {
            for y in [-0.3f32, 0.3] {
                for z in [0.0f32, 1.8] {
                    pts.push(Vec3::new(x, y, z));
                }
            }
        }
        let loc = place(&pts, Vec3::new(0.0, 0.0, 0.9));
        assert!((4.3..=5.8).contains(&loc.x), "{loc}");
        assert_eq!((loc.y, loc.z), (0.0, 1.0));
        // Walking 3 m toward the camera and 2 m sideways moves it back.
        pts.extend([Vec3::new(3.0, 2.0, 0.0), Vec3::new(3.0, 2.0, 1.8)]);
        let loc = place(&pts, Vec3::new(0.0, 0.0, 0.9));
        for p in &pts {
            let (px, _) = project(loc, *p).unwrap();
            assert!(px.x > 0.0 && px.x < 640.0 && px.y > 0.0 && px.y < 480.0, "{p} at {px}");
        }
    }
}
