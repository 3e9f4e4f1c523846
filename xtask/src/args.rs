//! Parsers for the command line's point and via-point arguments.

use anyhow::{Context, Result, bail};
use nalgebra::DVector;

/// `X,Y[,Z…]` as a vector.
pub fn parse_point(text: &str) -> Result<DVector<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .with_context(|| format!("`{s}` in `{text}` is not a number"))
        })
        .collect::<Result<_>>()?;
    if values.iter().any(|v| !v.is_finite()) {
        bail!("`{text}` contains a non-finite value");
    }
    Ok(DVector::from_vec(values))
}

/// A via-point `T:X,Y[,…]` or `T:X,Y,…;VX,VY,…` (time in seconds, position, optional velocity).
pub struct ViaArg {
    /// Time in seconds.
    pub t: f64,
    /// Position.
    pub position: DVector<f64>,
    /// Velocity, if given after a `;`.
    pub velocity: Option<DVector<f64>>,
}

/// Parses [`ViaArg`].
pub fn parse_via(text: &str) -> Result<ViaArg> {
    let (t, rest) = text
        .split_once(':')
        .with_context(|| format!("via-point `{text}` should look like T:X,Y (time in seconds)"))?;
    let t: f64 = t
        .trim()
        .parse()
        .with_context(|| format!("via-point time `{t}` is not a number"))?;
    let (p, v) = match rest.split_once(';') {
        Some((p, v)) => (p, Some(v)),
        None => (rest, None),
    };
    Ok(ViaArg {
        t,
        position: parse_point(p)?,
        velocity: v.map(parse_point).transpose()?,
    })
}

/// Fails unless `value` of `flag` lies in `range`; `why` says what the bound protects.
pub fn check_count(
    flag: &str,
    value: usize,
    range: std::ops::RangeInclusive<usize>,
    why: &str,
) -> Result<()> {
    if !range.contains(&value) {
        anyhow::bail!(
            "{flag} {value}: give {} to {} ({why})",
            range.start(),
            range.end()
        );
    }
    Ok(())
}
