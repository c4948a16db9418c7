//! BTF / Flat-BTF containers, images and masks (DESIGN §3 index order).
//!
//! Index order everywhere: view-major, then light, then row, then column; RGB interleaved.
//! Every accessor takes its indices in that order ([`Btf::get`]`(v, l, r, c)`,
//! [`Mask::get`]`(v, r, c)`, [`Image::get`]`(r, c)`, [`ImageMask::get`]`(r, c)`).
//! A texel `(v, l, r, c)` of a [`Btf`] of shape [`BtfShape`] is texel number
//! [`BtfShape::index`]`(v, l, r, c) = ((v·lights + l)·rows + r)·cols + c`, its red value is at
//! `3 · index`, green at `3 · index + 1`, blue at `3 · index + 2`.
//!
//! Undefined values are carried by an explicit [`Mask`] (one bit per view, row, column: the
//! visibility of a Flat-BTF texel depends on the view only), never by NaN. One view of a
//! [`Mask`] is an [`ImageMask`] (same bit order); where a caller holds one `bool` per texel
//! (row-major), [`ImageMask::from_bools`] / [`ImageMask::to_bools`] and
//! [`Mask::set_view_bools`] / [`Mask::view_bools`] convert without a detour.

use std::borrow::Cow;
use std::ops::Range;

use half::f16;
use half::slice::HalfFloatSliceExt;
use rayon::prelude::*;

/// Converts `src` to f32 into `out` (exact), 8 values at a time with the processor's F16C
/// instructions where it has them, in parallel (rayon) over slices longer than 2¹⁷ values.
/// The one f16 → f32 path of hot loops: `half`'s per-value `to_f32` dispatches on the CPU
/// at every call. Panics when the lengths differ.
pub fn f16_to_f32(src: &[f16], out: &mut [f32]) {
    const PART: usize = 1 << 16;
    assert_eq!(src.len(), out.len(), "f16_to_f32: lengths differ");
    if src.len() <= 2 * PART {
        src.convert_to_f32_slice(out);
    } else {
        out.par_chunks_mut(PART)
            .zip(src.par_chunks(PART))
            .for_each(|(o, s)| s.convert_to_f32_slice(o));
    }
}

/// Linear RGB triple (sRGB primaries, D65 white): one texel of every image and tensor.
pub type Rgb = [f32; 3];

/// Error of a constructor or of an operation given data of the wrong size: names the thing,
/// the value found and the value expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShapeError {
    /// A dimension is zero (or the product overflows `usize`).
    #[error(
        "invalid {what}: {dims} (expected every dimension >= 1 and a total that fits in memory)"
    )]
    InvalidDims {
        /// Which container.
        what: &'static str,
        /// The dimensions given.
        dims: String,
    },
    /// A buffer has the wrong length.
    #[error("{what} has {found} elements (expected {expected})")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The length the shape requires.
        expected: usize,
    },
    /// Two containers do not fit together.
    #[error("{what}: found {found} (expected {expected})")]
    Mismatch {
        /// What is compared.
        what: &'static str,
        /// What was given.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// An index is out of range.
    #[error("{what} index {index} out of range (expected 0..{len})")]
    OutOfRange {
        /// Which index.
        what: &'static str,
        /// The index given.
        index: usize,
        /// The number of valid indices.
        len: usize,
    },
}

/// Product of dimensions, `None` on zero or overflow.
fn checked_product(dims: &[usize]) -> Option<usize> {
    dims.iter().try_fold(
        1usize,
        |acc, &d| if d == 0 { None } else { acc.checked_mul(d) },
    )
}

/// The shape of a BTF / Flat-BTF: `views × lights × rows × cols` RGB texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BtfShape {
    /// Number of view directions.
    pub views: usize,
    /// Number of light directions.
    pub lights: usize,
    /// Number of rows (image height).
    pub rows: usize,
    /// Number of columns (image width).
    pub cols: usize,
}

impl BtfShape {
    /// A validated shape: every dimension ≥ 1 and `values()` fits in `usize`.
    pub fn new(views: usize, lights: usize, rows: usize, cols: usize) -> Result<Self, ShapeError> {
        let s = BtfShape {
            views,
            lights,
            rows,
            cols,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks every dimension ≥ 1 and that `values()` fits in `usize`.
    pub fn validate(&self) -> Result<(), ShapeError> {
        match checked_product(&[self.views, self.lights, self.rows, self.cols, 3]) {
            Some(_) => Ok(()),
            None => Err(ShapeError::InvalidDims {
                what: "BTF shape",
                dims: format!(
                    "views {} × lights {} × rows {} × cols {}",
                    self.views, self.lights, self.rows, self.cols
                ),
            }),
        }
    }

    /// Texel number of `(v, l, r, c)`: `((v·lights + l)·rows + r)·cols + c` (unchecked).
    pub fn index(&self, v: usize, l: usize, r: usize, c: usize) -> usize {
        ((v * self.lights + l) * self.rows + r) * self.cols + c
    }

    /// Texel number of `(v, l, r, c)`, or an error naming the index out of range.
    pub fn checked_index(
        &self,
        v: usize,
        l: usize,
        r: usize,
        c: usize,
    ) -> Result<usize, ShapeError> {
        for (what, index, len) in [
            ("view", v, self.views),
            ("light", l, self.lights),
            ("row", r, self.rows),
            ("column", c, self.cols),
        ] {
            if index >= len {
                return Err(ShapeError::OutOfRange { what, index, len });
            }
        }
        Ok(self.index(v, l, r, c))
    }

    /// Number of RGB texels.
    pub fn texels(&self) -> usize {
        self.views * self.lights * self.rows * self.cols
    }

    /// Number of scalar values (`3 · texels()`).
    pub fn values(&self) -> usize {
        3 * self.texels()
    }

    /// Number of texels of one `(v, l)` slice (`rows · cols`).
    pub fn slice_texels(&self) -> usize {
        self.rows * self.cols
    }
}

/// An RGB image: `data[row · width + col]`, row 0 first. Used for one `(v, l)` slice or any
/// RGB map. Fields are public; functions that take an `Image` check it with
/// [`Image::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// Linear RGB texels, row-major, row 0 first.
    pub data: Vec<[f32; 3]>,
}

impl Image {
    /// An image filled with `value`.
    pub fn filled(width: usize, height: usize, value: [f32; 3]) -> Result<Self, ShapeError> {
        let n = checked_product(&[width, height, 3]).ok_or_else(|| ShapeError::InvalidDims {
            what: "image",
            dims: format!("{width} × {height}"),
        })?;
        Ok(Image {
            width,
            height,
            data: vec![value; n / 3],
        })
    }

    /// A black image.
    pub fn new(width: usize, height: usize) -> Result<Self, ShapeError> {
        Self::filled(width, height, [0.0; 3])
    }

    /// An image from its texels (row-major, row 0 first), checking the length.
    pub fn from_data(width: usize, height: usize, data: Vec<[f32; 3]>) -> Result<Self, ShapeError> {
        let img = Image {
            width,
            height,
            data,
        };
        img.validate()?;
        Ok(img)
    }

    /// Checks `width, height ≥ 1` and `data.len() == width · height`.
    pub fn validate(&self) -> Result<(), ShapeError> {
        let n = checked_product(&[self.width, self.height, 3]).ok_or_else(|| {
            ShapeError::InvalidDims {
                what: "image",
                dims: format!("{} × {}", self.width, self.height),
            }
        })?;
        if self.data.len() != n / 3 {
            return Err(ShapeError::Length {
                what: "image data",
                found: self.data.len(),
                expected: n / 3,
            });
        }
        Ok(())
    }

    /// Texel at `row`, `col` (DESIGN order: row, then column). Panics when out of range.
    pub fn get(&self, row: usize, col: usize) -> [f32; 3] {
        self.data[texel_index(row, col, self.width, self.height)]
    }

    /// Sets the texel at `row`, `col`. Panics when out of range.
    pub fn set(&mut self, row: usize, col: usize, value: [f32; 3]) {
        self.data[texel_index(row, col, self.width, self.height)] = value;
    }
}

/// `row · width + col`, panicking with both indices when out of range.
#[inline]
fn texel_index(row: usize, col: usize, width: usize, height: usize) -> usize {
    assert!(
        col < width && row < height,
        "texel (row {row}, column {col}) outside {height} rows × {width} columns"
    );
    row * width + col
}

/// A bit-packed mask of one image: bit `row · width + col` is 1 where the texel is defined.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageMask {
    width: usize,
    height: usize,
    bits: Vec<u64>,
}

fn words(n: usize) -> usize {
    n.div_ceil(64)
}

/// Bit `i` of a packed mask.
#[inline]
fn bit(bits: &[u64], i: usize) -> bool {
    bits[i / 64] >> (i % 64) & 1 == 1
}

/// Sets bit `i` of a packed mask to `defined`.
#[inline]
fn put_bit(bits: &mut [u64], i: usize, defined: bool) {
    if defined {
        bits[i / 64] |= 1 << (i % 64);
    } else {
        bits[i / 64] &= !(1 << (i % 64));
    }
}

/// `n` bits all `defined`, the padding bits past `n` 0.
fn packed(n: usize, defined: bool) -> Vec<u64> {
    let mut bits = vec![if defined { u64::MAX } else { 0 }; words(n)];
    if let (true, Some(last)) = (!n.is_multiple_of(64), bits.last_mut()) {
        *last &= (1u64 << (n % 64)) - 1;
    }
    bits
}

impl ImageMask {
    /// A mask with every texel `defined` (or every texel undefined).
    pub fn new(width: usize, height: usize, defined: bool) -> Result<Self, ShapeError> {
        let n = checked_product(&[width, height]).ok_or_else(|| ShapeError::InvalidDims {
            what: "image mask",
            dims: format!("{width} × {height}"),
        })?;
        Ok(ImageMask {
            width,
            height,
            bits: packed(n, defined),
        })
    }

    /// A mask from one bool per texel (row-major, row 0 first).
    pub fn from_bools(width: usize, height: usize, defined: &[bool]) -> Result<Self, ShapeError> {
        let mut m = Self::new(width, height, false)?;
        if defined.len() != width * height {
            return Err(ShapeError::Length {
                what: "mask bools",
                found: defined.len(),
                expected: width * height,
            });
        }
        for (i, &d) in defined.iter().enumerate() {
            put_bit(&mut m.bits, i, d);
        }
        Ok(m)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The packed bits (bit `i % 64` of word `i / 64` for texel `i = row · width + col`;
    /// bits past the last texel are 0).
    pub fn bits(&self) -> &[u64] {
        &self.bits
    }

    /// Whether the texel at `row`, `col` is defined. Panics when out of range.
    pub fn get(&self, row: usize, col: usize) -> bool {
        bit(&self.bits, texel_index(row, col, self.width, self.height))
    }

    /// Whether texel number `i = row · width + col` is defined. Panics when out of range.
    pub fn get_index(&self, i: usize) -> bool {
        assert!(
            i < self.width * self.height,
            "texel {i} outside {}×{}",
            self.width,
            self.height
        );
        bit(&self.bits, i)
    }

    /// Marks the texel at `row`, `col` defined or not. Panics when out of range.
    pub fn set(&mut self, row: usize, col: usize, defined: bool) {
        let i = texel_index(row, col, self.width, self.height);
        put_bit(&mut self.bits, i, defined);
    }

    /// Number of defined texels.
    pub fn count_defined(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Whether each texel is defined, texel number `row · width + col` in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = bool> + '_ {
        (0..self.width * self.height).map(|i| bit(&self.bits, i))
    }

    /// One bool per texel (row-major, row 0 first): the inverse of [`ImageMask::from_bools`].
    pub fn to_bools(&self) -> Vec<bool> {
        self.iter().collect()
    }
}

/// A bit-packed mask per `(view, row, col)`: bit `(v · rows + r) · cols + c` is 1 where the
/// Flat-BTF texel `(r, c)` is defined for view `v` (for every light).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    views: usize,
    rows: usize,
    cols: usize,
    bits: Vec<u64>,
}

impl Mask {
    /// A mask with every texel `defined` (or every texel undefined).
    pub fn new(views: usize, rows: usize, cols: usize, defined: bool) -> Result<Self, ShapeError> {
        let n = checked_product(&[views, rows, cols]).ok_or_else(|| ShapeError::InvalidDims {
            what: "mask",
            dims: format!("views {views} × rows {rows} × cols {cols}"),
        })?;
        Ok(Mask {
            views,
            rows,
            cols,
            bits: packed(n, defined),
        })
    }

    /// A mask matching the views, rows and columns of `shape`.
    pub fn for_shape(shape: &BtfShape, defined: bool) -> Result<Self, ShapeError> {
        Self::new(shape.views, shape.rows, shape.cols, defined)
    }

    /// Number of views.
    pub fn views(&self) -> usize {
        self.views
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    fn bit_index(&self, v: usize, r: usize, c: usize) -> usize {
        assert!(
            v < self.views && r < self.rows && c < self.cols,
            "mask index ({v}, {r}, {c}) outside {}×{}×{}",
            self.views,
            self.rows,
            self.cols
        );
        (v * self.rows + r) * self.cols + c
    }

    /// Whether texel `(r, c)` is defined for view `v`. Panics when out of range.
    pub fn get(&self, v: usize, r: usize, c: usize) -> bool {
        bit(&self.bits, self.bit_index(v, r, c))
    }

    /// Marks texel `(r, c)` of view `v` defined or not. Panics when out of range.
    pub fn set(&mut self, v: usize, r: usize, c: usize, defined: bool) {
        let i = self.bit_index(v, r, c);
        put_bit(&mut self.bits, i, defined);
    }

    /// Number of defined `(view, row, col)` entries.
    pub fn count_defined(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Number of defined texels of view `v`. Panics when `v` is out of range.
    pub fn count_defined_view(&self, v: usize) -> usize {
        self.view_mask(v).count_defined()
    }

    /// The mask of view `v` as an image mask (`width = cols`, `height = rows`).
    /// Panics when `v` is out of range.
    pub fn view_mask(&self, v: usize) -> ImageMask {
        assert!(v < self.views, "view {v} outside 0..{}", self.views);
        let n = self.rows * self.cols;
        let base = v * n;
        let mut m = ImageMask {
            width: self.cols,
            height: self.rows,
            bits: vec![0; words(n)],
        };
        for i in 0..n {
            put_bit(&mut m.bits, i, bit(&self.bits, base + i));
        }
        m
    }

    /// One bool per texel of view `v` (row-major, row 0 first). Panics when `v` is out of
    /// range.
    pub fn view_bools(&self, v: usize) -> Vec<bool> {
        assert!(v < self.views, "view {v} outside 0..{}", self.views);
        let n = self.rows * self.cols;
        (v * n..(v + 1) * n).map(|j| bit(&self.bits, j)).collect()
    }

    /// Replaces the mask of view `v` by one bool per texel (row-major, row 0 first, `rows ·
    /// cols` of them), e.g. a synthesized view's visibility.
    pub fn set_view_bools(&mut self, v: usize, defined: &[bool]) -> Result<(), ShapeError> {
        self.check_view(v)?;
        let n = self.rows * self.cols;
        if defined.len() != n {
            return Err(ShapeError::Length {
                what: "view mask bools",
                found: defined.len(),
                expected: n,
            });
        }
        for (i, &d) in defined.iter().enumerate() {
            put_bit(&mut self.bits, v * n + i, d);
        }
        Ok(())
    }

    fn check_view(&self, v: usize) -> Result<(), ShapeError> {
        if v >= self.views {
            return Err(ShapeError::OutOfRange {
                what: "view",
                index: v,
                len: self.views,
            });
        }
        Ok(())
    }

    /// Replaces the mask of view `v` by `mask` (which must be `cols × rows`).
    pub fn set_view_mask(&mut self, v: usize, mask: &ImageMask) -> Result<(), ShapeError> {
        self.check_view(v)?;
        if mask.width != self.cols || mask.height != self.rows {
            return Err(ShapeError::Mismatch {
                what: "view mask size",
                found: format!("{} × {}", mask.width, mask.height),
                expected: format!("{} × {}", self.cols, self.rows),
            });
        }
        let n = self.rows * self.cols;
        for (i, d) in mask.iter().enumerate() {
            put_bit(&mut self.bits, v * n + i, d);
        }
        Ok(())
    }
}

/// Value storage of a [`Btf`]: f32 or f16, `3 · texels` values in the DESIGN §3 order.
#[derive(Debug, Clone, PartialEq)]
pub enum Storage {
    /// Single precision.
    F32(Vec<f32>),
    /// Half precision (relative rounding error ≤ 2⁻¹¹ in the normal range).
    F16(Vec<f16>),
}

impl Storage {
    /// Number of scalar values.
    pub fn len(&self) -> usize {
        match self {
            Storage::F32(v) => v.len(),
            Storage::F16(v) => v.len(),
        }
    }

    /// Whether the storage holds no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes per scalar value (4 or 2).
    pub fn bytes_per_value(&self) -> usize {
        match self {
            Storage::F32(_) => 4,
            Storage::F16(_) => 2,
        }
    }
}

/// A BTF (or the values of a Flat-BTF): `views × lights × rows × cols` RGB texels, in f32 or
/// f16. Architecture invariant: `storage.len() == shape.values()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Btf {
    shape: BtfShape,
    storage: Storage,
}

impl Btf {
    /// A zero BTF in f32.
    pub fn zeros_f32(shape: BtfShape) -> Result<Self, ShapeError> {
        shape.validate()?;
        Ok(Btf {
            shape,
            storage: Storage::F32(vec![0.0; shape.values()]),
        })
    }

    /// A zero BTF in f16.
    pub fn zeros_f16(shape: BtfShape) -> Result<Self, ShapeError> {
        shape.validate()?;
        Ok(Btf {
            shape,
            storage: Storage::F16(vec![f16::ZERO; shape.values()]),
        })
    }

    /// A BTF from its storage, checking the length against the shape.
    pub fn from_storage(shape: BtfShape, storage: Storage) -> Result<Self, ShapeError> {
        shape.validate()?;
        if storage.len() != shape.values() {
            return Err(ShapeError::Length {
                what: "BTF storage",
                found: storage.len(),
                expected: shape.values(),
            });
        }
        Ok(Btf { shape, storage })
    }

    /// A BTF from f32 values in the DESIGN §3 order.
    pub fn from_f32(shape: BtfShape, values: Vec<f32>) -> Result<Self, ShapeError> {
        Self::from_storage(shape, Storage::F32(values))
    }

    /// The shape.
    pub fn shape(&self) -> BtfShape {
        self.shape
    }

    /// The storage.
    pub fn storage(&self) -> &Storage {
        &self.storage
    }

    /// Mutable storage for in-crate bulk operations (the length must not change).
    pub(crate) fn storage_mut(&mut self) -> &mut Storage {
        &mut self.storage
    }

    /// Consumes the BTF, returning its storage.
    pub fn into_storage(self) -> Storage {
        self.storage
    }

    /// The values of one `(v, l)` slice as a mutable f32 slice (`3 · rows · cols` values),
    /// `None` when the storage is f16. Panics when `v` or `l` is out of range.
    pub fn slice_f32_mut(&mut self, v: usize, l: usize) -> Option<&mut [f32]> {
        assert!(
            v < self.shape.views && l < self.shape.lights,
            "slice ({v}, {l}) out of range"
        );
        let n = 3 * self.shape.slice_texels();
        let start = 3 * self.shape.index(v, l, 0, 0);
        match &mut self.storage {
            Storage::F32(d) => Some(&mut d[start..start + n]),
            Storage::F16(_) => None,
        }
    }

    /// The scalar values `range` (indices into the DESIGN §3 order, `3 · texel + channel`) as
    /// f32: borrowed from f32 storage, converted from f16 (exact). Panics when out of range.
    pub fn values_f32(&self, range: Range<usize>) -> Cow<'_, [f32]> {
        match &self.storage {
            Storage::F32(d) => Cow::Borrowed(&d[range]),
            Storage::F16(d) => {
                let mut out = vec![0.0f32; range.len()];
                f16_to_f32(&d[range], &mut out);
                Cow::Owned(out)
            }
        }
    }

    /// The `3 · lights · rows · cols` values of view `v` as f32 (see [`Btf::values_f32`]).
    /// Panics when `v` is out of range.
    pub fn view_f32(&self, v: usize) -> Cow<'_, [f32]> {
        assert!(
            v < self.shape.views,
            "view {v} outside 0..{}",
            self.shape.views
        );
        let n = 3 * self.shape.lights * self.shape.slice_texels();
        self.values_f32(v * n..(v + 1) * n)
    }

    /// The `3 · rows · cols` values of slice `(v, l)` as f32 (see [`Btf::values_f32`]).
    /// Panics when `v` or `l` is out of range.
    pub fn slice_values_f32(&self, v: usize, l: usize) -> Cow<'_, [f32]> {
        let start = 3 * self.checked(v, l, 0, 0);
        self.values_f32(start..start + 3 * self.shape.slice_texels())
    }

    /// Copies the `out.len()` scalar values from value index `start` into `out` as f32
    /// (no allocation; for loops that read row by row). Panics when out of range.
    pub fn read_f32(&self, start: usize, out: &mut [f32]) {
        let range = start..start + out.len();
        match &self.storage {
            Storage::F32(d) => out.copy_from_slice(&d[range]),
            Storage::F16(d) => f16_to_f32(&d[range], out),
        }
    }

    /// Scalar value number `i` (`3 · texel + channel`) as f32. Panics when out of range.
    #[inline]
    pub fn value_f32(&self, i: usize) -> f32 {
        match &self.storage {
            Storage::F32(d) => d[i],
            Storage::F16(d) => d[i].to_f32(),
        }
    }

    /// RGB texel `(v, l, r, c)`. Panics when out of range.
    pub fn get(&self, v: usize, l: usize, r: usize, c: usize) -> [f32; 3] {
        let i = 3 * self.checked(v, l, r, c);
        match &self.storage {
            Storage::F32(d) => [d[i], d[i + 1], d[i + 2]],
            Storage::F16(d) => [d[i].to_f32(), d[i + 1].to_f32(), d[i + 2].to_f32()],
        }
    }

    /// Sets RGB texel `(v, l, r, c)` (rounded to nearest in f16 storage). Panics when out of range.
    pub fn set(&mut self, v: usize, l: usize, r: usize, c: usize, rgb: [f32; 3]) {
        let i = 3 * self.checked(v, l, r, c);
        match &mut self.storage {
            Storage::F32(d) => d[i..i + 3].copy_from_slice(&rgb),
            Storage::F16(d) => {
                for k in 0..3 {
                    d[i + k] = f16::from_f32(rgb[k]);
                }
            }
        }
    }

    fn checked(&self, v: usize, l: usize, r: usize, c: usize) -> usize {
        match self.shape.checked_index(v, l, r, c) {
            Ok(i) => i,
            Err(e) => panic!("{e}"),
        }
    }

    /// An owned copy of slice `(v, l)` as an image (`width = cols`, `height = rows`).
    pub fn slice(&self, v: usize, l: usize) -> Result<Image, ShapeError> {
        let start = 3 * self.shape.checked_index(v, l, 0, 0)?;
        let n = self.shape.slice_texels();
        let data = self
            .values_f32(start..start + 3 * n)
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        Ok(Image {
            width: self.shape.cols,
            height: self.shape.rows,
            data,
        })
    }

    /// Writes `img` into slice `(v, l)`; `img` must be `cols × rows`.
    pub fn set_slice(&mut self, v: usize, l: usize, img: &Image) -> Result<(), ShapeError> {
        let start = 3 * self.shape.checked_index(v, l, 0, 0)?;
        img.validate()?;
        if img.width != self.shape.cols || img.height != self.shape.rows {
            return Err(ShapeError::Mismatch {
                what: "slice size",
                found: format!("{} × {}", img.width, img.height),
                expected: format!("{} × {}", self.shape.cols, self.shape.rows),
            });
        }
        let n = self.shape.slice_texels();
        match &mut self.storage {
            Storage::F32(d) => {
                for (dst, src) in d[start..start + 3 * n].chunks_exact_mut(3).zip(&img.data) {
                    dst.copy_from_slice(src);
                }
            }
            Storage::F16(d) => {
                for (dst, src) in d[start..start + 3 * n].chunks_exact_mut(3).zip(&img.data) {
                    for k in 0..3 {
                        dst[k] = f16::from_f32(src[k]);
                    }
                }
            }
        }
        Ok(())
    }

    /// A copy in f16 (round to nearest; values beyond ±65504 become ±∞).
    pub fn to_f16(&self) -> Btf {
        let storage = match &self.storage {
            Storage::F32(d) => Storage::F16(d.iter().map(|&x| f16::from_f32(x)).collect()),
            Storage::F16(d) => Storage::F16(d.clone()),
        };
        Btf {
            shape: self.shape,
            storage,
        }
    }

    /// A copy in f32 (exact from f16).
    pub fn to_f32(&self) -> Btf {
        let storage = match &self.storage {
            Storage::F32(d) => Storage::F32(d.clone()),
            Storage::F16(d) => {
                let mut out = vec![0.0f32; d.len()];
                f16_to_f32(d, &mut out);
                Storage::F32(out)
            }
        };
        Btf {
            shape: self.shape,
            storage,
        }
    }

    /// Size of the value storage in bytes (`values · 4` or `values · 2`).
    pub fn bytes(&self) -> usize {
        self.storage.len() * self.storage.bytes_per_value()
    }
}

/// A Flat-BTF: values per `(view, light, row, col)` in parameter space and the mask of defined
/// texels per `(view, row, col)`. Architecture invariant (checked by [`FlatBtf::new`]): the mask
/// has the views, rows and columns of the values.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatBtf {
    /// The values (undefined texels hold "don't care" finite values, e.g. filled ones).
    pub values: Btf,
    /// Defined texels per view.
    pub mask: Mask,
}

impl FlatBtf {
    /// A Flat-BTF, checking that the mask matches the values' shape.
    pub fn new(values: Btf, mask: Mask) -> Result<Self, ShapeError> {
        let s = values.shape();
        if (mask.views, mask.rows, mask.cols) != (s.views, s.rows, s.cols) {
            return Err(ShapeError::Mismatch {
                what: "Flat-BTF mask shape (views × rows × cols)",
                found: format!("{} × {} × {}", mask.views, mask.rows, mask.cols),
                expected: format!("{} × {} × {}", s.views, s.rows, s.cols),
            });
        }
        Ok(FlatBtf { values, mask })
    }

    /// The shape of the values.
    pub fn shape(&self) -> BtfShape {
        self.values.shape()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_order_is_view_light_row_col() {
        let s = BtfShape::new(2, 3, 4, 5).unwrap();
        assert_eq!(s.texels(), 120);
        assert_eq!(s.values(), 360);
        assert_eq!(s.index(0, 0, 0, 1), 1);
        assert_eq!(s.index(0, 0, 1, 0), 5);
        assert_eq!(s.index(0, 1, 0, 0), 20);
        assert_eq!(s.index(1, 0, 0, 0), 60);
        assert_eq!(s.index(1, 2, 3, 4), 119);
        // every index visited once in the nested loop order
        let mut k = 0;
        for v in 0..2 {
            for l in 0..3 {
                for r in 0..4 {
                    for c in 0..5 {
                        assert_eq!(s.index(v, l, r, c), k);
                        k += 1;
                    }
                }
            }
        }
        // storage follows it with RGB interleaved
        let mut b = Btf::zeros_f32(s).unwrap();
        b.set(1, 2, 3, 1, [7.0, 8.0, 9.0]);
        let Storage::F32(d) = b.storage() else {
            panic!("f32 expected")
        };
        let i = 3 * s.index(1, 2, 3, 1);
        assert_eq!(&d[i..i + 3], &[7.0, 8.0, 9.0]);
        assert_eq!(d.iter().filter(|&&x| x != 0.0).count(), 3);
        assert!(matches!(
            s.checked_index(0, 3, 0, 0),
            Err(ShapeError::OutOfRange {
                what: "light",
                index: 3,
                len: 3
            })
        ));
    }

    #[test]
    fn shapes_are_validated() {
        assert!(BtfShape::new(0, 1, 1, 1).is_err());
        assert!(BtfShape::new(usize::MAX, 2, 1, 1).is_err());
        let s = BtfShape::new(1, 1, 2, 2).unwrap();
        let e = Btf::from_f32(s, vec![0.0; 11]).unwrap_err();
        assert_eq!(
            e,
            ShapeError::Length {
                what: "BTF storage",
                found: 11,
                expected: 12
            }
        );
        assert!(e.to_string().contains("expected 12"));
        assert!(Image::from_data(2, 2, vec![[0.0; 3]; 3]).is_err());
        assert!(Image::new(0, 4).is_err());
        let mut b = Btf::zeros_f32(s).unwrap();
        assert!(b.set_slice(0, 0, &Image::new(3, 2).unwrap()).is_err());
        assert!(b.set_slice(1, 0, &Image::new(2, 2).unwrap()).is_err());
        assert!(b.slice(0, 1).is_err());
        let m = Mask::new(2, 2, 2, true).unwrap();
        assert!(FlatBtf::new(b.clone(), m).is_err());
        assert!(FlatBtf::new(b, Mask::for_shape(&s, true).unwrap()).is_ok());
        assert!(ImageMask::from_bools(2, 2, &[true; 3]).is_err());
    }

    #[test]
    fn slices_round_trip() {
        let s = BtfShape::new(2, 2, 3, 4).unwrap();
        let mut b = Btf::zeros_f32(s).unwrap();
        let img = Image::from_data(
            4,
            3,
            (0..12)
                .map(|i| [i as f32, 2.0 * i as f32, -(i as f32)])
                .collect(),
        )
        .unwrap();
        b.set_slice(1, 0, &img).unwrap();
        assert_eq!(b.slice(1, 0).unwrap(), img);
        assert_eq!(b.get(1, 0, 2, 3), [11.0, 22.0, -11.0]);
        assert_eq!(b.slice(0, 0).unwrap(), Image::new(4, 3).unwrap());
        let mut h = b.to_f16();
        assert_eq!(h.slice(1, 0).unwrap(), img); // small integers are exact in f16
        h.set_slice(0, 1, &img).unwrap();
        assert_eq!(h.get(0, 1, 1, 1), [5.0, 10.0, -5.0]);
        assert!(h.slice_f32_mut(0, 0).is_none());
        assert_eq!(b.slice_f32_mut(1, 0).unwrap()[3..6], [1.0, 2.0, -1.0]);
    }

    #[test]
    fn bulk_f16_conversion_is_the_scalar_one_for_every_bit_pattern() {
        // All 2¹⁶ patterns (NaNs compared by bits), repeated past the parallel threshold and
        // cut at an odd length so the SIMD tail and the parallel split are both exercised.
        let src: Vec<f16> = (0..5 * 65536 + 7)
            .map(|i| f16::from_bits((i % 65536) as u16))
            .collect();
        let mut out = vec![0.0f32; src.len()];
        f16_to_f32(&src, &mut out);
        let mismatch = src
            .iter()
            .zip(&out)
            .position(|(h, &x)| h.to_f32().to_bits() != x.to_bits());
        assert_eq!(mismatch, None);
        let short = &src[1000..1013];
        let mut out = [0.0f32; 13];
        f16_to_f32(short, &mut out);
        assert!(short.iter().zip(out).all(|(h, x)| h.to_f32() == x));
    }

    #[test]
    fn f16_round_trip_error_bound() {
        let s = BtfShape::new(1, 1, 16, 64).unwrap();
        let n = s.values();
        // values spread over [1e-4, 1e4], inside the f16 normal range (≥ 6.1e-5)
        let vals: Vec<f32> = (0..n)
            .map(|i| 10f32.powf(-4.0 + 8.0 * i as f32 / n as f32))
            .collect();
        let b = Btf::from_f32(s, vals.clone()).unwrap();
        let h = b.to_f16();
        assert_eq!(b.bytes(), 4 * n);
        assert_eq!(h.bytes(), 2 * n);
        let back = h.to_f32();
        let Storage::F32(d) = back.storage() else {
            panic!("f32 expected")
        };
        let mut worst = 0.0f64;
        for (x, y) in vals.iter().zip(d) {
            worst = worst.max(((x - y) / x).abs() as f64);
        }
        assert!(worst <= 2f64.powi(-11), "worst relative error {worst}");
        assert!(
            worst > 2f64.powi(-13),
            "f16 rounding should be visible: {worst}"
        );
        // f16 → f32 → f16 is exact
        assert_eq!(back.to_f16(), h);
    }

    #[test]
    fn mask_counts_and_view_masks() {
        let mut m = Mask::new(3, 5, 7, false).unwrap();
        assert_eq!(m.count_defined(), 0);
        let mut expected = 0;
        for v in 0..3 {
            for r in 0..5 {
                for c in 0..7 {
                    if (v + 2 * r + 3 * c) % 4 == 0 {
                        m.set(v, r, c, true);
                        expected += 1;
                    }
                }
            }
        }
        assert_eq!(m.count_defined(), expected);
        let per_view: usize = (0..3).map(|v| m.count_defined_view(v)).sum();
        assert_eq!(per_view, expected);
        let vm = m.view_mask(1);
        assert_eq!((vm.width(), vm.height()), (7, 5));
        for r in 0..5 {
            for c in 0..7 {
                assert_eq!(vm.get(r, c), (1 + 2 * r + 3 * c) % 4 == 0);
                assert_eq!(m.get(1, r, c), vm.get(r, c));
            }
        }
        m.set(0, 0, 0, false);
        assert_eq!(m.count_defined(), expected - 1);
        // all-defined masks don't count padding bits
        assert_eq!(Mask::new(3, 5, 7, true).unwrap().count_defined(), 105);
        assert_eq!(ImageMask::new(5, 13, true).unwrap().count_defined(), 65);
        // set_view_mask round trip
        let mut m2 = Mask::new(3, 5, 7, false).unwrap();
        m2.set_view_mask(2, &m.view_mask(2)).unwrap();
        assert_eq!(m2.view_mask(2), m.view_mask(2));
        assert_eq!(m2.count_defined(), m.count_defined_view(2));
        assert!(m2.set_view_mask(3, &vm).is_err());
        assert!(
            m2.set_view_mask(0, &ImageMask::new(5, 7, true).unwrap())
                .is_err()
        );
        let bm = ImageMask::from_bools(3, 1, &[true, false, true]).unwrap();
        assert_eq!(bm.count_defined(), 2);
        assert!(!bm.get(0, 1));
        // bools round trip, per image and per view
        assert_eq!(bm.to_bools(), [true, false, true]);
        assert_eq!(vm.to_bools(), m.view_bools(1));
        let mut m3 = Mask::new(3, 5, 7, true).unwrap();
        m3.set_view_bools(1, &m.view_bools(1)).unwrap();
        assert_eq!(m3.view_mask(1), vm);
        assert_eq!(m3.count_defined(), 70 + vm.count_defined());
        assert!(m3.set_view_bools(1, &[true; 34]).is_err());
        assert!(m3.set_view_bools(3, &[true; 35]).is_err());
    }

    #[test]
    fn get_takes_row_then_column_everywhere() {
        // 2 rows × 3 columns: texel (row 1, column 2) is the last one.
        let mut img = Image::new(3, 2).unwrap();
        img.set(1, 2, [1.0; 3]);
        assert_eq!(img.data[5], [1.0; 3]);
        assert_eq!(img.get(1, 2), [1.0; 3]);
        let mut m = ImageMask::new(3, 2, false).unwrap();
        m.set(1, 2, true);
        assert_eq!(m.to_bools(), [false, false, false, false, false, true]);
        assert!(m.get(1, 2) && m.get_index(5));
        let s = BtfShape::new(1, 1, 2, 3).unwrap();
        let mut b = Btf::zeros_f32(s).unwrap();
        b.set_slice(0, 0, &img).unwrap();
        assert_eq!(b.get(0, 0, 1, 2), img.get(1, 2));
        let mut mask = Mask::for_shape(&s, false).unwrap();
        mask.set_view_mask(0, &m).unwrap();
        assert!(mask.get(0, 1, 2));
        let r = std::panic::catch_unwind(|| img.get(2, 0));
        assert!(r.is_err(), "row 2 of 2 rows must panic");
    }

    #[test]
    fn f32_accessors_read_both_storages() {
        let s = BtfShape::new(2, 3, 2, 2).unwrap();
        let vals: Vec<f32> = (0..s.values()).map(|i| i as f32 * 0.5).collect();
        let b = Btf::from_f32(s, vals.clone()).unwrap();
        let h = b.to_f16(); // small halves are exact in f16
        for x in [&b, &h] {
            let per_view = 3 * 3 * 4;
            assert_eq!(&*x.view_f32(1), &vals[per_view..]);
            let start = 3 * s.index(1, 2, 0, 0);
            assert_eq!(&*x.slice_values_f32(1, 2), &vals[start..start + 12]);
            assert_eq!(&*x.values_f32(5..9), &vals[5..9]);
            let mut out = [0.0; 6];
            x.read_f32(start + 6, &mut out);
            assert_eq!(out, vals[start + 6..start + 12]);
            assert_eq!(x.value_f32(71), 35.5);
        }
        assert!(matches!(b.view_f32(0), Cow::Borrowed(_)));
        assert!(matches!(h.view_f32(0), Cow::Owned(_)));
    }
}
