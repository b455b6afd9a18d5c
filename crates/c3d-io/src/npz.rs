//! Reading numeric arrays and strings from `.npz` files (via `npyz`), with
//! the conversions SMPL and AMASS files need: any float or integer dtype to
//! f32 or i64, Fortran order to C order; and writing f32, i32 and u8 arrays
//! as numpy's `np.savez` does ([`write_npz`], atomically).

use std::io::{Read, Seek};

use npyz::npz::NpzArchive;
use npyz::{DType, Order, TypeChar};

use crate::error::ErrorKind;

/// An n-d array in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct Array<T> {
    pub shape: Vec<usize>,
    pub data: Vec<T>,
}

fn bad(msg: String) -> ErrorKind {
    ErrorKind::Format(msg)
}

/// An open `.npz`.
pub struct Npz<R: Read + Seek> {
    archive: NpzArchive<R>,
}

impl<R: Read + Seek> Npz<R> {
    pub fn new(reader: R) -> Result<Self, ErrorKind> {
        let archive = NpzArchive::new(reader).map_err(|e| bad(format!("not an npz (zip) archive: {e}")))?;
        Ok(Npz { archive })
    }

    pub fn names(&self) -> Vec<String> {
        self.archive.array_names().map(str::to_string).collect()
    }

    pub fn has(&self, name: &str) -> bool {
        self.archive.array_names().any(|n| n == name)
    }

    fn open(&mut self, name: &str) -> Result<npyz::NpyFile<impl Read + '_>, ErrorKind> {
        match self.archive.by_name(name) {
            Ok(Some(f)) => Ok(f),
            Ok(None) => Err(bad(format!("missing array {name:?}"))),
            Err(e) => Err(bad(format!("array {name:?}: {e}"))),
        }
    }

    /// Reads a numeric array as f32 (floats and integers of any width).
    pub fn f32(&mut self, name: &str) -> Result<Array<f32>, ErrorKind> {
        self.numeric(name, |x| x as f32, |x| x as f32)
    }

    /// Reads a numeric array as i64 (integers; floats must be whole numbers).
    pub fn i64(&mut self, name: &str) -> Result<Array<i64>, ErrorKind> {
        let a = self.numeric(name, |x| x, |x| x as i64)?;
        Ok(a)
    }

    fn numeric<T: Copy>(
        &mut self,
        name: &str,
        from_int: impl Fn(i64) -> T,
        from_float: impl Fn(f64) -> T,
    ) -> Result<Array<T>, ErrorKind> {
        let file = self.open(name)?;
        let shape: Vec<usize> = file.shape().iter().map(|&s| s as usize).collect();
        let order = file.order();
        let err = |e: std::io::Error| bad(format!("array {name:?}: {e}"));
        let DType::Plain(ts) = file.dtype() else {
            return Err(bad(format!("array {name:?} is a structured array, expected numbers")));
        };
        let data: Vec<T> = match (ts.type_char(), ts.size_field()) {
            (TypeChar::Float, 4) => {
                file.into_vec::<f32>().map_err(err)?.into_iter().map(|x| from_float(x.into())).collect()
            }
            (TypeChar::Float, 8) => file.into_vec::<f64>().map_err(err)?.into_iter().map(from_float).collect(),
            (TypeChar::Int, 1) => file.into_vec::<i8>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect(),
            (TypeChar::Int, 2) => {
                file.into_vec::<i16>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect()
            }
            (TypeChar::Int, 4) => {
                file.into_vec::<i32>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect()
            }
            (TypeChar::Int, 8) => file.into_vec::<i64>().map_err(err)?.into_iter().map(from_int).collect(),
            (TypeChar::Uint, 1) => {
                file.into_vec::<u8>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect()
            }
            (TypeChar::Uint, 2) => {
                file.into_vec::<u16>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect()
            }
            (TypeChar::Uint, 4) => {
                file.into_vec::<u32>().map_err(err)?.into_iter().map(|x| from_int(x.into())).collect()
            }
            (TypeChar::Uint, 8) => {
                file.into_vec::<u64>().map_err(err)?.into_iter().map(|x| from_int(x as i64)).collect()
            }
            _ => return Err(bad(format!("array {name:?} has dtype {ts}, expected numbers"))),
        };
        if data.len() != shape.iter().product::<usize>() {
            return Err(bad(format!("array {name:?} holds {} values for shape {shape:?}", data.len())));
        }
        Ok(match order {
            Order::C => Array { shape, data },
            Order::Fortran => Array { data: fortran_to_c(&data, &shape), shape },
        })
    }

    /// Reads a string (a 0-d or 1-element `U` or `S` array).
    pub fn string(&mut self, name: &str) -> Result<String, ErrorKind> {
        let file = self.open(name)?;
        let v = file.into_vec::<String>().map_err(|e| bad(format!("array {name:?} is not a string: {e}")))?;
        v.into_iter().next().ok_or_else(|| bad(format!("array {name:?} is empty")))
    }
}

/// The values of an array to write, in C order.
#[derive(Clone, Copy, Debug)]
pub enum Values<'a> {
    F32(&'a [f32]),
    I32(&'a [i32]),
    U8(&'a [u8]),
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::F32(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }
}

fn put<T: npyz::Serialize + npyz::AutoSerialize + Copy, W: std::io::Write + std::io::Seek>(
    npz: &mut npyz::npz::NpzWriter<W>,
    name: &str,
    shape: &[u64],
    values: &[T],
) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    // Stored, with a fixed timestamp (the zip epoch): zip's default stamps
    // each member with the time of writing, so the same arrays gave
    // different bytes, and numpy's `np.savez` stores uncompressed too.
    let options = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .last_modified_time(zip::DateTime::default());
    let mut w = npz.array::<T>(name, options)?.default_dtype().shape(shape).begin_nd()?;
    w.extend(values.iter().copied())?;
    w.finish()
}

/// Writes named arrays to an uncompressed `.npz` at `path` (a temporary
/// file, then a rename). A shape that does not hold its values is an error
/// naming the array, and nothing is written.
pub fn write_npz(path: &std::path::Path, arrays: &[(&str, Vec<usize>, Values)]) -> crate::Result<()> {
    use crate::error::AtPath;
    for (name, shape, values) in arrays {
        if shape.iter().product::<usize>() != values.len() {
            return Err(crate::Error::new(
                path,
                bad(format!("array {name:?}: shape {shape:?} but {} values", values.len())),
            ));
        }
    }
    let temp = crate::atomic::temp_beside(path)?;
    {
        let mut npz = npyz::npz::NpzWriter::new(std::io::BufWriter::new(temp.as_file()));
        for (name, shape, values) in arrays {
            let shape: Vec<u64> = shape.iter().map(|&s| s as u64).collect();
            match values {
                Values::F32(v) => put(&mut npz, name, &shape, v),
                Values::I32(v) => put(&mut npz, name, &shape, v),
                Values::U8(v) => put(&mut npz, name, &shape, v),
            }
            .at(path)?;
        }
        let mut w = npz.zip_writer().finish().map_err(std::io::Error::other).at(path)?;
        std::io::Write::flush(&mut w).at(path)?;
    }
    crate::atomic::persist(temp, path)
}

fn fortran_to_c<T: Copy>(data: &[T], shape: &[usize]) -> Vec<T> {
    let n = data.len();
    let mut out = Vec::with_capacity(n);
    let mut idx = vec![0usize; shape.len()];
    for _ in 0..n {
        // Fortran offset of the C-order multi-index `idx`.
        let mut off = 0;
        let mut stride = 1;
        for (i, &d) in idx.iter().zip(shape) {
            off += i * stride;
            stride *= d;
        }
        out.push(data[off]);
        for k in (0..shape.len()).rev() {
            idx[k] += 1;
            if idx[k] < shape[k] {
                break;
            }
            idx[k] = 0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_arrays_read_back_and_a_bad_shape_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npz");
        let f = [1.5f32, -2.0, 3.25, 4.0, 5.0, 6.0];
        let arrays = [
            ("f", vec![2, 3], Values::F32(&f)),
            ("i", vec![2], Values::I32(&[7, -8])),
            ("m", vec![3], Values::U8(&[0, 1, 1])),
        ];
        write_npz(&path, &arrays).unwrap();
        let mut npz = Npz::new(std::fs::File::open(&path).unwrap()).unwrap();
        assert_eq!(npz.f32("f").unwrap(), Array { shape: vec![2, 3], data: f.to_vec() });
        assert_eq!(npz.i64("i").unwrap().data, [7, -8]);
        assert_eq!(npz.i64("m").unwrap().data, [0, 1, 1]);
        // The same arrays give the same bytes, a second later too (the
        // zip members carry no time of writing).
        std::thread::sleep(std::time::Duration::from_millis(2100));
        let again = dir.path().join("again.npz");
        write_npz(&again, &arrays).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&again).unwrap());
        std::fs::remove_file(&again).unwrap();
        let bad = dir.path().join("b.npz");
        let e = write_npz(&bad, &[("f", vec![4], Values::F32(&f))]).unwrap_err().to_string();
        assert!(e.contains("b.npz") && e.contains("array \"f\": shape [4] but 6 values"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn fortran_order_is_transposed() {
        // The 2x3 matrix [[1,2,3],[4,5,6]] in Fortran order is 1,4,2,5,3,6.
        assert_eq!(fortran_to_c(&[1, 4, 2, 5, 3, 6], &[2, 3]), vec![1, 2, 3, 4, 5, 6]);
    }
}
