//! MATLAB level-5 MAT files (CLOTH3D's `info.mat`): a writer for double
//! arrays, character arrays and scalar structs, and a reader for the same
//! (plus the other numeric classes) that `c3d dataset verify` uses.
//!
//! Written here rather than taken from crates.io: `matio-rs` binds a C
//! library, and `matrw` (0.1) discards write errors; what c3d needs is a
//! few element types, so a small codec whose errors name the file is the
//! safer choice. The layout follows MathWorks' "MAT-File Format" (level 5):
//! a 128-byte header, then one `miMATRIX` element per variable; every
//! element is an 8-byte tag (type, byte count) and data padded to 8 bytes.
//! A test reads the output back with scipy (`tests/python`).

use std::path::Path;

use crate::atomic;
use crate::error::{AtPath, ErrorKind, Result};

/// A MAT variable: what c3d writes and reads.
#[derive(Clone, Debug, PartialEq)]
pub enum MatValue {
    /// A double array of `dims` (column-major `data`).
    Double { dims: Vec<usize>, data: Vec<f64> },
    /// An int64 array of `dims` (column-major `data`): CLOTH3D's `gender`.
    Int64 { dims: Vec<usize>, data: Vec<i64> },
    /// A 1 × n character array.
    Char(String),
    /// A 1 × 1 struct, its fields in order.
    Struct(Vec<(String, MatValue)>),
}

impl MatValue {
    /// A 1 × 1 double.
    pub fn scalar(v: f64) -> MatValue {
        MatValue::Double { dims: vec![1, 1], data: vec![v] }
    }

    /// A 1 × 1 int64.
    pub fn int(v: i64) -> MatValue {
        MatValue::Int64 { dims: vec![1, 1], data: vec![v] }
    }

    /// A 1 × n row of doubles.
    pub fn row(v: &[f64]) -> MatValue {
        MatValue::Double { dims: vec![1, v.len()], data: v.to_vec() }
    }

    /// A rows × cols matrix from column-major data.
    pub fn matrix(rows: usize, cols: usize, data: Vec<f64>) -> MatValue {
        MatValue::Double { dims: vec![rows, cols], data }
    }

    /// A numeric array's dimensions and values as doubles (int64 too).
    pub fn numbers(&self) -> Option<(&[usize], Vec<f64>)> {
        match self {
            MatValue::Double { dims, data } => Some((dims, data.clone())),
            MatValue::Int64 { dims, data } => Some((dims, data.iter().map(|&x| x as f64).collect())),
            _ => None,
        }
    }

    pub fn field(&self, name: &str) -> Option<&MatValue> {
        match self {
            MatValue::Struct(f) => f.iter().find(|(n, _)| n == name).map(|(_, v)| v),
            _ => None,
        }
    }
}

// Element types and array classes (MAT-File Format, tables 1-2 and 1-3).
const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MX_STRUCT: u32 = 2;
const MX_CHAR: u32 = 4;
const MX_DOUBLE: u32 = 6;
const MX_INT64: u32 = 14;
/// Struct field names are stored in fixed slots of this many bytes (31
/// characters and a NUL), MATLAB's limit.
const FIELD_SLOT: usize = 32;

fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().next_multiple_of(8), 0);
}

fn check_name(name: &str, limit: usize) -> std::result::Result<(), ErrorKind> {
    if name.is_empty() || name.len() > limit || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
        return Err(ErrorKind::Format(format!(
            "{name:?} is not a MAT variable or field name (ASCII, at most {limit})"
        )));
    }
    Ok(())
}

fn matrix(out: &mut Vec<u8>, name: &str, v: &MatValue) -> std::result::Result<(), ErrorKind> {
    let mut body = Vec::new();
    let (class, dims): (u32, Vec<usize>) = match v {
        MatValue::Double { dims, data } => {
            if dims.iter().product::<usize>() != data.len() || dims.len() < 2 {
                return Err(ErrorKind::Format(format!("{name}: dimensions {dims:?} for {} values", data.len())));
            }
            (MX_DOUBLE, dims.clone())
        }
        MatValue::Int64 { dims, data } => {
            if dims.iter().product::<usize>() != data.len() || dims.len() < 2 {
                return Err(ErrorKind::Format(format!("{name}: dimensions {dims:?} for {} values", data.len())));
            }
            (MX_INT64, dims.clone())
        }
        MatValue::Char(s) => {
            if !s.is_ascii() {
                return Err(ErrorKind::Format(format!("{name}: only ASCII text is written")));
            }
            (MX_CHAR, vec![1, s.len()])
        }
        MatValue::Struct(_) => (MX_STRUCT, vec![1, 1]),
    };
    let mut flags = Vec::with_capacity(8);
    flags.extend_from_slice(&class.to_le_bytes());
    flags.extend_from_slice(&0u32.to_le_bytes());
    element(&mut body, MI_UINT32, &flags);
    let d: Vec<u8> = dims.iter().flat_map(|&n| (n as i32).to_le_bytes()).collect();
    element(&mut body, MI_INT32, &d);
    element(&mut body, MI_INT8, name.as_bytes());
    match v {
        MatValue::Double { data, .. } => {
            let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            element(&mut body, MI_DOUBLE, &bytes);
        }
        MatValue::Int64 { data, .. } => {
            let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            element(&mut body, MI_INT64, &bytes);
        }
        MatValue::Char(s) => {
            let bytes: Vec<u8> = s.encode_utf16().flat_map(|c| c.to_le_bytes()).collect();
            element(&mut body, MI_UINT16, &bytes);
        }
        MatValue::Struct(fields) => {
            element(&mut body, MI_INT32, &(FIELD_SLOT as i32).to_le_bytes());
            let mut names = vec![0u8; FIELD_SLOT * fields.len()];
            for (k, (f, _)) in fields.iter().enumerate() {
                check_name(f, FIELD_SLOT - 1)?;
                names[k * FIELD_SLOT..k * FIELD_SLOT + f.len()].copy_from_slice(f.as_bytes());
            }
            element(&mut body, MI_INT8, &names);
            for (_, fv) in fields {
                // Fields are unnamed matrices.
                matrix(&mut body, "", fv)?;
            }
        }
    }
    element(out, MI_MATRIX, &body);
    Ok(())
}

/// The bytes of a MAT file holding `vars`.
pub fn encode(vars: &[(&str, MatValue)]) -> std::result::Result<Vec<u8>, ErrorKind> {
    let mut out = Vec::new();
    let text = format!("MATLAB 5.0 MAT-file, Platform: c3d {}, Created by: c3d", env!("CARGO_PKG_VERSION"));
    let mut header = text.into_bytes();
    header.resize(116, b' ');
    out.extend_from_slice(&header);
    out.extend_from_slice(&[0u8; 8]); // no subsystem data
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM"); // little-endian
    for (name, v) in vars {
        check_name(name, 63)?;
        matrix(&mut out, name, v)?;
    }
    Ok(out)
}

/// Writes `vars` to `path` as a level-5 MAT file, atomically.
pub fn write_mat(path: impl AsRef<Path>, vars: &[(&str, MatValue)]) -> Result<()> {
    let path = path.as_ref();
    let bytes = encode(vars).at(path)?;
    atomic::write(path, |w| std::io::Write::write_all(w, &bytes).map_err(ErrorKind::from))
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// The next element: its type and data (small elements unpacked).
    fn element(&mut self) -> std::result::Result<(u32, &'a [u8]), ErrorKind> {
        let tag = self
            .bytes
            .get(self.at..self.at + 8)
            .ok_or_else(|| ErrorKind::Format(format!("truncated: an element tag at byte {}", self.at)))?;
        let word = u32::from_le_bytes(tag[0..4].try_into().expect("4 bytes"));
        if word >> 16 != 0 {
            // Small data element: type in the low half, size in the high.
            let (ty, n) = (word & 0xffff, (word >> 16) as usize);
            if n > 4 {
                return Err(ErrorKind::Format(format!("a small element of {n} bytes at byte {}", self.at)));
            }
            let data = &tag[4..4 + n];
            self.at += 8;
            return Ok((ty, data));
        }
        let n = u32::from_le_bytes(tag[4..8].try_into().expect("4 bytes")) as usize;
        let start = self.at + 8;
        let data = self.bytes.get(start..start.saturating_add(n)).ok_or_else(|| {
            ErrorKind::Format(format!("truncated: an element of {n} bytes at byte {} runs past the end", self.at))
        })?;
        self.at = (start + n).next_multiple_of(8);
        Ok((word, data))
    }
}

fn numbers(ty: u32, d: &[u8]) -> std::result::Result<Vec<f64>, ErrorKind> {
    macro_rules! conv {
        ($t:ty) => {
            d.chunks_exact(std::mem::size_of::<$t>())
                .map(|c| <$t>::from_le_bytes(c.try_into().expect("sized chunk")) as f64)
                .collect()
        };
    }
    Ok(match ty {
        MI_INT8 => conv!(i8),
        MI_UINT8 => conv!(u8),
        MI_INT16 => conv!(i16),
        MI_UINT16 => conv!(u16),
        MI_INT32 => conv!(i32),
        MI_UINT32 => conv!(u32),
        MI_SINGLE => conv!(f32),
        MI_DOUBLE => conv!(f64),
        MI_INT64 => conv!(i64),
        MI_UINT64 => conv!(u64),
        other => return Err(ErrorKind::Format(format!("numeric data of element type {other}"))),
    })
}

fn parse_matrix(d: &[u8]) -> std::result::Result<(String, MatValue), ErrorKind> {
    let mut r = Reader { bytes: d, at: 0 };
    let (_, flags) = r.element()?;
    if flags.len() < 4 {
        return Err(ErrorKind::Format("array flags too short".into()));
    }
    let class = u32::from_le_bytes(flags[0..4].try_into().expect("4 bytes")) & 0xff;
    let complex = flags[1] & 0x08 != 0;
    let (_, dims) = r.element()?;
    let dims: Vec<usize> =
        dims.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().expect("4")).max(0) as usize).collect();
    let (_, name) = r.element()?;
    let name = String::from_utf8_lossy(name).into_owned();
    let count: usize = dims.iter().product();
    let value = match class {
        MX_STRUCT => {
            if count != 1 {
                return Err(ErrorKind::Format(format!("{name}: a struct array of {count} elements")));
            }
            let (_, slot) = r.element()?;
            let slot = numbers(MI_INT32, slot)?.first().copied().unwrap_or(0.0) as usize;
            let (_, names) = r.element()?;
            if slot == 0 {
                return Err(ErrorKind::Format(format!("{name}: field names of length 0")));
            }
            let mut fields = Vec::new();
            for chunk in names.chunks(slot) {
                let field = String::from_utf8_lossy(chunk.split(|&b| b == 0).next().unwrap_or(&[])).into_owned();
                let (ty, sub) = r.element()?;
                if ty != MI_MATRIX {
                    return Err(ErrorKind::Format(format!("{name}.{field}: element type {ty}, not a matrix")));
                }
                fields.push((field, parse_matrix(sub)?.1));
            }
            MatValue::Struct(fields)
        }
        MX_CHAR => {
            let (ty, data) = r.element()?;
            let text = match ty {
                MI_UTF8 | MI_UINT8 | MI_INT8 => String::from_utf8_lossy(data).into_owned(),
                MI_UINT16 | MI_UTF16 => {
                    let units: Vec<u16> = data.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
                    String::from_utf16_lossy(&units)
                }
                other => return Err(ErrorKind::Format(format!("{name}: characters of element type {other}"))),
            };
            MatValue::Char(text)
        }
        MX_INT64 => {
            let (ty, data) = r.element()?;
            if ty != MI_INT64 || data.len() != 8 * count {
                return Err(ErrorKind::Format(format!(
                    "{name}: int64 array of element type {ty}, {} bytes",
                    data.len()
                )));
            }
            if complex {
                return Err(ErrorKind::Format(format!("{name}: complex values")));
            }
            let data = data.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
            MatValue::Int64 { dims, data }
        }
        // The other numeric classes: double, single, the integers.
        6..=15 => {
            let (ty, data) = r.element()?;
            let data = numbers(ty, data)?;
            if data.len() != count {
                return Err(ErrorKind::Format(format!("{name}: {} values for dimensions {dims:?}", data.len())));
            }
            if complex {
                return Err(ErrorKind::Format(format!("{name}: complex values")));
            }
            MatValue::Double { dims, data }
        }
        other => return Err(ErrorKind::Format(format!("{name}: array class {other} is not read"))),
    };
    Ok((name, value))
}

/// Parses MAT bytes (little-endian, uncompressed level 5).
pub fn decode(bytes: &[u8]) -> std::result::Result<Vec<(String, MatValue)>, ErrorKind> {
    if bytes.len() < 128 {
        return Err(ErrorKind::Format(format!("truncated: {} bytes, a MAT header is 128", bytes.len())));
    }
    if !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err(ErrorKind::Format("not a level-5 MAT file (no 'MATLAB 5.0 MAT-file' header)".into()));
    }
    if &bytes[126..128] != b"IM" {
        return Err(ErrorKind::Format("big-endian or corrupt MAT file (endian indicator is not 'IM')".into()));
    }
    let mut r = Reader { bytes, at: 128 };
    let mut vars = Vec::new();
    while r.at < bytes.len() {
        let (ty, data) = r.element()?;
        if ty != MI_MATRIX {
            return Err(ErrorKind::Format(format!(
                "element type {ty} at the top level (compressed files are not read)"
            )));
        }
        vars.push(parse_matrix(data)?);
    }
    Ok(vars)
}

/// Reads a MAT file's variables.
pub fn read_mat(path: impl AsRef<Path>) -> Result<Vec<(String, MatValue)>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).at(path)?;
    decode(&bytes).at(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<(&'static str, MatValue)> {
        vec![
            ("poses", MatValue::matrix(2, 3, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0])),
            ("gender", MatValue::int(1)),
            ("zrot", MatValue::scalar(1.0)),
            ("name", MatValue::Char("walk".into())),
            (
                "outfit",
                MatValue::Struct(vec![(
                    "Tshirt".into(),
                    MatValue::Struct(vec![
                        ("fabric".into(), MatValue::Char("cotton".into())),
                        ("data".into(), MatValue::row(&[0.1, 0.2, 0.3])),
                    ]),
                )]),
            ),
        ]
    }

    #[test]
    fn round_trips() {
        let bytes = encode(&sample()).unwrap();
        assert_eq!(bytes.len() % 8, 0);
        let back = decode(&bytes).unwrap();
        let want: Vec<(String, MatValue)> = sample().into_iter().map(|(n, v)| (n.to_string(), v)).collect();
        assert_eq!(back, want);
    }

    #[test]
    fn truncation_and_garbage_are_errors() {
        let bytes = encode(&sample()).unwrap();
        // (128 bytes, the header alone, is a valid empty file.)
        for n in [0, 100, 135, 200, bytes.len() - 1] {
            assert!(decode(&bytes[..n]).is_err(), "{n} bytes");
        }
        let mut bad = bytes.clone();
        bad[126] = b'M';
        assert!(decode(&bad).is_err());
        assert!(encode(&[("bad name", MatValue::scalar(0.0))]).is_err());
        assert!(encode(&[("x", MatValue::Double { dims: vec![2, 2], data: vec![1.0] })]).is_err());
    }
}
