//! The experiment file (TOML) and its validation into a checked [`Plan`] before any work starts.
//!
//! Every error names the file, the line, the key, the value and what was expected, e.g.
//! `experiments/table3.toml:7: key 'resolution': invalid value 0 (expected 8..=4096)`.

use btf_core::sampling::Sampling;
use btf_meso::models::Model;
use serde::Deserialize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The experiment kinds the runner knows.
pub const TABLES: [&str; 6] = ["table1", "table2", "table3", "fig10", "rd", "gpu"];

/// How large a run is: the file's own values, or small values for tests (the file's `[quick]`
/// table, else built-in defaults: 32 × 32 texels, mesh resolution 32, `grid:3x6@60` views and
/// lights, 1 sample per texel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scale {
    /// The file's values (paper scale by default).
    Paper,
    /// The file's `[quick]` overrides, or built-in small values.
    Quick,
}

/// Keys that `[quick]` may override.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOverrides {
    models: Option<Spanned<Vec<Spanned<String>>>>,
    mesh_resolution: Option<Spanned<i64>>,
    resolution: Option<Spanned<i64>>,
    views: Option<Spanned<String>>,
    lights: Option<Spanned<String>>,
    spp: Option<Spanned<i64>>,
    vdim_spp: Option<Spanned<i64>>,
    flat_resolution: Option<Spanned<i64>>,
    samplings: Option<Spanned<Vec<Spanned<String>>>>,
    test_views: Option<Spanned<String>>,
    frames: Option<Spanned<i64>>,
    image_size: Option<Spanned<i64>>,
    packed: Option<Spanned<String>>,
}

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    table: Spanned<String>,
    models: Spanned<Vec<Spanned<String>>>,
    seed: Option<Spanned<i64>>,
    mesh_resolution: Option<Spanned<i64>>,
    resolution: Option<Spanned<i64>>,
    views: Option<Spanned<String>>,
    lights: Option<Spanned<String>>,
    spp: Option<Spanned<i64>>,
    texel1: Option<Spanned<[f64; 2]>>,
    texel2: Option<Spanned<[f64; 2]>>,
    vdim_spp: Option<Spanned<i64>>,
    flat_resolution: Option<Spanned<i64>>,
    samplings: Option<Spanned<Vec<Spanned<String>>>>,
    test_views: Option<Spanned<String>>,
    vdim_reference: Option<Spanned<String>>,
    vdim_bits: Option<Spanned<i64>>,
    codecs: Option<Spanned<Vec<RawCodec>>>,
    frames: Option<Spanned<i64>>,
    image_size: Option<Spanned<i64>>,
    packed: Option<Spanned<String>>,
    quick: Option<RawOverrides>,
}

/// One `[[codecs]]` entry of a rate–distortion experiment, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCodec {
    name: Spanned<String>,
    params: Option<Spanned<toml::Table>>,
    sweep: Option<Spanned<toml::Table>>,
    representations: Option<Spanned<Vec<Spanned<String>>>>,
}

/// The input a codec is given in a rate–distortion experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Representation {
    /// The reference BTF itself.
    Btf,
    /// The push-pull filled Flat-BTF with its mask; the stored VDIM is added to its size.
    FbtfVdim,
}

impl Representation {
    /// The name in files and CSV.
    pub fn name(self) -> &'static str {
        match self {
            Representation::Btf => "btf",
            Representation::FbtfVdim => "fbtf-vdim",
        }
    }
}

/// A validated `[[codecs]]` entry: every setting of its sweep, each already accepted by the codec.
#[derive(Debug, Clone, PartialEq)]
pub struct CodecSpec {
    /// The registry name.
    pub name: String,
    /// The parameter tables of the sweep, in file order.
    pub settings: Vec<toml::Table>,
    /// The inputs to encode.
    pub representations: Vec<Representation>,
}

/// A validated experiment: every value checked, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The experiment file.
    pub file: PathBuf,
    /// The experiment's name (the file stem), used for output files.
    pub name: String,
    /// The experiment kind (`table3`, …).
    pub table: String,
    /// Models, in file order.
    pub models: Vec<Model>,
    /// Seed of the procedural models and of every random choice.
    pub seed: u64,
    /// Mesh resolution of the procedural models (grid cells per side).
    pub mesh_resolution: usize,
    /// BTF and Flat-BTF resolution N (N × N texels).
    pub resolution: usize,
    /// View directions.
    pub views: Sampling,
    /// Light directions.
    pub lights: Sampling,
    /// Samples per texel (S × S).
    pub spp: usize,
    /// Texel 1 of Table 3, as a fraction of the image (x, y) in [0, 1).
    pub texel1: [f64; 2],
    /// Texel 2 of Table 3, as a fraction of the image (x, y) in [0, 1).
    pub texel2: [f64; 2],
    /// Samples per axis of the VDIMs (S x S unwrapped coordinates averaged per texel; report
    /// Table 1 and Figure 10 oversample: default 2, quick 1).
    pub vdim_spp: usize,
    /// Flat-BTF (geometry image) resolution M (M × M texels); defaults to `resolution`.
    pub flat_resolution: usize,
    /// The view samplings whose VDIM interpolation Figure 10 measures (default `grid:8x32`,
    /// `grid:16x16`, `ubo81`; quick `grid:3x8@80`, `grid:5x4@80`).
    pub samplings: Vec<Sampling>,
    /// Figure 10's test views: a `grid:PxA@T` whose directions are offset by half a step in
    /// both angles from the grid's own (default `grid:24x48@80`, quick `grid:4x6@80`).
    pub test_views: Sampling,
    /// The scale this plan was built for.
    pub scale: Scale,
    /// How a rate–distortion run stores its VDIMs (`vdim_reference`, `vdim_bits`).
    pub vdim: btf_synth::vdim_store::VdimStorage,
    /// The codecs of a rate–distortion run (`[[codecs]]`).
    pub codecs: Vec<CodecSpec>,
    /// GPU runs: frames per frames-per-second measurement (default 200, quick 5).
    pub frames: usize,
    /// GPU runs: image width and height in pixels (default 800, quick 128).
    pub image_size: usize,
    /// GPU runs: the `grid:PxA@T` view sampling of the packed VDIM (default `grid:8x16@80`,
    /// quick `grid:3x6@80`).
    pub packed: Sampling,
}

/// A bad experiment file.
#[derive(Debug, thiserror::Error)]
#[error("{}", self.render())]
pub struct PlanError {
    /// The file.
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// What is wrong, naming the key, the value and what was expected.
    pub message: String,
}

impl PlanError {
    fn render(&self) -> String {
        if self.line == 0 {
            format!("{}: {}", self.file, self.message)
        } else {
            format!("{}:{}: {}", self.file, self.line, self.message)
        }
    }
}

/// Resolves a bare experiment name (`table3.toml`) to `experiments/table3.toml`.
pub fn resolve(file: &Path) -> PathBuf {
    if file.exists() || file.components().count() > 1 {
        file.to_path_buf()
    } else {
        Path::new("experiments").join(file)
    }
}

struct Ctx<'a> {
    file: String,
    text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }
    fn err(&self, span: &Range<usize>, message: String) -> PlanError {
        PlanError {
            file: self.file.clone(),
            line: self.line(span),
            message,
        }
    }
    fn int(
        &self,
        v: &Spanned<i64>,
        key: &str,
        range: std::ops::RangeInclusive<i64>,
    ) -> Result<usize, PlanError> {
        let x = *v.get_ref();
        if range.contains(&x) {
            Ok(x as usize)
        } else {
            Err(self.err(
                &v.span(),
                format!(
                    "key '{key}': invalid value {x} (expected {}..={})",
                    range.start(),
                    range.end()
                ),
            ))
        }
    }
    fn sampling(&self, v: &Spanned<String>, key: &str) -> Result<Sampling, PlanError> {
        v.get_ref()
            .parse::<Sampling>()
            .map_err(|e| self.err(&v.span(), format!("key '{key}': {e}")))
    }
    fn models(&self, v: &Spanned<Vec<Spanned<String>>>) -> Result<Vec<Model>, PlanError> {
        if v.get_ref().is_empty() {
            return Err(self.err(
                &v.span(),
                "key 'models': empty list (expected at least one of button, isba, pulli, sponge)"
                    .into(),
            ));
        }
        v.get_ref()
            .iter()
            .map(|m| {
                m.get_ref()
                    .parse::<Model>()
                    .map_err(|e| self.err(&m.span(), format!("key 'models': {e}")))
            })
            .collect()
    }
}

/// Reads and validates an experiment file for a scale.
pub fn load(file: &Path, scale: Scale) -> Result<Plan, PlanError> {
    let path = resolve(file);
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| PlanError {
        file: shown.clone(),
        line: 0,
        message: format!("cannot read the experiment file: {e} (expected a TOML file, e.g. experiments/table3.toml)"),
    })?;
    parse(&text, &path, scale)
}

/// Validates the text of an experiment file.
pub fn parse(text: &str, path: &Path, scale: Scale) -> Result<Plan, PlanError> {
    let ctx = Ctx {
        file: path.display().to_string(),
        text,
    };
    let raw: RawExperiment = toml::from_str(text).map_err(|e| {
        let message = e.message().trim().replace('\n', " ");
        // Name the key of the offending line when the parser's message does not.
        let key = e.span().and_then(|span| {
            let start = text[..span.start.min(text.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            let line = text[start..].lines().next()?;
            let (key, _) = line.split_once('=')?;
            let key = key.trim().trim_matches('"');
            (!key.is_empty() && !message.contains(key)).then(|| key.to_string())
        });
        PlanError {
            file: ctx.file.clone(),
            line: e.span().map(|s| ctx.line(&s)).unwrap_or(0),
            message: match key {
                Some(k) => format!("key '{k}': {message}"),
                None => message,
            },
        }
    })?;
    let table = raw.table.get_ref().clone();
    if !TABLES.contains(&table.as_str()) {
        return Err(ctx.err(
            &raw.table.span(),
            format!(
                "key 'table': unknown experiment {table:?} (expected one of {})",
                TABLES.join(", ")
            ),
        ));
    }
    let q = match scale {
        Scale::Quick => raw.quick.unwrap_or_default(),
        Scale::Paper => RawOverrides::default(),
    };
    let quick = scale == Scale::Quick;
    let models = ctx.models(q.models.as_ref().unwrap_or(&raw.models))?;
    let seed = match &raw.seed {
        Some(s) => ctx.int(s, "seed", 0..=i64::MAX)? as u64,
        None => 1,
    };
    let pick_int = |over: &Option<Spanned<i64>>,
                    base: &Option<Spanned<i64>>,
                    key: &str,
                    range,
                    paper: usize,
                    small: usize| {
        // Quick scale: the `[quick]` value, else a built-in small one (never the paper value).
        match if quick { over.as_ref() } else { base.as_ref() } {
            Some(v) => ctx.int(v, key, range),
            None => Ok(if quick { small } else { paper }),
        }
    };
    let mesh_resolution = pick_int(
        &q.mesh_resolution,
        &raw.mesh_resolution,
        "mesh_resolution",
        8..=1024,
        96,
        32,
    )?;
    let resolution = pick_int(
        &q.resolution,
        &raw.resolution,
        "resolution",
        8..=4096,
        256,
        32,
    )?;
    let spp = pick_int(&q.spp, &raw.spp, "spp", 1..=16, 1, 1)?;
    let pick_sampling = |over: &Option<Spanned<String>>,
                         base: &Option<Spanned<String>>,
                         key: &str| match if quick {
        over.as_ref()
    } else {
        base.as_ref()
    } {
        Some(v) => ctx.sampling(v, key),
        None => Ok(if quick {
            Sampling::Grid {
                polar: 3,
                azimuth: 6,
                theta_max_deg: 60.0,
            }
        } else {
            Sampling::Ubo81
        }),
    };
    let views = pick_sampling(&q.views, &raw.views, "views")?;
    let lights = pick_sampling(&q.lights, &raw.lights, "lights")?;
    let texel = |v: &Option<Spanned<[f64; 2]>>, key: &str, default: [f64; 2]| match v {
        Some(t) if t.get_ref().iter().all(|c| (0.0..1.0).contains(c)) => Ok(*t.get_ref()),
        Some(t) => Err(ctx.err(
            &t.span(),
            format!(
                "key '{key}': invalid value {:?} (expected [x, y] with 0 <= x, y < 1)",
                t.get_ref()
            ),
        )),
        None => Ok(default),
    };
    let vdim_spp = pick_int(&q.vdim_spp, &raw.vdim_spp, "vdim_spp", 1..=16, 2, 1)?;
    let flat_resolution = pick_int(
        &q.flat_resolution,
        &raw.flat_resolution,
        "flat_resolution",
        8..=4096,
        resolution,
        resolution,
    )?;
    let samplings = match if quick {
        q.samplings.as_ref()
    } else {
        raw.samplings.as_ref()
    } {
        Some(list) if list.get_ref().is_empty() => {
            return Err(ctx.err(
                &list.span(),
                "key 'samplings': empty list (expected at least one sampling, e.g. 'grid:16x16')"
                    .into(),
            ));
        }
        Some(list) => list
            .get_ref()
            .iter()
            .map(|v| ctx.sampling(v, "samplings"))
            .collect::<Result<Vec<_>, _>>()?,
        None => {
            let names: &[&str] = if quick {
                &["grid:3x8@80", "grid:5x4@80"]
            } else {
                &["grid:8x32", "grid:16x16", "ubo81"]
            };
            names
                .iter()
                .map(|n| n.parse::<Sampling>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| ctx.err(&(0..0), format!("built-in samplings: {e}")))?
        }
    };
    let test_views = match if quick {
        q.test_views.as_ref()
    } else {
        raw.test_views.as_ref()
    } {
        Some(v) => match ctx.sampling(v, "test_views")? {
            g @ Sampling::Grid { .. } => g,
            other => {
                return Err(ctx.err(
                    &v.span(),
                    format!(
                        "key 'test_views': invalid value {other} (expected a grid, e.g. 'grid:24x48@80')"
                    ),
                ));
            }
        },
        None => Sampling::Grid {
            polar: if quick { 4 } else { 24 },
            azimuth: if quick { 6 } else { 48 },
            theta_max_deg: 80.0,
        },
    };
    let mut vdim = btf_synth::vdim_store::VdimStorage::default();
    if let Some(v) = &raw.vdim_reference {
        vdim.reference = match v.get_ref().as_str() {
            "f16" => btf_synth::vdim_store::ReferencePrecision::F16,
            "u16" => btf_synth::vdim_store::ReferencePrecision::U16,
            other => {
                return Err(ctx.err(
                    &v.span(),
                    format!("key 'vdim_reference': invalid value {other:?} (expected \"f16\" or \"u16\")"),
                ));
            }
        };
    }
    if let Some(v) = &raw.vdim_bits {
        vdim.delta_bits = ctx.int(v, "vdim_bits", 8..=16)? as u8;
    }
    let codecs = match &raw.codecs {
        Some(list) => list
            .get_ref()
            .iter()
            .map(|c| codec_spec(&ctx, c, quick))
            .collect::<Result<Vec<_>, _>>()?,
        None => Vec::new(),
    };
    if table == "rd" && codecs.is_empty() {
        return Err(ctx.err(
            &raw.table.span(),
            "experiment 'rd' has no [[codecs]] entry (expected at least one, e.g. [[codecs]] name = \"pca-view\")".into(),
        ));
    }
    let frames = pick_int(&q.frames, &raw.frames, "frames", 1..=100_000, 200, 5)?;
    let image_size = pick_int(
        &q.image_size,
        &raw.image_size,
        "image_size",
        16..=8192,
        800,
        128,
    )?;
    let packed = match if quick {
        q.packed.as_ref()
    } else {
        raw.packed.as_ref()
    } {
        Some(v) => {
            match ctx.sampling(v, "packed")? {
                g @ Sampling::Grid { .. } => g,
                other => {
                    return Err(ctx.err(
                    &v.span(),
                    format!("key 'packed': invalid value {other} (expected a grid, e.g. 'grid:8x16@80')"),
                ));
                }
            }
        }
        None => Sampling::Grid {
            polar: if quick { 3 } else { 8 },
            azimuth: if quick { 6 } else { 16 },
            theta_max_deg: 80.0,
        },
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| table.clone());
    Ok(Plan {
        file: path.to_path_buf(),
        name,
        table,
        models,
        seed,
        mesh_resolution,
        resolution,
        views,
        lights,
        spp,
        texel1: texel(&raw.texel1, "texel1", [0.3, 0.6])?,
        texel2: texel(&raw.texel2, "texel2", [0.7, 0.25])?,
        vdim_spp,
        flat_resolution,
        samplings,
        test_views,
        scale,
        vdim,
        codecs,
        frames,
        image_size,
        packed,
    })
}

/// Validates one `[[codecs]]` entry: the codec exists, `sweep` has one key with a non-empty
/// array, and every setting is accepted by the codec. Quick scale keeps the sweep's first and
/// last values.
fn codec_spec(ctx: &Ctx<'_>, c: &RawCodec, quick: bool) -> Result<CodecSpec, PlanError> {
    let registry = crate::codecs::registry();
    let name = c.name.get_ref().clone();
    let span = c.name.span();
    if !registry.names().contains(&name.as_str()) {
        return Err(ctx.err(
            &span,
            format!(
                "key 'name': unknown codec {name:?} (expected one of {})",
                registry.names().join(", ")
            ),
        ));
    }
    let base = c
        .params
        .as_ref()
        .map(|p| p.get_ref().clone())
        .unwrap_or_default();
    let mut settings = Vec::new();
    match &c.sweep {
        None => settings.push(base.clone()),
        Some(sw) => {
            let t = sw.get_ref();
            let (key, values) = match (t.len(), t.iter().next()) {
                (1, Some((k, toml::Value::Array(a)))) if !a.is_empty() => (k.clone(), a.clone()),
                _ => {
                    return Err(ctx.err(
                        &sw.span(),
                        format!(
                            "codec {name:?}: key 'sweep': invalid value {t} (expected one parameter with a non-empty list, e.g. {{ components = [1, 2, 4] }})"
                        ),
                    ));
                }
            };
            let picked: Vec<toml::Value> = if quick && values.len() > 2 {
                vec![values[0].clone(), values[values.len() - 1].clone()]
            } else {
                values
            };
            for v in picked {
                let mut s = base.clone();
                s.insert(key.clone(), v);
                settings.push(s);
            }
        }
    }
    for s in &settings {
        registry.create(&name, s.clone()).map_err(|e| {
            let at = c
                .sweep
                .as_ref()
                .map(|x| x.span())
                .or(c.params.as_ref().map(|x| x.span()));
            ctx.err(&at.unwrap_or(span.clone()), e.to_string())
        })?;
    }
    let representations = match &c.representations {
        None => vec![Representation::Btf, Representation::FbtfVdim],
        Some(list) => list
            .get_ref()
            .iter()
            .map(|r| match r.get_ref().as_str() {
                "btf" => Ok(Representation::Btf),
                "fbtf-vdim" => Ok(Representation::FbtfVdim),
                other => Err(ctx.err(
                    &r.span(),
                    format!("key 'representations': invalid value {other:?} (expected \"btf\" or \"fbtf-vdim\")"),
                )),
            })
            .collect::<Result<Vec<_>, _>>()?,
    };
    Ok(CodecSpec {
        name,
        settings,
        representations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str) -> String {
        parse(text, Path::new("x.toml"), Scale::Paper)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn defaults_are_paper_scale() {
        let p = parse(
            "table = 'table3'\nmodels = ['isba']\n",
            Path::new("t3.toml"),
            Scale::Paper,
        )
        .unwrap();
        assert_eq!(
            (p.resolution, p.views.len(), p.lights.len(), p.name.as_str()),
            (256, 81, 81, "t3")
        );
        let q = parse(
            "table = 'table3'\nmodels = ['isba']\n[quick]\nresolution = 16\n",
            Path::new("t3.toml"),
            Scale::Quick,
        )
        .unwrap();
        assert_eq!(q.resolution, 16);
    }

    #[test]
    fn bad_input_names_file_line_key_and_allowed_values() {
        let e = check("table = 'table3'\nmodels = ['isba']\ncolour = 3\n");
        assert!(e.starts_with("x.toml:3:") && e.contains("colour"), "{e}");
        let e = check("table = 'table3'\nmodels = ['isba']\nresolution = 'big'\n");
        assert!(
            e.starts_with("x.toml:3:")
                && e.contains("key 'resolution'")
                && e.contains("expected i64"),
            "{e}"
        );
        let e = check("table = 'table3'\nmodels = ['isba', 'velvet']\n");
        assert!(
            e.starts_with("x.toml:2:") && e.contains("velvet") && e.contains("sponge"),
            "{e}"
        );
        let e = check("table = 'table3'\nmodels = ['isba']\nviews = 'ubo82'\n");
        assert!(
            e.starts_with("x.toml:3:") && e.contains("views") && e.contains("ubo81"),
            "{e}"
        );
        for bad in [0, 100000] {
            let e = check(&format!(
                "table = 'table3'\nmodels = ['isba']\nresolution = {bad}\n"
            ));
            assert!(
                e.starts_with("x.toml:3:")
                    && e.contains(&format!("invalid value {bad} (expected 8..=4096)")),
                "{e}"
            );
        }
        let e = load(Path::new("no/such/file.toml"), Scale::Paper)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("no/such/file.toml: cannot read") && e.contains("cannot read"),
            "{e}"
        );
    }
}
