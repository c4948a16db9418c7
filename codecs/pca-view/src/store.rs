//! Stored vectors: f32 as they are, or f16 / 8-bit integers scaled by one f32 per vector (its
//! largest magnitude), so that any finite f32 range survives and the f16 values lie in [−1, 1]
//! (the integers in −127..=127).

use crate::model::LinearModel;
use crate::params::Precision;
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::transform::Transform;
use btf_codec::{CodecError, Result};

/// The scale of a vector stored in f16 or q8: its largest magnitude, or 1 for a zero or
/// non-finite vector.
fn vector_scale(xs: &[f32]) -> f32 {
    let max = xs.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    if max > 0.0 && max.is_finite() {
        max
    } else {
        1.0
    }
}

/// Writes `xs` in `precision`.
pub fn write_vector(w: &mut ByteWriter, xs: &[f32], precision: Precision) {
    match precision {
        Precision::F32 => w.f32s(xs),
        Precision::F16 => {
            let scale = vector_scale(xs);
            w.f32(scale);
            let scaled: Vec<f32> = xs.iter().map(|&x| (x / scale).clamp(-1.0, 1.0)).collect();
            w.f16s(&scaled);
        }
        Precision::Q8 => {
            let scale = vector_scale(xs);
            w.f32(scale);
            let q: Vec<u8> = xs
                .iter()
                .map(|&x| ((x / scale * 127.0).round().clamp(-127.0, 127.0) as i8) as u8)
                .collect();
            w.bytes(&q);
        }
    }
}

/// Writes a PCA model over `views` blocks of `d` columns (pca-global's model, each lpca
/// cluster): the mean per view, the `k` basis rows per (component, view), then the `k` weight
/// columns.
pub fn write_view_blocks(
    w: &mut ByteWriter,
    model: &LinearModel,
    (views, d): (usize, usize),
    precision: Precision,
) {
    let LinearModel {
        mean,
        basis,
        weights,
    } = model;
    let k = model.components();
    for v in 0..views {
        write_vector(w, &mean[v * d..(v + 1) * d], precision.of_means());
    }
    let mut part = vec![0.0f32; d];
    for q in 0..k {
        for v in 0..views {
            for (j, x) in part.iter_mut().enumerate() {
                *x = basis[(q, v * d + j)];
            }
            write_vector(w, &part, precision);
        }
    }
    for q in 0..k {
        write_vector(w, weights.col_as_slice(q), precision);
    }
}

/// Format byte of a payload whose precision tag is followed by a [`Transform`] tag. A payload
/// in `linear` keeps its codec's format 1 and no transform byte, so its stream is the one the
/// codec wrote before transforms existed.
pub const FORMAT_TRANSFORM: u8 = 2;

/// Writes the bytes that open a PCA payload: `format` and the precision tag for `linear`,
/// else [`FORMAT_TRANSFORM`], the precision tag and the transform tag.
pub fn write_header(w: &mut ByteWriter, format: u8, precision: Precision, transform: Transform) {
    if transform == Transform::Linear {
        w.u8(format);
        w.u8(precision.tag());
    } else {
        w.u8(FORMAT_TRANSFORM);
        w.u8(precision.tag());
        w.u8(transform.tag());
    }
}

/// Reads what [`write_header`] wrote: `format` (then `linear`) or [`FORMAT_TRANSFORM`] (then
/// the transform tag). `what` names the format, precision and transform fields in errors.
/// Returns the precision, the transform and the header's length in bytes.
pub fn read_header(
    r: &mut ByteReader<'_>,
    format: u8,
    what: [&'static str; 3],
) -> Result<(Precision, Transform, usize)> {
    let found = r.u8(what[0])?;
    if found != format && found != FORMAT_TRANSFORM {
        return Err(CodecError::corrupt(
            what[0],
            found,
            format!("{format} or {FORMAT_TRANSFORM}"),
        ));
    }
    let tag = r.u8(what[1])?;
    let precision = Precision::from_tag(tag)
        .ok_or_else(|| CodecError::corrupt(what[1], tag, "0 (f32), 1 (f16) or 2 (q8)"))?;
    if found == format {
        return Ok((precision, Transform::Linear, 2));
    }
    let tag = r.u8(what[2])?;
    let transform = Transform::from_tag(tag)
        .filter(|&t| t != Transform::Linear)
        .ok_or_else(|| CodecError::corrupt(what[2], tag, "1 (sqrt) or 2 (cbrt)"))?;
    Ok((precision, transform, 3))
}

/// `Ok` when exactly `expected` payload bytes remain after a header of `header` bytes, else a
/// corrupt-stream error `what` giving both lengths with the header counted, then `detail`
/// (`format_args!("for {shape:?} with {k} components")`).
pub fn check_payload_length(
    r: &ByteReader<'_>,
    what: &'static str,
    header: usize,
    expected: usize,
    detail: impl std::fmt::Display,
) -> Result<()> {
    if r.remaining() == expected {
        return Ok(());
    }
    Err(CodecError::corrupt(
        what,
        r.remaining().saturating_add(header),
        format!("{} {detail}", expected.saturating_add(header)),
    ))
}

/// Reads `n` values written by [`write_vector`] (lengths checked before allocating; the scale
/// must be finite and non-negative). Every value returned is finite: the reader rejects
/// non-finite f32 and f16 values, and a scale that overflows them is an error.
pub fn read_vector(
    r: &mut ByteReader<'_>,
    n: usize,
    precision: Precision,
    what: &'static str,
) -> Result<Vec<f32>> {
    if precision == Precision::F32 {
        return r.f32s(n, what);
    }
    let scale = r.f32(what)?;
    if scale < 0.0 {
        return Err(CodecError::corrupt(what, scale, "a non-negative scale"));
    }
    let v = if precision == Precision::Q8 {
        // The writer emits -127..=127; a -128 from elsewhere decodes as -127, within the scale.
        // q / 127 first, so ±127 decode to ±scale exactly (a constant vector is exact).
        (r.take(n, what)?.iter())
            .map(|&b| f32::from((b as i8).max(-127)) / 127.0 * scale)
            .collect()
    } else {
        let mut v = r.f16s(n, what)?;
        for x in &mut v {
            *x *= scale;
        }
        v
    };
    if v.iter().any(|x| !x.is_finite()) {
        return Err(CodecError::corrupt(
            what,
            "an overflowing scale",
            "finite values",
        ));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f16_vectors_keep_any_range_to_half_precision() {
        for xs in [
            vec![1e4f32, -3e5, 7.0],
            vec![1e-7, -2e-7, 0.0],
            vec![0.0; 3],
        ] {
            let mut w = ByteWriter::new();
            write_vector(&mut w, &xs, Precision::F16);
            let b = w.into_bytes();
            assert_eq!(b.len(), Precision::F16.vector_bytes(3));
            let mut r = ByteReader::new(&b);
            let back = read_vector(&mut r, 3, Precision::F16, "v").unwrap();
            let max = xs.iter().fold(0.0f32, |m, x| m.max(x.abs()));
            for (a, b) in xs.iter().zip(&back) {
                assert!((a - b).abs() <= max * 4.9e-4, "{a} vs {b}");
            }
            r.finish("v").unwrap();
        }
    }

    #[test]
    fn q8_vectors_round_to_the_nearest_of_255_levels() {
        let xs = vec![0.3f32, -1.0, 0.5, 0.0, 1e-3, -0.999];
        let mut w = ByteWriter::new();
        write_vector(&mut w, &xs, Precision::Q8);
        let b = w.into_bytes();
        assert_eq!(b.len(), Precision::Q8.vector_bytes(xs.len()));
        let mut r = ByteReader::new(&b);
        let back = read_vector(&mut r, xs.len(), Precision::Q8, "v").unwrap();
        r.finish("v").unwrap();
        // scale 1: the step is 1/127, the error at most half of it; ±max exactly.
        for (a, b) in xs.iter().zip(&back) {
            assert!((a - b).abs() <= 0.5 / 127.0 + 1e-7, "{a} vs {b}");
        }
        assert_eq!(back[1], -1.0);
        assert_eq!(back[3], 0.0);
        // A large range scales with its largest magnitude; -128 reads as -127.
        let mut w = ByteWriter::new();
        w.f32(254.0);
        w.bytes(&[0x80, 0x7f, 0x01]);
        let b = w.into_bytes();
        let back = read_vector(&mut ByteReader::new(&b), 3, Precision::Q8, "v").unwrap();
        assert_eq!(back, vec![-254.0, 254.0, 2.0]);
        // A truncated vector is an error.
        assert!(read_vector(&mut ByteReader::new(&b[..5]), 3, Precision::Q8, "v").is_err());
    }
}
