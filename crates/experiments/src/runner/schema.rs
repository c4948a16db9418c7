//! The experiment file (TOML) and its validation into a checked [`Plan`] before any work starts.
//!
//! Every error names the file, the line, the key, the value and what was expected, e.g.
//! `experiments/table3.toml:7: key 'resolution': invalid value 0 (expected 8..=4096)`.

use super::Experiment;
use super::fig10::Fig10;
use super::gpu::Gpu;
use super::model_spec::{EntryOptions, ModelSpec};
use super::rd::Rd;
use super::table1::Table1;
use super::table2::Table2;
use super::table3::Table3;
use btf_codec::Registry;
use btf_core::sampling::Sampling;
use btf_synth::parallax::ParallaxMode;
use btf_synth::shading::FlatShading;
use btf_synth::vdim_store::{ReferencePrecision, VdimStorage};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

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
    models: Option<Spanned<Vec<Spanned<RawModel>>>>,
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

/// The file as written: every key any experiment kind knows. Which keys a kind accepts is
/// checked by [`check_keys`]; each kind's typed configuration is built by its own function.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    experiment: Option<Spanned<String>>,
    /// The old name of `experiment`, still accepted.
    table: Option<Spanned<String>>,
    models: Spanned<Vec<Spanned<RawModel>>>,
    seed: Option<Spanned<i64>>,
    mesh_resolution: Option<Spanned<i64>>,
    resolution: Option<Spanned<i64>>,
    views: Option<Spanned<String>>,
    lights: Option<Spanned<String>>,
    spp: Option<Spanned<i64>>,
    flat_resolution: Option<Spanned<i64>>,
    parameterization: Option<Spanned<String>>,
    texel1: Option<Spanned<[f64; 2]>>,
    texel2: Option<Spanned<[f64; 2]>>,
    vdim_spp: Option<Spanned<i64>>,
    samplings: Option<Spanned<Vec<Spanned<String>>>>,
    test_views: Option<Spanned<String>>,
    vdim_reference: Option<Spanned<String>>,
    vdim_bits: Option<Spanned<i64>>,
    parallax: Option<Spanned<String>>,
    vdim_views: Option<Spanned<String>>,
    image_slices: Option<Spanned<i64>>,
    flat_fit: Option<Spanned<i64>>,
    flat_shading: Option<Spanned<String>>,
    codecs: Option<Spanned<Vec<RawCodec>>>,
    frames: Option<Spanned<i64>>,
    image_size: Option<Spanned<i64>>,
    packed: Option<Spanned<String>>,
    quick: Option<RawOverrides>,
}

/// One entry of `models`: a spec, or a table with a measured model's crop and directions.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawModel {
    Spec(String),
    Entry(RawModelEntry),
}

/// `{ model = "ubo2014:PATH", crop = [x, y, w, h], directions = "ubo81" }`, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModelEntry {
    model: String,
    crop: Option<[i64; 4]>,
    directions: Option<String>,
    height_scale: Option<f64>,
}

/// One `[[codecs]]` entry of a rate–distortion experiment, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCodec {
    name: Spanned<String>,
    params: Option<Spanned<toml::Table>>,
    sweep: Option<Spanned<toml::Table>>,
    target: Option<Spanned<RawTarget>>,
    representations: Option<Spanned<Vec<Spanned<String>>>>,
}

/// `target = { de_mean = 2.0, knob = "components", range = [1, 64] }`, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    de_mean: f64,
    knob: String,
    range: [i64; 2],
}

/// The input a codec is given in a rate–distortion experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Representation {
    /// The reference BTF itself.
    #[serde(rename = "btf")]
    Btf,
    /// The push-pull filled Flat-BTF with its mask; the stored VDIM is added to its size.
    #[serde(rename = "fbtf-vdim")]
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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CodecSpec {
    /// The registry name.
    pub name: String,
    /// The parameter tables of the sweep, in file order.
    pub settings: Vec<toml::Table>,
    /// The inputs to encode.
    pub representations: Vec<Representation>,
    /// Rate control instead of a sweep: `settings` then holds the one base setting, and each
    /// job searches the knob for the smallest stream that meets the target.
    pub target: Option<Target>,
}

/// A rate-control target: the smallest value of a monotone integer knob in `lo..=hi` whose
/// mean ΔE76 is at most `de_mean` (found by bisection; DESIGN's knobs raise bytes and lower
/// error, so the smallest such value is the smallest stream that meets the target).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// The mean ΔE76 to meet.
    pub de_mean: f64,
    /// The knob searched, one of the codec's [`btf_codec::Codec::MONOTONE_KNOBS`].
    pub knob: String,
    /// The smallest value tried.
    pub lo: i64,
    /// The largest value tried.
    pub hi: i64,
}

/// The validated configuration of each experiment kind: the keys that kind reads, and no
/// others (a key of another kind is an error naming the kinds that take it).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ExperimentConfig {
    /// Report Table 1 (reconstruction error of Flat-BTF ∘ VDIM).
    Table1(Table1),
    /// Report Table 2 (coherency variance).
    Table2(Table2),
    /// Report Table 3 (PNG/JPEG sizes of ABRDF images).
    Table3(Table3),
    /// Report Figure 10 (VDIM interpolation error per sampling).
    Fig10(Fig10),
    /// Rate–distortion of codecs on BTF against Flat-BTF + VDIM input.
    Rd(Rd),
    /// The GPU decoder: renders and frames per second.
    Gpu(Gpu),
}

impl ExperimentConfig {
    /// The kind's name, as written after `experiment =` and in the CSV's `table` column.
    pub fn name(&self) -> &'static str {
        match self {
            ExperimentConfig::Table1(_) => "table1",
            ExperimentConfig::Table2(_) => "table2",
            ExperimentConfig::Table3(_) => "table3",
            ExperimentConfig::Fig10(_) => "fig10",
            ExperimentConfig::Rd(_) => "rd",
            ExperimentConfig::Gpu(_) => "gpu",
        }
    }

    /// The experiment that runs this configuration.
    pub fn experiment(&self) -> &dyn Experiment {
        match self {
            ExperimentConfig::Table1(e) => e,
            ExperimentConfig::Table2(e) => e,
            ExperimentConfig::Table3(e) => e,
            ExperimentConfig::Fig10(e) => e,
            ExperimentConfig::Rd(e) => e,
            ExperimentConfig::Gpu(e) => e,
        }
    }

    /// The codecs of a kind that sweeps them (`rd`), if this is one.
    pub fn codecs(&self) -> Option<&[CodecSpec]> {
        match self {
            ExperimentConfig::Rd(e) => Some(&e.codecs),
            _ => None,
        }
    }
}

/// The experiment kinds the runner knows.
pub const KINDS: [&str; 6] = ["table1", "table2", "table3", "fig10", "rd", "gpu"];

/// The kind-specific keys and the kinds that take them (every other key is common to all).
const KIND_KEYS: [(&str, &[&str]); 16] = [
    ("parallax", &["rd"]),
    ("flat_shading", &["rd"]),
    ("image_slices", &["rd"]),
    ("flat_fit", &["rd", "table1"]),
    ("vdim_views", &["rd"]),
    ("texel1", &["table3"]),
    ("texel2", &["table3"]),
    ("vdim_spp", &["table1", "fig10", "rd", "gpu"]),
    ("samplings", &["fig10"]),
    ("test_views", &["fig10"]),
    ("vdim_reference", &["rd"]),
    ("vdim_bits", &["rd"]),
    ("codecs", &["rd"]),
    ("frames", &["gpu"]),
    ("image_size", &["gpu"]),
    ("packed", &["gpu"]),
];

/// A validated experiment: every value checked, ready to run.
///
/// Its [`fingerprint`](Plan::fingerprint) hashes everything that decides the rows (not the
/// file's path nor the scale's name, only the values they led to).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// The experiment file.
    #[serde(skip)]
    pub file: PathBuf,
    /// The experiment's name (the file stem), used for output files.
    pub name: String,
    /// Models, in file order: built-in names or OBJ tiles (`mesh:PATH`).
    pub models: Vec<ModelSpec>,
    /// Seed of the procedural models and of every random choice.
    pub seed: u64,
    /// Mesh resolution of the procedural models (grid cells per side).
    pub mesh_resolution: usize,
    /// BTF resolution N (N × N texels).
    pub resolution: usize,
    /// Flat-BTF (geometry image) resolution M (M × M texels); defaults to `resolution`.
    pub flat_resolution: usize,
    /// View directions.
    pub views: Sampling,
    /// Light directions.
    pub lights: Sampling,
    /// Samples per texel (S × S) of the reference.
    pub spp: usize,
    /// How each tile is parameterized (`parameterization`, default `mvc`).
    pub parameterization: Parameterization,
    /// The scale this plan was built for.
    #[serde(skip)]
    pub scale: Scale,
    /// The kind and its own configuration.
    pub experiment: ExperimentConfig,
}

/// Samples per texel axis of rd's and Table 1's reference by default: the smallest S whose
/// S × S reference is within mean ΔE76 0.5 of an 8 × 8 one on every model at paper scale
/// (`cargo run --release -p btf-synth --example antialias`; BENCHMARKS.md).
pub const REFERENCE_SPP: usize = 3;

/// Version of the fingerprint's canonical form; bump it when a change to the runner changes
/// rows without changing any plan value, so that `--resume` never mixes old and new rows.
const FINGERPRINT_VERSION: u32 = 5;

impl Plan {
    /// The experiment kind's name (`table3`, `rd`, …): the CSV's `table` column.
    pub fn kind(&self) -> &'static str {
        self.experiment.name()
    }

    /// The canonical text of the plan: JSON of every value that decides the rows, in a fixed
    /// key order (struct order; codec parameter tables sorted by key).
    pub fn canonical(&self) -> String {
        let body = serde_json::to_string(self).unwrap_or_default();
        format!("{{\"fingerprint_version\":{FINGERPRINT_VERSION},\"plan\":{body}}}")
    }

    /// A stable fingerprint: FNV-1a (64 bits) of [`Plan::canonical`], as 16 hex digits. The
    /// same plan gives the same fingerprint in every build and on every machine; resume,
    /// shards and caches compare it.
    pub fn fingerprint(&self) -> String {
        format!("{:016x}", fnv1a64(self.canonical().as_bytes()))
    }
}

/// FNV-1a, 64 bits.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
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
    quick: bool,
    /// The folder of the experiment file: `mesh:PATH` is relative to it.
    base: PathBuf,
}

type Key<T> = Option<Spanned<T>>;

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
    /// The value that applies at this scale: at quick scale the `[quick]` value (never the
    /// paper value), else the file's.
    fn pick<'k, T>(&self, over: &'k Key<T>, base: &'k Key<T>) -> Option<&'k Spanned<T>> {
        if self.quick {
            over.as_ref()
        } else {
            base.as_ref()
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
    /// An integer key with its paper and quick defaults.
    fn int_or(
        &self,
        (over, base): (&Key<i64>, &Key<i64>),
        key: &str,
        range: std::ops::RangeInclusive<i64>,
        paper: usize,
        small: usize,
    ) -> Result<usize, PlanError> {
        match self.pick(over, base) {
            Some(v) => self.int(v, key, range),
            None => Ok(if self.quick { small } else { paper }),
        }
    }
    fn sampling(&self, v: &Spanned<String>, key: &str) -> Result<Sampling, PlanError> {
        v.get_ref()
            .parse::<Sampling>()
            .map_err(|e| self.err(&v.span(), format!("key '{key}': {e}")))
    }
    /// A `grid:PxA@T` key, or `default` (paper, quick) when absent.
    fn grid_or(
        &self,
        (over, base): (&Key<String>, &Key<String>),
        key: &str,
        example: &str,
        default: (Sampling, Sampling),
    ) -> Result<Sampling, PlanError> {
        match self.pick(over, base) {
            Some(v) => match self.sampling(v, key)? {
                g @ Sampling::Grid { .. } => Ok(g),
                other => Err(self.err(
                    &v.span(),
                    format!(
                        "key '{key}': invalid value {other} (expected a grid, e.g. '{example}')"
                    ),
                )),
            },
            None => Ok(if self.quick { default.1 } else { default.0 }),
        }
    }
    fn models(&self, v: &Spanned<Vec<Spanned<RawModel>>>) -> Result<Vec<ModelSpec>, PlanError> {
        if v.get_ref().is_empty() {
            return Err(self.err(
                &v.span(),
                "key 'models': empty list (expected at least one of button, isba, pulli, sponge, mesh:PATH or a measured BTF)"
                    .into(),
            ));
        }
        v.get_ref()
            .iter()
            .map(|m| {
                let err = |e: String| self.err(&m.span(), format!("key 'models': {e}"));
                match m.get_ref() {
                    RawModel::Spec(spec) => ModelSpec::parse(spec, &self.base).map_err(err),
                    RawModel::Entry(e) => {
                        let crop = match e.crop {
                            Some(c) if c.iter().all(|&x| x >= 0) => Some(c.map(|x| x as usize)),
                            Some(c) => {
                                return Err(err(format!(
                                    "{}: crop {c:?} has a negative value (expected [x, y, w, h] in texels)",
                                    e.model
                                )));
                            }
                            None => None,
                        };
                        let directions = match &e.directions {
                            Some(d) => Some(d.parse::<Sampling>().map_err(|x| {
                                err(format!("{}: directions {d:?}: {x}", e.model))
                            })?),
                            None => None,
                        };
                        let options = EntryOptions {
                            crop,
                            directions,
                            height_scale: e.height_scale,
                        };
                        ModelSpec::parse_entry(&e.model, &options, &self.base).map_err(err)
                    }
                }
            })
            .collect()
    }
}

fn grid(polar: usize, azimuth: usize, theta_max_deg: f64) -> Sampling {
    Sampling::Grid {
        polar,
        azimuth,
        theta_max_deg,
    }
}

/// Reads and validates an experiment file for a scale; `registry` holds the codecs that
/// `[[codecs]]` entries may name.
pub fn load(file: &Path, scale: Scale, registry: &Registry) -> Result<Plan, PlanError> {
    let path = resolve(file);
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| PlanError {
        file: shown.clone(),
        line: 0,
        message: format!("cannot read the experiment file: {e} (expected a TOML file, e.g. experiments/table3.toml)"),
    })?;
    parse(&text, &path, scale, registry)
}

fn toml_error(ctx: &Ctx<'_>, e: &toml::de::Error) -> PlanError {
    let text = ctx.text;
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
}

/// The kind-specific keys present in the file (top level and `[quick]`), with their spans.
fn present_kind_keys(raw: &RawExperiment) -> Vec<(&'static str, Range<usize>)> {
    fn at<T>(name: &'static str, k: &Key<T>) -> Option<(&'static str, Range<usize>)> {
        k.as_ref().map(|v| (name, v.span()))
    }
    let q = raw.quick.as_ref();
    [
        at("texel1", &raw.texel1),
        at("texel2", &raw.texel2),
        at("vdim_spp", &raw.vdim_spp),
        at("samplings", &raw.samplings),
        at("test_views", &raw.test_views),
        at("vdim_reference", &raw.vdim_reference),
        at("vdim_bits", &raw.vdim_bits),
        at("parallax", &raw.parallax),
        at("vdim_views", &raw.vdim_views),
        at("image_slices", &raw.image_slices),
        at("flat_fit", &raw.flat_fit),
        at("flat_shading", &raw.flat_shading),
        at("codecs", &raw.codecs),
        at("frames", &raw.frames),
        at("image_size", &raw.image_size),
        at("packed", &raw.packed),
        q.and_then(|q| at("vdim_spp", &q.vdim_spp)),
        q.and_then(|q| at("samplings", &q.samplings)),
        q.and_then(|q| at("test_views", &q.test_views)),
        q.and_then(|q| at("frames", &q.frames)),
        q.and_then(|q| at("image_size", &q.image_size)),
        q.and_then(|q| at("packed", &q.packed)),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// Every key the file sets belongs to its experiment kind (an unused key is an error).
fn check_keys(ctx: &Ctx<'_>, raw: &RawExperiment, kind: &str) -> Result<(), PlanError> {
    for (key, span) in present_kind_keys(raw) {
        let takers = KIND_KEYS
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(&[][..], |(_, t)| *t);
        if !takers.contains(&kind) {
            return Err(ctx.err(
                &span,
                format!(
                    "key '{key}' is not read by experiment '{kind}' (it belongs to {})",
                    takers.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// Validates the text of an experiment file.
pub fn parse(
    text: &str,
    path: &Path,
    scale: Scale,
    registry: &Registry,
) -> Result<Plan, PlanError> {
    let mut ctx = Ctx {
        file: path.display().to_string(),
        text,
        quick: false,
        base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let raw: RawExperiment = toml::from_str(text).map_err(|e| toml_error(&ctx, &e))?;
    let kind_key = match (&raw.experiment, &raw.table) {
        (Some(k), None) | (None, Some(k)) => k,
        (Some(_), Some(t)) => {
            return Err(ctx.err(
                &t.span(),
                "key 'table': the old name of 'experiment' (expected only one of them)".into(),
            ));
        }
        (None, None) => {
            return Err(ctx.err(
                &(0..0),
                format!(
                    "missing key 'experiment' (expected one of {})",
                    KINDS.join(", ")
                ),
            ));
        }
    };
    let kind = kind_key.get_ref().clone();
    let key_name = if raw.experiment.is_some() {
        "experiment"
    } else {
        "table"
    };
    if !KINDS.contains(&kind.as_str()) {
        return Err(ctx.err(
            &kind_key.span(),
            format!(
                "key '{key_name}': unknown experiment {kind:?} (expected one of {})",
                KINDS.join(", ")
            ),
        ));
    }
    check_keys(&ctx, &raw, &kind)?;
    ctx.quick = scale == Scale::Quick;
    let q = match scale {
        Scale::Quick => raw.quick.as_ref(),
        Scale::Paper => None,
    };
    let none = RawOverrides::default();
    let q = q.unwrap_or(&none);
    let model_list = q.models.as_ref().unwrap_or(&raw.models);
    let models = ctx.models(model_list)?;
    if kind.as_str() != "rd"
        && let Some(m) = models.iter().find_map(ModelSpec::measured)
    {
        return Err(ctx.err(
            &model_list.span(),
            format!(
                "key 'models': {} is a measured BTF, which only experiment 'rd' takes (expected \
                 built-in models or mesh:PATH for '{}')",
                m.spec,
                kind.as_str()
            ),
        ));
    }
    let seed = match &raw.seed {
        Some(s) => ctx.int(s, "seed", 0..=i64::MAX)? as u64,
        None => 1,
    };
    let mesh_resolution = ctx.int_or(
        (&q.mesh_resolution, &raw.mesh_resolution),
        "mesh_resolution",
        8..=1024,
        96,
        32,
    )?;
    let resolution = ctx.int_or(
        (&q.resolution, &raw.resolution),
        "resolution",
        8..=4096,
        256,
        32,
    )?;
    // rd and Table 1 compare against the reference, so theirs is antialiased by default
    // (REFERENCE_SPP, measured: BENCHMARKS.md "Antialiased references"); the other kinds keep
    // the report's one sample per texel. Quick runs take 1.
    let spp_default = if matches!(kind.as_str(), "rd" | "table1") {
        REFERENCE_SPP
    } else {
        1
    };
    let spp = ctx.int_or((&q.spp, &raw.spp), "spp", 1..=16, spp_default, 1)?;
    let parameterization = match &raw.parameterization {
        None => Parameterization::Mvc,
        Some(v) => {
            let p = match v.get_ref().as_str() {
                "mvc" => Parameterization::Mvc,
                "stretch" => Parameterization::Stretch,
                "file" => Parameterization::File,
                other => {
                    return Err(ctx.err(
                        &v.span(),
                        format!(
                            "key 'parameterization': unknown parameterization {other:?} (expected \
                             \"mvc\", \"stretch\" or \"file\")"
                        ),
                    ));
                }
            };
            if p == Parameterization::File
                && let Some(m) = models.iter().find(|m| !m.has_uvs())
            {
                return Err(ctx.err(
                    &v.span(),
                    format!(
                        "key 'parameterization': \"file\" takes each tile's own texture \
                         coordinates (OBJ vt), and model '{m}' has none (expected mesh: models \
                         with vt, or \"mvc\" / \"stretch\")"
                    ),
                ));
            }
            p
        }
    };
    let small = grid(3, 6, 60.0);
    let direction_sampling =
        |over: &Key<String>, base: &Key<String>, key: &str| match ctx.pick(over, base) {
            Some(v) => ctx.sampling(v, key),
            None => Ok(if ctx.quick {
                small.clone()
            } else {
                Sampling::Ubo81
            }),
        };
    let views = direction_sampling(&q.views, &raw.views, "views")?;
    let lights = direction_sampling(&q.lights, &raw.lights, "lights")?;
    let flat_resolution = ctx.int_or(
        (&q.flat_resolution, &raw.flat_resolution),
        "flat_resolution",
        8..=4096,
        resolution,
        resolution,
    )?;
    let vdim_spp = || ctx.int_or((&q.vdim_spp, &raw.vdim_spp), "vdim_spp", 1..=16, 2, 1);
    let experiment = match kind.as_str() {
        "table1" => ExperimentConfig::Table1(Table1 {
            vdim_spp: vdim_spp()?,
            flat_fit: flat_fit(&ctx, &raw)?,
        }),
        "table2" => ExperimentConfig::Table2(Table2),
        "table3" => ExperimentConfig::Table3(table3_config(&ctx, &raw)?),
        "fig10" => ExperimentConfig::Fig10(fig10_config(&ctx, &raw, q, vdim_spp()?)?),
        "rd" => ExperimentConfig::Rd(rd_config(&ctx, &raw, kind_key, registry, vdim_spp()?)?),
        _ => ExperimentConfig::Gpu(Gpu {
            vdim_spp: vdim_spp()?,
            frames: ctx.int_or((&q.frames, &raw.frames), "frames", 1..=100_000, 200, 5)?,
            image_size: ctx.int_or(
                (&q.image_size, &raw.image_size),
                "image_size",
                16..=8192,
                800,
                128,
            )?,
            packed: ctx.grid_or(
                (&q.packed, &raw.packed),
                "packed",
                "grid:8x16@80",
                (grid(8, 16, 80.0), grid(3, 6, 80.0)),
            )?,
        }),
    };
    let name = super::model_spec::file_stem(path).unwrap_or_else(|| kind.clone());
    Ok(Plan {
        file: path.to_path_buf(),
        name,
        models,
        seed,
        mesh_resolution,
        resolution,
        flat_resolution,
        views,
        lights,
        spp,
        parameterization,
        scale,
        experiment,
    })
}

/// How each tile of a plan is parameterized onto the unit square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Parameterization {
    /// Mean value coordinates (Floater 2003), the default.
    Mvc,
    /// Sander's L2 stretch minimized from MVC (Yoshizawa et al. 2004), default parameters.
    Stretch,
    /// The tile's own texture coordinates (OBJ `vt`; mesh: models only).
    File,
}

impl Parameterization {
    /// The name written in files and the CSV.
    pub fn name(self) -> &'static str {
        match self {
            Parameterization::Mvc => "mvc",
            Parameterization::Stretch => "stretch",
            Parameterization::File => "file",
        }
    }

    /// The library method that computes it; `None` for `file` (nothing to compute).
    pub fn method(self) -> Option<btf_param::ParamMethod> {
        match self {
            Parameterization::Mvc => Some(btf_param::ParamMethod::Mvc),
            Parameterization::Stretch => Some(btf_param::ParamMethod::Stretch(
                btf_param::StretchParams::default(),
            )),
            Parameterization::File => None,
        }
    }
}

fn table3_config(ctx: &Ctx<'_>, raw: &RawExperiment) -> Result<Table3, PlanError> {
    let texel = |v: &Key<[f64; 2]>, key: &str, default: [f64; 2]| match v {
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
    Ok(Table3 {
        texel1: texel(&raw.texel1, "texel1", [0.3, 0.6])?,
        texel2: texel(&raw.texel2, "texel2", [0.7, 0.25])?,
    })
}

fn fig10_config(
    ctx: &Ctx<'_>,
    raw: &RawExperiment,
    q: &RawOverrides,
    vdim_spp: usize,
) -> Result<Fig10, PlanError> {
    let samplings = match ctx.pick(&q.samplings, &raw.samplings) {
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
        None if ctx.quick => vec![grid(3, 8, 80.0), grid(5, 4, 80.0)],
        None => vec![grid(8, 32, 80.0), grid(16, 16, 80.0), Sampling::Ubo81],
    };
    let test_views = ctx.grid_or(
        (&q.test_views, &raw.test_views),
        "test_views",
        "grid:24x48@80",
        (grid(24, 48, 80.0), grid(4, 6, 80.0)),
    )?;
    Ok(Fig10 {
        vdim_spp,
        samplings,
        test_views,
    })
}

/// `flat_fit` (rd, table1): least-squares steps fitting the Flat-BTF to the reference, 0..=64,
/// default 0.
fn flat_fit(ctx: &Ctx<'_>, raw: &RawExperiment) -> Result<usize, PlanError> {
    match &raw.flat_fit {
        Some(v) => ctx.int(v, "flat_fit", 0..=64),
        None => Ok(0),
    }
}

fn rd_config(
    ctx: &Ctx<'_>,
    raw: &RawExperiment,
    kind_key: &Spanned<String>,
    registry: &Registry,
    vdim_spp: usize,
) -> Result<Rd, PlanError> {
    let mut vdim = VdimStorage::default();
    if let Some(v) = &raw.vdim_reference {
        vdim.reference = match v.get_ref().as_str() {
            "f16" => ReferencePrecision::F16,
            "u16" => ReferencePrecision::U16,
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
            .map(|c| codec_spec(ctx, c, registry))
            .collect::<Result<Vec<_>, _>>()?,
        None => Vec::new(),
    };
    if codecs.is_empty() {
        return Err(ctx.err(
            &kind_key.span(),
            "experiment 'rd' has no [[codecs]] entry (expected at least one, e.g. [[codecs]] name = \"pca-view\")".into(),
        ));
    }
    let heights_from_data = raw
        .parallax
        .as_ref()
        .is_some_and(|v| v.get_ref() == "estimated");
    let parallax = match &raw.parallax {
        _ if heights_from_data => ParallaxMode::HeightMap,
        Some(v) => v.get_ref().parse::<ParallaxMode>().map_err(|e| {
            ctx.err(
                &v.span(),
                format!("key 'parallax': {e}, or \"estimated\" (heights from the BTF alone)"),
            )
        })?,
        None => ParallaxMode::Auto,
    };
    let vdim_views = match &raw.vdim_views {
        Some(v) => Some(ctx.sampling(v, "vdim_views")?),
        None => None,
    };
    let image_slices = match &raw.image_slices {
        Some(v) => ctx.int(v, "image_slices", 0..=1_000_000)?,
        None => super::slice_metrics::DEFAULT_SLICES,
    };
    let flat_fit = flat_fit(ctx, raw)?;
    let flat_shading = match &raw.flat_shading {
        Some(v) => v
            .get_ref()
            .parse::<FlatShading>()
            .map_err(|e| ctx.err(&v.span(), format!("key 'flat_shading': {e}")))?,
        None => FlatShading::None,
    };
    if flat_shading == FlatShading::Geometric && parallax == ParallaxMode::Sampled {
        let span = raw
            .flat_shading
            .as_ref()
            .map(|v| v.span())
            .unwrap_or_default();
        return Err(ctx.err(
            &span,
            "key 'flat_shading': \"geometric\" needs geometry at the decoder (parallax \"auto\", \"identity\", \"height-map\", \"mesh\" or \"estimated\"), not \"sampled\"".into(),
        ));
    }
    Ok(Rd {
        vdim_spp,
        vdim,
        codecs,
        parallax,
        vdim_views,
        heights_from_data,
        image_slices,
        flat_fit,
        flat_shading,
    })
}

/// Validates one `[[codecs]]` entry: the codec exists, `sweep` has one key with a non-empty
/// array, and every setting is accepted by the codec. Quick scale keeps the sweep's first and
/// last values.
fn codec_spec(ctx: &Ctx<'_>, c: &RawCodec, registry: &Registry) -> Result<CodecSpec, PlanError> {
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
    let mut target = None;
    match (&c.sweep, &c.target) {
        (Some(_), Some(t)) => {
            return Err(ctx.err(
                &t.span(),
                format!("codec {name:?}: keys 'sweep' and 'target' exclude each other (expected one of them)"),
            ));
        }
        (None, Some(t)) => {
            let checked = check_target(t.get_ref(), &name, &base, registry)
                .map_err(|e| ctx.err(&t.span(), format!("codec {name:?}: key 'target': {e}")))?;
            settings.push(base.clone());
            target = Some(checked);
        }
        (None, None) => settings.push(base.clone()),
        (Some(sw), None) => {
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
            let picked: Vec<toml::Value> = if ctx.quick && values.len() > 2 {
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
        target,
    })
}

/// Checks a rate-control target: a positive finite ΔE, a knob the codec declares monotone and
/// not fixed in `params`, and a range whose ends the codec accepts.
fn check_target(
    t: &RawTarget,
    name: &str,
    base: &toml::Table,
    registry: &Registry,
) -> Result<Target, String> {
    if !(t.de_mean.is_finite() && t.de_mean > 0.0) {
        return Err(format!(
            "de_mean = {} (expected a positive number of ΔE76 units, e.g. 2.0)",
            t.de_mean
        ));
    }
    let knobs = registry.monotone_knobs(name).unwrap_or(&[]);
    if !knobs.contains(&t.knob.as_str()) {
        return Err(format!(
            "knob {:?} is not declared monotone by {name} (expected {})",
            t.knob,
            if knobs.is_empty() {
                format!("no target: {name} declares no monotone knob")
            } else {
                format!("one of {}", knobs.join(", "))
            }
        ));
    }
    if base.contains_key(&t.knob) {
        return Err(format!(
            "knob {:?} is also fixed in 'params' (expected it in one place)",
            t.knob
        ));
    }
    let [lo, hi] = t.range;
    if lo > hi {
        return Err(format!(
            "range = [{lo}, {hi}] (expected [LOW, HIGH] with LOW <= HIGH)"
        ));
    }
    for v in [lo, hi] {
        let mut p = base.clone();
        p.insert(t.knob.clone(), toml::Value::Integer(v));
        registry
            .create(name, p)
            .map_err(|e| format!("range end {v}: {e}"))?;
    }
    Ok(Target {
        de_mean: t.de_mean,
        knob: t.knob.clone(),
        lo,
        hi,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codecs::registry;

    fn check(text: &str) -> String {
        parse(text, Path::new("x.toml"), Scale::Paper, &registry())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn every_experiment_file_of_the_repository_loads_at_both_scales() {
        // A typo in a committed experiment file (an unknown key, a codec parameter a codec
        // does not take) fails here, not hours into a paper-scale run.
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(
            files.len() >= 10,
            "{} files in {}",
            files.len(),
            dir.display()
        );
        for f in &files {
            for scale in [Scale::Paper, Scale::Quick] {
                let plan = load(f, scale, &registry());
                assert!(plan.is_ok(), "{}: {}", f.display(), plan.err().unwrap());
            }
        }
    }

    #[test]
    fn defaults_are_paper_scale() {
        let p = parse(
            "table = 'table3'\nmodels = ['isba']\n",
            Path::new("t3.toml"),
            Scale::Paper,
            &registry(),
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
            &registry(),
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
        let rd = "experiment = 'rd'\nmodels = ['pulli']\n[[codecs]]\nname = 'raw'\n";
        let e = check(&rd.replace("[[", "flat_shading = 'phong'\n[["));
        assert!(
            e.starts_with("x.toml:3:") && e.contains("flat_shading") && e.contains("geometric"),
            "{e}"
        );
        let e = check(&rd.replace("[[", "parallax = 'sampled'\nflat_shading = 'geometric'\n[["));
        assert!(
            e.starts_with("x.toml:4:") && e.contains("flat_shading") && e.contains("sampled"),
            "{e}"
        );
        let e = load(Path::new("no/such/file.toml"), Scale::Paper, &registry())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("no/such/file.toml: cannot read") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn experiment_key_old_name_and_keys_of_other_kinds() {
        let plan = |text: &str| parse(text, Path::new("x.toml"), Scale::Paper, &registry());
        let new = plan("experiment = 'table3'\nmodels = ['isba']\n").unwrap();
        let old = plan("table = 'table3'\nmodels = ['isba']\n").unwrap();
        assert_eq!(new, old);
        assert_eq!(new.kind(), "table3");
        let e = check("experiment = 'table3'\ntable = 'table3'\nmodels = ['isba']\n");
        assert!(e.starts_with("x.toml:2:") && e.contains("only one"), "{e}");
        let e = check("models = ['isba']\n");
        assert!(
            e.contains("missing key 'experiment'") && e.contains("fig10"),
            "{e}"
        );
        let e = check("experiment = 'table4'\nmodels = ['isba']\n");
        assert!(e.starts_with("x.toml:1:") && e.contains("table4"), "{e}");
        // A key another kind reads is an error at its line, naming the kinds that take it.
        let e = check("experiment = 'table3'\nmodels = ['isba']\npacked = 'grid:8x16@80'\n");
        assert!(
            e.starts_with("x.toml:3:") && e.contains("'packed'") && e.contains("gpu"),
            "{e}"
        );
        let e = check("experiment = 'table2'\nmodels = ['isba']\n[quick]\nvdim_spp = 1\n");
        assert!(e.starts_with("x.toml:4:") && e.contains("vdim_spp"), "{e}");
        let e = check("experiment = 'rd'\nmodels = ['isba']\n");
        assert!(e.contains("no [[codecs]] entry"), "{e}");
    }

    #[test]
    fn fingerprint_is_stable_and_follows_every_value() {
        let fp = |text: &str| {
            parse(text, Path::new("dir/x.toml"), Scale::Paper, &registry())
                .unwrap()
                .fingerprint()
        };
        let base = "experiment = 'rd'\nmodels = ['isba']\n[[codecs]]\nname = 'pca-view'\nsweep = { components = [1, 2] }\n";
        let a = fp(base);
        assert_eq!(a.len(), 16);
        // Same values, other spelling, other folder: same fingerprint.
        let respelled = parse(
            &base.replace("experiment = 'rd'", "table = \"rd\"\nseed = 1"),
            Path::new("elsewhere/x.toml"),
            Scale::Paper,
            &registry(),
        )
        .unwrap()
        .fingerprint();
        assert_eq!(a, respelled);
        // Any value that changes rows changes it.
        for changed in [
            base.replace("['isba']", "['pulli']"),
            base.replace("[1, 2]", "[1, 4]"),
            format!("seed = 2\n{base}"),
            base.replace("models = ['isba']", "models = ['isba']\nvdim_bits = 10"),
        ] {
            assert_ne!(fp(&changed), a, "{changed}");
        }
        // The canonical form names the kind and its own keys only.
        let p = parse(base, Path::new("x.toml"), Scale::Paper, &registry()).unwrap();
        let c = p.canonical();
        assert!(
            c.contains("\"rd\"") && c.contains("\"codecs\"") && !c.contains("packed"),
            "{c}"
        );
        // FNV-1a of a known text (published test vector: "a" -> af63dc4c8601ec8c).
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
