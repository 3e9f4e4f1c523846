//! NPY demonstrations (NumPy's `.npy`, format versions 1–3).
//!
//! A float64 or float32 array of shape `(N, 1 + O)` (one demonstration) or `(H, N, 1 + O)`
//! (H demonstrations), each row `[t, x_1 … x_O]`, C or Fortran order. Velocities are central
//! differences of the positions.

use std::path::Path;

use nalgebra::DMatrix;

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

/// Parses NPY bytes; `path` is only used in error messages.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Vec<Trajectory>> {
    let err = |m: String| LfdError::file(path, m);
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(err("not an NPY file (missing the \\x93NUMPY magic)".into()));
    }
    let major = bytes[6];
    let (hlen, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        _ => return Err(err(format!("unsupported NPY format version {major}"))),
    };
    let header = bytes
        .get(start..start + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| err("truncated or non-text NPY header".into()))?;
    let field = |key: &str| -> Result<&str> {
        let i = header
            .find(&format!("'{key}'"))
            .ok_or_else(|| err(format!("NPY header lacks '{key}'")))?;
        let rest = &header[i + key.len() + 2..];
        let colon = rest
            .find(':')
            .ok_or_else(|| err(format!("NPY header field '{key}' is malformed")))?;
        Ok(rest[colon + 1..].trim_start())
    };
    let descr = field("descr")?;
    let elem = if descr.starts_with("'<f8'") || descr.starts_with("'f8'") {
        8
    } else if descr.starts_with("'<f4'") || descr.starts_with("'f4'") {
        4
    } else {
        return Err(err(format!(
            "field 'descr': dtype {} is not supported; save as little-endian float64 (<f8) or float32 (<f4)",
            descr.split(',').next().unwrap_or(descr)
        )));
    };
    let fortran = field("fortran_order")?.starts_with("True");
    let shape_txt = field("shape")?;
    let inside = shape_txt
        .strip_prefix('(')
        .and_then(|rest| rest.split_once(')'))
        .map(|(inside, _)| inside)
        .ok_or_else(|| {
            err("field 'shape' is malformed: expected a tuple such as (200, 4)".into())
        })?;
    let shape: Vec<usize> = inside
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse()
                .map_err(|_| err(format!("field 'shape': `{s}` is not a size")))
        })
        .collect::<Result<_>>()?;
    let (h, n, c) = match shape[..] {
        [n, c] => (1, n, c),
        [h, n, c] => (h, n, c),
        _ => {
            return Err(err(format!(
                "field 'shape': {shape:?}; expected (N, 1+O) or (H, N, 1+O) with rows [t, positions]"
            )));
        }
    };
    if c < 2 {
        return Err(err(format!(
            "field 'shape': {c} columns; need [t, x_1 … x_O] with O >= 1"
        )));
    }
    let data = &bytes[start + hlen..];
    let needed = h
        .checked_mul(n)
        .and_then(|v| v.checked_mul(c))
        .and_then(|v| v.checked_mul(elem));
    if needed.is_none_or(|needed| needed > data.len()) {
        return Err(err(format!(
            "field 'shape': {shape:?} needs more than the {} data bytes the file holds",
            data.len()
        )));
    }
    let value = |flat: usize| -> f64 {
        let b = &data[flat * elem..flat * elem + elem];
        if elem == 8 {
            f64::from_le_bytes(b.try_into().expect("8 bytes"))
        } else {
            f32::from_le_bytes(b.try_into().expect("4 bytes")) as f64
        }
    };
    let at = |i: usize, k: usize, j: usize| -> f64 {
        let flat = if fortran {
            if shape.len() == 2 {
                k + n * j
            } else {
                i + h * (k + n * j)
            }
        } else {
            (i * n + k) * c + j
        };
        value(flat)
    };
    (0..h)
        .map(|i| {
            let times: Vec<f64> = (0..n).map(|k| at(i, k, 0)).collect();
            let pos = DMatrix::from_fn(c - 1, n, |d, k| at(i, k, d + 1));
            Trajectory::from_recorded_positions(times, pos)
                .map_err(|e| err(format!("demonstration {i}: {e}")))
        })
        .collect()
}

/// NPY (version 1, float64, C order) bytes of `demos`, shape `(H, N, 1 + O)`; all demos must
/// have the same length and dimension.
pub fn to_bytes(demos: &[Trajectory]) -> Result<Vec<u8>> {
    let first = demos
        .first()
        .ok_or_else(|| LfdError::Invalid("no demonstrations to write".into()))?;
    let (n, o) = (first.len(), first.dim());
    if let Some(d) = demos.iter().find(|d| d.len() != n || d.dim() != o) {
        return Err(LfdError::dimension(
            "demonstration length for NPY",
            n,
            d.len(),
        ));
    }
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        demos.len(),
        n,
        o + 1
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for d in demos {
        for k in 0..n {
            out.extend_from_slice(&d.times()[k].to_le_bytes());
            for r in 0..o {
                out.extend_from_slice(&d.positions()[(r, k)].to_le_bytes());
            }
        }
    }
    Ok(out)
}
