//! Image-set formats: UBO2003 / ATRIUM (a ZIP or a folder of JPEGs named
//! `tl%03d pl%03d tv%03d pv%03d.jpg`) and UTIA (folders `tv%03d_pv%03d/` of
//! `tl%03d_pl%03d_tv%03d_pv%03d.png` or `.exr`).
//!
//! Views are the distinct `(θv, φv)` of the names, lights the distinct `(θl, φl)`, each sorted
//! by θ then φ (ring by ring, φ increasing). Every view must hold every light exactly once: a
//! missing or duplicated image is an [`MeasuredError::Entry`] naming it. Images are decoded one
//! at a time in [`MeasuredBtf::read_view`]; the first is decoded at open to learn the size, and
//! every later one must have that size.

use crate::error::{MeasuredError, Result};
use crate::plan::{Format, Info, MeasuredBtf, ViewRead, check_read};
use btf_core::{Direction, Image, srgb_decode};
use std::collections::BTreeMap;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

/// `Read + Seek + Send`, for the archive behind a [`ImageSet`].
pub trait ReadSeek: Read + Seek + Send {}
impl<T: Read + Seek + Send> ReadSeek for T {}

/// The four integer angles of an image name, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NameAngles {
    /// θ of the light.
    pub tl: u32,
    /// φ of the light.
    pub pl: u32,
    /// θ of the view.
    pub tv: u32,
    /// φ of the view.
    pub pv: u32,
}

fn field(s: &str, prefix: &str) -> Option<u32> {
    let digits = s.strip_prefix(prefix)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 6 {
        return None;
    }
    digits.parse().ok()
}

fn four(tokens: &[&str]) -> Option<NameAngles> {
    match tokens {
        [a, b, c, d] => Some(NameAngles {
            tl: field(a, "tl")?,
            pl: field(b, "pl")?,
            tv: field(c, "tv")?,
            pv: field(d, "pv")?,
        }),
        _ => None,
    }
}

/// Strips a case-insensitive extension `ext` (with the dot).
fn strip_ext<'a>(name: &'a str, ext: &str) -> Option<&'a str> {
    let n = name.len().checked_sub(ext.len())?;
    (name.is_char_boundary(n) && name[n..].eq_ignore_ascii_case(ext)).then(|| &name[..n])
}

/// Parses a UBO2003 file name `tl%03d pl%03d tv%03d pv%03d.jpg` (the last path component;
/// fields separated by whitespace; the last four fields count, so a prefix such as a running
/// number is allowed, as btf-extractor reads the names from their end).
pub fn parse_ubo2003_name(name: &str) -> Option<NameAngles> {
    let base = name.rsplit(['/', '\\']).next()?;
    let stem = strip_ext(base, ".jpg").or_else(|| strip_ext(base, ".jpeg"))?;
    let tokens: Vec<&str> = stem.split_whitespace().collect();
    four(&tokens[tokens.len().checked_sub(4)?..])
}

/// Parses a UTIA file name `tl%03d_pl%03d_tv%03d_pv%03d.png|.exr`; returns the angles and
/// whether it is an EXR.
pub fn parse_utia_name(name: &str) -> Option<(NameAngles, bool)> {
    let (stem, exr) = match strip_ext(name, ".png") {
        Some(s) => (s, false),
        None => (strip_ext(name, ".exr")?, true),
    };
    Some((four(&stem.split('_').collect::<Vec<_>>())?, exr))
}

/// Parses a UTIA view folder name `tv%03d_pv%03d`.
pub fn parse_utia_folder(name: &str) -> Option<(u32, u32)> {
    let (a, b) = name.split_once('_')?;
    Some((field(a, "tv")?, field(b, "pv")?))
}

/// How an image is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    /// 8-bit sRGB JPEG.
    Jpeg,
    /// 8/16-bit sRGB PNG.
    Png,
    /// Linear EXR (half or float).
    Exr,
}

impl ImageKind {
    fn name(self) -> &'static str {
        match self {
            ImageKind::Jpeg => "JPEG",
            ImageKind::Png => "PNG",
            ImageKind::Exr => "EXR",
        }
    }
}

/// Decodes an sRGB-encoded JPEG or PNG held in memory to linear RGB (row 0 = the file's first
/// line). `path` and `entry` name it in errors.
pub fn decode_srgb_image(bytes: &[u8], kind: ImageKind, path: &Path, entry: &str) -> Result<Image> {
    let format = match kind {
        ImageKind::Png => image::ImageFormat::Png,
        _ => image::ImageFormat::Jpeg,
    };
    let err = |source: image::ImageError| MeasuredError::Decode {
        path: path.to_path_buf(),
        entry: entry.to_string(),
        kind: kind.name(),
        source: Box::new(source),
    };
    let decoded = image::load_from_memory_with_format(bytes, format)
        .map_err(err)?
        .into_rgb32f();
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let data = decoded.pixels().map(|p| p.0.map(srgb_decode)).collect();
    Image::from_data(w, h, data)
        .map_err(|e| MeasuredError::entry(path, entry, e.to_string(), "a non-empty image"))
}

enum Store {
    Zip(Box<zip::ZipArchive<Box<dyn ReadSeek>>>),
    Folder(PathBuf),
}

/// One image of the set.
#[derive(Debug, Clone)]
struct Entry {
    /// ZIP entry name, or path relative to the folder.
    name: String,
    kind: ImageKind,
}

/// A UBO2003 (ZIP or folder) or UTIA image set, read one view at a time.
pub struct ImageSet {
    info: Info,
    store: Store,
    /// Entry of (view, light): `entries[view · lights + light]`.
    entries: Vec<Entry>,
}

fn sorted_dirs(keys: impl Iterator<Item = (u32, u32)>) -> Vec<(u32, u32)> {
    let mut v: Vec<(u32, u32)> = keys.collect();
    v.sort_unstable();
    v.dedup();
    v
}

fn direction(path: &Path, entry: &str, (t, p): (u32, u32)) -> Result<Direction> {
    if t >= 90 {
        return Err(MeasuredError::entry(
            path,
            entry,
            format!("θ = {t}°"),
            "θ in [0°, 90°)",
        ));
    }
    Ok(Direction::from_degrees(f64::from(t), f64::from(p)))
}

impl ImageSet {
    /// Builds the set from named entries: checks completeness and duplicates.
    fn build(
        format: Format,
        path: &Path,
        store: Store,
        found: Vec<(NameAngles, Entry)>,
        name_of: impl Fn(NameAngles) -> String,
    ) -> Result<Self> {
        if found.is_empty() {
            return Err(MeasuredError::entry(
                path,
                "(none)",
                "no image with a measurement name",
                match format {
                    Format::Utia => "tv%03d_pv%03d/tl%03d_pl%03d_tv%03d_pv%03d.png or .exr",
                    _ => "images named `tl%03d pl%03d tv%03d pv%03d.jpg`",
                },
            ));
        }
        let views = sorted_dirs(found.iter().map(|(a, _)| (a.tv, a.pv)));
        let lights = sorted_dirs(found.iter().map(|(a, _)| (a.tl, a.pl)));
        let mut map: BTreeMap<NameAngles, Entry> = BTreeMap::new();
        for (a, e) in found {
            if let Some(first) = map.get(&a) {
                return Err(MeasuredError::entry(
                    path,
                    &e.name,
                    format!("duplicates the direction of {}", first.name),
                    "one image per view × light",
                ));
            }
            map.insert(a, e);
        }
        let mut entries = Vec::with_capacity(views.len() * lights.len());
        for &(tv, pv) in &views {
            for &(tl, pl) in &lights {
                let a = NameAngles { tl, pl, tv, pv };
                match map.remove(&a) {
                    Some(e) => entries.push(e),
                    None => {
                        return Err(MeasuredError::entry(
                            path,
                            name_of(a),
                            "missing",
                            format!(
                                "one image per view × light ({} views × {} lights)",
                                views.len(),
                                lights.len()
                            ),
                        ));
                    }
                }
            }
        }
        let dirs = |list: &[(u32, u32)], what: &str| -> Result<Vec<Direction>> {
            list.iter().map(|&d| direction(path, what, d)).collect()
        };
        let mut set = ImageSet {
            info: Info {
                format,
                path: path.to_path_buf(),
                width: 0,
                height: 0,
                views: dirs(&views, "view direction")?,
                lights: dirs(&lights, "light direction")?,
                resident_bytes: 0,
            },
            store,
            entries,
        };
        let first = set.image(0)?;
        set.info.width = first.width;
        set.info.height = first.height;
        set.info.resident_bytes = 2 * 12 * (first.width as u64) * (first.height as u64);
        Ok(set)
    }

    /// Opens a UBO2003 ZIP file.
    pub fn open_ubo2003_zip(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let f = std::fs::File::open(path).map_err(|e| MeasuredError::io(path, "open", e))?;
        Self::ubo2003_zip_from(Box::new(std::io::BufReader::new(f)), path)
    }

    /// A UBO2003 ZIP from any reader (`path` names it in errors).
    pub fn ubo2003_zip_from(reader: Box<dyn ReadSeek>, path: &Path) -> Result<Self> {
        let zerr = |entry: &str, e: zip::result::ZipError| MeasuredError::Decode {
            path: path.to_path_buf(),
            entry: entry.to_string(),
            kind: "ZIP",
            source: Box::new(e),
        };
        let archive = zip::ZipArchive::new(reader).map_err(|e| zerr("(central directory)", e))?;
        let mut found = Vec::new();
        let names: Vec<String> = archive.file_names().map(str::to_string).collect();
        for name in &names {
            if !name.ends_with('/') {
                found.extend(ubo2003_jpeg(path, name)?);
            }
        }
        found.sort_by(|a, b| a.1.name.cmp(&b.1.name));
        Self::ubo2003(
            Format::Ubo2003Zip,
            path,
            Store::Zip(Box::new(archive)),
            found,
        )
    }

    /// Opens a folder of UBO2003 JPEGs (not recursive).
    pub fn open_ubo2003_folder(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let mut found = Vec::new();
        for name in list_dir(dir)? {
            found.extend(ubo2003_jpeg(dir, &name)?);
        }
        Self::ubo2003(
            Format::Ubo2003Folder,
            dir,
            Store::Folder(dir.to_path_buf()),
            found,
        )
    }

    /// A UBO2003 set (a ZIP or a folder) of the JPEGs `found`, named as UBO2003 names them.
    fn ubo2003(
        format: Format,
        path: &Path,
        store: Store,
        found: Vec<(NameAngles, Entry)>,
    ) -> Result<Self> {
        Self::build(format, path, store, found, ubo2003_name)
    }

    /// Opens a UTIA folder (`tv%03d_pv%03d/` subfolders of PNG or EXR images).
    pub fn open_utia(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let mut found = Vec::new();
        for sub in list_dir(dir)? {
            let Some((tv, pv)) = parse_utia_folder(&sub) else {
                continue;
            };
            let subdir = dir.join(&sub);
            if !subdir.is_dir() {
                continue;
            }
            for name in list_dir(&subdir)? {
                let rel = format!("{sub}/{name}");
                let is_image =
                    strip_ext(&name, ".png").is_some() || strip_ext(&name, ".exr").is_some();
                if !is_image {
                    continue;
                }
                let (a, exr) = parse_utia_name(&name).ok_or_else(|| {
                    MeasuredError::entry(
                        dir,
                        &rel,
                        "an image whose name does not parse",
                        "`tl%03d_pl%03d_tv%03d_pv%03d.png` or `.exr`",
                    )
                })?;
                if (a.tv, a.pv) != (tv, pv) {
                    return Err(MeasuredError::entry(
                        dir,
                        &rel,
                        format!("view θ {}°, φ {}° in the name", a.tv, a.pv),
                        format!("the folder's view θ {tv}°, φ {pv}°"),
                    ));
                }
                let kind = if exr { ImageKind::Exr } else { ImageKind::Png };
                found.push((a, Entry { name: rel, kind }));
            }
        }
        Self::build(
            Format::Utia,
            dir,
            Store::Folder(dir.to_path_buf()),
            found,
            |a| {
                format!(
                    "tv{:03}_pv{:03}/tl{:03}_pl{:03}_tv{:03}_pv{:03}.png",
                    a.tv, a.pv, a.tl, a.pl, a.tv, a.pv
                )
            },
        )
    }

    /// Decodes image `i` (= view · lights + light).
    fn image(&mut self, i: usize) -> Result<Image> {
        let e = self.entries[i].clone();
        let path = self.info.path.clone();
        let img = match &mut self.store {
            Store::Zip(z) => {
                let mut file = z.by_name(&e.name).map_err(|err| MeasuredError::Decode {
                    path: path.clone(),
                    entry: e.name.clone(),
                    kind: "ZIP",
                    source: Box::new(err),
                })?;
                // A ZIP's stated size is not trusted for allocation: read to the end.
                let mut bytes = Vec::new();
                file.read_to_end(&mut bytes)
                    .map_err(|err| MeasuredError::Decode {
                        path: path.clone(),
                        entry: e.name.clone(),
                        kind: "ZIP",
                        source: Box::new(err),
                    })?;
                decode_srgb_image(&bytes, e.kind, &path, &e.name)?
            }
            Store::Folder(dir) => {
                let file = dir.join(&e.name);
                match e.kind {
                    ImageKind::Exr => btf_core::read_exr_rgb(&file)?,
                    ImageKind::Png => btf_core::read_png_srgb(&file)?,
                    ImageKind::Jpeg => {
                        let bytes = std::fs::read(&file)
                            .map_err(|err| MeasuredError::io(&file, "read", err))?;
                        decode_srgb_image(&bytes, e.kind, &path, &e.name)?
                    }
                }
            }
        };
        if self.info.width != 0 && (img.width, img.height) != (self.info.width, self.info.height) {
            return Err(MeasuredError::entry(
                &path,
                &e.name,
                format!("{} × {} pixels", img.width, img.height),
                format!(
                    "{} × {} (the size of the first image)",
                    self.info.width, self.info.height
                ),
            ));
        }
        Ok(img)
    }
}

/// The angles and entry of `name` (a ZIP entry or a file of a folder in `source`) when it is a
/// UBO2003 JPEG (`.jpg` or `.jpeg`), `None` for another file, an error when the name of a JPEG
/// does not parse.
fn ubo2003_jpeg(source: &Path, name: &str) -> Result<Option<(NameAngles, Entry)>> {
    let base = name.rsplit('/').next().unwrap_or(name);
    if strip_ext(base, ".jpg").is_none() && strip_ext(base, ".jpeg").is_none() {
        return Ok(None);
    }
    let a = parse_ubo2003_name(name).ok_or_else(|| {
        MeasuredError::entry(
            source,
            name,
            "a JPEG whose name does not parse",
            "`tl%03d pl%03d tv%03d pv%03d.jpg`",
        )
    })?;
    let entry = Entry {
        name: name.to_string(),
        kind: ImageKind::Jpeg,
    };
    Ok(Some((a, entry)))
}

fn ubo2003_name(a: NameAngles) -> String {
    format!(
        "tl{:03} pl{:03} tv{:03} pv{:03}.jpg",
        a.tl, a.pl, a.tv, a.pv
    )
}

/// File names of a folder, sorted.
fn list_dir(dir: &Path) -> Result<Vec<String>> {
    let rd = std::fs::read_dir(dir).map_err(|e| MeasuredError::io(dir, "list folder", e))?;
    let mut names = Vec::new();
    for e in rd {
        let e = e.map_err(|err| MeasuredError::io(dir, "list folder", err))?;
        names.push(e.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    Ok(names)
}

impl MeasuredBtf for ImageSet {
    fn info(&self) -> &Info {
        &self.info
    }

    fn read_view(&mut self, at: ViewRead<'_>, out: &mut [f32]) -> Result<()> {
        check_read(&self.info, at, out)?;
        let ViewRead {
            view,
            lights,
            region,
        } = at;
        let (rows, cols) = (region.rows(), region.cols());
        let h = self.info.height;
        let nl = self.info.lights.len();
        for (li, &l) in lights.iter().enumerate() {
            let img = self.image(view * nl + l)?;
            for r in 0..rows {
                // The project's row r is the image's line H − 1 − r (see the crate docs).
                let line = h - 1 - region.row(r);
                for c in 0..cols {
                    let px = img.data[line * img.width + region.col(c)];
                    let o = 3 * ((li * rows + r) * cols + c);
                    out[o..o + 3].copy_from_slice(&px);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_with_prefixes_and_folders_and_nothing_else() {
        let a = NameAngles {
            tl: 15,
            pl: 60,
            tv: 75,
            pv: 345,
        };
        assert_eq!(parse_ubo2003_name("tl015 pl060 tv075 pv345.jpg"), Some(a));
        assert_eq!(
            parse_ubo2003_name("wool/00012 tl015 pl060 tv075 pv345.JPG"),
            Some(a)
        );
        assert_eq!(parse_ubo2003_name("tl015 pl060 tv075.jpg"), None);
        assert_eq!(parse_ubo2003_name("tl015 pl060 tv075 pvx45.jpg"), None);
        assert_eq!(parse_ubo2003_name("tl015 pl060 tv075 pv345.png"), None);
        assert_eq!(
            parse_utia_name("tl015_pl060_tv075_pv345.exr"),
            Some((a, true))
        );
        assert_eq!(
            parse_utia_name("tl015_pl060_tv075_pv345.png"),
            Some((a, false))
        );
        assert_eq!(parse_utia_name("tl015_pl060_tv075_pv345_x.png"), None);
        assert_eq!(parse_utia_folder("tv075_pv345"), Some((75, 345)));
        assert_eq!(parse_utia_folder("tv075-pv345"), None);
    }
}
