//! Readers and writers of measured BTF formats: UBO2003 / ATRIUM (ZIP or folder of JPEGs),
//! UTIA (folders of PNG or EXR images) and UBO2014 `.btf` (DFMF and FMF bodies), cross-read
//! from the Bonn group's MATLAB btflib and the MIT-licensed `btf.hh` of btf-extractor.
//!
//! # Reading
//!
//! [`open`] detects the format of a path (a `.btf` file, a `.zip`, a folder of `tv…_pv…`
//! subfolders or of `tl… pl… tv… pv….jpg` images) and returns a [`MeasuredBtf`], which knows
//! its [`Info`] (size, file directions, resident memory) before any value is read, and streams
//! one view at a time ([`MeasuredBtf::read_view`]: lights × texels × RGB of one view, for any
//! light subset and crop). [`plan()`] checks [`LoadOptions`] (crop / subsample [`Region`], view
//! and light [`Selection`]: all, the nearest file directions of a named sampling such as
//! `ubo81`, or explicit indices) and estimates the memory ([`Plan::bytes`],
//! [`estimate_bytes`]; [`MeasuredError::TooLarge`] above `memory_limit`, 2 GiB by default)
//! before any work; [`load`] fills a [`btf_core::Btf`] and returns the directions as
//! `list:` [`btf_core::Sampling`]s ([`load_path`] does open + plan + load).
//!
//! # Writing
//!
//! [`write_as`] writes [`OutputFormat::Dfmf`] (colour model 0 or 11, K components per channel,
//! f16 factors), [`OutputFormat::Fmf`] and [`OutputFormat::UtiaExr`] ([`write::write_utia_exr`]),
//! all atomic (temporary name, then rename). [`write::encode_dfmf`] returns the file's bytes
//! (the `dfmf` codec's payload).
//! A converter parses [`OutputFormat`] (`dfmf | fmf | utia-exr`), checks
//! [`FactorOptions::new`]`(components, colour model 0 | 11)`, adds
//! [`OutputFormat::memory_bytes`] to the plan's bytes, and calls [`write_as`].
//!
//! # Example
//!
//! ```
//! use btf_core::{Btf, BtfShape, Direction};
//! use btf_measured::{ColorModel, FactorOptions, LoadOptions, Region, Selection};
//!
//! // A 2 views × 3 lights × 4 × 5 BTF written as a DFMF file, then read back cropped.
//! let shape = BtfShape::new(2, 3, 4, 5).unwrap();
//! let values: Vec<f32> = (0..shape.values()).map(|i| 0.2 + 0.5 * ((i % 7) as f32 / 7.0)).collect();
//! let btf = Btf::from_f32(shape, values).unwrap();
//! let views = [Direction::from_degrees(0.0, 0.0), Direction::from_degrees(30.0, 90.0)];
//! let lights = [0.0, 20.0, 40.0].map(|t| Direction::from_degrees(t, 45.0));
//! let path = std::env::temp_dir().join(format!("btf-measured-doc-{}.btf", std::process::id()));
//! let opts = FactorOptions { components: 6, color_model: ColorModel::Rgb, ..Default::default() };
//! btf_measured::write_as(btf_measured::OutputFormat::Dfmf, &path, &btf, &views, &lights, &opts).unwrap();
//!
//! let mut src = btf_measured::open(&path).unwrap();
//! assert_eq!(src.info().format, btf_measured::Format::Ubo2014Dfmf);
//! let load = LoadOptions {
//!     region: Some(Region { x: 1, y: 0, width: 4, height: 4, step: 2 }),
//!     lights: Selection::Indices(vec![2]),
//!     ..Default::default()
//! };
//! let plan = btf_measured::plan(src.info(), &load).unwrap(); // memory checked here
//! let loaded = btf_measured::load(src.as_mut(), &plan).unwrap();
//! assert_eq!(loaded.btf.shape(), BtfShape::new(2, 1, 2, 2).unwrap());
//! // 6 = views · lights components: exact up to f16 rounding.
//! let (a, b) = (btf.get(1, 2, 2, 3), loaded.btf.get(1, 0, 1, 1));
//! assert!((0..3).all(|c| (a[c] - b[c]).abs() < 2e-3));
//! # std::fs::remove_file(&path).unwrap();
//! ```
//!
//! # Conventions (checked by `tests/conventions.rs`)
//!
//! - **Direction frame.** Every format's angles are taken as the project's (DESIGN §3): θ the
//!   polar angle from the surface normal +z, φ the azimuth from +x (image columns, left to
//!   right) towards +y (image rows, bottom to top). UBO2003 / UTIA names give whole degrees,
//!   UBO2014 stores radians (f32); no offset or mirroring is applied. This is the frame in
//!   which the images' x axis runs to the right and y upward, so that z points towards a
//!   viewer looking at the image: the frame the Bonn and UTIA data describe with their
//!   (θ, φ) pairs. (Their papers do not state the handedness of φ on the image; if a data set
//!   turns out to be mirrored, the fix is φ → −φ here, nowhere else.)
//! - **Rows.** The project's row 0 lies at y ≈ 0 (DESIGN §3), i.e. the *bottom* line of an
//!   image as displayed. JPEG / PNG / EXR files store their top line first, so row `r` of a
//!   loaded BTF is line `H − 1 − r` of the file (the UTIA writer writes the same way). UBO2014
//!   stores texel columns bottom-up already: Bonn's reader reads pixel `(x, y)` (y from the
//!   top) at column `(H − 1 − y) · W + x`, so the project's `(row r, column c)` is file column
//!   `r · W + c`, with no flip.
//! - **Channel order and colour.** RGB in that order in every format (no BGR). JPEG and PNG
//!   are sRGB-encoded 8-bit (16-bit PNG accepted) and decoded with btf-core's
//!   [`btf_core::srgb_decode`]; EXR is linear. UBO2014 values are linear RGB after the colour
//!   model: 0 = RGB as stored; 11 = log-luminance + chroma ratios
//!   ([`ubo2014::log_luma_chroma_to_rgb`], clamped to [0, 1] like Bonn's decoder); FMF's
//!   dynamic-range reduction decodes `exp(x) − 1e-5`. The header's RGB scale, colour mean,
//!   colour transform and cosine flag are kept in [`ubo2014::Header`] / [`ubo2014::BodyInfo`]
//!   but not applied (neither Bonn reader applies them).
//! - **Directions per view.** UBO2014 may list lights per view; like Bonn's reader the first
//!   view's list is used and every view must have as many lights.
//! - **Direction order.** UBO2014: file order. Image sets: views and lights sorted by θ then
//!   φ (ring by ring, φ increasing, the order of btf-core's samplings).
//!
//! # Errors
//!
//! Every error ([`MeasuredError`]) names the file (and, in an archive or folder, the entry),
//! the byte offset where that applies, what was found and what was expected; no input makes a
//! reader panic or allocate more than the file's length justifies.

mod cursor;
pub mod error;
pub mod fuzz;
pub mod images;
pub mod plan;
pub mod ubo2014;
pub mod write;

pub use error::{MeasuredError, Result};
pub use images::ImageSet;
pub use plan::{
    DEFAULT_MEMORY_LIMIT, Format, Info, LoadOptions, Loaded, MeasuredBtf, Plan, Region, Selection,
    ViewRead, estimate_bytes, for_each_view, load, plan,
};
pub use ubo2014::{ColorModel, Model, Ubo2014};
pub use write::{
    FactorOptions, OUTPUT_FORMATS, OutputFormat, encode_dfmf, encode_fmf, encode_fmf_with_heights,
    factor_memory_bytes, write_as, write_utia_exr,
};

use std::path::Path;

/// Detects the format of `path` (see [`Format`]).
pub fn detect(path: impl AsRef<Path>) -> Result<Format> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path).map_err(|e| MeasuredError::io(path, "open", e))?;
    if meta.is_dir() {
        let rd = std::fs::read_dir(path).map_err(|e| MeasuredError::io(path, "list folder", e))?;
        let (mut utia, mut jpg) = (false, false);
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            utia |= images::parse_utia_folder(&name).is_some();
            jpg |= images::parse_ubo2003_name(&name).is_some();
        }
        return match (utia, jpg) {
            (true, _) => Ok(Format::Utia),
            (false, true) => Ok(Format::Ubo2003Folder),
            _ => Err(MeasuredError::entry(
                path,
                "(folder)",
                "neither `tv%03d_pv%03d` subfolders nor `tl%03d pl%03d tv%03d pv%03d.jpg` images",
                "a UTIA or UBO2003 folder",
            )),
        };
    }
    let mut head = [0u8; 5];
    let mut f = std::fs::File::open(path).map_err(|e| MeasuredError::io(path, "open", e))?;
    let n =
        std::io::Read::read(&mut f, &mut head).map_err(|e| MeasuredError::io(path, "read", e))?;
    match &head[..n] {
        [b'P', b'K', ..] => Ok(Format::Ubo2003Zip),
        [b'!', b'D', ..] => Ok(Format::Ubo2014Dfmf),
        [b'!', ..] => Ok(Format::Ubo2014Fmf),
        other => Err(MeasuredError::Corrupt {
            path: path.to_path_buf(),
            offset: 0,
            what: "magic".into(),
            found: format!("{:?}", String::from_utf8_lossy(other)),
            expected: "`PK` (a UBO2003 ZIP) or `!` (a UBO2014 .btf)".into(),
        }),
    }
}

/// Opens `path` as a measured BTF of the detected format.
pub fn open(path: impl AsRef<Path>) -> Result<Box<dyn MeasuredBtf>> {
    let path = path.as_ref();
    open_as(path, detect(path)?)
}

/// Opens `path` as `format`.
pub fn open_as(path: impl AsRef<Path>, format: Format) -> Result<Box<dyn MeasuredBtf>> {
    let path = path.as_ref();
    Ok(match format {
        Format::Ubo2003Zip => Box::new(ImageSet::open_ubo2003_zip(path)?),
        Format::Ubo2003Folder => Box::new(ImageSet::open_ubo2003_folder(path)?),
        Format::Utia => Box::new(ImageSet::open_utia(path)?),
        Format::Ubo2014Dfmf | Format::Ubo2014Fmf => Box::new(Ubo2014::open(path)?),
    })
}

/// Opens a model-spec family (`"ubo2003"`, `"ubo2014"` or `"utia"`, as in `ubo2014:PATH`):
/// detects the format and checks it belongs to the family.
pub fn open_family(family: &str, path: impl AsRef<Path>) -> Result<Box<dyn MeasuredBtf>> {
    let path = path.as_ref();
    let format = detect(path)?;
    if format.family() != family {
        return Err(MeasuredError::invalid(
            "model spec",
            format!("{family}:{} holds {}", path.display(), format.family()),
            format!("a {family} file or folder"),
        ));
    }
    open_as(path, format)
}

/// The height map of an FMF file of header version ≥ 2: `(width, height, codes)`, row-major
/// in the file's texel order (index r · W + c: the project's row r, column c; units not
/// documented by the format); `None` for every other file or folder.
pub fn height_map(path: impl AsRef<Path>) -> Result<Option<(usize, usize, Vec<u16>)>> {
    let path = path.as_ref();
    match detect(path)? {
        Format::Ubo2014Fmf => Ok(Ubo2014::open(path)?.body().height_map.clone()),
        _ => Ok(None),
    }
}

/// Opens `path`, plans `opts` (refusing a plan above its memory limit before reading any
/// value) and loads it.
pub fn load_path(path: impl AsRef<Path>, opts: &LoadOptions) -> Result<Loaded> {
    let mut src = open(path)?;
    let p = plan(src.info(), opts)?;
    load(src.as_mut(), &p)
}
