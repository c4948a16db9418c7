//! Image I/O of slices and maps: linear EXR and sRGB 8-bit PNG (DESIGN §3 "Exchange files").
//!
//! Every file stores row 0 first (`Image::data[0..width]` is the first line of the file).
//! Writes are atomic: the file is written to `PATH.tmp` (the full name with `.tmp` appended)
//! and renamed onto `PATH`, so a reader never sees a partial file.

use crate::color::{srgb_decode, srgb_encode};
use crate::tensor::Image;
use std::path::{Path, PathBuf};

/// Boxed error of an underlying codec or file operation.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Error of an image read or write; always names the file.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// Writing (or renaming into place) failed.
    #[error("cannot write {kind} image {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// "EXR", "PNG" or "NPY".
        kind: &'static str,
        /// The cause.
        source: BoxError,
    },
    /// Reading or decoding failed.
    #[error("cannot read {kind} image {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// "EXR", "PNG" or "NPY".
        kind: &'static str,
        /// The cause.
        source: BoxError,
    },
    /// The data handed to a write function does not match its size.
    #[error("cannot write {}: {reason}", path.display())]
    InvalidData {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// `path` with `.tmp` appended to its file name.
fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// Runs `write` on the temporary path, then renames it onto `path`.
fn atomic_write(
    path: &Path,
    kind: &'static str,
    write: impl FnOnce(&Path) -> Result<(), BoxError>,
) -> Result<(), IoError> {
    let tmp = tmp_path(path);
    let err = |source: BoxError| IoError::Write {
        path: path.to_path_buf(),
        kind,
        source,
    };
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(Box::new(e))
    })
}

fn check_image(path: &Path, img: &Image) -> Result<(), IoError> {
    img.validate().map_err(|e| IoError::InvalidData {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

fn png_dims(path: &Path, w: usize, h: usize, len: usize) -> Result<(u32, u32), IoError> {
    let invalid = |reason: String| IoError::InvalidData {
        path: path.to_path_buf(),
        reason,
    };
    if w == 0 || h == 0 || w.checked_mul(h) != Some(len) {
        return Err(invalid(format!(
            "{len} pixels given for a {w} × {h} image (expected {})",
            w * h
        )));
    }
    match (u32::try_from(w), u32::try_from(h)) {
        (Ok(a), Ok(b)) => Ok((a, b)),
        _ => Err(invalid(format!(
            "size {w} × {h} exceeds the PNG limit (expected at most {} per side)",
            u32::MAX
        ))),
    }
}

/// Writes a C-order little-endian f32 array of `shape` as a NumPy `.npy` file (format 1.0),
/// atomically: `value(i)` is element `i` in row-major order. For handing matrices to the
/// Python anchors in `scripts/` (`numpy.load` reads it as is).
pub fn write_npy_f32(
    path: impl AsRef<Path>,
    shape: &[usize],
    value: impl Fn(usize) -> f32,
) -> Result<(), IoError> {
    use std::io::Write;
    let path = path.as_ref();
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let tuple = match dims.len() {
        1 => format!("{},", dims[0]),
        _ => dims.join(", "),
    };
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({tuple}), }}");
    let mut header = dict.into_bytes();
    // Magic (6) + version (2) + length (2) + header + newline, padded to 64 bytes.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(b' ');
    }
    header.push(b'\n');
    let Ok(header_len) = u16::try_from(header.len()) else {
        return Err(IoError::InvalidData {
            path: path.to_path_buf(),
            reason: format!(
                "{} dimensions give a header too long for .npy 1.0",
                shape.len()
            ),
        });
    };
    let count: usize = shape.iter().product();
    atomic_write(path, "NPY", |tmp| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(tmp)?);
        f.write_all(b"\x93NUMPY\x01\x00")?;
        f.write_all(&header_len.to_le_bytes())?;
        f.write_all(&header)?;
        for i in 0..count {
            f.write_all(&value(i).to_le_bytes())?;
        }
        f.flush()?;
        Ok(())
    })
}

/// Writes a linear RGB image as a 32-bit float EXR (lossless), row 0 first.
pub fn write_exr_rgb(path: impl AsRef<Path>, img: &Image) -> Result<(), IoError> {
    let path = path.as_ref();
    check_image(path, img)?;
    atomic_write(path, "EXR", |tmp| {
        exr::prelude::write_rgb_file(tmp, img.width, img.height, |x, y| {
            let p = img.data[y * img.width + x];
            (p[0], p[1], p[2])
        })
        .map_err(|e| Box::new(e) as BoxError)
    })
}

/// Reads the first RGB(A) layer of an EXR file as a linear image (alpha ignored), row 0 first.
pub fn read_exr_rgb(path: impl AsRef<Path>) -> Result<Image, IoError> {
    let path = path.as_ref();
    let read = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| Image {
            width: res.width(),
            height: res.height(),
            data: vec![[0.0; 3]; res.width() * res.height()],
        },
        |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width;
            img.data[pos.y() * w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| IoError::Read {
        path: path.to_path_buf(),
        kind: "EXR",
        source: Box::new(e),
    })?;
    Ok(read.layer_data.channel_data.pixels)
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    bytes: &[u8],
    color: image::ExtendedColorType,
) -> Result<(), IoError> {
    use image::ImageEncoder;
    atomic_write(path, "PNG", |tmp| {
        let file = std::fs::File::create(tmp)?;
        let mut writer = std::io::BufWriter::new(file);
        image::codecs::png::PngEncoder::new(&mut writer).write_image(bytes, w, h, color)?;
        std::io::Write::flush(&mut writer)?;
        Ok(())
    })
}

/// Quantizes a linear value to an sRGB-encoded byte: clamped to [0, 1], NaN → 0.
pub fn linear_to_srgb8(x: f32) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    (srgb_encode(x) * 255.0).round().clamp(0.0, 255.0) as u8
}

/// Writes a linear RGB image as an 8-bit sRGB-encoded PNG (values clamped to [0, 1], NaN → 0).
pub fn write_png_srgb(path: impl AsRef<Path>, img: &Image) -> Result<(), IoError> {
    let path = path.as_ref();
    check_image(path, img)?;
    let (w, h) = png_dims(path, img.width, img.height, img.data.len())?;
    let bytes: Vec<u8> = img
        .data
        .iter()
        .flat_map(|p| p.map(linear_to_srgb8))
        .collect();
    write_png(path, w, h, &bytes, image::ExtendedColorType::Rgb8)
}

/// Writes an 8-bit grey PNG (`pixels.len() == width · height`, row 0 first).
pub fn write_png_gray(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    pixels: &[u8],
) -> Result<(), IoError> {
    let path = path.as_ref();
    let (w, h) = png_dims(path, width, height, pixels.len())?;
    write_png(path, w, h, pixels, image::ExtendedColorType::L8)
}

/// Writes an 8-bit RGB PNG of already-encoded bytes (`pixels.len() == width · height`).
pub fn write_png_rgb8(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    pixels: &[[u8; 3]],
) -> Result<(), IoError> {
    let path = path.as_ref();
    let (w, h) = png_dims(path, width, height, pixels.len())?;
    let bytes: Vec<u8> = pixels.iter().flatten().copied().collect();
    write_png(path, w, h, &bytes, image::ExtendedColorType::Rgb8)
}

/// Reads a PNG (any bit depth and colour type; alpha ignored) as sRGB-encoded and returns it
/// decoded to linear RGB, row 0 first.
pub fn read_png_srgb(path: impl AsRef<Path>) -> Result<Image, IoError> {
    let path = path.as_ref();
    let err = |source: BoxError| IoError::Read {
        path: path.to_path_buf(),
        kind: "PNG",
        source,
    };
    let reader = image::ImageReader::open(path).map_err(|e| err(Box::new(e)))?;
    let mut reader = reader.with_guessed_format().map_err(|e| err(Box::new(e)))?;
    reader.set_format(image::ImageFormat::Png);
    let decoded = reader.decode().map_err(|e| err(Box::new(e)))?.into_rgb32f();
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let data = decoded.pixels().map(|p| p.0.map(srgb_decode)).collect();
    Ok(Image {
        width: w,
        height: h,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory under the system temp dir, unique per process and test.
    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("btf-core-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn gradient(w: usize, h: usize) -> Image {
        let data = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                [
                    x / w as f32,
                    y / h as f32,
                    (x * 0.37 + y * 0.11).sin().abs(),
                ]
            })
            .collect();
        Image::from_data(w, h, data).unwrap()
    }

    #[test]
    fn npy_header_is_aligned_and_values_follow_in_order() {
        let dir = temp_dir("npy");
        let p = dir.join("x.npy");
        write_npy_f32(&p, &[2, 3], |i| i as f32 * 0.5).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(header.contains("'shape': (2, 3)"), "{header}");
        assert!(header.ends_with('\n'));
        let data: Vec<f32> = bytes[10 + len..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(data, vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5]);
        // A 1-d shape is the tuple "(n,)".
        write_npy_f32(&p, &[4], |_| 1.0).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert!(String::from_utf8_lossy(&bytes).contains("'shape': (4,)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = temp_dir("exr");
        let mut img = gradient(7, 5);
        img.data[0] = [1e-30, -2.5, 1234.5678]; // HDR and negative values survive
        let p = dir.join("slice.exr");
        write_exr_rgb(&p, &img).unwrap();
        assert!(!tmp_path(&p).exists(), "temporary file left behind");
        let back = read_exr_rgb(&p).unwrap();
        assert_eq!(back, img);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_round_trip_within_one_step() {
        let dir = temp_dir("png");
        let img = gradient(9, 4);
        let p = dir.join("slice.png");
        write_png_srgb(&p, &img).unwrap();
        let back = read_png_srgb(&p).unwrap();
        assert_eq!((back.width, back.height), (9, 4));
        for (a, b) in img.data.iter().zip(&back.data) {
            for k in 0..3 {
                let step = (srgb_encode(a[k]) - srgb_encode(b[k])).abs() * 255.0;
                assert!(step <= 0.5 + 1e-3, "{a:?} vs {b:?}: {step} steps");
            }
        }
        // row 0 first: the top-left pixel of the file is data[0]
        assert_eq!(back.data[0][1], 0.0);
        assert!(back.data[9 * 3][1] > 0.5);
        // clamping and NaN
        let hostile = Image::from_data(2, 1, vec![[f32::NAN, -1.0, 7.0], [0.5, 0.5, 0.5]]).unwrap();
        let q = dir.join("hostile.png");
        write_png_srgb(&q, &hostile).unwrap();
        let back = read_png_srgb(&q).unwrap();
        assert_eq!(back.data[0], [0.0, 0.0, 1.0]);
        // grey and rgb8
        let g = dir.join("gray.png");
        write_png_gray(&g, 3, 2, &[0, 50, 100, 150, 200, 255]).unwrap();
        let back = read_png_srgb(&g).unwrap();
        assert!((srgb_encode(back.data[4][0]) * 255.0 - 200.0).abs() < 0.01);
        let c = dir.join("rgb8.png");
        write_png_rgb8(&c, 1, 2, &[[255, 0, 10], [1, 2, 3]]).unwrap();
        let back = read_png_srgb(&c).unwrap();
        assert!((srgb_encode(back.data[0][2]) * 255.0 - 10.0).abs() < 0.01);
        assert!(!tmp_path(&c).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_name_the_path() {
        let dir = temp_dir("errors");
        let missing = dir.join("does-not-exist.exr");
        let e = read_exr_rgb(&missing).unwrap_err();
        assert!(matches!(e, IoError::Read { .. }));
        assert!(e.to_string().contains("does-not-exist.exr"), "{e}");
        let e = read_png_srgb(dir.join("nope.png")).unwrap_err();
        assert!(e.to_string().contains("nope.png"), "{e}");
        let e = write_png_gray(dir.join("bad.png"), 3, 3, &[0; 8]).unwrap_err();
        assert!(
            matches!(e, IoError::InvalidData { .. }) && e.to_string().contains("bad.png"),
            "{e}"
        );
        let bad = Image {
            width: 2,
            height: 2,
            data: vec![[0.0; 3]; 3],
        };
        assert!(matches!(
            write_exr_rgb(dir.join("bad.exr"), &bad),
            Err(IoError::InvalidData { .. })
        ));
        let e = write_exr_rgb(dir.join("no-such-dir").join("x.exr"), &gradient(2, 2)).unwrap_err();
        assert!(
            matches!(e, IoError::Write { .. }) && e.to_string().contains("x.exr"),
            "{e}"
        );
        // a corrupt file is a read error, not a panic
        let corrupt = dir.join("corrupt.png");
        std::fs::write(&corrupt, b"not a png").unwrap();
        assert!(matches!(read_png_srgb(&corrupt), Err(IoError::Read { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
