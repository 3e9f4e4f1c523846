//! MATLAB 5 MAT-files, enough for the PbDlib 2-D letters layout: a variable `demos`, a `1 x n`
//! cell array of structs with fields `pos` and `vel` (`O x N` float matrices; `acc` is ignored).
//! Compressed (`miCOMPRESSED`) and uncompressed files, either byte order, any numeric storage
//! type. Samples are 0.01 s apart, at `t = 0.01, 0.02, …` as in the public data's reference code.

use std::io::Read;
use std::path::Path;

use flate2::read::ZlibDecoder;
use nalgebra::DMatrix;

use crate::error::{LfdError, Result};
use crate::trajectory::{Trajectory, central_differences, recorded_velocities};

/// Sample spacing of the letters format.
pub const SAMPLE_DT: f64 = 0.01;

/// Deepest nesting of cells and structs read (the demos layout nests 2: a cell of structs).
const MAX_NESTING: usize = 16;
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
const MI_COMPRESSED: u32 = 15;
const MX_CELL: u8 = 1;
const MX_STRUCT: u8 = 2;
const MX_CHAR: u8 = 4;
const MX_DOUBLE: u8 = 6;

/// A value read from a MAT-file.
#[derive(Clone, Debug, PartialEq)]
pub enum MatValue {
    /// A real numeric array, column-major, converted to f64.
    Numeric {
        /// Dimensions.
        dims: Vec<usize>,
        /// Values in column-major order.
        data: Vec<f64>,
    },
    /// A cell array.
    Cell {
        /// Dimensions.
        dims: Vec<usize>,
        /// Cells in column-major order.
        items: Vec<MatValue>,
    },
    /// A struct array.
    Struct {
        /// Dimensions.
        dims: Vec<usize>,
        /// Field names.
        fields: Vec<String>,
        /// For each element, one value per field.
        elements: Vec<Vec<MatValue>>,
    },
    /// Anything else (chars, sparse, objects): kept as its class number.
    Unsupported(u8),
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    big_endian: bool,
}

type Named = (String, MatValue);

impl<'a> Reader<'a> {
    fn u32_at(&self, at: usize) -> Option<u32> {
        let b: [u8; 4] = self.bytes.get(at..at + 4)?.try_into().ok()?;
        Some(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    /// Next data element: (type, payload).
    fn element(&mut self) -> std::result::Result<Option<(u32, &'a [u8])>, String> {
        if self.pos + 8 > self.bytes.len() {
            return Ok(None);
        }
        let first = self.u32_at(self.pos).ok_or("truncated element tag")?;
        if first >> 16 != 0 {
            // small data element: type and size in one word, data in the next four bytes
            let (ty, n) = (first & 0xFFFF, (first >> 16) as usize);
            if n > 4 {
                return Err(format!("small data element claims {n} bytes"));
            }
            let data = &self.bytes[self.pos + 4..self.pos + 4 + n];
            self.pos += 8;
            return Ok(Some((ty, data)));
        }
        let n = self.u32_at(self.pos + 4).ok_or("truncated element tag")? as usize;
        let start = self.pos + 8;
        let data = self
            .bytes
            .get(start..start + n)
            .ok_or_else(|| format!("element of {n} bytes runs past the end of the file"))?;
        self.pos = start + n;
        if first != MI_COMPRESSED {
            self.pos = self.pos.div_ceil(8) * 8;
        }
        Ok(Some((first, data)))
    }

    fn numbers(&self, ty: u32, data: &[u8]) -> std::result::Result<Vec<f64>, String> {
        let be = self.big_endian;
        macro_rules! conv {
            ($t:ty, $n:expr) => {
                data.chunks_exact($n)
                    .map(|c| {
                        let b = c.try_into().expect("chunk size");
                        (if be {
                            <$t>::from_be_bytes(b)
                        } else {
                            <$t>::from_le_bytes(b)
                        }) as f64
                    })
                    .collect()
            };
        }
        Ok(match ty {
            MI_INT8 => data.iter().map(|&b| b as i8 as f64).collect(),
            MI_UINT8 => data.iter().map(|&b| b as f64).collect(),
            MI_INT16 => conv!(i16, 2),
            MI_UINT16 => conv!(u16, 2),
            MI_INT32 => conv!(i32, 4),
            MI_UINT32 => conv!(u32, 4),
            MI_SINGLE => conv!(f32, 4),
            MI_DOUBLE => conv!(f64, 8),
            MI_INT64 => conv!(i64, 8),
            MI_UINT64 => conv!(u64, 8),
            other => return Err(format!("unexpected numeric storage type {other}")),
        })
    }

    fn sub(&self, data: &'a [u8]) -> Reader<'a> {
        Reader {
            bytes: data,
            pos: 0,
            big_endian: self.big_endian,
        }
    }

    /// Parses the payload of an miMATRIX element nested `depth` cells or structs deep.
    fn matrix(&self, data: &'a [u8], depth: usize) -> std::result::Result<Named, String> {
        if depth > MAX_NESTING {
            return Err(format!(
                "cells or structs nested more than {MAX_NESTING} deep; the demos layout needs 2"
            ));
        }
        if data.is_empty() {
            return Ok((
                String::new(),
                MatValue::Numeric {
                    dims: vec![0, 0],
                    data: vec![],
                },
            ));
        }
        let mut r = self.sub(data);
        let (_, flags) = r.element()?.ok_or("matrix without array flags")?;
        let class = *flags.first().ok_or("empty array flags")?;
        let class = if self.big_endian {
            *flags.get(3).ok_or("short array flags")?
        } else {
            class
        };
        let (ty, d) = r.element()?.ok_or("matrix without dimensions")?;
        let dims: Vec<usize> = self
            .numbers(ty, d)?
            .into_iter()
            .map(|v| v as usize)
            .collect();
        let (_, name) = r.element()?.ok_or("matrix without a name")?;
        let name = String::from_utf8_lossy(name).into_owned();
        let count = dims
            .iter()
            .try_fold(1usize, |n, d| n.checked_mul(*d))
            .ok_or_else(|| format!("array `{name}` has dimensions {dims:?}, too many to count"))?;
        // Every cell or struct element is at least an 8-byte tag: a count the remaining bytes
        // cannot hold is a corrupt file, refused before anything is allocated for it.
        let room = (data.len() - r.pos) / 8;
        if matches!(class, MX_CELL | MX_STRUCT) && count > room {
            return Err(format!(
                "array `{name}` claims {count} elements (dims {dims:?}) but only {} bytes follow",
                data.len() - r.pos
            ));
        }
        let value = match class {
            MX_CELL => {
                let mut items = Vec::with_capacity(count);
                for _ in 0..count {
                    let (ty, d) = r.element()?.ok_or("cell array ends early")?;
                    if ty != MI_MATRIX {
                        return Err(format!("cell holds element type {ty}, expected a matrix"));
                    }
                    items.push(self.matrix(d, depth + 1)?.1);
                }
                MatValue::Cell { dims, items }
            }
            MX_STRUCT => {
                let (ty, d) = r.element()?.ok_or("struct without field-name length")?;
                let len = *self
                    .numbers(ty, d)?
                    .first()
                    .ok_or("empty field-name length")? as usize;
                let (_, names) = r.element()?.ok_or("struct without field names")?;
                if len == 0 {
                    return Err("struct field-name length is 0".into());
                }
                let fields: Vec<String> = names
                    .chunks(len)
                    .map(|c| {
                        String::from_utf8_lossy(c)
                            .trim_end_matches('\0')
                            .to_string()
                    })
                    .collect();
                let mut elements = Vec::with_capacity(count);
                for _ in 0..count {
                    let mut values = Vec::with_capacity(fields.len());
                    for f in &fields {
                        let (ty, d) = r
                            .element()?
                            .ok_or_else(|| format!("struct field `{f}` missing"))?;
                        if ty != MI_MATRIX {
                            return Err(format!("struct field `{f}` has element type {ty}"));
                        }
                        values.push(self.matrix(d, depth + 1)?.1);
                    }
                    elements.push(values);
                }
                MatValue::Struct {
                    dims,
                    fields,
                    elements,
                }
            }
            MX_CHAR => MatValue::Unsupported(class),
            3 | 5 => MatValue::Unsupported(class),
            6..=15 => {
                let (ty, d) = r.element()?.ok_or("numeric array without data")?;
                let data = self.numbers(ty, d)?;
                if data.len() != count {
                    return Err(format!(
                        "numeric array `{name}` has {} values for dims {dims:?}",
                        data.len()
                    ));
                }
                MatValue::Numeric { dims, data }
            }
            other => MatValue::Unsupported(other),
        };
        Ok((name, value))
    }
}

/// Parses all top-level variables of a MAT-file.
pub fn parse_variables(bytes: &[u8], path: &Path) -> Result<Vec<(String, MatValue)>> {
    let err = |m: String| LfdError::file(path, m);
    if bytes.len() < 128 {
        return Err(err(
            "too short for a MATLAB 5 MAT-file (no 128-byte header)".into(),
        ));
    }
    // v7.3 files are HDF5 containers behind a MAT-style text header (version 0x0200)
    let version_73 = matches!(&bytes[124..126], [0x00, 0x02] | [0x02, 0x00]);
    let hdf5_body = bytes.get(512..520) == Some(b"\x89HDF\r\n\x1a\n".as_slice());
    if version_73 || hdf5_body || bytes.starts_with(b"MATLAB 7.3") {
        return Err(err(
            "is a MATLAB v7.3 MAT-file (an HDF5 container), which autolfd does not read; in \
             MATLAB save it as version 7: save(FILE, 'demos', '-v7')"
                .into(),
        ));
    }
    let big_endian = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        _ => {
            return Err(err(
                "not a MATLAB 5 MAT-file (bad endian indicator; v7.3/HDF5 files are not supported, save with -v7)".into(),
            ));
        }
    };
    let top = Reader {
        bytes,
        pos: 128,
        big_endian,
    };
    let mut r = Reader {
        bytes,
        pos: 128,
        big_endian,
    };
    let mut vars = Vec::new();
    let mut inflated: Vec<Vec<u8>> = Vec::new();
    while let Some((ty, data)) = r.element().map_err(&err)? {
        match ty {
            MI_MATRIX => vars.push(top.matrix(data, 0).map_err(&err)?),
            MI_COMPRESSED => {
                let mut out = Vec::new();
                ZlibDecoder::new(data)
                    .read_to_end(&mut out)
                    .map_err(|e| err(format!("compressed variable does not inflate: {e}")))?;
                inflated.push(out);
            }
            _ => {}
        }
    }
    for buf in &inflated {
        let mut ir = Reader {
            bytes: buf,
            pos: 0,
            big_endian,
        };
        while let Some((ty, data)) = ir.element().map_err(&err)? {
            if ty == MI_MATRIX {
                vars.push(ir.matrix(data, 0).map_err(&err)?);
            }
        }
    }
    Ok(vars)
}

fn matrix_field(
    values: &[MatValue],
    fields: &[String],
    name: &str,
) -> Option<(usize, usize, Vec<f64>)> {
    let i = fields.iter().position(|f| f == name)?;
    match &values[i] {
        MatValue::Numeric { dims, data } if dims.len() == 2 => {
            Some((dims[0], dims[1], data.clone()))
        }
        _ => None,
    }
}

/// Reads the demonstrations of a letters MAT-file (variable `demos`, or the only cell array).
pub fn parse_demos(bytes: &[u8], path: &Path) -> Result<Vec<Trajectory>> {
    let err = |m: String| LfdError::file(path, m);
    let vars = parse_variables(bytes, path)?;
    let cells = vars
        .iter()
        .find(|(n, _)| n == "demos")
        .or_else(|| {
            let cells: Vec<_> = vars
                .iter()
                .filter(|(_, v)| matches!(v, MatValue::Cell { .. }))
                .collect();
            if cells.len() == 1 {
                Some(cells[0])
            } else {
                None
            }
        })
        .ok_or_else(|| {
            let names: Vec<&str> = vars.iter().map(|(n, _)| n.as_str()).collect();
            err(format!("no variable `demos` (found: {names:?})"))
        })?;
    let MatValue::Cell { items, .. } = &cells.1 else {
        return Err(err(format!(
            "variable `{}` is not a cell array of structs",
            cells.0
        )));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let MatValue::Struct {
                fields, elements, ..
            } = item
            else {
                return Err(err(format!("demos{{{}}} is not a struct", i + 1)));
            };
            let values = elements
                .first()
                .ok_or_else(|| err(format!("demos{{{}}} is an empty struct", i + 1)))?;
            let (o, n, pos) = matrix_field(values, fields, "pos").ok_or_else(|| {
                err(format!(
                    "demos{{{}}}.pos is missing or not a 2-D numeric matrix",
                    i + 1
                ))
            })?;
            if o == 0 || n < 2 {
                return Err(err(format!(
                    "demos{{{}}}.pos is {o} x {n}; need O >= 1 rows and >= 2 samples",
                    i + 1
                )));
            }
            let times: Vec<f64> = (0..n).map(|k| SAMPLE_DT * (k + 1) as f64).collect();
            let positions = DMatrix::from_column_slice(o, n, &pos);
            let velocities = match matrix_field(values, fields, "vel") {
                Some((vo, vn, vel)) if (vo, vn) == (o, n) => DMatrix::from_column_slice(o, n, &vel),
                Some((vo, vn, _)) => {
                    return Err(err(format!(
                        "demos{{{}}}.vel is {vo} x {vn} but pos is {o} x {n}",
                        i + 1
                    )));
                }
                None => recorded_velocities(&times, &positions),
            };
            Trajectory::new(times, positions, velocities)
                .map_err(|e| err(format!("demos{{{}}}: {e}", i + 1)))
        })
        .collect()
}

fn push_element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

fn matrix_element(class: u8, dims: &[usize], name: &str, body: &[u8]) -> Vec<u8> {
    let mut m = Vec::new();
    push_element(&mut m, MI_UINT32, &[[class, 0, 0, 0], [0; 4]].concat());
    let d: Vec<u8> = dims
        .iter()
        .flat_map(|&v| (v as i32).to_le_bytes())
        .collect();
    push_element(&mut m, MI_INT32, &d);
    push_element(&mut m, MI_INT8, name.as_bytes());
    m.extend_from_slice(body);
    let mut out = Vec::new();
    push_element(&mut out, MI_MATRIX, &m);
    out
}

fn double_matrix(rows: usize, cols: usize, data: &[f64]) -> Vec<u8> {
    let mut body = Vec::new();
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    push_element(&mut body, MI_DOUBLE, &bytes);
    matrix_element(MX_DOUBLE, &[rows, cols], "", &body)
}

/// Uncompressed MAT-file bytes in the letters layout: `demos`, a `1 x H` cell of structs with
/// `pos`, `vel` and `acc`.
pub fn to_bytes(demos: &[Trajectory]) -> Vec<u8> {
    let mut header = b"MATLAB 5.0 MAT-file, written by autolfd".to_vec();
    header.resize(116, b' ');
    header.extend_from_slice(&[0; 8]);
    header.extend_from_slice(&0x0100u16.to_le_bytes());
    header.extend_from_slice(b"IM");
    let mut cells = Vec::new();
    for d in demos {
        let acc = central_differences(d.times(), d.velocities());
        let mut body = Vec::new();
        let len = 8usize;
        body.extend_from_slice(&((4u32 << 16) | MI_INT32).to_le_bytes());
        body.extend_from_slice(&(len as i32).to_le_bytes());
        let mut names = Vec::new();
        for f in ["pos", "vel", "acc"] {
            let mut b = f.as_bytes().to_vec();
            b.resize(len, 0);
            names.extend(b);
        }
        push_element(&mut body, MI_INT8, &names);
        for m in [d.positions(), d.velocities(), &acc] {
            body.extend(double_matrix(m.nrows(), m.ncols(), m.as_slice()));
        }
        cells.extend(matrix_element(MX_STRUCT, &[1, 1], "", &body));
    }
    let mut out = header;
    out.extend(matrix_element(MX_CELL, &[1, demos.len()], "demos", &cells));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Vec<u8> {
        let mut header = b"MATLAB 5.0 MAT-file, hostile".to_vec();
        header.resize(116, b' ');
        header.extend_from_slice(&[0; 8]);
        header.extend_from_slice(&0x0100u16.to_le_bytes());
        header.extend_from_slice(b"IM");
        header
    }

    /// A matrix element whose dimensions are written as unsigned 64-bit numbers.
    fn matrix_u64_dims(class: u8, dims: &[u64], body: &[u8]) -> Vec<u8> {
        let mut m = Vec::new();
        push_element(&mut m, MI_UINT32, &[[class, 0, 0, 0], [0; 4]].concat());
        let d: Vec<u8> = dims.iter().flat_map(|v| v.to_le_bytes()).collect();
        push_element(&mut m, MI_UINT64, &d);
        push_element(&mut m, MI_INT8, b"demos");
        m.extend_from_slice(body);
        let mut out = Vec::new();
        push_element(&mut out, MI_MATRIX, &m);
        out
    }

    fn error_of(bytes: Vec<u8>) -> String {
        parse_variables(&bytes, Path::new("hostile.mat"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_v73_file_is_named_with_the_way_to_save_it() {
        let mut bytes = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".to_vec();
        bytes.resize(124, b' ');
        bytes.extend_from_slice(&[0x00, 0x02]);
        bytes.extend_from_slice(b"IM");
        bytes.resize(512, 0);
        bytes.extend_from_slice(b"\x89HDF\r\n\x1a\n");
        bytes.resize(2048, 0);
        let err = parse_demos(&bytes, Path::new("v73.mat"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("v7.3") && err.contains("-v7"), "{err}");
    }

    #[test]
    fn dimensions_whose_product_overflows_are_refused() {
        // 2^63 x 2 wraps to 0 in release arithmetic: an empty buffer for a huge matrix.
        let mut bytes = header();
        bytes.extend(matrix_u64_dims(MX_DOUBLE, &[1 << 63, 2], &[]));
        let message = error_of(bytes);
        assert!(message.contains("too many to count"), "{message}");
    }

    #[test]
    fn a_cell_claiming_more_elements_than_bytes_is_refused() {
        let mut bytes = header();
        bytes.extend(matrix_u64_dims(MX_CELL, &[1, 1 << 40], &[]));
        let message = error_of(bytes);
        assert!(
            message.contains("claims 1099511627776 elements"),
            "{message}"
        );
    }

    #[test]
    fn deeply_nested_cells_are_refused_without_overflowing_the_stack() {
        let mut inner = matrix_element(MX_CELL, &[0, 0], "", &[]);
        for _ in 0..100 {
            inner = matrix_element(MX_CELL, &[1, 1], "", &inner);
        }
        let mut bytes = header();
        bytes.extend(inner);
        let message = error_of(bytes);
        assert!(message.contains("nested more than"), "{message}");
    }
}
