//! AMASS motions (`.npz`): `poses` (N×156 SMPL-H or N×72 SMPL), `trans`
//! (N×3), `mocap_framerate` (or `mocap_frame_rate`), and optionally `betas`
//! and `gender`.
//!
//! AMASS bodies are SMPL's, posed in a Z-up world whose root orientation
//! already includes the Y-up→Z-up turn, which is c3d's convention too, so θ
//! and trans carry over. SMPL-H's first 22 joints are SMPL's; SMPL's two
//! hand joints (22, 23) have no SMPL-H counterpart (SMPL-H has fingers
//! there) and are set to rest.

use std::path::Path;

use c3d_core::body::{Gender, Theta, JOINTS};
use c3d_core::glam::Vec3;
use c3d_core::motion::Motion;

use crate::error::{AtPath, ErrorKind, Result};
use crate::npz::Npz;

/// An AMASS sequence: the motion plus the subject's shape and gender, if given.
#[derive(Clone, Debug)]
pub struct Amass {
    pub motion: Motion,
    pub betas: Vec<f32>,
    pub gender: Option<Gender>,
}

/// Reads an AMASS `.npz`, naming the motion after the file.
pub fn read_amass(path: impl AsRef<Path>) -> Result<Amass> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).at(path)?;
    let name = path.file_stem().map_or("amass".into(), |s| s.to_string_lossy().into_owned());
    parse_amass(std::io::BufReader::new(file), &name).at(path)
}

pub fn parse_amass<R: std::io::Read + std::io::Seek>(reader: R, name: &str) -> Result<Amass, ErrorKind> {
    let mut npz = Npz::new(reader)?;
    let bad = |m: String| ErrorKind::Format(m);
    let poses = npz.f32("poses")?;
    let (n, width) = match poses.shape[..] {
        [n, w] if w == 72 || w == 156 || w == 165 => (n, w),
        _ => return Err(bad(format!("array \"poses\" has shape {:?}, expected (N, 72) or (N, 156)", poses.shape))),
    };
    let trans = npz.f32("trans")?;
    if trans.shape != [n, 3] {
        return Err(bad(format!("array \"trans\" has shape {:?}, expected ({n}, 3)", trans.shape)));
    }
    let rate_key = ["mocap_framerate", "mocap_frame_rate"].into_iter().find(|k| npz.has(k));
    let Some(rate_key) = rate_key else {
        return Err(bad("missing array \"mocap_framerate\"".into()));
    };
    let fps = npz.f32(rate_key)?.data.first().copied().unwrap_or(f32::NAN);
    let used = if width == 72 { JOINTS } else { 22 };
    let thetas: Vec<Theta> = poses
        .data
        .chunks_exact(width)
        .map(|row| {
            std::array::from_fn(|j| if j < used { Vec3::from_slice(&row[3 * j..3 * j + 3]) } else { Vec3::ZERO })
        })
        .collect();
    let trans: Vec<Vec3> = trans.data.chunks_exact(3).map(Vec3::from_slice).collect();
    let motion = Motion::new(name, fps, thetas, trans).map_err(|e| bad(e.to_string()))?;
    let betas = if npz.has("betas") { npz.f32("betas")?.data } else { Vec::new() };
    let gender = if npz.has("gender") {
        let g = npz.string("gender")?;
        // AMASS also has "neutral"; c3d's models are female and male.
        g.parse::<Gender>().ok()
    } else {
        None
    };
    Ok(Amass { motion, betas, gender })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smpl::tests::npz_bytes;
    use std::io::Cursor;

    #[test]
    fn smplh_poses_map_to_smpl() {
        let n = 3;
        let mut poses = vec![0.0; n * 156];
        poses[156 + 4 * 3] = 1.0; // frame 1, left knee x
        poses[156 + 22 * 3] = 5.0; // frame 1, an SMPL-H finger: dropped
        let bytes = npz_bytes(&[
            ("poses", &[3, 156], poses),
            ("trans", &[3, 3], (0..9).map(|i| i as f64).collect()),
            ("mocap_framerate", &[], vec![120.0]),
            ("betas", &[16], vec![0.5; 16]),
        ]);
        let a = parse_amass(Cursor::new(bytes), "seq").unwrap();
        assert_eq!((a.motion.frames(), a.motion.fps), (3, 120.0));
        assert_eq!(a.motion.poses[1][4], Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(a.motion.poses[1][22], Vec3::ZERO);
        assert_eq!(a.motion.trans[2], Vec3::new(6.0, 7.0, 8.0));
        assert_eq!(a.betas.len(), 16);
        assert!(a.gender.is_none());
    }

    #[test]
    fn malformed_amass_gets_clear_errors() {
        let e = parse_amass(Cursor::new(npz_bytes(&[("poses", &[2, 10], vec![0.0; 20])])), "x").unwrap_err();
        assert!(e.to_string().contains("expected (N, 72) or (N, 156)"), "{e}");
        let bytes = npz_bytes(&[("poses", &[2, 72], vec![0.0; 144]), ("trans", &[2, 3], vec![0.0; 6])]);
        let e = parse_amass(Cursor::new(bytes), "x").unwrap_err();
        assert!(e.to_string().contains("mocap_framerate"), "{e}");
        let bytes = npz_bytes(&[
            ("poses", &[2, 72], vec![f64::NAN; 144]),
            ("trans", &[2, 3], vec![0.0; 6]),
            ("mocap_framerate", &[], vec![60.0]),
        ]);
        let e = parse_amass(Cursor::new(bytes), "x").unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }
}
