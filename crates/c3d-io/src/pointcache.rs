//! PC2 and PC16 point caches (byte layout: `shared/reference/formats.md`).
//!
//! Both share a 32-byte little-endian header that starts with
//! `POINTCACHE2\0`; PC2 stores f32 payloads, CLOTH3D's PC16 stores IEEE
//! binary16. Nothing in the header tells them apart, so the precision comes
//! from the file extension and is checked against the file size.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use c3d_core::glam::Vec3;
use half::f16;
use half::slice::HalfFloatSliceExt;

use crate::atomic;
use crate::error::{AtPath, Error, ErrorKind, Result, Signature};

/// `POINTCACHE2` followed by NUL (Blender checks byte 11).
pub const SIGNATURE: [u8; 12] = *b"POINTCACHE2\0";
/// Bytes before the payload.
pub const HEADER_LEN: u64 = 32;
/// The only version Blender and CLOTH3D write.
pub const VERSION: i32 = 1;
/// Offset of the sample count, rewritten on every append.
const SAMPLES_OFFSET: u64 = 28;
/// Largest finite f16.
pub const F16_MAX: f32 = 65504.0;

/// How payload values are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Precision {
    /// `.pc2`: IEEE binary32.
    F32,
    /// `.pc16`: IEEE binary16 (CLOTH3D).
    F16,
}

impl Precision {
    /// Bytes per stored coordinate.
    pub const fn value_bytes(self) -> u64 {
        match self {
            Precision::F32 => 4,
            Precision::F16 => 2,
        }
    }

    /// The file extension that selects this precision.
    pub const fn extension(self) -> &'static str {
        match self {
            Precision::F32 => "pc2",
            Precision::F16 => "pc16",
        }
    }

    /// The other precision.
    pub const fn other(self) -> Precision {
        match self {
            Precision::F32 => Precision::F16,
            Precision::F16 => Precision::F32,
        }
    }

    /// Chooses the precision from a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Precision> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "pc2" => Ok(Precision::F32),
            "pc16" => Ok(Precision::F16),
            _ => Err(Error::new(path, ErrorKind::UnknownExtension(ext))),
        }
    }
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Precision::F32 => "PC2 (f32)",
            Precision::F16 => "PC16 (f16)",
        })
    }
}

/// The 32-byte header, decoded and checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    pub version: i32,
    pub points: u32,
    pub start: f32,
    pub sample_rate: f32,
    pub samples: u32,
}

impl Header {
    /// A version-1 header.
    pub fn new(points: u32, samples: u32, start: f32, sample_rate: f32) -> Self {
        Header { version: VERSION, points, start, sample_rate, samples }
    }

    /// Decodes the first 32 bytes of `bytes`.
    pub fn decode(bytes: &[u8]) -> Result<Header, ErrorKind> {
        let Some(h) = bytes.get(..HEADER_LEN as usize) else {
            return Err(ErrorKind::HeaderTooShort { len: bytes.len() as u64 });
        };
        let word = |at: usize| [h[at], h[at + 1], h[at + 2], h[at + 3]];
        let signature: [u8; 12] = h[..12].try_into().expect("12-byte slice");
        if signature != SIGNATURE {
            return Err(ErrorKind::BadSignature { found: Signature(signature) });
        }
        let version = i32::from_le_bytes(word(12));
        if version != VERSION {
            return Err(ErrorKind::UnsupportedVersion(version));
        }
        let count = |field, at| {
            let value = i32::from_le_bytes(word(at));
            u32::try_from(value).map_err(|_| ErrorKind::NegativeCount { field, value })
        };
        let real = |field, at| {
            let value = f32::from_le_bytes(word(at));
            if value.is_finite() {
                Ok(value)
            } else {
                Err(ErrorKind::NonFiniteHeader { field, value })
            }
        };
        Ok(Header {
            version,
            points: count("point", 16)?,
            start: real("start frame", 20)?,
            sample_rate: real("sample rate", 24)?,
            samples: count("sample", 28)?,
        })
    }

    /// The 32 header bytes.
    pub fn encode(&self) -> [u8; 32] {
        let mut h = [0u8; 32];
        h[..12].copy_from_slice(&SIGNATURE);
        h[12..16].copy_from_slice(&self.version.to_le_bytes());
        h[16..20].copy_from_slice(&(self.points as i32).to_le_bytes());
        h[20..24].copy_from_slice(&self.start.to_le_bytes());
        h[24..28].copy_from_slice(&self.sample_rate.to_le_bytes());
        h[28..32].copy_from_slice(&(self.samples as i32).to_le_bytes());
        h
    }

    /// Bytes of one frame's payload.
    pub fn frame_bytes(&self, precision: Precision) -> u64 {
        u64::from(self.points) * 3 * precision.value_bytes()
    }

    /// The exact file size this header implies. Saturates for headers no
    /// real file can match (2^31 points x 2^31 samples overflows u64).
    pub fn file_size(&self, precision: Precision) -> u64 {
        self.frame_bytes(precision).saturating_mul(u64::from(self.samples)).saturating_add(HEADER_LEN)
    }

    /// Checks an actual file size against this header, telling truncation,
    /// a mislabelled precision and plain garbage apart.
    pub fn check_size(&self, precision: Precision, actual: u64) -> Result<(), ErrorKind> {
        let expected = self.file_size(precision);
        if actual == expected {
            return Ok(());
        }
        let other = precision.other();
        let (points, samples) = (self.points, self.samples);
        Err(if actual == self.file_size(other) {
            ErrorKind::WrongPrecision { actual, precision, other }
        } else if actual < expected {
            ErrorKind::Truncated { actual, expected, points, samples, precision }
        } else {
            ErrorKind::SizeMismatch { actual, expected, points, samples, precision }
        })
    }
}

/// An animated point set: `samples` frames of `points` positions each.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCache {
    pub start: f32,
    pub sample_rate: f32,
    points: usize,
    samples: usize,
    /// Frame-major positions: frame k is `data[k*points..(k+1)*points]`.
    data: Vec<Vec3>,
}

impl PointCache {
    /// An empty cache with CLOTH3D's defaults (start 0, one frame per sample).
    pub fn new(points: usize) -> Self {
        PointCache { start: 0.0, sample_rate: 1.0, points, samples: 0, data: Vec::new() }
    }

    /// A cache from frame-major positions; their count must be a whole number
    /// of frames.
    pub fn from_frames(points: usize, data: Vec<Vec3>) -> Result<Self, ErrorKind> {
        let samples = whole_frames(data.len(), points)?;
        Ok(PointCache { start: 0.0, sample_rate: 1.0, points, samples, data })
    }

    pub fn points(&self) -> usize {
        self.points
    }

    /// Number of frames.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Frame `k`, or an error when `k >= samples`.
    pub fn frame(&self, k: usize) -> Result<&[Vec3], ErrorKind> {
        if k >= self.samples {
            return Err(ErrorKind::FrameOutOfRange { frame: k, samples: self.samples });
        }
        Ok(&self.data[k * self.points..(k + 1) * self.points])
    }

    /// All frames in order.
    pub fn frames(&self) -> impl Iterator<Item = &[Vec3]> + '_ {
        (0..self.samples).map(|k| &self.data[k * self.points..(k + 1) * self.points])
    }

    /// All positions, frame-major.
    pub fn positions(&self) -> &[Vec3] {
        &self.data
    }

    /// Appends one or more whole frames.
    pub fn push_frames(&mut self, frames: &[Vec3]) -> Result<(), ErrorKind> {
        self.samples += whole_frames(frames.len(), self.points)?;
        self.data.extend_from_slice(frames);
        Ok(())
    }

    /// The header this cache is written with.
    pub fn header(&self) -> Result<Header, ErrorKind> {
        Ok(Header {
            version: VERSION,
            points: to_i32_count("points", self.points)?,
            start: self.start,
            sample_rate: self.sample_rate,
            samples: to_i32_count("samples", self.samples)?,
        })
    }

    /// Decodes a whole file's bytes.
    pub fn decode(bytes: &[u8], precision: Precision) -> Result<Self, ErrorKind> {
        let header = Header::decode(bytes)?;
        header.check_size(precision, bytes.len() as u64)?;
        let points = header.points as usize;
        let samples = header.samples as usize;
        let mut data = vec![Vec3::ZERO; points * samples];
        decode_payload(&bytes[HEADER_LEN as usize..], precision, &mut data);
        Ok(PointCache { start: header.start, sample_rate: header.sample_rate, points, samples, data })
    }

    /// Encodes the whole file: header, then payload.
    pub fn encode(&self, precision: Precision) -> Result<Vec<u8>, ErrorKind> {
        let header = self.header()?;
        let mut out = Vec::with_capacity(header.file_size(precision) as usize);
        out.extend_from_slice(&header.encode());
        encode_payload(&self.data, self.points, 0, precision, &mut out)?;
        Ok(out)
    }

    /// Reads a `.pc2` or `.pc16` file whole.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let precision = Precision::from_path(path)?;
        let bytes = std::fs::read(path).at(path)?;
        Self::decode(&bytes, precision).at(path)
    }

    /// Writes a `.pc2` or `.pc16` file atomically (temp file, then rename).
    /// Nothing is written when a value can't be stored.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let precision = Precision::from_path(path)?;
        let bytes = self.encode(precision).at(path)?;
        atomic::write(path, |w| w.write_all(&bytes).map_err(ErrorKind::from))
    }
}

fn whole_frames(values: usize, points: usize) -> Result<usize, ErrorKind> {
    match (values, points) {
        (0, _) => Ok(0),
        (_, 0) => Err(ErrorKind::PartialFrame { got: values, points }),
        _ if !values.is_multiple_of(points) => Err(ErrorKind::PartialFrame { got: values, points }),
        _ => Ok(values / points),
    }
}

fn to_i32_count(what: &'static str, count: usize) -> Result<u32, ErrorKind> {
    i32::try_from(count).map(|c| c as u32).map_err(|_| ErrorKind::TooLarge { what, count, max: i32::MAX as usize })
}

/// Decodes a payload whose length is exactly `out.len() * 3` values.
fn decode_payload(bytes: &[u8], precision: Precision, out: &mut [Vec3]) {
    let out: &mut [f32] = bytemuck::cast_slice_mut(out);
    match precision {
        Precision::F32 => {
            for (v, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
        }
        Precision::F16 => {
            // Gather the little-endian bits first so that half's bulk
            // conversion (F16C on x86 when present) does the arithmetic.
            let bits: Vec<f16> =
                bytes.chunks_exact(2).map(|b| f16::from_bits(u16::from_le_bytes([b[0], b[1]]))).collect();
            bits.convert_to_f32_slice(out);
        }
    }
}

/// Checks that every value can be stored, then appends the payload. On an
/// error nothing has been appended. `first_frame` only labels errors.
fn encode_payload(
    data: &[Vec3],
    points: usize,
    first_frame: usize,
    precision: Precision,
    out: &mut Vec<u8>,
) -> Result<(), ErrorKind> {
    let values: &[f32] = bytemuck::cast_slice(data);
    let locate = |i: usize| {
        let vertex = i / 3;
        (first_frame + vertex / points.max(1), vertex % points.max(1))
    };
    for (i, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            let (frame, vertex) = locate(i);
            return Err(ErrorKind::NonFiniteValue { frame, vertex, value });
        }
        if precision == Precision::F16 && value.abs() > F16_MAX {
            let (frame, vertex) = locate(i);
            return Err(ErrorKind::F16Overflow { frame, vertex, value });
        }
    }
    match precision {
        Precision::F32 => out.extend(values.iter().flat_map(|v| v.to_le_bytes())),
        Precision::F16 => {
            // half's from_f32 rounds to nearest, ties to even.
            let mut halves = vec![f16::ZERO; values.len()];
            halves.convert_from_f32_slice(values);
            out.extend(halves.iter().flat_map(|h| h.to_bits().to_le_bytes()));
        }
    }
    Ok(())
}

/// The largest rounding error f16 makes on a value of magnitude at most
/// `max_abs`: half the spacing of f16 numbers at that magnitude.
/// It is 2^-11 on [1, 2), and formats.md's looser 2^-11 on [-1, 1] and
/// 2^-10 on [-2, 2] follow from it.
pub fn f16_error_bound(max_abs: f32) -> f32 {
    if !max_abs.is_finite() || max_abs > F16_MAX {
        return f32::INFINITY;
    }
    // Below 2^-14 f16 is subnormal with a fixed spacing of 2^-24.
    let exponent = if max_abs < 2f32.powi(-14) { -14 } else { max_abs.log2().floor() as i32 };
    2f32.powi(exponent - 11)
}

/// What [`convert`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conversion {
    pub from: Precision,
    pub to: Precision,
    pub points: usize,
    pub samples: usize,
    /// Largest |coordinate change|, measured on the file as written.
    pub max_error: f32,
}

/// Converts a point cache between precisions, chosen by the extensions.
/// The output is written atomically and read back to measure the error.
pub fn convert(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<Conversion> {
    let (input, output) = (input.as_ref(), output.as_ref());
    let from = Precision::from_path(input)?;
    let to = Precision::from_path(output)?;
    let cache = PointCache::read(input)?;
    cache.write(output)?;
    let back = PointCache::read(output)?;
    let max_error =
        cache.positions().iter().zip(back.positions()).fold(0.0f32, |m, (a, b)| m.max((*a - *b).abs().max_element()));
    Ok(Conversion { from, to, points: cache.points(), samples: cache.samples(), max_error })
}

/// Random access to the frames of a file, without reading it whole.
#[derive(Debug)]
pub struct PointCacheReader {
    file: File,
    path: PathBuf,
    header: Header,
    precision: Precision,
}

impl PointCacheReader {
    /// Opens a file and checks its header against its size.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let precision = Precision::from_path(&path)?;
        let (file, header) = open_checked(&path, precision, OpenOptions::new().read(true))?;
        Ok(PointCacheReader { file, path, header, precision })
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Reads frame `k`; `k >= samples` is an error.
    pub fn read_frame(&mut self, k: usize) -> Result<Vec<Vec3>> {
        let samples = self.header.samples as usize;
        if k >= samples {
            return Err(Error::new(&self.path, ErrorKind::FrameOutOfRange { frame: k, samples }));
        }
        let frame_bytes = self.header.frame_bytes(self.precision);
        let mut bytes = vec![0u8; frame_bytes as usize];
        self.file
            .seek(SeekFrom::Start(HEADER_LEN + k as u64 * frame_bytes))
            .and_then(|_| self.file.read_exact(&mut bytes))
            .at(&self.path)?;
        let mut out = vec![Vec3::ZERO; self.header.points as usize];
        decode_payload(&bytes, self.precision, &mut out);
        Ok(out)
    }
}

/// Opens a file, decodes its header and checks its size.
fn open_checked(path: &Path, precision: Precision, options: &OpenOptions) -> Result<(File, Header)> {
    let mut file = options.open(path).at(path)?;
    let size = file.metadata().at(path)?.len();
    let mut bytes = Vec::with_capacity(HEADER_LEN as usize);
    (&mut file).take(HEADER_LEN).read_to_end(&mut bytes).at(path)?;
    let header = Header::decode(&bytes).at(path)?;
    header.check_size(precision, size).at(path)?;
    Ok((file, header))
}

/// Streams frames into a point cache, rewriting the sample count after every
/// append as CLOTH3D's `writePC2Frames` does, so the file is always valid.
///
/// [`PointCacheWriter::create`] writes to a temporary file that
/// [`PointCacheWriter::finish`] renames into place; dropping the writer
/// without finishing removes it. [`PointCacheWriter::append_to`] extends an
/// existing file in place.
#[derive(Debug)]
pub struct PointCacheWriter {
    target: Target,
    path: PathBuf,
    header: Header,
    precision: Precision,
    scratch: Vec<u8>,
}

#[derive(Debug)]
enum Target {
    Temp(tempfile::NamedTempFile),
    InPlace(File),
}

impl Target {
    fn file(&mut self) -> &mut File {
        match self {
            Target::Temp(t) => t.as_file_mut(),
            Target::InPlace(f) => f,
        }
    }
}

impl PointCacheWriter {
    /// Starts a new cache of `points` points at `path` (precision by
    /// extension), with start 0 and sample rate 1 as CLOTH3D writes.
    pub fn create(path: impl AsRef<Path>, points: usize) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let precision = Precision::from_path(&path)?;
        let points = to_i32_count("points", points).at(&path)?;
        let header = Header::new(points, 0, 0.0, 1.0);
        let mut temp = atomic::temp_beside(&path)?;
        temp.write_all(&header.encode()).at(&path)?;
        Ok(PointCacheWriter { target: Target::Temp(temp), path, header, precision, scratch: Vec::new() })
    }

    /// Opens an existing, valid cache to append frames to it in place.
    pub fn append_to(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let precision = Precision::from_path(&path)?;
        let (file, header) = open_checked(&path, precision, OpenOptions::new().read(true).write(true))?;
        Ok(PointCacheWriter { target: Target::InPlace(file), path, header, precision, scratch: Vec::new() })
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Appends whole frames (frame-major). Values are checked before anything
    /// is written; a frame-count or point-count mismatch is an error.
    pub fn append(&mut self, frames: &[Vec3]) -> Result<()> {
        let points = self.header.points as usize;
        let added = whole_frames(frames.len(), points).at(&self.path)?;
        let samples = to_i32_count("samples", self.header.samples as usize + added).at(&self.path)?;
        self.scratch.clear();
        encode_payload(frames, points, self.header.samples as usize, self.precision, &mut self.scratch)
            .at(&self.path)?;
        let old_len = self.header.file_size(self.precision);
        let file = self.target.file();
        let written = file
            .seek(SeekFrom::Start(old_len))
            .and_then(|_| file.write_all(&self.scratch))
            .and_then(|_| file.seek(SeekFrom::Start(SAMPLES_OFFSET)))
            .and_then(|_| file.write_all(&(samples as i32).to_le_bytes()));
        if let Err(e) = written {
            // Leave the file as it was: old count, old length.
            let _ = file.set_len(old_len);
            return Err(Error::new(&self.path, e));
        }
        self.header.samples = samples;
        Ok(())
    }

    /// Flushes to disk and, for a new cache, renames it into place.
    pub fn finish(self) -> Result<Header> {
        let path = self.path;
        match self.target {
            Target::Temp(temp) => atomic::persist(temp, &path)?,
            Target::InPlace(file) => file.sync_all().at(&path)?,
        }
        Ok(self.header)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header of a real CLOTH3D `.pc16`, quoted in formats.md.
    const CLOTH3D_HEADER: &str = "504f494e544341434845320001000000 8b270000 00000000 0000803f 0a000000";

    fn hex(s: &str) -> Vec<u8> {
        let s: String = s.split_whitespace().collect();
        (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap()).collect()
    }

    #[test]
    fn real_cloth3d_header_decodes() {
        let bytes = hex(CLOTH3D_HEADER);
        assert_eq!(bytes.len(), 32);
        let h = Header::decode(&bytes).unwrap();
        assert_eq!(h, Header { version: 1, points: 10123, start: 0.0, sample_rate: 1.0, samples: 10 });
        assert_eq!(h.file_size(Precision::F16), 607_412);
        assert_eq!(h.encode().to_vec(), bytes);
        assert!(h.check_size(Precision::F16, 607_412).is_ok());
        assert!(matches!(
            h.check_size(Precision::F32, 607_412),
            Err(ErrorKind::WrongPrecision { precision: Precision::F32, other: Precision::F16, .. })
        ));
    }

    #[test]
    fn header_errors_are_specific() {
        let good = hex(CLOTH3D_HEADER);
        let mut bad = good.clone();
        bad[11] = b'X';
        assert!(matches!(Header::decode(&bad), Err(ErrorKind::BadSignature { .. })));
        let mut bad = good.clone();
        bad[16..20].copy_from_slice(&(-5i32).to_le_bytes());
        assert!(matches!(Header::decode(&bad), Err(ErrorKind::NegativeCount { field: "point", value: -5 })));
        let mut bad = good.clone();
        bad[12] = 2;
        assert!(matches!(Header::decode(&bad), Err(ErrorKind::UnsupportedVersion(2))));
        assert!(matches!(Header::decode(&good[..20]), Err(ErrorKind::HeaderTooShort { len: 20 })));
        let h = Header::decode(&good).unwrap();
        assert!(matches!(h.check_size(Precision::F16, 1000), Err(ErrorKind::Truncated { .. })));
        assert!(matches!(h.check_size(Precision::F16, 700_000), Err(ErrorKind::SizeMismatch { .. })));
    }

    /// Found by the fuzzer: the implied size overflowed u64.
    #[test]
    fn huge_counts_are_truncation_not_overflow() {
        let h = Header::new(i32::MAX as u32, i32::MAX as u32, 0.0, 1.0);
        assert_eq!(h.file_size(Precision::F32), u64::MAX);
        assert!(matches!(h.check_size(Precision::F32, 64), Err(ErrorKind::Truncated { .. })));
        let mut bytes = h.encode().to_vec();
        bytes.extend([0u8; 24]);
        assert!(PointCache::decode(&bytes, Precision::F16).is_err());
    }

    #[test]
    fn f16_bound_matches_formats_md() {
        assert_eq!(f16_error_bound(1.0), 2f32.powi(-11));
        assert_eq!(f16_error_bound(0.999), 2f32.powi(-12));
        assert_eq!(f16_error_bound(1.999), 2f32.powi(-11));
        assert_eq!(f16_error_bound(2.0), 2f32.powi(-10));
        assert_eq!(f16_error_bound(0.0), 2f32.powi(-25));
        assert!(f16_error_bound(70000.0).is_infinite());
    }

    #[test]
    fn encode_rejects_unstorable_values() {
        let mut c = PointCache::new(2);
        c.push_frames(&[Vec3::ZERO, Vec3::ONE, Vec3::ZERO, Vec3::new(0.0, 70000.0, 0.0)]).unwrap();
        assert!(matches!(c.encode(Precision::F16), Err(ErrorKind::F16Overflow { frame: 1, vertex: 1, .. })));
        assert!(c.encode(Precision::F32).is_ok());
        let c = PointCache::from_frames(1, vec![Vec3::new(f32::NAN, 0.0, 0.0)]).unwrap();
        assert!(matches!(c.encode(Precision::F32), Err(ErrorKind::NonFiniteValue { frame: 0, vertex: 0, .. })));
        assert!(matches!(PointCache::from_frames(2, vec![Vec3::ZERO; 3]), Err(ErrorKind::PartialFrame { .. })));
    }

    #[test]
    fn f16_rounds_to_nearest_even() {
        // 1 + 2^-11 lies halfway between 1 and 1 + 2^-10: ties go to even (1).
        // 1 + 3·2^-11 lies halfway between 1 + 2^-10 and 1 + 2^-9: even is 1 + 2^-9.
        let c = PointCache::from_frames(1, vec![Vec3::new(1.0 + 2f32.powi(-11), 1.0 + 3.0 * 2f32.powi(-11), 65504.0)])
            .unwrap();
        let back = PointCache::decode(&c.encode(Precision::F16).unwrap(), Precision::F16).unwrap();
        assert_eq!(back.frame(0).unwrap()[0], Vec3::new(1.0, 1.0 + 2f32.powi(-9), 65504.0));
    }
}
