//! Writes a Python pickle of a dict of numpy arrays: the layout SMPL's
//! model files have, which CLOTH3D-style readers open with `pickle.load`.
//!
//! Written here because no maintained crate writes numpy arrays into a
//! pickle (serde-pickle writes Python's own types only). The format is
//! small: protocol 3, and each array as numpy's own `__reduce__` spells it,
//! `numpy.core.multiarray._reconstruct(ndarray, (0,), b'b')` followed by a
//! BUILD with `(1, shape, dtype, False, raw bytes)`. `numpy.core` is the
//! path numpy 1.x writes and numpy 2 still reads.

use std::path::Path;

use crate::atomic;
use crate::error::{ErrorKind, Result};

/// A numpy array: shape and little-endian, C-order data.
#[derive(Clone, Debug, PartialEq)]
pub enum Array {
    F64 { shape: Vec<usize>, data: Vec<f64> },
    U32 { shape: Vec<usize>, data: Vec<u32> },
    I64 { shape: Vec<usize>, data: Vec<i64> },
}

impl Array {
    fn parts(&self) -> (&[usize], &'static str, Vec<u8>) {
        match self {
            Array::F64 { shape, data } => (shape, "f8", data.iter().flat_map(|x| x.to_le_bytes()).collect()),
            Array::U32 { shape, data } => (shape, "u4", data.iter().flat_map(|x| x.to_le_bytes()).collect()),
            Array::I64 { shape, data } => (shape, "i8", data.iter().flat_map(|x| x.to_le_bytes()).collect()),
        }
    }

    fn len(&self) -> usize {
        match self {
            Array::F64 { data, .. } => data.len(),
            Array::U32 { data, .. } => data.len(),
            Array::I64 { data, .. } => data.len(),
        }
    }
}

// Pickle opcodes (Python's `pickletools`).
const PROTO: u8 = 0x80;
const STOP: u8 = b'.';
const EMPTY_DICT: u8 = b'}';
const MARK: u8 = b'(';
const SETITEMS: u8 = b'u';
const GLOBAL: u8 = b'c';
const BININT: u8 = b'J';
const BINUNICODE: u8 = b'X';
const BINBYTES: u8 = b'B';
const TUPLE: u8 = b't';
const TUPLE1: u8 = 0x85;
const TUPLE3: u8 = 0x87;
const REDUCE: u8 = b'R';
const BUILD: u8 = b'b';
const NONE: u8 = b'N';
const NEWTRUE: u8 = 0x88;
const NEWFALSE: u8 = 0x89;

fn int(out: &mut Vec<u8>, v: i32) {
    out.push(BININT);
    out.extend_from_slice(&v.to_le_bytes());
}

fn text(out: &mut Vec<u8>, s: &str) {
    out.push(BINUNICODE);
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn bytes(out: &mut Vec<u8>, b: &[u8]) {
    out.push(BINBYTES);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b);
}

fn global(out: &mut Vec<u8>, module: &str, name: &str) {
    out.push(GLOBAL);
    out.extend_from_slice(format!("{module}\n{name}\n").as_bytes());
}

fn array(out: &mut Vec<u8>, shape: &[usize], kind: &str, data: &[u8]) {
    global(out, "numpy.core.multiarray", "_reconstruct");
    global(out, "numpy", "ndarray");
    int(out, 0);
    out.push(TUPLE1);
    bytes(out, b"b");
    out.extend([TUPLE3, REDUCE]);
    // State: (version, shape, dtype, is_fortran, data).
    out.push(MARK);
    int(out, 1);
    out.push(MARK);
    for &n in shape {
        int(out, n as i32);
    }
    out.push(TUPLE);
    global(out, "numpy", "dtype");
    text(out, kind);
    out.extend([NEWFALSE, NEWTRUE, TUPLE3, REDUCE]);
    // The dtype's state: (version, byte order, subarray, names, fields,
    // elsize, alignment, flags), as numpy writes it for a plain number.
    out.push(MARK);
    int(out, 3);
    text(out, "<");
    out.extend([NONE, NONE, NONE]);
    int(out, -1);
    int(out, -1);
    int(out, 0);
    out.extend([TUPLE, BUILD]);
    out.push(NEWFALSE);
    bytes(out, data);
    out.extend([TUPLE, BUILD]);
}

/// The bytes of a pickled dict `{name: array}`, in order.
pub fn encode(items: &[(&str, Array)]) -> std::result::Result<Vec<u8>, ErrorKind> {
    let mut out = vec![PROTO, 3, EMPTY_DICT, MARK];
    for (name, a) in items {
        let (shape, kind, data) = a.parts();
        if shape.iter().product::<usize>() != a.len() || shape.iter().any(|&n| n > i32::MAX as usize) {
            return Err(ErrorKind::Format(format!("{name}: shape {shape:?} for {} values", a.len())));
        }
        if data.len() > u32::MAX as usize {
            return Err(ErrorKind::Format(format!("{name}: {} bytes, more than a pickle's 4 GiB item", data.len())));
        }
        text(&mut out, name);
        array(&mut out, shape, kind, &data);
    }
    out.extend([SETITEMS, STOP]);
    Ok(out)
}

/// Writes `items` to `path` as a pickled dict of numpy arrays, atomically.
pub fn write_pickle(path: impl AsRef<Path>, items: &[(&str, Array)]) -> Result<()> {
    let path = path.as_ref();
    let out = encode(items).map_err(|e| crate::Error::new(path, e))?;
    atomic::write(path, |w| std::io::Write::write_all(w, &out).map_err(ErrorKind::from))
}

/// `model` in SMPL's pickle layout: `v_template` (V×3), `shapedirs`
/// (V×3×B), `posedirs` (V×3×207, zeros when the model has none),
/// `J_regressor` (24×V), `weights` (V×24), `kintree_table` (2×24, the
/// root's parent 4294967295 as in SMPL's files) and `f` (F×3).
pub fn smpl_layout(model: &c3d_core::BodyModel) -> Vec<(&'static str, Array)> {
    use c3d_core::body::{JOINTS, POSE_FEATURES};
    let v = model.vertex_count();
    let dirs = |d: &[c3d_core::glam::Vec3], k: usize| {
        let mut out = vec![0.0f64; v * 3 * k];
        for (i, p) in d.iter().enumerate() {
            let (vertex, c) = (i / k, i % k);
            for axis in 0..3 {
                out[(vertex * 3 + axis) * k + c] = p[axis] as f64;
            }
        }
        out
    };
    let dense = |rows: &c3d_core::body::SparseRows, cols: usize| {
        let mut out = vec![0.0f64; rows.len() * cols];
        for (r, row) in rows.iter().enumerate() {
            for &(c, w) in row {
                out[r * cols + c as usize] = w as f64;
            }
        }
        out
    };
    let mut kintree: Vec<i64> = model.parents.iter().map(|p| p.map_or(4_294_967_295, |p| p as i64)).collect();
    kintree.extend((0..JOINTS as i64).collect::<Vec<_>>());
    vec![
        (
            "v_template",
            Array::F64 {
                shape: vec![v, 3],
                data: model.template.iter().flat_map(|p| p.to_array().map(f64::from)).collect(),
            },
        ),
        ("shapedirs", Array::F64 { shape: vec![v, 3, model.num_betas], data: dirs(&model.shapedirs, model.num_betas) }),
        (
            "posedirs",
            Array::F64 {
                shape: vec![v, 3, POSE_FEATURES],
                data: model
                    .posedirs
                    .as_deref()
                    .map_or_else(|| vec![0.0; v * 3 * POSE_FEATURES], |p| dirs(p, POSE_FEATURES)),
            },
        ),
        ("J_regressor", Array::F64 { shape: vec![JOINTS, v], data: dense(&model.regressor, v) }),
        ("weights", Array::F64 { shape: vec![v, JOINTS], data: dense(&model.weights, JOINTS) }),
        ("kintree_table", Array::I64 { shape: vec![2, JOINTS], data: kintree }),
        ("f", Array::U32 { shape: vec![model.faces.len(), 3], data: model.faces.iter().flatten().copied().collect() }),
    ]
}

/// Writes `model` as an SMPL-layout pickle (see [`smpl_layout`]).
pub fn write_model_pickle(path: impl AsRef<Path>, model: &c3d_core::BodyModel) -> Result<()> {
    write_pickle(path, &smpl_layout(model))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_is_framed_as_a_pickle_and_bad_shapes_are_refused() {
        let b = encode(&[("f", Array::U32 { shape: vec![1, 3], data: vec![0, 1, 2] })]).unwrap();
        assert_eq!(&b[..4], &[PROTO, 3, EMPTY_DICT, MARK]);
        assert_eq!(&b[b.len() - 2..], &[SETITEMS, STOP]);
        // The raw data is in the stream, little-endian.
        let raw: Vec<u8> = [0u32, 1, 2].iter().flat_map(|x| x.to_le_bytes()).collect();
        assert!(b.windows(raw.len()).any(|w| w == raw));
        assert!(encode(&[("x", Array::F64 { shape: vec![2, 2], data: vec![1.0] })]).is_err());
    }
}
