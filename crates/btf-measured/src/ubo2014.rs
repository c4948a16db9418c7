//! UBO2014 `.btf` files: the common header, the DFMF and FMF bodies, and the factor model that
//! decodes one view at a time.
//!
//! Layout (little endian; cross-read from Bonn's btflib and btf-extractor's `btf.hh`):
//!
//! - `!` and a signature: `DFMF08FC`, `FMF12FCE` or `FMF06FC` (`BDIF…` is recognised and
//!   refused); a trailing `R` when rotations follow the geometry.
//! - Common header: `u32 size` (the whole header block including itself: 264 for version 1),
//!   `u32 version`, three `char[80]` (measurement setup, image sensor, light source),
//!   `f32 ppmm`, `f32[3]` RGB scale; version > 1: `u32` cosine flag; > 2: `u32` length + XML;
//!   > 3: `u32` channel count + per channel `u32` length + name.
//! - `u32 views`; per view `f32 θ, φ` (radians), `u32 lights` and `lights × (f32 θ, φ)`
//!   (the first view's list is kept; every view must have as many); `u32 width, height`; with
//!   `R`: `u32 count` + `count × f32[9]`.
//! - DFMF: `u32` components, `i32` colour model, `f32[3]` mean, `f32[9]` transform; per channel:
//!   `u8` scalar size (2 = half, 4, 8), `u32 k`, `u32 rows` (= views · lights, row =
//!   view · lights + light), `u32 columns` (= width · height), `k` singular values, `U`
//!   (rows × k, row-major), `S·Vᵀ` (columns × k, row-major). Value = Σ_j U[row, j] · SVᵀ[col, j].
//! - FMF: (FMF1 only) `u8` header version; ≥ 1: `u32` dynamic-range-reduction flag; ≥ 2:
//!   `u32 width, height` + `u16` height map; then `u32 k0`, `u8` scalar size, `u32 k1`
//!   (k = max(1, min(k0, k1))), `u32 rows` (= views · lights · channels, row =
//!   (view · lights + light) · channels + channel), `u32 columns`, `k` singular values, `U`,
//!   `S·Vᵀ` (one for all channels).
//! - Nothing may follow.

use crate::cursor::Cursor;
use crate::error::{MeasuredError, Result};
use crate::plan::{Format, Info, MeasuredBtf, ViewRead, check_read};
use btf_core::Direction;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use std::io::{Read, Seek};
use std::path::Path;

/// ε of the log-luminance colour model and of the dynamic-range reduction.
pub const DRR_EPS: f32 = 1e-5;

/// Header size of a version-1 common header (`size` field included).
pub const HEADER_V1_SIZE: u32 = 264;

/// The body kinds of a UBO2014 file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// Decorrelated full matrix factorization, one factorization per channel (`!DFMF08FC`).
    Dfmf,
    /// Full matrix factorization with the extended header (`!FMF12FCE`).
    Fmf1,
    /// Full matrix factorization, plain (`!FMF06FC`).
    Fmf0,
}

impl Body {
    /// The signature after `!` (without `R`).
    pub fn signature(self) -> &'static [u8] {
        match self {
            Body::Dfmf => b"DFMF08FC",
            Body::Fmf1 => b"FMF12FCE",
            Body::Fmf0 => b"FMF06FC",
        }
    }
}

/// Colour model of a DFMF body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorModel {
    /// 0: the channels are linear R, G, B.
    Rgb,
    /// 11: `c0 = ln(Y + ε)`, `c1`, `c2` chroma ratios: `Y = exp(c0) − ε`, `U = c1·Y + ε`,
    /// `V = c2·Y + ε`, then BT.601 YUV → RGB clamped to [0, 1] (Bonn's decoder).
    #[default]
    LogLumaChroma,
}

impl ColorModel {
    /// The code stored in files (0 or 11).
    pub fn code(self) -> i32 {
        match self {
            ColorModel::Rgb => 0,
            ColorModel::LogLumaChroma => 11,
        }
    }

    /// The model of a code.
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            0 => Some(ColorModel::Rgb),
            11 => Some(ColorModel::LogLumaChroma),
            _ => None,
        }
    }
}

/// YUV → RGB rows of Bonn's decoder (BT.601 analogue YUV).
pub const YUV_TO_RGB: [[f32; 3]; 3] = [
    [1.0, 0.0, 1.139_83],
    [1.0, -0.394_65, -0.580_6],
    [1.0, 2.032_11, 0.0],
];

/// Colour model 11 decoded to RGB: `c` are the three channel values of one texel.
pub fn log_luma_chroma_to_rgb(c: [f32; 3]) -> [f32; 3] {
    let y = c[0].exp() - DRR_EPS;
    let yuv = [y, c[1] * y + DRR_EPS, c[2] * y + DRR_EPS];
    YUV_TO_RGB.map(|row| {
        let x = row[0] * yuv[0] + row[1] * yuv[1] + row[2] * yuv[2];
        if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }
    })
}

/// The common header and geometry of a UBO2014 file.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The body kind.
    pub body: Body,
    /// Whether rotations follow the geometry (signature suffix `R`).
    pub has_rotations: bool,
    /// Header version.
    pub version: u32,
    /// The three `char[80]` fields (measurement setup, image sensor, light source), raw.
    pub strings: [Vec<u8>; 3],
    /// Pixels per millimetre.
    pub ppmm: f32,
    /// RGB scale (kept, not applied: Bonn's readers ignore it).
    pub rgb_scale: [f32; 3],
    /// Cosine flag (version > 1; kept, not applied).
    pub cosine_flag: u32,
    /// XML (version > 2).
    pub xml: Vec<u8>,
    /// Channel names (version > 3); `None` for earlier versions (R, G, B).
    pub channels: Option<Vec<Vec<u8>>>,
    /// View directions, file frame = project frame (θ polar from +z, φ from +x towards +y).
    pub views: Vec<Direction>,
    /// Light directions (the first view's list).
    pub lights: Vec<Direction>,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Rotation matrices (with `R`), 9 floats each.
    pub rotations: Vec<[f32; 9]>,
}

impl Header {
    /// Number of channels (3 unless the version-4 header says otherwise).
    pub fn channel_count(&self) -> usize {
        self.channels.as_ref().map_or(3, Vec::len)
    }
}

/// Where one factorization lies in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorBlock {
    /// Bytes per scalar (2, 4 or 8).
    pub scalar_size: u8,
    /// Components.
    pub k: usize,
    /// Rows of `U`.
    pub rows: usize,
    /// Columns (rows of `S·Vᵀ`).
    pub cols: usize,
    /// Offset of the singular values.
    pub sigma_offset: u64,
    /// Offset of `U`.
    pub u_offset: u64,
    /// Offset of `S·Vᵀ`.
    pub sv_offset: u64,
}

impl FactorBlock {
    /// Bytes of f32 factors once loaded.
    pub fn loaded_bytes(&self) -> u64 {
        4 * (self.k as u64) * (self.rows as u64 + self.cols as u64)
    }
}

/// The body fields of a UBO2014 file (factors not loaded).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyInfo {
    /// DFMF: the components field; FMF: k0.
    pub components: u32,
    /// DFMF colour model (FMF: RGB).
    pub color_model: ColorModel,
    /// DFMF colour mean (kept, not applied).
    pub color_mean: [f32; 3],
    /// DFMF colour transform (kept, not applied: the decoder uses [`YUV_TO_RGB`]).
    pub color_transform: [f32; 9],
    /// FMF1 header version (0 for others).
    pub fmf_header_version: u8,
    /// FMF dynamic range reduction: values are `exp(x) − ε`.
    pub dynamic_range_reduction: bool,
    /// FMF1 ≥ 2: height map `(width, height, values)` (row-major, units undocumented).
    pub height_map: Option<(usize, usize, Vec<u16>)>,
    /// FMF: k1.
    pub components1: u32,
    /// DFMF: one block per channel; FMF: one block for all channels.
    pub blocks: Vec<FactorBlock>,
}

/// One loaded factorization: `U` (rows × k) and `S·Vᵀ` (cols × k), row-major f32.
#[derive(Debug, Clone, PartialEq)]
pub struct Factors {
    /// Components.
    pub k: usize,
    /// Singular values as stored.
    pub sigma: Vec<f32>,
    /// `U`, rows × k.
    pub u: Vec<f32>,
    /// `S·Vᵀ` transposed: cols × k.
    pub sv: Vec<f32>,
}

const SIGNATURES: &str = "DFMF08FC, FMF12FCE or FMF06FC after `!`";

fn read_signature<R: Read + Seek>(c: &mut Cursor<R>) -> Result<(Body, bool)> {
    let bang = c.u8("signature `!`")?;
    if bang != b'!' {
        return Err(c.corrupt(0, "signature", format!("{:?}", bang as char), SIGNATURES));
    }
    let four = c.bytes(4, "signature")?;
    let (body, rest): (Body, &[u8]) = match &four[..] {
        b"DFMF" => (Body::Dfmf, b"08FC"),
        b"FMF1" => (Body::Fmf1, b"2FCE"),
        b"FMF0" => (Body::Fmf0, b"6FC"),
        other => {
            let what = if other == b"BDIF" {
                "signature (BDIF is not supported)"
            } else {
                "signature"
            };
            return Err(c.corrupt(1, what, String::from_utf8_lossy(other), SIGNATURES));
        }
    };
    let got = c.bytes(rest.len() as u64, "signature")?;
    if got != rest {
        let mut s = four.clone();
        s.extend_from_slice(&got);
        return Err(c.corrupt(1, "signature", String::from_utf8_lossy(&s), SIGNATURES));
    }
    let at = c.pos();
    let rot = c.remaining() > 0 && c.u8("rotation flag")? == b'R';
    if !rot {
        c.seek_to(at)?;
    }
    Ok((body, rot))
}

fn read_direction<R: Read + Seek>(c: &mut Cursor<R>, what: &str) -> Result<Direction> {
    let at = c.pos();
    let theta = c.f32(what)?;
    let phi = c.f32(what)?;
    let ok =
        theta.is_finite() && phi.is_finite() && (0.0..std::f32::consts::FRAC_PI_2).contains(&theta);
    if !ok {
        return Err(c.corrupt(
            at,
            what,
            format!("(θ {theta}, φ {phi}) rad"),
            "finite angles with θ in [0, π/2)",
        ));
    }
    Ok(Direction {
        theta: f64::from(theta),
        phi: f64::from(phi),
    })
}

fn read_len_prefixed<R: Read + Seek>(c: &mut Cursor<R>, what: &str) -> Result<Vec<u8>> {
    let n = c.u32(what)?;
    c.bytes(u64::from(n), what)
}

/// Parses the signature, common header and geometry.
pub(crate) fn read_header<R: Read + Seek>(c: &mut Cursor<R>) -> Result<Header> {
    let (body, has_rotations) = read_signature(c)?;
    let start = c.pos();
    let size = c.u32("header size")?;
    let version = c.u32("header version")?;
    if version == 0 {
        return Err(c.corrupt(start + 4, "header version", 0, ">= 1"));
    }
    let mut strings: [Vec<u8>; 3] = Default::default();
    for (s, what) in strings
        .iter_mut()
        .zip(["measurement setup", "image sensor", "light source"])
    {
        *s = c.bytes(80, what)?;
    }
    let ppmm = c.f32("ppmm")?;
    let rgb_scale = [
        c.f32("RGB scale")?,
        c.f32("RGB scale")?,
        c.f32("RGB scale")?,
    ];
    let cosine_flag = if version > 1 {
        c.u32("cosine flag")?
    } else {
        0
    };
    let xml = if version > 2 {
        read_len_prefixed(c, "XML")?
    } else {
        Vec::new()
    };
    let channels = if version > 3 {
        let at = c.pos();
        let n = c.u32("channel count")?;
        if n != 3 {
            return Err(c.corrupt(
                at,
                "channel count",
                n,
                "3 (R, G, B or a 3-channel colour model)",
            ));
        }
        let mut names = Vec::new();
        for _ in 0..n {
            names.push(read_len_prefixed(c, "channel name")?);
        }
        Some(names)
    } else {
        None
    };
    let read = c.pos() - start;
    if u64::from(size) != read {
        return Err(c.corrupt(
            start,
            "header size",
            size,
            format!("{read} (the bytes of a version-{version} header)"),
        ));
    }
    let at = c.pos();
    let nv = c.u32("view count")?;
    c.need(u64::from(nv) * 12, "view list")?;
    if nv == 0 {
        return Err(c.corrupt(at, "view count", 0, ">= 1"));
    }
    let mut views = Vec::with_capacity(nv as usize);
    let mut lights = Vec::new();
    for v in 0..nv {
        views.push(read_direction(c, &format!("direction of view {v}"))?);
        let at = c.pos();
        let nl = c.u32("light count")?;
        if v == 0 {
            if nl == 0 {
                return Err(c.corrupt(at, "light count of view 0", 0, ">= 1"));
            }
            c.need(u64::from(nl) * 8, "light list")?;
            lights.reserve(nl as usize);
            for l in 0..nl {
                lights.push(read_direction(c, &format!("direction of light {l}"))?);
            }
        } else if nl as usize != lights.len() {
            return Err(c.corrupt(
                at,
                format!("light count of view {v}"),
                nl,
                format!("{} (the first view's)", lights.len()),
            ));
        } else {
            c.skip(u64::from(nl) * 8, "light list")?;
        }
    }
    let at = c.pos();
    let width = c.u32("width")? as usize;
    let height = c.u32("height")? as usize;
    if width == 0
        || height == 0
        || width
            .checked_mul(height)
            .is_none_or(|n| n > u32::MAX as usize)
    {
        return Err(c.corrupt(
            at,
            "image size",
            format!("{width} × {height}"),
            "width, height >= 1 and width · height < 2^32",
        ));
    }
    let mut rotations = Vec::new();
    if has_rotations {
        let n = c.u32("rotation count")?;
        c.need(u64::from(n) * 36, "rotations")?;
        for _ in 0..n {
            let mut m = [0.0f32; 9];
            for x in &mut m {
                *x = c.f32("rotation")?;
            }
            rotations.push(m);
        }
    }
    Ok(Header {
        body,
        has_rotations,
        version,
        strings,
        ppmm,
        rgb_scale,
        cosine_flag,
        xml,
        channels,
        views,
        lights,
        width,
        height,
        rotations,
    })
}

/// Reads a factor block's size fields (at the cursor: `k` already read by the caller) and
/// skips its data.
fn factor_block<R: Read + Seek>(
    c: &mut Cursor<R>,
    what: &str,
    scalar_size: u8,
    k: usize,
    rows: usize,
    cols: usize,
) -> Result<FactorBlock> {
    let s = u64::from(scalar_size);
    let sigma_offset = c.pos();
    c.skip(s * k as u64, &format!("{what} singular values"))?;
    let u_offset = c.pos();
    c.skip(
        s * k as u64 * rows as u64,
        &format!("{what} U ({rows} × {k})"),
    )?;
    let sv_offset = c.pos();
    c.skip(
        s * k as u64 * cols as u64,
        &format!("{what} S·Vᵀ ({cols} × {k})"),
    )?;
    Ok(FactorBlock {
        scalar_size,
        k,
        rows,
        cols,
        sigma_offset,
        u_offset,
        sv_offset,
    })
}

fn scalar_size<R: Read + Seek>(c: &mut Cursor<R>, what: &str) -> Result<u8> {
    let at = c.pos();
    let s = c.u8(what)?;
    if ![2, 4, 8].contains(&s) {
        return Err(c.corrupt(at, what, s, "2 (half), 4 or 8"));
    }
    Ok(s)
}

fn check_dim<R: Read + Seek>(
    c: &Cursor<R>,
    at: u64,
    what: String,
    found: u32,
    expected: usize,
    why: &str,
) -> Result<()> {
    if found as usize != expected {
        return Err(c.corrupt(at, what, found, format!("{expected} ({why})")));
    }
    Ok(())
}

/// Parses the body fields and checks that nothing follows.
pub(crate) fn read_body<R: Read + Seek>(c: &mut Cursor<R>, h: &Header) -> Result<BodyInfo> {
    let (nv, nl) = (h.views.len(), h.lights.len());
    let rows = nv * nl;
    let cols = h.width * h.height;
    let channels = h.channel_count();
    let vl = format!("views · lights = {nv} · {nl}");
    let wh = format!("width · height = {} · {}", h.width, h.height);
    let mut info = BodyInfo {
        components: 0,
        color_model: ColorModel::Rgb,
        color_mean: [0.0; 3],
        color_transform: [0.0; 9],
        fmf_header_version: 0,
        dynamic_range_reduction: false,
        height_map: None,
        components1: 0,
        blocks: Vec::new(),
    };
    match h.body {
        Body::Dfmf => {
            info.components = c.u32("components")?;
            let at = c.pos();
            let code = c.i32("colour model")?;
            info.color_model = ColorModel::from_code(code).ok_or_else(|| {
                c.corrupt(
                    at,
                    "colour model",
                    code,
                    "0 (RGB) or 11 (log-luminance + chroma)",
                )
            })?;
            for x in &mut info.color_mean {
                *x = c.f32("colour mean")?;
            }
            for x in &mut info.color_transform {
                *x = c.f32("colour transform")?;
            }
            for ch in 0..channels {
                let what = format!("channel {ch}");
                let size = scalar_size(c, &format!("{what} scalar size"))?;
                let at = c.pos();
                let k = c.u32("components")?;
                if k == 0 {
                    return Err(c.corrupt(at, format!("{what} components"), 0, ">= 1"));
                }
                let at = c.pos();
                let r = c.u32("rows")?;
                check_dim(c, at, format!("{what} rows"), r, rows, &vl)?;
                let at = c.pos();
                let cl = c.u32("columns")?;
                check_dim(c, at, format!("{what} columns"), cl, cols, &wh)?;
                info.blocks
                    .push(factor_block(c, &what, size, k as usize, rows, cols)?);
            }
        }
        Body::Fmf1 | Body::Fmf0 => {
            if h.body == Body::Fmf1 {
                let at = c.pos();
                info.fmf_header_version = c.u8("FMF header version")?;
                if info.fmf_header_version >= 3 {
                    return Err(c.corrupt(
                        at,
                        "FMF header version",
                        info.fmf_header_version,
                        "0, 1 or 2",
                    ));
                }
                if info.fmf_header_version >= 1 {
                    info.dynamic_range_reduction = c.u32("dynamic range reduction flag")? != 0;
                }
                if info.fmf_header_version >= 2 {
                    let hw = c.u32("height map width")? as u64;
                    let hh = c.u32("height map height")? as u64;
                    let n = hw * hh;
                    let bytes = c.bytes(2 * n, "height map")?;
                    let values = bytes
                        .chunks_exact(2)
                        .map(|b| u16::from_le_bytes([b[0], b[1]]))
                        .collect();
                    if n > 0 {
                        info.height_map = Some((hw as usize, hh as usize, values));
                    }
                }
            }
            info.components = c.u32("components k0")?;
            let size = scalar_size(c, "scalar size")?;
            info.components1 = c.u32("components k1")?;
            let k = info.components.min(info.components1).max(1) as usize;
            let at = c.pos();
            let r = c.u32("rows")?;
            check_dim(
                c,
                at,
                "rows".into(),
                r,
                rows * channels,
                &format!("{vl} · {channels} channels"),
            )?;
            let at = c.pos();
            let cl = c.u32("columns")?;
            check_dim(c, at, "columns".into(), cl, cols, &wh)?;
            info.blocks
                .push(factor_block(c, "factors", size, k, rows * channels, cols)?);
        }
    }
    if c.remaining() != 0 {
        return Err(c.corrupt(
            c.pos(),
            "end of file",
            format!("{} more bytes", c.remaining()),
            format!("the end of the file at byte {}", c.pos()),
        ));
    }
    Ok(info)
}

fn read_scalars<R: Read + Seek>(
    c: &mut Cursor<R>,
    offset: u64,
    n: usize,
    size: u8,
    what: &str,
    check: Option<usize>,
) -> Result<Vec<f32>> {
    c.seek_to(offset)?;
    let bytes = c.bytes(n as u64 * u64::from(size), what)?;
    let s = size as usize;
    let values: Vec<f32> = bytes
        .chunks_exact(s)
        .map(|b| match s {
            2 => half::f16::from_le_bytes([b[0], b[1]]).to_f32(),
            4 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            _ => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32,
        })
        .collect();
    if let Some(k) = check
        && let Some(i) = values.iter().position(|x| !x.is_finite())
    {
        return Err(c.corrupt(
            offset + (i * s) as u64,
            format!("{what} entry ({}, {})", i / k, i % k),
            values[i],
            "a finite number (f32 range)",
        ));
    }
    Ok(values)
}

/// Loads the factors of `block`, checking every entry of `U` and `S·Vᵀ` is finite.
pub(crate) fn load_block<R: Read + Seek>(
    c: &mut Cursor<R>,
    block: &FactorBlock,
    what: &str,
) -> Result<Factors> {
    let mut read = |offset, n, part: &str, check| {
        read_scalars(
            c,
            offset,
            n,
            block.scalar_size,
            &format!("{what} {part}"),
            check,
        )
    };
    let sigma = read(block.sigma_offset, block.k, "singular values", None)?;
    let u = read(block.u_offset, block.rows * block.k, "U", Some(block.k))?;
    let sv = read(block.sv_offset, block.cols * block.k, "S·Vᵀ", Some(block.k))?;
    Ok(Factors {
        k: block.k,
        sigma,
        u,
        sv,
    })
}

/// The decodable content of a UBO2014 file: header, body fields and loaded factors.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Header and geometry.
    pub header: Header,
    /// Body fields.
    pub body: BodyInfo,
    /// DFMF: one per channel; FMF: one.
    pub factors: Vec<Factors>,
}

impl Model {
    /// Parses a whole `.btf` file held in memory (`name` is used in errors).
    pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<Model> {
        let mut c = Cursor::new(std::io::Cursor::new(bytes), name)?;
        let header = read_header(&mut c)?;
        let body = read_body(&mut c, &header)?;
        let factors = load_all(&mut c, &body)?;
        Ok(Model {
            header,
            body,
            factors,
        })
    }

    /// The values `at` asks for: `lights × rows × cols × 3` linear RGB (see
    /// [`MeasuredBtf::read_view`]). Indices must be valid (unchecked here).
    pub fn decode_view(&self, at: ViewRead<'_>, out: &mut [f32]) {
        let ViewRead {
            view,
            lights,
            region,
        } = at;
        let h = &self.header;
        let nl_file = h.lights.len();
        let (rows, cols) = (region.rows(), region.cols());
        let ntex = rows * cols;
        let nl = lights.len();
        let channels = 3;
        // Texel t of the output ↔ file column (region.row(r)) · width + region.col(c).
        let columns: Vec<usize> = (0..ntex)
            .map(|t| region.row(t / cols) * h.width + region.col(t % cols))
            .collect();
        for ch in 0..channels {
            let (f, row_of): (&Factors, Box<dyn Fn(usize) -> usize>) = match h.body {
                Body::Dfmf => (&self.factors[ch], Box::new(|lv| lv)),
                _ => (&self.factors[0], Box::new(move |lv| lv * channels + ch)),
            };
            let k = f.k;
            let mut usel = Vec::with_capacity(nl * k);
            for &l in lights {
                let row = row_of(view * nl_file + l);
                usel.extend_from_slice(&f.u[row * k..(row + 1) * k]);
            }
            let mut svsel = Vec::with_capacity(ntex * k);
            for &col in &columns {
                svsel.extend_from_slice(&f.sv[col * k..(col + 1) * k]);
            }
            let mut p = Mat::<f32>::zeros(nl, ntex);
            matmul(
                p.as_mut(),
                Accum::Replace,
                MatRef::from_row_major_slice(&usel, nl, k),
                MatRef::from_row_major_slice(&svsel, ntex, k).transpose(),
                1.0f32,
                Par::Seq,
            );
            for li in 0..nl {
                for t in 0..ntex {
                    out[(li * ntex + t) * 3 + ch] = p[(li, t)];
                }
            }
        }
        let model = self.body.color_model;
        let drr = self.body.dynamic_range_reduction;
        for px in out.chunks_exact_mut(3) {
            let mut c = [px[0], px[1], px[2]];
            if model == ColorModel::LogLumaChroma {
                c = log_luma_chroma_to_rgb(c);
            }
            if drr {
                c = c.map(|x| x.exp() - DRR_EPS);
            }
            px.copy_from_slice(&c);
        }
    }

    /// Bytes of the loaded factors.
    pub fn resident_bytes(&self) -> u64 {
        self.body.blocks.iter().map(FactorBlock::loaded_bytes).sum()
    }
}

fn load_all<R: Read + Seek>(c: &mut Cursor<R>, body: &BodyInfo) -> Result<Vec<Factors>> {
    body.blocks
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let what = if body.blocks.len() == 1 {
                "factors".to_string()
            } else {
                format!("channel {i}")
            };
            load_block(c, b, &what)
        })
        .collect()
}

/// A UBO2014 `.btf` file opened for streaming: the header and body fields are parsed at
/// [`Ubo2014::open`], the factors loaded at the first [`MeasuredBtf::read_view`].
pub struct Ubo2014 {
    info: Info,
    header: Header,
    body: BodyInfo,
    cursor: Cursor<std::io::BufReader<std::fs::File>>,
    model: Option<Model>,
}

impl Ubo2014 {
    /// Opens `path` and parses everything but the factor data (checking every size).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let f = std::fs::File::open(path).map_err(|e| MeasuredError::io(path, "open", e))?;
        let mut cursor = Cursor::new(std::io::BufReader::new(f), path)?;
        let header = read_header(&mut cursor)?;
        let body = read_body(&mut cursor, &header)?;
        let info = Info {
            format: match header.body {
                Body::Dfmf => Format::Ubo2014Dfmf,
                _ => Format::Ubo2014Fmf,
            },
            path: path.to_path_buf(),
            width: header.width,
            height: header.height,
            views: header.views.clone(),
            lights: header.lights.clone(),
            resident_bytes: body.blocks.iter().map(FactorBlock::loaded_bytes).sum(),
        };
        Ok(Ubo2014 {
            info,
            header,
            body,
            cursor,
            model: None,
        })
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The body fields.
    pub fn body(&self) -> &BodyInfo {
        &self.body
    }

    /// Loads the factors (once) and returns the model.
    pub fn model(&mut self) -> Result<&Model> {
        if self.model.is_none() {
            let factors = load_all(&mut self.cursor, &self.body)?;
            self.model = Some(Model {
                header: self.header.clone(),
                body: self.body.clone(),
                factors,
            });
        }
        Ok(self.model.as_ref().expect("loaded above"))
    }
}

impl MeasuredBtf for Ubo2014 {
    fn info(&self) -> &Info {
        &self.info
    }

    fn read_view(&mut self, at: ViewRead<'_>, out: &mut [f32]) -> Result<()> {
        check_read(&self.info, at, out)?;
        self.model()?.decode_view(at, out);
        Ok(())
    }
}
