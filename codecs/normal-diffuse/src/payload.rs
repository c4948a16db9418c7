//! The payload format (table in the crate docs), its parser, and [`NormalDiffuseMaps`], the
//! decoded per-texel maps.

use crate::octahedral;
use crate::params::Precision;
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::{CodecError, Result};
use btf_core::{BtfShape, Direction};

/// Payload format version.
pub const PAYLOAD_VERSION: u8 = 1;

/// The decoded maps of a stream, texel `r · cols + c` (row 0 first, DESIGN §3).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalDiffuseMaps {
    /// Rows of the maps.
    pub rows: usize,
    /// Columns of the maps.
    pub cols: usize,
    /// Unit normals in the tile frame (x along columns, y along rows, z up).
    pub normals: Vec<[f32; 3]>,
    /// Diffuse albedo ρ (linear RGB reflectance factor).
    pub albedo: Vec<[f32; 3]>,
    /// The specular lobe, when the stream has one.
    pub specular: Option<SpecularMap>,
}

/// The grey normalized Phong lobe of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecularMap {
    /// k_s per texel (same order as the normals).
    pub ks: Vec<f32>,
    /// The Phong exponent e.
    pub exponent: f32,
}

/// A parsed payload: maps plus the directions the stream was encoded for.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    /// The maps.
    pub maps: NormalDiffuseMaps,
    /// View directions.
    pub views: Vec<Direction>,
    /// Light directions.
    pub lights: Vec<Direction>,
}

/// Quantizes linear values to 8-bit sRGB codes (clamped to [0, 1]).
fn srgb8(x: f32) -> u8 {
    btf_core::io::linear_to_srgb8(x)
}

fn from_srgb8(q: u8) -> f32 {
    btf_core::color::srgb_decode(f32::from(q) / 255.0)
}

/// Largest finite f16.
const F16_MAX: f32 = 65504.0;

fn write_values(w: &mut ByteWriter, xs: &[f32], p: Precision) {
    match p {
        Precision::F16 => {
            let clamped: Vec<f32> = xs.iter().map(|x| x.clamp(0.0, F16_MAX)).collect();
            w.f16s(&clamped);
        }
        Precision::Srgb8 => {
            let q: Vec<u8> = xs.iter().map(|&x| srgb8(x)).collect();
            w.bytes(&q);
        }
    }
}

fn read_values(
    r: &mut ByteReader<'_>,
    n: usize,
    p: Precision,
    what: &'static str,
) -> Result<Vec<f32>> {
    match p {
        Precision::F16 => r.f16s(n, what),
        Precision::Srgb8 => Ok(r.take(n, what)?.iter().map(|&q| from_srgb8(q)).collect()),
    }
}

/// What [`write()`] stores for each texel.
#[derive(Debug, Clone, Copy)]
pub struct Encoded<'a> {
    /// Octahedral codes of the normals.
    pub normals: &'a [[u16; 2]],
    /// Diffuse albedo.
    pub albedo: &'a [[f32; 3]],
    /// k_s per texel and the exponent, with specular.
    pub specular: Option<(&'a [f32], f32)>,
    /// Storage of ρ and k_s.
    pub precision: Precision,
}

/// Writes a payload.
pub fn write(w: &mut ByteWriter, views: &[Direction], lights: &[Direction], e: &Encoded<'_>) {
    w.u8(PAYLOAD_VERSION);
    w.u8(u8::from(e.specular.is_some()));
    w.u8(match e.precision {
        Precision::F16 => 0,
        Precision::Srgb8 => 1,
    });
    w.f32(e.specular.map_or(0.0, |s| s.1));
    w.directions(views);
    w.directions(lights);
    for q in e.normals {
        w.u16(q[0]);
        w.u16(q[1]);
    }
    let flat: Vec<f32> = e.albedo.iter().flatten().copied().collect();
    write_values(w, &flat, e.precision);
    if let Some((ks, _)) = e.specular {
        write_values(w, ks, e.precision);
    }
}

/// Parses a payload of values of `shape` (every count comes from the shape, every length is
/// checked before allocation, trailing bytes are rejected).
pub fn parse(shape: BtfShape, payload: &[u8]) -> Result<Parsed> {
    let mut r = ByteReader::new(payload);
    let version = r.u8("normal-diffuse payload version")?;
    if version != PAYLOAD_VERSION {
        return Err(CodecError::corrupt(
            "normal-diffuse payload version",
            version,
            PAYLOAD_VERSION,
        ));
    }
    let specular = match r.u8("specular flag")? {
        0 => false,
        1 => true,
        x => {
            return Err(CodecError::corrupt(
                "specular flag",
                x,
                "0 (none) or 1 (phong)",
            ));
        }
    };
    let precision = match r.u8("precision")? {
        0 => Precision::F16,
        1 => Precision::Srgb8,
        x => return Err(CodecError::corrupt("precision", x, "0 (f16) or 1 (srgb8)")),
    };
    let exponent = r.f32("exponent")?;
    if specular && !(1.0..=1000.0).contains(&exponent) {
        return Err(CodecError::corrupt("exponent", exponent, "1..=1000"));
    }
    if !specular && exponent != 0.0 {
        return Err(CodecError::corrupt(
            "exponent",
            exponent,
            "0 without specular",
        ));
    }
    let views = r.directions(shape.views, "view directions")?;
    let lights = r.directions(shape.lights, "light directions")?;
    let n = shape.slice_texels();
    let codes = r.take(n.saturating_mul(4), "normals")?;
    let normals = codes
        .chunks_exact(4)
        .map(|c| {
            octahedral::decode([
                u16::from_le_bytes([c[0], c[1]]),
                u16::from_le_bytes([c[2], c[3]]),
            ])
        })
        .collect();
    let flat = read_values(&mut r, n.saturating_mul(3), precision, "albedo")?;
    let albedo = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let specular = if specular {
        Some(SpecularMap {
            ks: read_values(&mut r, n, precision, "specular factors")?,
            exponent,
        })
    } else {
        None
    };
    r.finish("normal-diffuse payload")?;
    Ok(Parsed {
        maps: NormalDiffuseMaps {
            rows: shape.rows,
            cols: shape.cols,
            normals,
            albedo,
            specular,
        },
        views,
        lights,
    })
}
