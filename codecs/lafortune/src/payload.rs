//! The payload format (after the btf-codec container header), little endian:
//!
//! | bytes | field |
//! | --- | --- |
//! | 1 | lobes K (1..=3) |
//! | 1 | fit mode: 0 `all`, 1 `per-view` |
//! | 1 | precision: 0 `f16`, 1 `f32` |
//! | 4 × 2 × views | view directions (θ, φ), radians, f32 |
//! | 4 × 2 × lights | light directions (θ, φ), radians, f32 |
//! | 4 × units | per-unit scale `s` (f32, in [0, 1e30]) |
//! | (2 or 4) × units × (3 + 6K) | per unit: ρ_d RGB, then per lobe ρ RGB, Cxy, Cz, n |
//!
//! A unit is a texel (`all`, row-major) or a (view, texel) pair (`per-view`, view-major). The
//! amplitudes are stored divided by `s` (in [0, [`RHO_MAX`](crate::fit::RHO_MAX)]), so f16 keeps
//! its relative precision for values from 1e-6 to 1e4.

use crate::fit::{RHO_MAX, ScaledFit};
use crate::params::{EXPONENT_LIMIT, FitMode, MAX_LOBES, Precision};
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::{CodecError, Result};
use btf_core::{BtfShape, Direction};

/// Largest per-unit scale accepted from a stream.
pub const SCALE_MAX: f32 = 1e30;

/// Values stored per unit for `k` lobes.
pub fn values_per_unit(k: usize) -> usize {
    3 + 6 * k
}

/// Everything a payload holds, parsed and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Payload {
    /// Lobes per unit.
    pub lobes: usize,
    /// Fit mode.
    pub fit: FitMode,
    /// Storage precision.
    pub precision: Precision,
    /// View directions.
    pub views: Vec<Direction>,
    /// Light directions.
    pub lights: Vec<Direction>,
    /// Per-unit scales.
    pub scales: Vec<f32>,
    /// Per-unit values (`values_per_unit(lobes)` each, amplitudes divided by the scale).
    pub values: Vec<f32>,
}

/// Writes the payload of fitted units.
pub fn write(
    out: &mut ByteWriter,
    lobes: usize,
    fit: FitMode,
    precision: Precision,
    views: &[Direction],
    lights: &[Direction],
    units: &[ScaledFit],
) {
    out.u8(lobes as u8);
    out.u8(match fit {
        FitMode::All => 0,
        FitMode::PerView => 1,
    });
    out.u8(match precision {
        Precision::F16 => 0,
        Precision::F32 => 1,
    });
    out.directions(views);
    out.directions(lights);
    let scales: Vec<f32> = units.iter().map(|u| u.scale).collect();
    out.f32s(&scales);
    let mut values = Vec::with_capacity(units.len() * values_per_unit(lobes));
    for u in units {
        values.extend_from_slice(&u.model.diffuse);
        for l in &u.model.lobes {
            values.extend_from_slice(&l.rho);
            values.extend_from_slice(&[l.cxy, l.cz, l.n]);
        }
    }
    match precision {
        Precision::F16 => out.f16s(&values),
        Precision::F32 => out.f32s(&values),
    }
}

/// Parses and checks a payload of values of `shape`.
pub fn read(shape: BtfShape, payload: &[u8]) -> Result<Payload> {
    let mut r = ByteReader::new(payload);
    let lobes = r.u8("lafortune lobe count")? as usize;
    if !(1..=MAX_LOBES).contains(&lobes) {
        return Err(CodecError::corrupt("lafortune lobe count", lobes, "1..=3"));
    }
    let fit = r.choice(
        "lafortune fit mode",
        &[FitMode::All, FitMode::PerView],
        "0 (all) or 1 (per-view)",
    )?;
    let precision = r.choice(
        "lafortune precision",
        &[Precision::F16, Precision::F32],
        "0 (f16) or 1 (f32)",
    )?;
    let views = r.directions(shape.views, "lafortune view directions")?;
    let lights = r.directions(shape.lights, "lafortune light directions")?;
    let units = match fit {
        FitMode::All => shape.slice_texels(),
        FitMode::PerView => shape.views.saturating_mul(shape.slice_texels()),
    };
    let scales = r.f32s(units, "lafortune texel scales")?;
    if let Some(s) = scales.iter().find(|s| !(0.0..=SCALE_MAX).contains(*s)) {
        return Err(CodecError::corrupt(
            "lafortune texel scale",
            s,
            format!("a number in [0, {SCALE_MAX:e}]"),
        ));
    }
    let p = values_per_unit(lobes);
    let count = units.saturating_mul(p);
    let values = match precision {
        Precision::F16 => r.f16s(count, "lafortune parameters")?,
        Precision::F32 => r.f32s(count, "lafortune parameters")?,
    };
    r.finish("lafortune payload")?;
    let rho_max = (RHO_MAX * 1.001) as f32;
    let n_max = (EXPONENT_LIMIT * 1.001) as f32;
    for unit in values.chunks_exact(p) {
        let bad = |what: &'static str, x: f32, expected: String| {
            Err(CodecError::corrupt(what, x, expected))
        };
        for &x in &unit[..3] {
            if !(0.0..=rho_max).contains(&x) {
                return bad("lafortune diffuse amplitude", x, format!("[0, {RHO_MAX}]"));
            }
        }
        for lobe in unit[3..].chunks_exact(6) {
            for &x in &lobe[..3] {
                if !(0.0..=rho_max).contains(&x) {
                    return bad("lafortune lobe amplitude", x, format!("[0, {RHO_MAX}]"));
                }
            }
            for &x in &lobe[3..5] {
                if !(-1.001..=1.001).contains(&x) {
                    return bad("lafortune lobe coefficient", x, "[-1, 1]".into());
                }
            }
            if !(0.999..=n_max).contains(&lobe[5]) {
                return bad(
                    "lafortune lobe exponent",
                    lobe[5],
                    format!("[1, {EXPONENT_LIMIT}]"),
                );
            }
        }
    }
    Ok(Payload {
        lobes,
        fit,
        precision,
        views,
        lights,
        scales,
        values,
    })
}
