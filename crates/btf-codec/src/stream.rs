//! Byte streams: a little-endian [`ByteWriter`] / bounds-checked [`ByteReader`] pair for payloads,
//! and the container every codec stream is wrapped in.
//!
//! # Container (version 1, little endian)
//!
//! | bytes | field |
//! | --- | --- |
//! | 4 | magic `FBTC` |
//! | 2 | container version (1) |
//! | 1 + n | codec name length n (1..=64), then its ASCII name |
//! | 4 × 4 | shape: views, lights, rows, cols (u32 each) |
//! | 8 | payload length (u64) |
//! | 4 | CRC-32 (IEEE) of the header bytes before it and the payload |
//! | … | payload (the codec's own format) |
//!
//! The size of an encoded BTF is the length of the whole container, header included.
//! Architecture invariant: a reader never indexes past its buffer and never allocates more than
//! the bytes it has been given justify; every failure is a [`CodecError`], never a panic.

use crate::error::{CodecError, Result};
use btf_core::{BtfShape, Direction};
use half::f16;

/// Magic bytes at the start of every stream.
pub const MAGIC: [u8; 4] = *b"FBTC";
/// Container version written and accepted.
pub const VERSION: u16 = 1;
/// Longest codec name.
pub const MAX_NAME: usize = 64;
/// Largest dimension of a shape accepted from a stream.
pub const MAX_DIM: u32 = 1 << 16;

/// A growable little-endian byte buffer.
#[derive(Debug, Default, Clone)]
pub struct ByteWriter {
    bytes: Vec<u8>,
}

impl ByteWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }
    /// Bytes written so far.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }
    /// Whether nothing was written.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }
    /// The bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
    /// Appends raw bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.bytes.extend_from_slice(b);
    }
    /// Appends a u8.
    pub fn u8(&mut self, x: u8) {
        self.bytes.push(x);
    }
    /// Appends a u16.
    pub fn u16(&mut self, x: u16) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends a u32.
    pub fn u32(&mut self, x: u32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends a u64.
    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends an f32.
    pub fn f32(&mut self, x: f32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends f32 values.
    pub fn f32s(&mut self, xs: &[f32]) {
        self.bytes.reserve(4 * xs.len());
        for &x in xs {
            self.f32(x);
        }
    }
    /// Appends directions as (θ, φ) f32 pairs in radians, read back by
    /// [`ByteReader::directions`].
    pub fn directions(&mut self, ds: &[Direction]) {
        for d in ds {
            self.f32(d.theta as f32);
            self.f32(d.phi as f32);
        }
    }
    /// Appends values rounded to f16.
    pub fn f16s(&mut self, xs: &[f32]) {
        self.bytes.reserve(2 * xs.len());
        for &x in xs {
            self.u16(f16::from_f32(x).to_bits());
        }
    }
    /// Appends a length-prefixed (u32) byte block.
    pub fn block(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.bytes(b);
    }
}

/// A bounds-checked little-endian reader over a byte slice.
#[derive(Debug, Clone)]
pub struct ByteReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> ByteReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }
    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
    /// The next `n` bytes, or [`CodecError::Truncated`] naming `what`.
    pub fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8]> {
        if n > self.remaining() {
            return Err(CodecError::Truncated {
                what,
                needed: n,
                available: self.remaining(),
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N]> {
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    /// A u8.
    pub fn u8(&mut self, what: &'static str) -> Result<u8> {
        Ok(self.array::<1>(what)?[0])
    }
    /// A u16.
    pub fn u16(&mut self, what: &'static str) -> Result<u16> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }
    /// A u32.
    pub fn u32(&mut self, what: &'static str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    /// A u64.
    pub fn u64(&mut self, what: &'static str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }
    /// A u32 that must lie in `range` (a count or an index read from the stream).
    pub fn u32_in(
        &mut self,
        what: &'static str,
        range: std::ops::RangeInclusive<u32>,
    ) -> Result<u32> {
        let x = self.u32(what)?;
        if !range.contains(&x) {
            return Err(CodecError::corrupt(
                what,
                x,
                format!("{}..={}", range.start(), range.end()),
            ));
        }
        Ok(x)
    }
    /// A u8 tag that picks one of `choices` (tag i: `choices[i]`); `expected` says which tags
    /// exist, for the error.
    pub fn choice<T: Copy>(
        &mut self,
        what: &'static str,
        choices: &[T],
        expected: &str,
    ) -> Result<T> {
        let x = self.u8(what)?;
        match choices.get(usize::from(x)) {
            Some(&c) => Ok(c),
            None => Err(CodecError::corrupt(what, x, expected)),
        }
    }
    /// An f32 that must be finite.
    pub fn f32(&mut self, what: &'static str) -> Result<f32> {
        let x = f32::from_le_bytes(self.array(what)?);
        if !x.is_finite() {
            return Err(CodecError::corrupt(what, x, "a finite number"));
        }
        Ok(x)
    }
    /// `n` finite f32 values (the length is checked before anything is allocated).
    pub fn f32s(&mut self, n: usize, what: &'static str) -> Result<Vec<f32>> {
        self.finite_values::<4>(n, what, f32::from_le_bytes)
    }
    /// `n` directions written by [`ByteWriter::directions`] (finite angles).
    pub fn directions(&mut self, n: usize, what: &'static str) -> Result<Vec<Direction>> {
        let a = self.f32s(n.saturating_mul(2), what)?;
        Ok(a.chunks_exact(2)
            .map(|p| Direction {
                theta: f64::from(p[0]),
                phi: f64::from(p[1]),
            })
            .collect())
    }
    /// `n` finite f16 values, widened to f32.
    pub fn f16s(&mut self, n: usize, what: &'static str) -> Result<Vec<f32>> {
        self.finite_values::<2>(n, what, |b| f16::from_le_bytes(b).to_f32())
    }
    /// `n` values of `B` bytes each, converted by `value`, all of which must be finite.
    fn finite_values<const B: usize>(
        &mut self,
        n: usize,
        what: &'static str,
        value: impl Fn([u8; B]) -> f32,
    ) -> Result<Vec<f32>> {
        let bytes = self.take(n.saturating_mul(B), what)?;
        let v: Vec<f32> = bytes
            .chunks_exact(B)
            .map(|c| value(c.try_into().expect("chunks of B bytes")))
            .collect();
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(CodecError::corrupt(what, x, "finite numbers"));
        }
        Ok(v)
    }
    /// A length-prefixed (u32) byte block.
    pub fn block(&mut self, what: &'static str) -> Result<&'a [u8]> {
        let n = self.u32(what)? as usize;
        self.take(n, what)
    }
    /// Checks that every byte was read.
    pub fn finish(&self, what: &'static str) -> Result<()> {
        if self.remaining() != 0 {
            return Err(CodecError::corrupt(
                what,
                format!("{} trailing bytes", self.remaining()),
                "the end of the stream",
            ));
        }
        Ok(())
    }
}

/// The slicing-by-8 tables of CRC-32 (reflected polynomial 0xEDB88320): `T[0]` the bytewise
/// table, `T[k][i]` the CRC of byte i followed by k zero bytes.
const fn crc_tables() -> [[u32; 256]; 8] {
    let mut t = [[0u32; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut k = 1;
    while k < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[k - 1][i];
            t[k][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        k += 1;
    }
    t
}

static CRC_TABLES: [[u32; 256]; 8] = crc_tables();

/// CRC-32 (IEEE 802.3, as in PNG and zip) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32_parts(&[bytes])
}

/// CRC-32 of the concatenation of `parts`: slicing by 8 (eight table lookups per 8 bytes,
/// independent of one another, instead of one dependent lookup per byte; 4.3× the bytewise
/// speed, BENCHMARKS.md), the tail of each part bytewise.
pub fn crc32_parts(parts: &[&[u8]]) -> u32 {
    let t = &CRC_TABLES;
    let mut c = 0xFFFF_FFFFu32;
    for part in parts {
        let (words, tail) = part.as_chunks::<8>();
        for w in words {
            let lo = c ^ u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
            let hi = u32::from_le_bytes([w[4], w[5], w[6], w[7]]);
            let byte = |x: u32, s: u32| ((x >> s) & 0xFF) as usize;
            c = t[7][byte(lo, 0)]
                ^ t[6][byte(lo, 8)]
                ^ t[5][byte(lo, 16)]
                ^ t[4][byte(lo, 24)]
                ^ t[3][byte(hi, 0)]
                ^ t[2][byte(hi, 8)]
                ^ t[1][byte(hi, 16)]
                ^ t[0][byte(hi, 24)];
        }
        for &b in tail {
            c = t[0][((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
        }
    }
    c ^ 0xFFFF_FFFF
}

/// The header of a container.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The codec that wrote the payload.
    pub codec: String,
    /// The shape of the encoded BTF.
    pub shape: BtfShape,
}

/// Wraps `payload` into a container.
pub fn write_container(codec: &str, shape: BtfShape, payload: &[u8]) -> Vec<u8> {
    assert!(
        !codec.is_empty() && codec.len() <= MAX_NAME && codec.is_ascii(),
        "codec names are 1..=64 ASCII bytes"
    );
    let mut w = ByteWriter::new();
    w.bytes(&MAGIC);
    w.u16(VERSION);
    w.u8(codec.len() as u8);
    w.bytes(codec.as_bytes());
    for d in [shape.views, shape.lights, shape.rows, shape.cols] {
        w.u32(d as u32);
    }
    w.u64(payload.len() as u64);
    let crc = crc32_parts(&[w.bytes.as_slice(), payload]);
    w.u32(crc);
    w.bytes(payload);
    w.into_bytes()
}

/// Reads a container: its header and its payload, checksum verified.
pub fn read_container(stream: &[u8]) -> Result<(Header, &[u8])> {
    let mut r = ByteReader::new(stream);
    let magic = r.take(4, "magic")?;
    if magic != MAGIC {
        return Err(CodecError::corrupt(
            "magic",
            format!("{magic:?}"),
            "b\"FBTC\"",
        ));
    }
    let version = r.u16("container version")?;
    if version != VERSION {
        return Err(CodecError::corrupt("container version", version, VERSION));
    }
    let n = r.u8("codec name length")? as usize;
    if n == 0 || n > MAX_NAME {
        return Err(CodecError::corrupt("codec name length", n, "1..=64"));
    }
    let name = r.take(n, "codec name")?;
    let codec = std::str::from_utf8(name)
        .ok()
        .filter(|s| s.is_ascii())
        .ok_or_else(|| CodecError::corrupt("codec name", format!("{name:?}"), "ASCII"))?
        .to_string();
    let mut dims = [0usize; 4];
    for (d, what) in dims.iter_mut().zip(["views", "lights", "rows", "cols"]) {
        let _ = what;
        *d = r.u32_in("shape dimension", 1..=MAX_DIM)? as usize;
    }
    let shape = BtfShape::new(dims[0], dims[1], dims[2], dims[3])?;
    let len = r.u64("payload length")?;
    let header_bytes = &stream[..r.pos];
    let crc = r.u32("checksum")?;
    if len != r.remaining() as u64 {
        return Err(CodecError::corrupt(
            "payload length",
            len,
            format!("{} (the bytes after the header)", r.remaining()),
        ));
    }
    let payload = r.take(len as usize, "payload")?;
    let found = crc32_parts(&[header_bytes, payload]);
    if found != crc {
        return Err(CodecError::Checksum {
            expected: crc,
            found,
        });
    }
    Ok((Header { codec, shape }, payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_published_check_value() {
        // The CRC-32/ISO-HDLC check value of "123456789".
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        // Slicing by 8 against the bitwise definition, over every length and split of a
        // pseudo-random buffer.
        let bitwise = |bytes: &[u8]| {
            let mut c = 0xFFFF_FFFFu32;
            for &b in bytes {
                c ^= u32::from(b);
                for _ in 0..8 {
                    c = if c & 1 != 0 {
                        0xEDB8_8320 ^ (c >> 1)
                    } else {
                        c >> 1
                    };
                }
            }
            c ^ 0xFFFF_FFFF
        };
        let mut x = 0x9E37_79B9u32;
        let data: Vec<u8> = (0..67)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (x >> 24) as u8
            })
            .collect();
        for len in 0..data.len() {
            let want = bitwise(&data[..len]);
            assert_eq!(crc32(&data[..len]), want, "length {len}");
            for split in 0..=len {
                let parts = [&data[..split], &data[split..len]];
                assert_eq!(crc32_parts(&parts), want, "length {len}, split {split}");
            }
        }
    }

    #[test]
    fn container_round_trips_and_rejects_damage() {
        let shape = BtfShape::new(2, 3, 4, 5).unwrap();
        let s = write_container("raw", shape, &[1, 2, 3, 4]);
        let (h, p) = read_container(&s).unwrap();
        assert_eq!(h.codec, "raw");
        assert_eq!(h.shape, shape);
        assert_eq!(p, &[1, 2, 3, 4]);
        for n in 0..s.len() {
            assert!(read_container(&s[..n]).is_err(), "truncated at {n}");
        }
        for i in 0..s.len() {
            let mut t = s.clone();
            t[i] ^= 0x10;
            assert!(read_container(&t).is_err(), "flip at {i}");
        }
    }

    #[test]
    fn reader_checks_bounds_and_values() {
        let mut w = ByteWriter::new();
        w.f32(1.5);
        w.f32(f32::NAN);
        w.u32(7);
        let b = w.into_bytes();
        let mut r = ByteReader::new(&b);
        assert_eq!(r.f32("a").unwrap(), 1.5);
        assert!(matches!(
            r.f32("b"),
            Err(CodecError::Corrupt { what: "b", .. })
        ));
        assert!(r.u32_in("k", 1..=5).is_err());
        let e = r.take(1, "tail").unwrap_err();
        assert_eq!(
            e.to_string(),
            "corrupt stream: truncated while reading tail (1 bytes needed, 0 left)"
        );
        let mut r = ByteReader::new(&b);
        assert!(r.f32s(usize::MAX, "huge").is_err());
        assert!(r.finish("x").is_err());
    }
}
