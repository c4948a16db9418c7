//! Writers: UBO2014 DFMF and FMF `.btf` files (per-channel or joint SVD, f16 factors) and UTIA
//! folders of EXR images. Every file is written atomically (`PATH.tmp`, then renamed; a folder
//! is staged as `PATH.tmp/` and renamed as a whole).

use crate::error::{MeasuredError, Result};
use crate::ubo2014::{Body, ColorModel, DRR_EPS, HEADER_V1_SIZE, YUV_TO_RGB};
use btf_core::{Btf, Direction, Image};
use codec_pca_view::linalg::{gram, project, to_f32, top_eigen};
use faer::Par;
use half::f16;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Options of the DFMF / FMF writers.
#[derive(Debug, Clone, Copy)]
pub struct FactorOptions {
    /// Components per channel (DFMF) or in total (FMF); capped at the matrix rank bound
    /// `min(rows, columns)`.
    pub components: usize,
    /// Colour model (DFMF only; FMF always stores RGB).
    pub color_model: ColorModel,
    /// Parallelism of the products (faer's `Par`, passed to every call; nothing global).
    pub par: Par,
}

impl Default for FactorOptions {
    fn default() -> Self {
        FactorOptions {
            components: 16,
            color_model: ColorModel::LogLumaChroma,
            par: Par::Seq,
        }
    }
}

fn check_input(values: &Btf, views: &[Direction], lights: &[Direction], k: usize) -> Result<()> {
    let s = values.shape();
    if views.len() != s.views || lights.len() != s.lights {
        return Err(MeasuredError::invalid(
            "directions",
            format!("{} views, {} lights", views.len(), lights.len()),
            format!("{} views, {} lights (the values' shape)", s.views, s.lights),
        ));
    }
    for (i, d) in views.iter().chain(lights).enumerate() {
        let upper = (0.0..std::f64::consts::FRAC_PI_2).contains(&d.theta) && d.phi.is_finite();
        if !upper {
            return Err(MeasuredError::invalid(
                "direction",
                format!("#{i} (views, then lights) = ({}, {}) rad", d.theta, d.phi),
                "finite angles with θ in [0, π/2)",
            ));
        }
    }
    if k == 0 {
        return Err(MeasuredError::invalid("components", 0, ">= 1"));
    }
    let u32ok = |n: usize| u32::try_from(n).is_ok();
    if !(u32ok(s.views * s.lights * 3) && u32ok(s.slice_texels()) && u32ok(s.cols) && u32ok(s.rows))
    {
        return Err(MeasuredError::invalid(
            "shape",
            format!("{s:?}"),
            "views · lights · 3 and rows · cols below 2^32",
        ));
    }
    Ok(())
}

/// RGB → the three channels of `model` (inverse of the decoder, exact up to rounding where
/// the RGB lies in [0, 1]; model 11 clamps negative RGB to 0 first).
pub fn encode_color(model: ColorModel, rgb: [f32; 3]) -> [f32; 3] {
    match model {
        ColorModel::Rgb => rgb,
        ColorModel::LogLumaChroma => {
            let rgb = rgb.map(|x| if x.is_finite() { x.max(0.0) } else { 0.0 });
            let yuv = rgb_to_yuv(rgb);
            let y = yuv[0].max(0.0);
            let ratio = |c: f32| {
                if y > 1e-6 {
                    ((c - DRR_EPS) / y).clamp(-64.0, 64.0)
                } else {
                    0.0
                }
            };
            [(y + DRR_EPS).ln(), ratio(yuv[1]), ratio(yuv[2])]
        }
    }
}

/// The inverse of [`YUV_TO_RGB`] applied to `rgb` (computed in f64 from the decoder's matrix,
/// so encoding and decoding are each other's inverse).
fn rgb_to_yuv(rgb: [f32; 3]) -> [f32; 3] {
    let m = YUV_TO_RGB.map(|r| r.map(f64::from));
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let cof = |i: usize, j: usize| {
        let (a, b) = ((i + 1) % 3, (i + 2) % 3);
        let (c, d) = ((j + 1) % 3, (j + 2) % 3);
        m[a][c] * m[b][d] - m[a][d] * m[b][c]
    };
    let x = rgb.map(f64::from);
    // inverse[i][j] = cof(j, i) / det
    [0, 1, 2].map(|i| ((0..3).map(|j| cof(j, i) * x[j]).sum::<f64>() / det) as f32)
}

/// A rank-k factorization `M ≈ U · SVᵀ` of the row-major `rows × cols` matrix `m`, balanced
/// per component (max |U_j| = max |SV_j|, so both fit f16) and rounded to f16.
struct Fit {
    k: usize,
    sigma: Vec<f16>,
    u: Vec<f16>,
    sv: Vec<f16>,
}

fn factorize(m: &[f32], rows: usize, cols: usize, k: usize, par: Par, what: &str) -> Result<Fit> {
    let k = k.min(rows).min(cols);
    let fail = |source| MeasuredError::Factorization {
        what: what.to_string(),
        source,
    };
    // u: rows × k, sv: cols × k (row-major f32).
    let (lambda, u, sv) = if rows <= cols {
        // x = Mᵀ (cols × rows); Gram = M Mᵀ; basis rows = left singular vectors.
        let mut x = vec![0.0f32; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                x[c * rows + r] = m[r * cols + c];
            }
        }
        let (lambda, basis) = top_eigen(&gram(&x, rows, par), k).map_err(fail)?;
        let basis = to_f32(basis.as_ref());
        let sv = project(&x, rows, basis.as_ref(), par); // cols × k
        let u = faer::Mat::from_fn(rows, k, |i, j| basis[(j, i)]);
        (lambda, u, sv)
    } else {
        let (lambda, basis) = top_eigen(&gram(m, cols, par), k).map_err(fail)?;
        let basis = to_f32(basis.as_ref());
        let u = project(m, cols, basis.as_ref(), par); // rows × k
        let sv = faer::Mat::from_fn(cols, k, |i, j| basis[(j, i)]);
        (lambda, u, sv)
    };
    let mut fu = vec![f16::ZERO; rows * k];
    let mut fsv = vec![f16::ZERO; cols * k];
    for j in 0..k {
        let a = (0..rows).map(|i| u[(i, j)].abs()).fold(0.0f32, f32::max);
        let b = (0..cols).map(|i| sv[(i, j)].abs()).fold(0.0f32, f32::max);
        let d = if a > 0.0 && b > 0.0 {
            (b / a).sqrt()
        } else {
            1.0
        };
        for i in 0..rows {
            fu[i * k + j] = f16::from_f32(u[(i, j)] * d);
        }
        for i in 0..cols {
            fsv[i * k + j] = f16::from_f32(sv[(i, j)] / d);
        }
    }
    if let Some(i) = fu.iter().chain(&fsv).position(|x| !x.is_finite()) {
        return Err(MeasuredError::invalid(
            "values",
            format!("{what}: factor entry {i} beyond the f16 range"),
            "balanced factors below 65504 in magnitude (values below about 1e9)",
        ));
    }
    let sigma = lambda
        .iter()
        .map(|&l| f16::from_f32((l.max(0.0).sqrt() as f32).min(f16::MAX.to_f32())))
        .collect();
    Ok(Fit {
        k,
        sigma,
        u: fu,
        sv: fsv,
    })
}

fn put_u32(out: &mut Vec<u8>, x: u32) {
    out.extend_from_slice(&x.to_le_bytes());
}
fn put_f32(out: &mut Vec<u8>, x: f32) {
    out.extend_from_slice(&x.to_le_bytes());
}
fn put_f16s(out: &mut Vec<u8>, xs: &[f16]) {
    for x in xs {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Writes `!SIGNATURE`, a version-1 common header and the geometry.
fn write_common(
    out: &mut Vec<u8>,
    body: Body,
    shape: btf_core::BtfShape,
    views: &[Direction],
    lights: &[Direction],
) {
    out.push(b'!');
    out.extend_from_slice(body.signature());
    put_u32(out, HEADER_V1_SIZE);
    put_u32(out, 1);
    for text in ["flatbtf", "flatbtf btf-measured", "flatbtf"] {
        let mut field = [0u8; 80];
        field[..text.len()].copy_from_slice(text.as_bytes());
        out.extend_from_slice(&field);
    }
    put_f32(out, 0.0); // ppmm: unknown
    for _ in 0..3 {
        put_f32(out, 1.0);
    }
    put_u32(out, views.len() as u32);
    for v in views {
        put_f32(out, v.theta as f32);
        put_f32(out, v.phi as f32);
        put_u32(out, lights.len() as u32);
        for l in lights {
            put_f32(out, l.theta as f32);
            put_f32(out, l.phi as f32);
        }
    }
    put_u32(out, shape.cols as u32);
    put_u32(out, shape.rows as u32);
}

/// Encodes `values` (with its view and light directions, project frame) as a DFMF `.btf` file
/// in memory: colour model `opts.color_model`, one SVD per channel of the `(views · lights) ×
/// (rows · cols)` matrix (row `v · lights + l`, column `row · cols + col`), `opts.components`
/// components each, f16 factors balanced per component, singular values in f16.
pub fn encode_dfmf(
    values: &Btf,
    views: &[Direction],
    lights: &[Direction],
    opts: &FactorOptions,
) -> Result<Vec<u8>> {
    check_input(values, views, lights, opts.components)?;
    let s = values.shape();
    let (rows, cols) = (s.views * s.lights, s.slice_texels());
    let mut out = Vec::new();
    write_common(&mut out, Body::Dfmf, s, views, lights);
    let k = opts.components.min(rows).min(cols);
    put_u32(&mut out, k as u32);
    out.extend_from_slice(&opts.color_model.code().to_le_bytes());
    for _ in 0..3 {
        put_f32(&mut out, 0.0);
    }
    // The colour transform field (informational: decoders use the model's fixed matrix).
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let transform = match opts.color_model {
        ColorModel::Rgb => identity,
        ColorModel::LogLumaChroma => YUV_TO_RGB,
    };
    for x in transform.iter().flatten() {
        put_f32(&mut out, *x);
    }
    // One channel at a time: its matrix (and the factorization's transposed copy) only.
    let mut plane = vec![0.0f32; rows * cols];
    let mut buf = vec![0.0f32; 3 * cols];
    for ch in 0..3 {
        for r in 0..rows {
            values.read_f32(3 * r * cols, &mut buf);
            for (t, px) in buf.chunks_exact(3).enumerate() {
                plane[r * cols + t] = encode_color(opts.color_model, [px[0], px[1], px[2]])[ch];
            }
        }
        let fit = factorize(
            &plane,
            rows,
            cols,
            opts.components,
            opts.par,
            &format!("channel {ch}"),
        )?;
        put_factors(&mut out, &fit, rows, cols);
    }
    Ok(out)
}

/// One factor block: scalar size 2 (f16), k, rows, columns, the singular values, U and S·Vᵀ.
fn put_factors(out: &mut Vec<u8>, fit: &Fit, rows: usize, cols: usize) {
    out.push(2);
    put_u32(out, fit.k as u32);
    put_u32(out, rows as u32);
    put_u32(out, cols as u32);
    put_f16s(out, &fit.sigma);
    put_f16s(out, &fit.u);
    put_f16s(out, &fit.sv);
}

/// Encodes `values` as an FMF `.btf` file (`!FMF12FCE`, FMF header version 1, no dynamic range
/// reduction): one SVD of the `(views · lights · 3) × (rows · cols)` matrix of linear RGB (row
/// `(v · lights + l) · 3 + channel`), `opts.components` components, f16 factors.
pub fn encode_fmf(
    values: &Btf,
    views: &[Direction],
    lights: &[Direction],
    opts: &FactorOptions,
) -> Result<Vec<u8>> {
    encode_fmf_with_heights(values, views, lights, opts, None)
}

/// [`encode_fmf`] with a height map (FMF header version 2): `(width, height, codes)`,
/// row-major in the file's texel order (index r · W + c, the project's row r), which
/// [`crate::height_map`] reads back.
pub fn encode_fmf_with_heights(
    values: &Btf,
    views: &[Direction],
    lights: &[Direction],
    opts: &FactorOptions,
    heights: Option<(usize, usize, &[u16])>,
) -> Result<Vec<u8>> {
    check_input(values, views, lights, opts.components)?;
    if let Some((w, h, codes)) = heights
        && codes.len() != w * h
    {
        return Err(MeasuredError::invalid(
            "height map",
            format!("{} codes for {w} x {h}", codes.len()),
            "width · height codes",
        ));
    }
    let s = values.shape();
    let (lv, cols) = (s.views * s.lights, s.slice_texels());
    let rows = 3 * lv;
    let mut m = vec![0.0f32; rows * cols];
    let mut buf = vec![0.0f32; 3 * cols];
    for r in 0..lv {
        values.read_f32(3 * r * cols, &mut buf);
        for (t, px) in buf.chunks_exact(3).enumerate() {
            for ch in 0..3 {
                m[(3 * r + ch) * cols + t] = if px[ch].is_finite() { px[ch] } else { 0.0 };
            }
        }
    }
    let fit = factorize(&m, rows, cols, opts.components, opts.par, "factors")?;
    let mut out = Vec::new();
    write_common(&mut out, Body::Fmf1, s, views, lights);
    out.push(if heights.is_some() { 2 } else { 1 }); // FMF header version
    put_u32(&mut out, 0); // no dynamic range reduction
    if let Some((w, h, codes)) = heights {
        put_u32(&mut out, w as u32);
        put_u32(&mut out, h as u32);
        out.extend(codes.iter().flat_map(|c| c.to_le_bytes()));
    }
    put_u32(&mut out, fit.k as u32);
    put_factors(&mut out, &fit, rows, cols);
    Ok(out)
}

/// Bytes [`encode_dfmf`] / [`encode_fmf`] hold besides the input and the output: the matrix
/// being factored and its transposed copy (f32), the Gram matrix of its smaller side (f64).
/// (FMF's matrix has 3 × the rows.) A caller can refuse a conversion above its budget first.
pub fn factor_memory_bytes(shape: btf_core::BtfShape, fmf: bool) -> u64 {
    let rows = (shape.views * shape.lights * if fmf { 3 } else { 1 }) as u64;
    let cols = shape.slice_texels() as u64;
    let small = rows.min(cols);
    (8 * rows)
        .saturating_mul(cols)
        .saturating_add((8 * small).saturating_mul(small))
}

/// `path` with `.tmp` appended.
fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// Writes `bytes` to `path` atomically (`PATH.tmp`, then rename).
pub fn write_file_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let path = path.as_ref();
    let tmp = tmp_path(path);
    let res = (|| {
        let mut f =
            std::fs::File::create(&tmp).map_err(|e| MeasuredError::io(&tmp, "create", e))?;
        f.write_all(bytes)
            .map_err(|e| MeasuredError::io(&tmp, "write", e))?;
        f.sync_all()
            .map_err(|e| MeasuredError::io(&tmp, "sync", e))?;
        std::fs::rename(&tmp, path).map_err(|e| MeasuredError::io(path, "rename into place", e))
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Rounds a direction to the integer degrees of a UTIA / UBO2003 name.
fn degrees(d: Direction) -> (u32, u32) {
    let (t, p) = d.to_degrees();
    (
        t.round().max(0.0) as u32,
        p.rem_euclid(360.0).round() as u32 % 360,
    )
}

/// Writes `values` as a UTIA folder at `dir`: `tv%03d_pv%03d/tl%03d_pl%03d_tv%03d_pv%03d.exr`
/// (angles rounded to whole degrees; two directions with the same name are an error), linear
/// RGB as 32-bit float EXR (btf-core's lossless EXR writer; UTIA's own files are half float,
/// which every reader accepts alike), the image's first line = the project's last row (see the
/// crate docs). Staged in `DIR.tmp/` and renamed onto `dir`, which must not exist.
pub fn write_utia_exr(
    dir: impl AsRef<Path>,
    values: &Btf,
    views: &[Direction],
    lights: &[Direction],
) -> Result<()> {
    let dir = dir.as_ref();
    check_input(values, views, lights, 1)?;
    for (what, dirs) in [("view", views), ("light", lights)] {
        let names: Vec<_> = dirs.iter().map(|&d| degrees(d)).collect();
        for (i, n) in names.iter().enumerate() {
            if let Some(j) = names[..i].iter().position(|m| m == n) {
                return Err(MeasuredError::invalid(
                    "UTIA directions",
                    format!("{what}s {j} and {i} both round to θ {}°, φ {}°", n.0, n.1),
                    "directions distinct in whole degrees",
                ));
            }
        }
    }
    if dir.exists() {
        return Err(MeasuredError::invalid(
            "UTIA output folder",
            dir.display(),
            "a folder that does not exist yet",
        ));
    }
    let tmp = tmp_path(dir);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)
            .map_err(|e| MeasuredError::io(&tmp, "remove stale staging folder", e))?;
    }
    let s = values.shape();
    let res = (|| {
        for (v, &vd) in views.iter().enumerate() {
            let (tv, pv) = degrees(vd);
            let sub = tmp.join(format!("tv{tv:03}_pv{pv:03}"));
            std::fs::create_dir_all(&sub)
                .map_err(|e| MeasuredError::io(&sub, "create folder", e))?;
            for (l, &ld) in lights.iter().enumerate() {
                let (tl, pl) = degrees(ld);
                let mut img = Image::new(s.cols, s.rows)
                    .map_err(|e| MeasuredError::invalid("image", e, "a valid size"))?;
                for r in 0..s.rows {
                    for c in 0..s.cols {
                        img.set(s.rows - 1 - r, c, values.get(v, l, r, c));
                    }
                }
                let file = sub.join(format!("tl{tl:03}_pl{pl:03}_tv{tv:03}_pv{pv:03}.exr"));
                btf_core::write_exr_rgb(&file, &img)?;
            }
        }
        std::fs::rename(&tmp, dir).map_err(|e| MeasuredError::io(dir, "rename into place", e))
    })();
    if res.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    res
}

impl FactorOptions {
    /// Checked options from the command-line values: `components >= 1`, `color_model` 0 or 11
    /// (sequential products; set [`FactorOptions::par`] for more threads).
    pub fn new(components: usize, color_model: i32) -> Result<Self> {
        if components == 0 {
            return Err(MeasuredError::invalid("components", 0, ">= 1"));
        }
        let color_model = ColorModel::from_code(color_model).ok_or_else(|| {
            MeasuredError::invalid(
                "colour model",
                color_model,
                "0 (RGB) or 11 (log-luminance + chroma)",
            )
        })?;
        Ok(FactorOptions {
            components,
            color_model,
            par: Par::Seq,
        })
    }
}

/// The formats a converter writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// UBO2014 DFMF `.btf` ([`encode_dfmf`]).
    Dfmf,
    /// UBO2014 FMF `.btf` ([`encode_fmf`]).
    Fmf,
    /// UTIA folder of EXR images ([`write_utia_exr`]).
    UtiaExr,
}

/// The names [`OutputFormat`] parses.
pub const OUTPUT_FORMATS: &str = "dfmf, fmf, utia-exr";

impl std::str::FromStr for OutputFormat {
    type Err = MeasuredError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "dfmf" => Ok(OutputFormat::Dfmf),
            "fmf" => Ok(OutputFormat::Fmf),
            "utia-exr" => Ok(OutputFormat::UtiaExr),
            other => Err(MeasuredError::invalid(
                "output format",
                other,
                OUTPUT_FORMATS,
            )),
        }
    }
}

impl OutputFormat {
    /// Extra bytes the writer holds besides its input ([`factor_memory_bytes`]; 0 for UTIA).
    pub fn memory_bytes(self, shape: btf_core::BtfShape) -> u64 {
        match self {
            OutputFormat::Dfmf => factor_memory_bytes(shape, false),
            OutputFormat::Fmf => factor_memory_bytes(shape, true),
            OutputFormat::UtiaExr => 0,
        }
    }
}

/// Writes `values` as `format` at `path`, atomically (temporary name, then rename; `opts` is
/// unused for UTIA): the one writer of every output format.
pub fn write_as(
    format: OutputFormat,
    path: impl AsRef<Path>,
    values: &Btf,
    views: &[Direction],
    lights: &[Direction],
    opts: &FactorOptions,
) -> Result<()> {
    match format {
        OutputFormat::Dfmf => write_file_atomic(path, &encode_dfmf(values, views, lights, opts)?),
        OutputFormat::Fmf => write_file_atomic(path, &encode_fmf(values, views, lights, opts)?),
        OutputFormat::UtiaExr => write_utia_exr(path, values, views, lights),
    }
}
