//! CSV demonstrations.
//!
//! A header row names the columns; `#` lines and blank lines are ignored.
//! - `t` (required): time in seconds.
//! - `demo` (optional): an integer id; rows of one demonstration are contiguous.
//! - positions: `x`, `y`, `z` for up to three dimensions, or `x0`, `x1`, … for any number.
//! - velocities (optional): the position names prefixed with `v` (`vx`, `vy`, or `vx0`, …);
//!   without them velocities are estimated from the positions
//!   ([`crate::trajectory::recorded_velocities`]).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::DMatrix;

use crate::error::{LfdError, Result};
use crate::trajectory::Trajectory;

/// Position column names for dimension `o`.
pub fn position_names(o: usize) -> Vec<String> {
    if o <= 3 {
        ["x", "y", "z"][..o].iter().map(|s| s.to_string()).collect()
    } else {
        (0..o).map(|i| format!("x{i}")).collect()
    }
}

/// The file's text without the byte-order mark spreadsheet programs start UTF-8 files with.
fn utf8_text<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| LfdError::file(path, format!("not UTF-8 text: {e}")))?;
    Ok(text.strip_prefix('\u{feff}').unwrap_or(text))
}

/// The pose header `t, x, y, z, qw, qx, qy, qz` (and `demo`, `vx`… as in any CSV) renamed to
/// seven coordinates `x0 … x6`, so that [`parse`] reads a pose file as a 7-coordinate one.
pub fn pose_columns_as_coordinates(bytes: &[u8], path: &Path) -> Result<Vec<u8>> {
    let text = utf8_text(bytes, path)?;
    let mut out = String::with_capacity(text.len());
    let mut renamed = false;
    for line in text.lines() {
        if !renamed && !line.trim().is_empty() && !line.trim_start().starts_with('#') {
            let cols: Vec<String> = line
                .split(',')
                .map(|c| c.trim().to_ascii_lowercase())
                .collect();
            const POSE: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];
            if let Some(missing) = POSE.iter().find(|n| !cols.iter().any(|c| c == *n)) {
                return Err(LfdError::file(
                    path,
                    format!(
                        "pose header `{line}` has no `{missing}` column: give t, x, y, z, qw, qx, qy, qz"
                    ),
                ));
            }
            let named: Vec<String> = cols
                .iter()
                .map(|c| {
                    let (v, base) = c
                        .strip_prefix('v')
                        .filter(|b| POSE.contains(b))
                        .map_or(("", c.as_str()), |b| ("v", b));
                    match POSE.iter().position(|n| *n == base) {
                        Some(k) => format!("{v}x{k}"),
                        None => c.clone(),
                    }
                })
                .collect();
            out.push_str(&named.join(","));
            renamed = true;
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    Ok(out.into_bytes())
}

/// Parses CSV text; `path` is only used in error messages.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Vec<Trajectory>> {
    let text = utf8_text(bytes, path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| LfdError::file(path, "empty CSV: expected a header row such as `t,x,y`"))?;
    let cols: Vec<String> = header
        .split(',')
        .map(|c| c.trim().to_ascii_lowercase())
        .collect();
    let find = |name: &str| cols.iter().position(|c| c == name);
    let t_col = find("t")
        .ok_or_else(|| LfdError::file(path, format!("header `{header}` has no `t` column")))?;
    let demo_col = find("demo");
    let o = (1..=cols.len())
        .rev()
        .find(|&o| position_names(o).iter().all(|n| find(n).is_some()))
        .ok_or_else(|| {
            LfdError::file(
                path,
                format!(
                    "header `{header}` has no position columns (`x`, `y`, `z` or `x0`, `x1`, …)"
                ),
            )
        })?;
    let pos_cols: Vec<usize> = position_names(o).iter().filter_map(|n| find(n)).collect();
    let vel_cols: Option<Vec<usize>> = position_names(o)
        .iter()
        .map(|n| find(&format!("v{n}")))
        .collect();

    let mut groups: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    for (lineno, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(LfdError::file(
                path,
                format!(
                    "line {}: {} fields, but the header has {}",
                    lineno + 1,
                    fields.len(),
                    cols.len()
                ),
            ));
        }
        let num = |c: usize| -> Result<f64> {
            let v: f64 = fields[c].parse().map_err(|_| {
                LfdError::file(
                    path,
                    format!(
                        "line {}, column `{}`: `{}` is not a number",
                        lineno + 1,
                        cols[c],
                        fields[c]
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(LfdError::file(
                    path,
                    format!(
                        "line {}, column `{}`: value is not finite",
                        lineno + 1,
                        cols[c]
                    ),
                ));
            }
            Ok(v)
        };
        let id = demo_col.map(|c| fields[c].to_string()).unwrap_or_default();
        let mut row = vec![num(t_col)?];
        for &c in &pos_cols {
            row.push(num(c)?);
        }
        if let Some(vc) = &vel_cols {
            for &c in vc {
                row.push(num(c)?);
            }
        }
        match groups.last_mut() {
            Some((gid, rows)) if *gid == id => rows.push(row),
            _ => groups.push((id, vec![row])),
        }
    }
    groups
        .into_iter()
        .map(|(id, rows)| {
            let n = rows.len();
            let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
            let pos = DMatrix::from_fn(o, n, |d, k| rows[k][1 + d]);
            let traj = if vel_cols.is_some() {
                Trajectory::new(
                    times,
                    pos,
                    DMatrix::from_fn(o, n, |d, k| rows[k][1 + o + d]),
                )
            } else {
                Trajectory::from_recorded_positions(times, pos)
            };
            traj.map_err(|e| LfdError::file(path, format!("demo `{id}`: {e}")))
        })
        .collect()
}

/// CSV text of `demos` with a header: `demo,t,<positions>,<velocities>` (the `demo` column only
/// when there is more than one).
pub fn to_string(demos: &[Trajectory]) -> String {
    let mut s = String::new();
    let Some(first) = demos.first() else {
        return s;
    };
    let names = position_names(first.dim());
    let many = demos.len() > 1;
    if many {
        s.push_str("demo,");
    }
    s.push('t');
    for n in &names {
        let _ = write!(s, ",{n}");
    }
    for n in &names {
        let _ = write!(s, ",v{n}");
    }
    s.push('\n');
    for (i, d) in demos.iter().enumerate() {
        for k in 0..d.len() {
            if many {
                let _ = write!(s, "{i},");
            }
            let _ = write!(s, "{}", d.times()[k]);
            for r in 0..d.dim() {
                let _ = write!(s, ",{}", d.positions()[(r, k)]);
            }
            for r in 0..d.dim() {
                let _ = write!(s, ",{}", d.velocities()[(r, k)]);
            }
            s.push('\n');
        }
    }
    s
}

/// Writes `demos` as CSV to `path` atomically.
pub fn write(path: &Path, demos: &[Trajectory]) -> Result<()> {
    super::output::write_output(path, to_string(demos).as_bytes())
}

/// CSV text of pose trajectories: `demo,t,x,y,z,qw,qx,qy,qz` (the `demo` column only when
/// there is more than one), the layout [`crate::io::load_poses`] reads (velocities are
/// estimated from the samples there, as for any recording).
pub fn poses_to_string(poses: &[crate::pose::PoseTrajectory]) -> String {
    let mut s = String::new();
    let many = poses.len() > 1;
    if many {
        s.push_str("demo,");
    }
    s.push_str("t,x,y,z,qw,qx,qy,qz\n");
    for (i, pose) in poses.iter().enumerate() {
        let p = pose.position();
        for k in 0..pose.len() {
            if many {
                let _ = write!(s, "{i},");
            }
            let q = pose.orientations()[k];
            let _ = write!(s, "{}", p.times()[k]);
            for r in 0..3 {
                let _ = write!(s, ",{}", p.positions()[(r, k)]);
            }
            let _ = write!(s, ",{},{},{},{}", q.w, q.i, q.j, q.k);
            s.push('\n');
        }
    }
    s
}

/// Writes pose trajectories as CSV to `path` atomically ([`poses_to_string`]).
pub fn write_poses(path: &Path, poses: &[crate::pose::PoseTrajectory]) -> Result<()> {
    super::output::write_output(path, poses_to_string(poses).as_bytes())
}
