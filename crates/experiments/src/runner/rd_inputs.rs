//! The inputs of one `rd` model (reference BTF, Flat-BTF, mask, parallax side information),
//! built once and shared by every codec point of that model.
//!
//! Within a process the last model's inputs are kept in memory (at most one model at a time:
//! jobs run in model order). Across processes (shards, resumed runs) they are cached in the
//! job store as `inputs/MODEL.bin`: a header naming the plan's fingerprint and the model, the
//! sections below, and a 64-bit checksum of everything before it. A file of another plan, of
//! another model, truncated or damaged is never read: it is rebuilt (and said so). The
//! decoder is re-opened from the side information, so the cache holds no derived state.
//!
//! Disk: 2 bytes a value for the BTF and the Flat-BTF (f16), plus the mask and side
//! information: views · lights · (N² + M²) · 6 bytes a model, 5.2 GB at rd_paper's scale
//! (256², 81 × 81, M = N). A model's file is removed once all its jobs are finished.

use super::rows::{Row, from_csv, to_csv};
use anyhow::{Context, Result, bail};
use btf_core::{Btf, BtfShape, Direction, Storage};
use btf_synth::flat_pipeline::{FlatDecoder, Prepared, SideInfo};
use btf_synth::parallax::ParallaxMode;
use btf_synth::shading::GeometricTerm;
use btf_synth::vdim_store;
use half::f16;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// What every codec point of a model is evaluated against.
pub struct Data {
    /// The experiment's views.
    pub views: Vec<Direction>,
    /// The experiment's lights.
    pub lights: Vec<Direction>,
    /// The reference BTF (f16).
    pub btf: Btf,
    /// The encode side with its parallax side information and the decoder of it; `None` for
    /// a measured BTF without meso-geometry (its points take BTF input only).
    pub prepared: Option<Prepared>,
    /// N.
    pub n: usize,
    /// The rows measured while building (stage timings), reported by the model's first job.
    pub build_rows: Vec<Row>,
    /// The reference's CIELAB values in f32, converted once for every point's ΔE (not
    /// cached on disk: computed when the inputs are built or read).
    pub lab: Vec<[f32; 3]>,
}

impl Data {
    /// The inputs of a model (the Lab values are filled when they are cached or read).
    pub fn new(
        (views, lights): (Vec<Direction>, Vec<Direction>),
        btf: Btf,
        prepared: Option<Prepared>,
        build_rows: Vec<Row>,
    ) -> Self {
        let n = btf.shape().rows;
        Data {
            views,
            lights,
            btf,
            prepared,
            n,
            build_rows,
            lab: Vec::new(),
        }
    }

    /// The Flat-BTF side of the inputs; an error for a model that has none.
    pub fn flat(&self) -> Result<&Prepared> {
        self.prepared.as_ref().context(
            "this model has no Flat-BTF + VDIM input (a measured BTF without meso-geometry)",
        )
    }

    /// The CIELAB values of view `v` of the reference.
    pub fn view_lab(&self, v: usize) -> &[[f32; 3]] {
        let per_view = self.lab.len() / self.views.len().max(1);
        &self.lab[v * per_view..(v + 1) * per_view]
    }

    /// Fills [`Data::lab`] from the reference.
    fn with_lab(mut self) -> Self {
        use rayon::prelude::*;
        let per_view = self.btf.shape().values() / self.views.len().max(1);
        let mut lab = vec![[0.0f32; 3]; per_view / 3 * self.views.len()];
        for (v, out) in lab.chunks_mut(per_view / 3).enumerate() {
            let rgb = self.btf.view_f32(v);
            out.par_iter_mut()
                .zip(rgb.par_chunks_exact(3))
                .for_each(|(o, c)| {
                    *o = btf_core::color::rgb_to_lab([c[0], c[1], c[2]]).map(|x| x as f32)
                });
        }
        self.lab = lab;
        self
    }
}

const MAGIC: &[u8; 8] = b"FBTFRDIN";
/// The layout with the Flat-BTF sections (3: with the shading flag; 1 was without it).
const VERSION: u32 = 3;
/// The layout without them (BTF input only): the reference, then the checksum.
const VERSION_BTF_ONLY: u32 = 2;

/// The in-process cache: the key (fingerprint and model) and the inputs of the last model.
type Slot = Option<(String, Arc<Data>)>;
static LAST: Mutex<Slot> = Mutex::new(None);

/// The inputs of `model` for the plan `fingerprint`: from memory, else from the cache in
/// `dir`, else from `build` (then written to the cache). `views`, `lights` are the plan's.
pub fn get(
    dir: &Path,
    fingerprint: &str,
    model: &str,
    views: &[Direction],
    lights: &[Direction],
    build: impl FnOnce() -> Result<Data>,
) -> Result<Arc<Data>> {
    let key = format!("{fingerprint}/{model}");
    let mut last = LAST.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((k, d)) = last.as_ref()
        && *k == key
    {
        return Ok(d.clone());
    }
    // At most one model in memory: drop the previous one before building or reading.
    *last = None;
    let path = path_of(dir, model);
    let cached = load(&path, fingerprint, model, views, lights).unwrap_or_else(|e| {
        eprintln!(
            "  {}: {} (rebuilding it)",
            path.display(),
            crate::one_line(&e)
        );
        None
    });
    let data = match cached {
        Some(d) => d,
        None => {
            let d = build()?;
            save(&path, fingerprint, model, &d)?;
            d
        }
    };
    let data = Arc::new(data.with_lab());
    *last = Some((key, data.clone()));
    Ok(data)
}

fn path_of(dir: &Path, model: &str) -> PathBuf {
    dir.join(format!("{}.bin", super::jobs::file_stem(model)))
}

/// A writer that checksums what it writes.
struct Out<W: Write> {
    w: W,
    hash: Hash,
}

impl<W: Write> Out<W> {
    fn bytes(&mut self, b: &[u8]) -> Result<()> {
        self.hash.update(b);
        self.w.write_all(b)?;
        Ok(())
    }
    fn u64(&mut self, x: u64) -> Result<()> {
        self.bytes(&x.to_le_bytes())
    }
    fn f64(&mut self, x: f64) -> Result<()> {
        self.u64(x.to_bits())
    }
    fn block(&mut self, b: &[u8]) -> Result<()> {
        self.u64(b.len() as u64)?;
        self.bytes(b)
    }
    fn btf(&mut self, b: &Btf) -> Result<()> {
        let s = b.shape();
        for x in [s.views, s.lights, s.rows, s.cols] {
            self.u64(x as u64)?;
        }
        let Storage::F16(values) = b.storage() else {
            bail!("the rd inputs are f16");
        };
        let mut buf = Vec::with_capacity(1 << 20);
        for chunk in values.chunks(1 << 19) {
            buf.clear();
            buf.extend(chunk.iter().flat_map(|x| x.to_bits().to_le_bytes()));
            self.bytes(&buf)?;
        }
        Ok(())
    }
}

/// A reader that checksums what it reads.
struct In<R: Read> {
    r: R,
    hash: Hash,
}

impl<R: Read> In<R> {
    fn bytes(&mut self, n: usize) -> Result<Vec<u8>> {
        let mut b = vec![0u8; n];
        self.r.read_exact(&mut b).context("the file ends early")?;
        self.hash.update(&b);
        Ok(b)
    }
    fn u64(&mut self) -> Result<u64> {
        let b = self.bytes(8)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, limit: u64) -> Result<usize> {
        let n = self.u64()?;
        if n > limit {
            bail!("a length of {n} exceeds {limit}");
        }
        Ok(n as usize)
    }
    fn block(&mut self) -> Result<Vec<u8>> {
        let n = self.len(1 << 40)?;
        self.bytes(n)
    }
    fn btf(&mut self) -> Result<Btf> {
        let mut d = [0usize; 4];
        for x in &mut d {
            *x = self.len(1 << 32)?;
        }
        let shape = BtfShape::new(d[0], d[1], d[2], d[3])?;
        let n = shape.values();
        let mut values = Vec::with_capacity(n);
        let mut left = n;
        while left > 0 {
            let take = left.min(1 << 19);
            let b = self.bytes(2 * take)?;
            values.extend(
                b.chunks_exact(2)
                    .map(|c| f16::from_bits(u16::from_le_bytes([c[0], c[1]]))),
            );
            left -= take;
        }
        Ok(Btf::from_storage(shape, Storage::F16(values))?)
    }
}

fn save(path: &Path, fingerprint: &str, model: &str, d: &Data) -> Result<()> {
    let dir = path.parent().context("cache path has a folder")?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
    let write = || -> Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut o = Out {
            w: BufWriter::with_capacity(1 << 20, file),
            hash: Hash::new(),
        };
        o.bytes(MAGIC)?;
        let version = if d.prepared.is_some() {
            VERSION
        } else {
            VERSION_BTF_ONLY
        };
        o.u64(u64::from(version))?;
        o.block(fingerprint.as_bytes())?;
        o.block(model.as_bytes())?;
        o.block(to_csv(&d.build_rows)?.as_bytes())?;
        o.btf(&d.btf)?;
        if let Some(p) = &d.prepared {
            save_flat(&mut o, p)?;
        }
        let sum = o.hash.finish();
        o.w.write_all(&sum.to_le_bytes())?;
        o.w.flush()?;
        Ok(())
    };
    write().with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} into place", tmp.display()))
}

/// The Flat-BTF sections: Flat-BTF, mask, side information, VDIM error, notes.
fn save_flat<W: Write>(o: &mut Out<W>, p: &Prepared) -> Result<()> {
    o.btf(&p.fbtf)?;
    o.block(&vdim_store::store_mask(&p.mask))?;
    match &p.side {
        SideInfo::Identity {
            views,
            resolution,
            flat_resolution,
        } => {
            o.u64(0)?;
            for x in [*views, *resolution, *flat_resolution] {
                o.u64(x as u64)?;
            }
        }
        SideInfo::Geometry { mode, bytes } => {
            o.u64(1)?;
            o.block(mode.name().as_bytes())?;
            o.block(bytes)?;
        }
        SideInfo::Sampled { vdim, mask, at } => {
            o.u64(2)?;
            o.block(vdim)?;
            o.block(mask)?;
            o.u64(u64::from(at.is_some()))?;
        }
    }
    o.f64(p.vdim_error.0)?;
    o.f64(p.vdim_error.1)?;
    o.f64(p.side_decode_seconds)?;
    o.block(p.notes.join("\n").as_bytes())?;
    // Whether the Flat-BTF is divided by the geometric term (the term itself is derived
    // state: the reader recomputes it from the side information).
    o.u64(u64::from(p.decoder.shading().is_some()))?;
    Ok(())
}

/// The cached inputs, `None` when there is no file; an error when there is one that is not
/// this plan's and model's or does not check.
fn load(
    path: &Path,
    fingerprint: &str,
    model: &str,
    views: &[Direction],
    lights: &[Direction],
) -> Result<Option<Data>> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot open {}", path.display())),
    };
    let mut i = In {
        r: BufReader::with_capacity(1 << 20, file),
        hash: Hash::new(),
    };
    let magic = i.bytes(8)?;
    let version = i.u64()?;
    if magic != MAGIC
        || ![VERSION, VERSION_BTF_ONLY]
            .map(u64::from)
            .contains(&version)
    {
        bail!("not an rd inputs file of this version");
    }
    let text = |b: Vec<u8>| String::from_utf8(b).context("text that is not UTF-8");
    let found = text(i.block()?)?;
    if found != fingerprint {
        bail!("written for another plan (fingerprint {found}, this plan's is {fingerprint})");
    }
    if text(i.block()?)? != model {
        bail!("written for another model");
    }
    let build_rows = from_csv(&text(i.block()?)?)?;
    let btf = i.btf()?;
    let prepared = if version == u64::from(VERSION) {
        Some(load_flat(&mut i, views)?)
    } else {
        None
    };
    let expect = i.hash.finish();
    let mut sum = [0u8; 8];
    i.r.read_exact(&mut sum)
        .context("the checksum is missing")?;
    if u64::from_le_bytes(sum) != expect {
        bail!("checksum mismatch (a damaged file)");
    }
    let mut rest = [0u8; 1];
    if i.r.read(&mut rest)? != 0 {
        bail!("bytes after the checksum");
    }
    // The decoder is opened (for geometric modes: the tile rebuilt) only from checked bytes.
    let prepared = prepared.map(|p| p.open(lights)).transpose()?;
    Ok(Some(Data::new(
        (views.to_vec(), lights.to_vec()),
        btf,
        prepared,
        build_rows,
    )))
}

/// The sections [`save_flat`] writes, read but not yet opened.
struct FlatSections {
    fbtf: Btf,
    mask: btf_core::Mask,
    side: SideInfo,
    vdim_error: (f64, f64),
    side_decode_seconds: f64,
    notes: Vec<String>,
    shaded: bool,
}

impl FlatSections {
    /// Opens the decoder from the side information (with its geometric term under `lights`
    /// when the Flat-BTF was normalized).
    fn open(self, lights: &[Direction]) -> Result<Prepared> {
        let mut decoder = FlatDecoder::open(&self.side)?;
        if self.shaded {
            decoder.set_shading(GeometricTerm::of_side(&self.side, lights)?)?;
        }
        Ok(Prepared {
            fbtf: self.fbtf,
            mask: self.mask,
            side: self.side,
            decoder,
            vdim_error: self.vdim_error,
            side_decode_seconds: self.side_decode_seconds,
            notes: self.notes,
        })
    }
}

/// Reads the sections [`save_flat`] writes.
fn load_flat<R: Read>(i: &mut In<R>, views: &[Direction]) -> Result<FlatSections> {
    let text = |b: Vec<u8>| String::from_utf8(b).context("text that is not UTF-8");
    let fbtf = i.btf()?;
    let mask = vdim_store::load_mask(&i.block()?)?;
    let side = match i.u64()? {
        0 => {
            let mut d = [0usize; 3];
            for x in &mut d {
                *x = i.len(1 << 32)?;
            }
            SideInfo::Identity {
                views: d[0],
                resolution: d[1],
                flat_resolution: d[2],
            }
        }
        1 => {
            let name = text(i.block()?)?;
            let mode: ParallaxMode = name.parse().map_err(|e: String| anyhow::anyhow!(e))?;
            SideInfo::Geometry {
                mode,
                bytes: i.block()?,
            }
        }
        2 => {
            let vdim = i.block()?;
            let mask = i.block()?;
            let at = (i.u64()? == 1).then(|| views.to_vec());
            SideInfo::Sampled { vdim, mask, at }
        }
        t => bail!("unknown side information tag {t}"),
    };
    let vdim_error = (i.f64()?, i.f64()?);
    let side_decode_seconds = i.f64()?;
    let notes_text = text(i.block()?)?;
    let shaded = match i.u64()? {
        0 => false,
        1 => true,
        t => bail!("unknown shading flag {t}"),
    };
    Ok(FlatSections {
        shaded,
        fbtf,
        mask,
        side,
        vdim_error,
        side_decode_seconds,
        notes: notes_text
            .lines()
            .filter(|l| !l.is_empty())
            .map(str::to_string)
            .collect(),
    })
}

/// A fast 64-bit checksum over 8-byte words (the tail zero-padded), for telling a damaged or
/// truncated cache file from a good one (not a cryptographic hash).
struct Hash {
    h: u64,
    pending: Vec<u8>,
    len: u64,
}

impl Hash {
    fn new() -> Self {
        Self {
            h: 0x9e37_79b9_7f4a_7c15,
            pending: Vec::with_capacity(8),
            len: 0,
        }
    }

    fn word(&mut self, w: u64) {
        self.h = (self.h.rotate_left(23) ^ w).wrapping_mul(0xff51_afd7_ed55_8ccd);
    }

    fn update(&mut self, mut b: &[u8]) {
        self.len += b.len() as u64;
        if !self.pending.is_empty() {
            let take = (8 - self.pending.len()).min(b.len());
            self.pending.extend_from_slice(&b[..take]);
            b = &b[take..];
            if self.pending.len() == 8 {
                let w = u64::from_le_bytes(self.pending[..].try_into().expect("8 bytes"));
                self.pending.clear();
                self.word(w);
            }
        }
        let mut chunks = b.chunks_exact(8);
        for c in &mut chunks {
            self.word(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        self.pending.extend_from_slice(chunks.remainder());
    }

    fn finish(&mut self) -> u64 {
        let mut tail = [0u8; 8];
        tail[..self.pending.len()].copy_from_slice(&self.pending);
        let (t, len) = (u64::from_le_bytes(tail), self.len);
        self.word(t);
        self.word(len);
        self.h ^ (self.h >> 29)
    }
}

#[cfg(test)]
mod tests {
    use super::{Data, Hash, load, save};
    use btf_core::{Btf, BtfShape, Sampling};
    use btf_synth::Scene;
    use btf_synth::flat_pipeline::{ParallaxConfig, TileInput, prepare};
    use btf_synth::vdim::VdimParams;

    /// A cached model with a Flat-BTF divided by its geometric term reads back with the same
    /// values and a decoder that multiplies by the same term (recomputed from the side
    /// information); one without the division reads back without a term.
    #[test]
    fn a_cached_shaded_flat_btf_reads_back_with_its_decoder_term() {
        let n = 16;
        let params = btf_meso::ModelParams {
            resolution: 12,
            seed: 1,
        };
        let tile = btf_meso::models::build(btf_meso::Model::Pulli, &params).unwrap();
        let param = btf_param::ParamMethod::Mvc
            .parameterize(&tile.mesh)
            .unwrap();
        let gi = btf_param::geometry_image::geometry_image(
            &tile.mesh,
            &param,
            &tile.material.albedo,
            n,
            2,
        )
        .unwrap();
        let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
        let input = TileInput {
            mesh: &tile.mesh,
            material: &tile.material,
            scene: &scene,
            gi: &gi,
            uv: &param.uv,
        };
        let views = "grid:2x3@50".parse::<Sampling>().unwrap().directions();
        let lights = "grid:2x2@45".parse::<Sampling>().unwrap().directions();
        let vdim = VdimParams {
            resolution: n,
            samples_per_axis: 1,
        };
        let dir = std::env::temp_dir().join(format!("flatbtf-rd-inputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for shaded in [false, true] {
            let mut p = prepare(input, &views, &lights, vdim, &ParallaxConfig::default()).unwrap();
            if shaded {
                p.normalize_shading(&lights).unwrap();
            }
            let shape = BtfShape::new(views.len(), lights.len(), n, n).unwrap();
            let d = Data::new(
                (views.clone(), lights.clone()),
                Btf::zeros_f16(shape).unwrap(),
                Some(p),
                Vec::new(),
            );
            let path = dir.join(format!("pulli-{shaded}.bin"));
            save(&path, "fingerprint", "pulli", &d).unwrap();
            let back = load(&path, "fingerprint", "pulli", &views, &lights)
                .unwrap()
                .unwrap();
            let (a, b) = (d.flat().unwrap(), back.flat().unwrap());
            assert_eq!(a.decoder.shading().is_some(), shaded);
            assert_eq!(a.decoder.shading(), b.decoder.shading());
            for v in 0..views.len() {
                assert_eq!(a.fbtf.view_f32(v), b.fbtf.view_f32(v), "view {v}");
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn checksum_sees_every_byte_and_does_not_depend_on_the_split() {
        let data: Vec<u8> = (0..1000u32).map(|i| (i * 7 % 251) as u8).collect();
        let whole = {
            let mut h = Hash::new();
            h.update(&data);
            h.finish()
        };
        let split = {
            let mut h = Hash::new();
            for part in data.chunks(13) {
                h.update(part);
            }
            h.finish()
        };
        assert_eq!(whole, split);
        for i in [0, 7, 8, 500, 999] {
            let mut bad = data.clone();
            bad[i] ^= 1;
            let mut h = Hash::new();
            h.update(&bad);
            assert_ne!(h.finish(), whole, "flip at {i}");
        }
        let mut short = Hash::new();
        short.update(&data[..999]);
        assert_ne!(short.finish(), whole);
    }
}
