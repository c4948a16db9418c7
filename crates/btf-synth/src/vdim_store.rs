//! Storage of a VDIM encoding (`R + d·δ`, report §3.4) as bytes, so that a Flat-BTF pipeline's
//! size counts the indirection maps at the precision the run uses (DESIGN §5).
//!
//! # Stream (version 1, little endian)
//!
//! | field | bytes |
//! | --- | --- |
//! | magic `VDIM`, version u16 = 1 | 6 |
//! | N (u32), views V (u32), reference precision (u8: 0 = f16, 1 = u16), Δ bits b (u8, 8..=16) | 10 |
//! | view directions: V × (θ, φ) f32 radians | 8 V |
//! | u16 only: ranges (s_lo, s_hi, t_lo, t_hi) f32 | 16 |
//! | R: planes s and t, each a PNG block (u32 length + bytes) of N × N | … |
//! | d_max f32, then d: a PNG block of N × (V N) (view v in rows vN..(v+1)N) | … |
//! | δ angle: a PNG block of N × (V N) | … |
//!
//! Quantization (all planes are lossless PNGs of the quantized integers, so smooth maps
//! deflate well):
//! - R in **f16**: the f16 bit pattern of each unwrapped coordinate (relative step 2⁻¹¹:
//!   ≤ 4.9e-4 for |s| < 1, an eighth of a texel at N = 256); in **u16**: `round((x − lo) /
//!   (hi − lo) · 65535)` over the stored range (step (hi − lo) / 65535, ≈ 5e-5 for a range of 3).
//! - d: `round(d / d_max · (2^b − 1))`, step `d_max / (2^b − 1)`.
//! - δ: its angle `a = atan2(δy, δx)` as `round(a / 2π · 2^b) mod 2^b`, step `2π / 2^b`; decoded
//!   as `(cos a, sin a)`.
//!
//! Planes of b ≤ 8 bits are 8-bit PNGs, others 16-bit. The default b = 12 gives a step of
//! d_max / 4095 for d and 0.09° for the angle of δ. The Flat-BTF mask is stored beside it
//! ([`store_mask`], one 1-bit PNG); the stored VDIM and mask are what a Flat-BTF pipeline adds
//! to a codec's bytes.

use crate::error::{Result, SynthError};
use crate::vdim::VdimEncoding;
use btf_core::Direction;
use std::f64::consts::TAU;
use std::io::Cursor;

/// Precision of the reference map R.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferencePrecision {
    /// IEEE half floats.
    F16,
    /// 16-bit fixed point over the stored range.
    U16,
}

/// How a VDIM is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VdimStorage {
    /// Precision of R.
    pub reference: ReferencePrecision,
    /// Bits of d and of δ's angle (8..=16).
    pub delta_bits: u8,
}

impl Default for VdimStorage {
    fn default() -> Self {
        Self {
            reference: ReferencePrecision::U16,
            delta_bits: 12,
        }
    }
}

const MAGIC: &[u8; 4] = b"VDIM";

pub(crate) fn corrupt(
    what: &'static str,
    found: impl ToString,
    expected: impl ToString,
) -> SynthError {
    SynthError::Corrupt {
        what,
        found: found.to_string(),
        expected: expected.to_string(),
    }
}

pub(crate) fn png_plane(width: usize, height: usize, bits: u8, data: &[u16]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_compression(png::Compression::High);
        let bytes: Vec<u8> = if bits <= 8 {
            enc.set_depth(png::BitDepth::Eight);
            data.iter().map(|&x| x as u8).collect()
        } else {
            enc.set_depth(png::BitDepth::Sixteen);
            data.iter().flat_map(|x| x.to_be_bytes()).collect()
        };
        let mut w = enc.write_header().expect("PNG header into memory");
        w.write_image_data(&bytes).expect("PNG data into memory");
        w.finish().expect("PNG end into memory");
    }
    out
}

pub(crate) fn read_plane(
    bytes: &[u8],
    width: usize,
    height: usize,
    bits: u8,
    what: &'static str,
) -> Result<Vec<u16>> {
    let depth = if bits <= 8 { 1 } else { 2 };
    let expected = width * height * depth;
    let mut dec = png::Decoder::new_with_limits(
        Cursor::new(bytes),
        png::Limits {
            bytes: expected + (1 << 20),
        },
    );
    dec.set_transformations(png::Transformations::IDENTITY);
    let mut reader = dec
        .read_info()
        .map_err(|e| corrupt(what, e, "a PNG plane"))?;
    let info = reader.info();
    let want_depth = if bits <= 8 {
        png::BitDepth::Eight
    } else {
        png::BitDepth::Sixteen
    };
    if (info.width as usize, info.height as usize) != (width, height)
        || info.color_type != png::ColorType::Grayscale
        || info.bit_depth != want_depth
    {
        return Err(corrupt(
            what,
            format!(
                "{}x{} {:?} {:?}",
                info.width, info.height, info.color_type, info.bit_depth
            ),
            format!("{width}x{height} grayscale {want_depth:?}"),
        ));
    }
    let mut buf = vec![0u8; expected];
    reader
        .next_frame(&mut buf)
        .map_err(|e| corrupt(what, e, "a complete PNG plane"))?;
    Ok(if depth == 1 {
        buf.iter().map(|&b| u16::from(b)).collect()
    } else {
        buf.chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect()
    })
}

pub(crate) fn block(out: &mut Vec<u8>, b: &[u8]) {
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b);
}

/// Serializes `enc` at the precision `storage` asks for.
pub fn store(enc: &VdimEncoding, storage: VdimStorage) -> Result<Vec<u8>> {
    let bits = storage.delta_bits;
    if !(8..=16).contains(&bits) {
        return Err(SynthError::Parameter {
            name: "VDIM delta bits",
            value: bits.to_string(),
            expected: "8..=16",
        });
    }
    let n = enc.resolution;
    let nn = n * n;
    let views = enc.directions.len();
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&(views as u32).to_le_bytes());
    out.push(match storage.reference {
        ReferencePrecision::F16 => 0,
        ReferencePrecision::U16 => 1,
    });
    out.push(bits);
    for d in &enc.directions {
        out.extend_from_slice(&(d.theta as f32).to_le_bytes());
        out.extend_from_slice(&(d.phi as f32).to_le_bytes());
    }
    match storage.reference {
        ReferencePrecision::F16 => {
            for axis in 0..2 {
                let plane: Vec<u16> = enc
                    .reference
                    .iter()
                    .map(|r| half::f16::from_f64(r[axis]).to_bits())
                    .collect();
                block(&mut out, &png_plane(n, n, 16, &plane));
            }
        }
        ReferencePrecision::U16 => {
            let mut planes = Vec::new();
            for axis in 0..2 {
                let (lo, hi) = enc
                    .reference
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                        (a.min(r[axis]), b.max(r[axis]))
                    });
                let (lo, hi) = (lo as f32, (hi as f32).max(lo as f32 + 1e-6));
                out.extend_from_slice(&lo.to_le_bytes());
                out.extend_from_slice(&hi.to_le_bytes());
                let scale = 65535.0 / f64::from(hi - lo);
                planes.push(
                    enc.reference
                        .iter()
                        .map(|r| {
                            ((r[axis] - f64::from(lo)) * scale)
                                .round()
                                .clamp(0.0, 65535.0) as u16
                        })
                        .collect::<Vec<u16>>(),
                );
            }
            for p in planes {
                block(&mut out, &png_plane(n, n, 16, &p));
            }
        }
    }
    let levels = f64::from((1u32 << bits) - 1);
    let dmax = enc.distance.iter().fold(0.0f32, |a, &d| a.max(d)).max(1e-9);
    out.extend_from_slice(&dmax.to_le_bytes());
    let dq: Vec<u16> = enc
        .distance
        .iter()
        .map(|&d| {
            (f64::from(d) / f64::from(dmax) * levels)
                .round()
                .clamp(0.0, levels) as u16
        })
        .collect();
    block(&mut out, &png_plane(n, views * n, bits, &dq));
    let full = f64::from(1u32 << bits);
    let aq: Vec<u16> = enc
        .delta
        .iter()
        .map(|d| {
            let a = f64::from(d[1]).atan2(f64::from(d[0])).rem_euclid(TAU);
            ((a / TAU * full).round() as u32 % (1u32 << bits)) as u16
        })
        .collect();
    block(&mut out, &png_plane(n, views * n, bits, &aq));
    debug_assert_eq!(dq.len(), views * nn);
    Ok(out)
}

pub(crate) struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `b`.
    pub(crate) fn new(b: &'a [u8]) -> Self {
        Self { b, pos: 0 }
    }
    pub(crate) fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8]> {
        if self.b.len() - self.pos < n {
            return Err(corrupt(
                what,
                format!("{} bytes left", self.b.len() - self.pos),
                format!("{n} bytes"),
            ));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub(crate) fn u32(&mut self, what: &'static str) -> Result<u32> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    pub(crate) fn f32(&mut self, what: &'static str) -> Result<f32> {
        let s = self.take(4, what)?;
        let x = f32::from_le_bytes([s[0], s[1], s[2], s[3]]);
        if !x.is_finite() {
            return Err(corrupt(what, x, "a finite number"));
        }
        Ok(x)
    }
    pub(crate) fn f64(&mut self, what: &'static str) -> Result<f64> {
        let s = self.take(8, what)?;
        let x = f64::from_le_bytes([s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]]);
        if !x.is_finite() {
            return Err(corrupt(what, x, "a finite number"));
        }
        Ok(x)
    }
    /// Two u32 sizes named `names`, each in its range, checked together as `what`
    /// ("a × b").
    pub(crate) fn dims(
        &mut self,
        names: [&'static str; 2],
        what: &'static str,
        ranges: [std::ops::RangeInclusive<usize>; 2],
    ) -> Result<(usize, usize)> {
        let a = self.u32(names[0])? as usize;
        let b = self.u32(names[1])? as usize;
        if !ranges[0].contains(&a) || !ranges[1].contains(&b) {
            let range =
                |r: &std::ops::RangeInclusive<usize>| format!("{}..={}", r.start(), r.end());
            return Err(corrupt(
                what,
                format!("{a} × {b}"),
                format!("{} × {}", range(&ranges[0]), range(&ranges[1])),
            ));
        }
        Ok((a, b))
    }
    /// Errors unless every byte was read.
    pub(crate) fn finish(&self, what: &'static str) -> Result<()> {
        if self.pos == self.b.len() {
            Ok(())
        } else {
            Err(corrupt(
                what,
                format!("{} trailing bytes", self.b.len() - self.pos),
                "none",
            ))
        }
    }
    pub(crate) fn block(&mut self, what: &'static str) -> Result<&'a [u8]> {
        let n = self.u32(what)? as usize;
        self.take(n, what)
    }
}

/// Reads a stream written by [`store`] back into an encoding.
pub fn load(bytes: &[u8]) -> Result<VdimEncoding> {
    let mut r = Reader { b: bytes, pos: 0 };
    if r.take(4, "magic")? != MAGIC {
        return Err(corrupt("magic", format!("{:?}", &bytes[..4]), "b\"VDIM\""));
    }
    let version = r.take(2, "version")?;
    if version != [1, 0] {
        return Err(corrupt("version", format!("{version:?}"), 1));
    }
    let (n, views) = r.dims(
        ["resolution", "view count"],
        "resolution × views",
        [1..=8192, 1..=65536],
    )?;
    let head = r.take(2, "precision")?;
    let (prec, bits) = (head[0], head[1]);
    if prec > 1 || !(8..=16).contains(&bits) {
        return Err(corrupt(
            "precision / delta bits",
            format!("{prec} / {bits}"),
            "0 or 1 / 8..=16",
        ));
    }
    let mut directions = Vec::with_capacity(views.min(r.b.len() / 8));
    for _ in 0..views {
        let th = f64::from(r.f32("view theta")?);
        let ph = f64::from(r.f32("view phi")?);
        directions.push(Direction { theta: th, phi: ph });
    }
    let nn = n * n;
    let mut reference = vec![[0.0f64; 2]; nn];
    if prec == 0 {
        for axis in 0..2 {
            let p = read_plane(r.block("R plane")?, n, n, 16, "R plane")?;
            for (dst, q) in reference.iter_mut().zip(p) {
                dst[axis] = f64::from(half::f16::from_bits(q).to_f32());
            }
        }
        if reference
            .iter()
            .any(|x| !(x[0].is_finite() && x[1].is_finite()))
        {
            return Err(corrupt("R plane", "a non-finite f16", "finite coordinates"));
        }
    } else {
        let mut ranges = [(0.0f64, 0.0f64); 2];
        for rg in &mut ranges {
            *rg = (f64::from(r.f32("R range")?), f64::from(r.f32("R range")?));
        }
        for (axis, (lo, hi)) in ranges.iter().enumerate() {
            let p = read_plane(r.block("R plane")?, n, n, 16, "R plane")?;
            let step = (hi - lo) / 65535.0;
            for (dst, q) in reference.iter_mut().zip(p) {
                dst[axis] = lo + f64::from(q) * step;
            }
        }
    }
    let dmax = r.f32("d max")?;
    let levels = f64::from((1u32 << bits) - 1);
    let dq = read_plane(r.block("d plane")?, n, views * n, bits, "d plane")?;
    let distance: Vec<f32> = dq
        .iter()
        .map(|&q| (f64::from(q).min(levels) / levels * f64::from(dmax.max(0.0))) as f32)
        .collect();
    let aq = read_plane(r.block("angle plane")?, n, views * n, bits, "angle plane")?;
    let full = f64::from(1u32 << bits);
    let delta: Vec<[f32; 2]> = aq
        .iter()
        .map(|&q| {
            let a = f64::from(q) / full * TAU;
            [a.cos() as f32, a.sin() as f32]
        })
        .collect();
    if r.pos != bytes.len() {
        return Err(corrupt(
            "stream end",
            format!("{} trailing bytes", bytes.len() - r.pos),
            "none",
        ));
    }
    VdimEncoding::from_parts(n, reference, directions, distance, delta)
}

/// Stores a Flat-BTF mask (views × M × M bits) as one 1-bit grayscale PNG of M × (V·M), view
/// v in rows vM..(v+1)M: the side information a decoder needs to re-fill the holes of a
/// decoded Flat-BTF. Layout: magic `FMSK`, V (u32), M (u32), PNG block.
pub fn store_mask(mask: &btf_core::Mask) -> Vec<u8> {
    let (v, m) = (mask.views(), mask.cols());
    let mut out = Vec::new();
    out.extend_from_slice(b"FMSK");
    out.extend_from_slice(&(v as u32).to_le_bytes());
    out.extend_from_slice(&(m as u32).to_le_bytes());
    let row_bytes = m.div_ceil(8);
    let mut bits = vec![0u8; row_bytes * v * m];
    for vi in 0..v {
        for r in 0..m {
            for c in 0..m {
                if mask.get(vi, r, c) {
                    bits[(vi * m + r) * row_bytes + c / 8] |= 0x80 >> (c % 8);
                }
            }
        }
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, m as u32, (v * m) as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::One);
        enc.set_compression(png::Compression::High);
        let mut w = enc.write_header().expect("PNG header into memory");
        w.write_image_data(&bits).expect("PNG data into memory");
        w.finish().expect("PNG end into memory");
    }
    block(&mut out, &png_bytes);
    out
}

/// Reads a mask written by [`store_mask`].
pub fn load_mask(bytes: &[u8]) -> Result<btf_core::Mask> {
    let mut r = Reader { b: bytes, pos: 0 };
    if r.take(4, "mask magic")? != b"FMSK" {
        return Err(corrupt("mask magic", "other bytes", "b\"FMSK\""));
    }
    let (v, m) = r.dims(
        ["mask views", "mask resolution"],
        "mask views × resolution",
        [1..=65536, 1..=8192],
    )?;
    let png_bytes = r.block("mask plane")?;
    if r.pos != bytes.len() {
        return Err(corrupt("mask stream end", "trailing bytes", "none"));
    }
    let row_bytes = m.div_ceil(8);
    let mut dec = png::Decoder::new_with_limits(
        Cursor::new(png_bytes),
        png::Limits {
            bytes: row_bytes * v * m + (1 << 20),
        },
    );
    dec.set_transformations(png::Transformations::IDENTITY);
    let mut reader = dec
        .read_info()
        .map_err(|e| corrupt("mask plane", e, "a PNG"))?;
    let info = reader.info();
    if (info.width as usize, info.height as usize, info.bit_depth) != (m, v * m, png::BitDepth::One)
    {
        return Err(corrupt(
            "mask plane",
            format!("{}x{}", info.width, info.height),
            format!("{m}x{} 1-bit", v * m),
        ));
    }
    let mut bits = vec![0u8; row_bytes * v * m];
    reader
        .next_frame(&mut bits)
        .map_err(|e| corrupt("mask plane", e, "a complete PNG"))?;
    let mut mask = btf_core::Mask::new(v, m, m, false)
        .map_err(|e| corrupt("mask shape", e, "a valid shape"))?;
    for vi in 0..v {
        for row in 0..m {
            for c in 0..m {
                if bits[(vi * m + row) * row_bytes + c / 8] & (0x80 >> (c % 8)) != 0 {
                    mask.set(vi, row, c, true);
                }
            }
        }
    }
    Ok(mask)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_round_trip() {
        let mut mask = btf_core::Mask::new(3, 13, 13, true).unwrap();
        for k in 0..40 {
            mask.set(k % 3, (k * 7) % 13, (k * 5) % 13, false);
        }
        let bytes = store_mask(&mask);
        assert_eq!(load_mask(&bytes).unwrap(), mask);
        assert!(load_mask(&bytes[..bytes.len() - 1]).is_err());
    }

    fn encoding(n: usize) -> VdimEncoding {
        // A plane at height h: R = texel centres, d = h tan θ, δ = (cos φ, sin φ).
        let h = 0.05;
        let dirs: Vec<Direction> = (0..6)
            .map(|k| Direction::from_degrees(15.0 * k as f64, 60.0 * k as f64))
            .collect();
        let reference = (0..n * n)
            .map(|t| {
                [
                    ((t % n) as f64 + 0.5) / n as f64,
                    ((t / n) as f64 + 0.5) / n as f64,
                ]
            })
            .collect();
        let mut distance = Vec::new();
        let mut delta = Vec::new();
        for d in &dirs {
            for _ in 0..n * n {
                distance.push((h * d.theta.tan()) as f32);
                delta.push([d.phi.cos() as f32, d.phi.sin() as f32]);
            }
        }
        VdimEncoding::from_parts(n, reference, dirs, distance, delta).unwrap()
    }

    #[test]
    fn round_trip_error_is_the_quantization_step() {
        let enc = encoding(16);
        let dmax = enc.distance.iter().fold(0.0f32, |a, &d| a.max(d)) as f64;
        for (reference, bits) in [
            (ReferencePrecision::U16, 12u8),
            (ReferencePrecision::F16, 16),
            (ReferencePrecision::U16, 8),
        ] {
            let bytes = store(
                &enc,
                VdimStorage {
                    reference,
                    delta_bits: bits,
                },
            )
            .unwrap();
            let back = load(&bytes).unwrap();
            let levels = f64::from((1u32 << bits) - 1);
            let mut worst = 0.0f64;
            for v in 0..enc.directions.len() {
                for t in 0..256 {
                    let (a, b) = (enc.sample(v, t), back.sample(v, t));
                    worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
                }
            }
            let r_step = match reference {
                ReferencePrecision::U16 => 1.0 / 65535.0,
                ReferencePrecision::F16 => 2f64.powi(-11),
            };
            let bound = r_step * 2f64.sqrt()
                + 0.5 * dmax / levels
                + dmax * std::f64::consts::PI / f64::from(1u32 << bits);
            assert!(worst <= bound, "{reference:?}/{bits}: {worst} > {bound}");
            assert!(worst > 0.0 || bits == 16);
        }
        // Fewer bits, fewer bytes.
        let a = store(
            &enc,
            VdimStorage {
                reference: ReferencePrecision::U16,
                delta_bits: 8,
            },
        )
        .unwrap()
        .len();
        let b = store(
            &enc,
            VdimStorage {
                reference: ReferencePrecision::U16,
                delta_bits: 16,
            },
        )
        .unwrap()
        .len();
        assert!(a < b, "{a} >= {b}");
    }

    #[test]
    fn damaged_streams_are_errors() {
        let bytes = store(&encoding(8), VdimStorage::default()).unwrap();
        for n in (0..bytes.len()).step_by(7) {
            assert!(load(&bytes[..n]).is_err(), "truncated at {n}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(load(&longer).is_err());
        for i in (0..bytes.len()).step_by(5) {
            let mut b = bytes.clone();
            b[i] ^= 0xA5;
            let _ = load(&b); // must not panic
        }
        assert!(
            store(
                &encoding(4),
                VdimStorage {
                    reference: ReferencePrecision::U16,
                    delta_bits: 7
                }
            )
            .is_err()
        );
    }
}
