//! Core types of flatbtf: direction samplings, BTF / Flat-BTF containers and masks, colour
//! (CIELAB, ΔE), streaming statistics, hole filling and image I/O of slices.
//!
//! btf-core knows nothing of geometry, codecs or GPUs; every other crate of the workspace
//! builds on it.
//!
//! # Modules
//!
//! - [`sampling`]: [`Direction`] and [`Sampling`] (`ubo81`, `grid:PxA[@T]`, `list:...`) with
//!   nearest-direction lookup and interpolation weights.
//! - [`tensor`]: [`BtfShape`], [`Btf`] (f32 or f16), [`Image`], [`Mask`], [`ImageMask`],
//!   [`FlatBtf`].
//! - [`color`]: sRGB transfer, linear RGB → XYZ → CIELAB (with the libm-free cube roots
//!   [`cbrt_fast`] / [`cbrtf_fast`]), ΔE76 and ΔE2000.
//! - [`ssim`]: [`ssim()`] (Wang et al. 2004, 11 × 11 Gaussian window) on display values
//!   ([`display_srgb`]).
//! - [`stats`]: [`RunningStats`] (Welford, mergeable).
//! - [`fill`]: the [`Filler`] trait (with the in-place [`Filler::fill_slice`]) and
//!   [`PushPull`] hole filling (one reused per-thread pyramid buffer, no allocation per level).
//! - [`io`]: linear EXR and sRGB PNG read/write of images, atomic writes.
//! - [`brdf`]: the value convention and the normalized Phong formula (the one CPU home of
//!   both), generic over `f32` / `f64`.
//! - [`rng`]: [`rng::SplitMix64`], the workspace's deterministic generator.
//!
//! # Conventions (DESIGN §3)
//!
//! - Directions point away from the surface (z > 0); `theta` is the polar angle from +z,
//!   `phi` the azimuth from +x towards +y; degrees at interfaces (text, files), radians in
//!   [`Direction`].
//! - Index order of every array: view-major, then light, then row, then column; RGB
//!   interleaved. Images are row-major, row 0 first, in memory and in every file.
//! - Values are linear RGB reflectance factors (sRGB primaries, D65); CIELAB uses the XYZ of
//!   RGB (1, 1, 1) as white.
//!
//! # Invariants
//!
//! - Architecture invariant: undefined texels are carried by an explicit mask ([`Mask`],
//!   [`ImageMask`]), never by NaN in a tensor.
//! - Architecture invariant: a [`Btf`]'s storage always holds exactly `shape.values()` values
//!   and a [`FlatBtf`]'s mask always has the views, rows and columns of its values; the
//!   constructors check this and return [`ShapeError`] instead of panicking.
//! - Architecture invariant: a sampling's direction order is fixed (ring by ring, increasing
//!   φ within a ring) and its text form round-trips through `Display` / `FromStr` / serde.
//! - Architecture invariant: hole fillers never change defined texels.
//!
//! # Example
//!
//! ```
//! use btf_core::{Sampling, Direction, Image, ImageMask, PushPull, Filler, rgb_to_lab};
//!
//! let views: Sampling = "grid:8x32".parse().unwrap();
//! assert_eq!(views.len(), 256);
//! let w = views.interpolate(Direction::from_degrees(20.0, 33.0));
//! assert!((w.pairs().iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-12);
//!
//! let mut img = Image::filled(4, 4, [0.5, 0.5, 0.5]).unwrap();
//! let mut mask = ImageMask::new(4, 4, true).unwrap();
//! mask.set(2, 1, false); // row 2, column 1
//! img.set(2, 1, [0.0; 3]);
//! PushPull::default().fill(&mut img, &mask).unwrap();
//! assert!((img.get(2, 1)[0] - 0.5).abs() < 1e-6);
//!
//! let lab = rgb_to_lab([1.0, 1.0, 1.0]);
//! assert!((lab[0] - 100.0).abs() < 1e-9);
//! ```

pub mod brdf;
pub mod color;
pub mod fill;
pub mod io;
pub mod rng;
pub mod sampling;
pub mod ssim;
pub mod stats;
pub mod tensor;

pub use color::{
    cbrt_fast, cbrtf_fast, delta_e76, delta_e2000, linear_rgb_to_xyz, rgb_to_lab, rgb_to_lab_f32,
    srgb_decode, srgb_encode, xyz_to_lab,
};
pub use fill::{FillError, Filler, PushPull, fill_flat_btf};
pub use io::{
    IoError, read_exr_rgb, read_png_srgb, write_exr_rgb, write_npy_f32, write_png_gray,
    write_png_rgb8, write_png_srgb,
};
pub use sampling::{Direction, Interpolation, Ring, Sampling, SamplingError};
pub use ssim::{SsimError, display_srgb, ssim};
pub use stats::RunningStats;
pub use tensor::{
    Btf, BtfShape, FlatBtf, Image, ImageMask, Mask, Rgb, ShapeError, Storage, f16_to_f32,
};
