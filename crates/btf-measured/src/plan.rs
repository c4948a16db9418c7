//! What to read: the [`MeasuredBtf`] streaming interface, crop / subsample ([`Region`]),
//! direction selection ([`Selection`]), the checked [`Plan`] with its memory estimate, and the
//! convenience [`load`] that fills a [`Btf`].

use crate::error::{MeasuredError, Result};
use btf_core::{Btf, BtfShape, Direction, Sampling};
use std::path::PathBuf;

/// Memory limit of [`LoadOptions::default`]: 2 GiB.
pub const DEFAULT_MEMORY_LIMIT: u64 = 2 << 30;

/// The measured formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// UBO2003 / ATRIUM: a ZIP of JPEGs `tl%03d pl%03d tv%03d pv%03d.jpg`.
    Ubo2003Zip,
    /// UBO2003 / ATRIUM unpacked into a folder (same names).
    Ubo2003Folder,
    /// UTIA: one folder per view `tv%03d_pv%03d/` of PNG (8-bit sRGB) or EXR images.
    Utia,
    /// UBO2014 `.btf` with a DFMF body (`!DFMF08FC`).
    Ubo2014Dfmf,
    /// UBO2014 `.btf` with an FMF body (`!FMF12FCE`, `!FMF06FC`).
    Ubo2014Fmf,
}

impl Format {
    /// The model-spec family name: `ubo2003`, `utia` or `ubo2014`.
    pub fn family(self) -> &'static str {
        match self {
            Format::Ubo2003Zip | Format::Ubo2003Folder => "ubo2003",
            Format::Utia => "utia",
            Format::Ubo2014Dfmf | Format::Ubo2014Fmf => "ubo2014",
        }
    }
}

/// What an opened measured BTF holds, known before any value is read.
#[derive(Debug, Clone, PartialEq)]
pub struct Info {
    /// The format.
    pub format: Format,
    /// The file or folder opened.
    pub path: PathBuf,
    /// Image width (columns).
    pub width: usize,
    /// Image height (rows).
    pub height: usize,
    /// View directions in the project's frame (see the crate docs), file order.
    pub views: Vec<Direction>,
    /// Light directions in the project's frame, file order (the same for every view).
    pub lights: Vec<Direction>,
    /// Bytes the reader holds once it reads values (UBO2014: its factors as f32; image sets:
    /// one decoded image).
    pub resident_bytes: u64,
}

/// A measured BTF that streams one view at a time.
pub trait MeasuredBtf: Send {
    /// What the source holds.
    fn info(&self) -> &Info;

    /// Writes the values `at` asks for into `out`: [`ViewRead::values`] f32 in the DESIGN §3
    /// order (light, row, column, RGB), linear RGB.
    fn read_view(&mut self, at: ViewRead<'_>, out: &mut [f32]) -> Result<()>;
}

/// What one [`MeasuredBtf::read_view`] reads: file view `view` under the file lights `lights`
/// (in that order) inside `region`.
#[derive(Debug, Clone, Copy)]
pub struct ViewRead<'a> {
    /// File view index.
    pub view: usize,
    /// File light indices, in output order.
    pub lights: &'a [usize],
    /// The crop (and step) read.
    pub region: &'a Region,
}

impl<'a> ViewRead<'a> {
    /// File view `view` under the file lights `lights` inside `region`.
    pub fn new(view: usize, lights: &'a [usize], region: &'a Region) -> Self {
        ViewRead {
            view,
            lights,
            region,
        }
    }

    /// Values written: `lights × rows × cols × 3`.
    pub fn values(&self) -> usize {
        3 * self.lights.len() * self.region.rows() * self.region.cols()
    }
}

/// A crop `[x, y, width, height]` in the project's image frame (column x, row y; row 0 at
/// y ≈ 0, see the crate docs), subsampled every `step` texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    /// First column.
    pub x: usize,
    /// First row.
    pub y: usize,
    /// Columns of the crop.
    pub width: usize,
    /// Rows of the crop.
    pub height: usize,
    /// Keep every `step`-th column and row of the crop (1 = all).
    pub step: usize,
}

impl Region {
    /// The whole `width × height` image.
    pub fn full(width: usize, height: usize) -> Self {
        Region {
            x: 0,
            y: 0,
            width,
            height,
            step: 1,
        }
    }

    /// Rows read (`ceil(height / step)`).
    pub fn rows(&self) -> usize {
        self.height.div_ceil(self.step.max(1))
    }

    /// Columns read (`ceil(width / step)`).
    pub fn cols(&self) -> usize {
        self.width.div_ceil(self.step.max(1))
    }

    /// The image row of output row `r`.
    pub fn row(&self, r: usize) -> usize {
        self.y + r * self.step
    }

    /// The image column of output column `c`.
    pub fn col(&self, c: usize) -> usize {
        self.x + c * self.step
    }

    /// Checks the region lies inside a `width × height` image and is not empty.
    pub fn validate(&self, width: usize, height: usize) -> Result<()> {
        let ok = self.width >= 1
            && self.height >= 1
            && self.step >= 1
            && self.x.checked_add(self.width).is_some_and(|e| e <= width)
            && self.y.checked_add(self.height).is_some_and(|e| e <= height);
        if ok {
            Ok(())
        } else {
            Err(MeasuredError::invalid(
                "crop",
                format!(
                    "[{}, {}, {}, {}] step {}",
                    self.x, self.y, self.width, self.height, self.step
                ),
                format!("x + width <= {width}, y + height <= {height}, width, height, step >= 1"),
            ))
        }
    }
}

/// Which file directions to read.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Selection {
    /// Every file direction, in file order.
    #[default]
    All,
    /// For each direction of the sampling (in its order), the nearest file direction (largest
    /// dot product; the first on ties). Two sampled directions may pick the same file one.
    Nearest(Sampling),
    /// These file direction indices, in this order.
    Indices(Vec<usize>),
}

impl Selection {
    /// The file indices picked among `file` directions.
    pub fn pick(&self, what: &'static str, file: &[Direction]) -> Result<Vec<usize>> {
        match self {
            Selection::All => Ok((0..file.len()).collect()),
            Selection::Nearest(s) => {
                let list = Sampling::List(file.to_vec());
                Ok(s.directions()
                    .into_iter()
                    .map(|d| list.nearest(d))
                    .collect())
            }
            Selection::Indices(ix) => {
                if ix.is_empty() {
                    return Err(MeasuredError::invalid(what, "no index", "at least one"));
                }
                if let Some(&bad) = ix.iter().find(|&&i| i >= file.len()) {
                    return Err(MeasuredError::invalid(
                        what,
                        bad,
                        format!("0..{} (the file's directions)", file.len()),
                    ));
                }
                Ok(ix.clone())
            }
        }
    }
}

/// Options of [`plan`] / [`load`].
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Crop and subsampling; `None`: the whole image.
    pub region: Option<Region>,
    /// Views to read.
    pub views: Selection,
    /// Lights to read.
    pub lights: Selection,
    /// Refuse a plan whose [`Plan::bytes`] exceeds this (default 2 GiB).
    pub memory_limit: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            region: None,
            views: Selection::All,
            lights: Selection::All,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// A checked reading plan: which file views and lights, which texels.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// File view indices, output order.
    pub views: Vec<usize>,
    /// File light indices, output order.
    pub lights: Vec<usize>,
    /// The texels.
    pub region: Region,
    /// Directions of the output views (file directions).
    pub view_directions: Vec<Direction>,
    /// Directions of the output lights (file directions).
    pub light_directions: Vec<Direction>,
    /// Largest angle (degrees) between a requested sampling direction and the file direction
    /// picked for it (0 for [`Selection::All`] / [`Selection::Indices`]).
    pub max_match_deg: f64,
    /// [`Plan::bytes`] computed for the source it was made for.
    pub bytes: u64,
}

impl Plan {
    /// The read of file view `view` under the plan's lights and region.
    pub fn read(&self, view: usize) -> ViewRead<'_> {
        ViewRead::new(view, &self.lights, &self.region)
    }

    /// The shape of the loaded BTF.
    pub fn shape(&self) -> Result<BtfShape> {
        BtfShape::new(
            self.views.len(),
            self.lights.len(),
            self.region.rows(),
            self.region.cols(),
        )
        .map_err(|e| MeasuredError::invalid("plan shape", e, "a shape that fits in memory"))
    }

    /// Bytes of one streamed view (`lights × rows × cols × 3` f32).
    pub fn view_bytes(&self) -> u64 {
        12 * (self.lights.len() as u64) * (self.region.rows() as u64) * (self.region.cols() as u64)
    }

    /// Bytes of the whole loaded tensor in f32.
    pub fn tensor_bytes(&self) -> u64 {
        self.view_bytes().saturating_mul(self.views.len() as u64)
    }
}

fn max_match(wanted: &Selection, file: &[Direction], picked: &[usize]) -> f64 {
    match wanted {
        Selection::Nearest(s) => s
            .directions()
            .iter()
            .zip(picked)
            .map(|(d, &i)| d.angle_to(file[i]).to_degrees())
            .fold(0.0, f64::max),
        _ => 0.0,
    }
}

/// Checks `opts` against `info` and returns the plan, with its memory need: the f32 tensor
/// [`load`] fills plus the reader's resident bytes. Refuses ([`MeasuredError::TooLarge`]) a
/// plan above `opts.memory_limit` before anything is read.
pub fn plan(info: &Info, opts: &LoadOptions) -> Result<Plan> {
    let region = opts
        .region
        .unwrap_or_else(|| Region::full(info.width, info.height));
    region.validate(info.width, info.height)?;
    let views = opts.views.pick("view selection", &info.views)?;
    let lights = opts.lights.pick("light selection", &info.lights)?;
    let max_match_deg = max_match(&opts.views, &info.views, &views).max(max_match(
        &opts.lights,
        &info.lights,
        &lights,
    ));
    let mut p = Plan {
        view_directions: views.iter().map(|&i| info.views[i]).collect(),
        light_directions: lights.iter().map(|&i| info.lights[i]).collect(),
        views,
        lights,
        region,
        max_match_deg,
        bytes: 0,
    };
    p.bytes = p.tensor_bytes().saturating_add(info.resident_bytes);
    if p.bytes > opts.memory_limit {
        return Err(MeasuredError::TooLarge {
            needed: p.bytes,
            limit: opts.memory_limit,
        });
    }
    Ok(p)
}

/// The memory [`load`] would need for `opts` on `info` (bytes), without the limit check.
pub fn estimate_bytes(info: &Info, opts: &LoadOptions) -> Result<u64> {
    plan(
        info,
        &LoadOptions {
            memory_limit: u64::MAX,
            ..opts.clone()
        },
    )
    .map(|p| p.bytes)
}

/// A loaded measured BTF: values and their directions as list samplings.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// The values (f32), shape `views × lights × rows × cols`.
    pub btf: Btf,
    /// The view directions (a `list:` sampling, file directions in output order).
    pub views: Sampling,
    /// The light directions.
    pub lights: Sampling,
    /// The plan that was read.
    pub plan: Plan,
}

/// Calls `f(output view index, values)` for every view of `plan`, one view buffer reused.
pub fn for_each_view(
    src: &mut dyn MeasuredBtf,
    plan: &Plan,
    mut f: impl FnMut(usize, &[f32]) -> Result<()>,
) -> Result<()> {
    let mut buf = vec![0.0f32; (plan.view_bytes() / 4) as usize];
    for (i, &view) in plan.views.iter().enumerate() {
        src.read_view(plan.read(view), &mut buf)?;
        f(i, &buf)?;
    }
    Ok(())
}

/// Reads `plan` from `src` into a [`Btf`].
pub fn load(src: &mut dyn MeasuredBtf, plan: &Plan) -> Result<Loaded> {
    let shape = plan.shape()?;
    let per_view = 3 * shape.lights * shape.slice_texels();
    let mut values = vec![0.0f32; shape.values()];
    for (i, &view) in plan.views.iter().enumerate() {
        src.read_view(
            plan.read(view),
            &mut values[i * per_view..(i + 1) * per_view],
        )?;
    }
    let btf = Btf::from_f32(shape, values)
        .map_err(|e| MeasuredError::invalid("loaded values", e, "the plan's shape"))?;
    let list = |d: &[Direction], what: &'static str| {
        Sampling::list(d.to_vec()).map_err(|e| MeasuredError::invalid(what, e, "θ in [0°, 90°)"))
    };
    Ok(Loaded {
        btf,
        views: list(&plan.view_directions, "view directions")?,
        lights: list(&plan.light_directions, "light directions")?,
        plan: plan.clone(),
    })
}

/// Checks `out.len()` for [`MeasuredBtf::read_view`] and the indices.
pub(crate) fn check_read(info: &Info, at: ViewRead<'_>, out: &[f32]) -> Result<()> {
    let ViewRead {
        view,
        lights,
        region,
    } = at;
    if view >= info.views.len() {
        return Err(MeasuredError::invalid(
            "view index",
            view,
            format!("0..{}", info.views.len()),
        ));
    }
    if let Some(&l) = lights.iter().find(|&&l| l >= info.lights.len()) {
        return Err(MeasuredError::invalid(
            "light index",
            l,
            format!("0..{}", info.lights.len()),
        ));
    }
    region.validate(info.width, info.height)?;
    let n = at.values();
    if out.len() != n {
        return Err(MeasuredError::invalid(
            "view buffer length",
            out.len(),
            format!("{n} (lights × rows × cols × 3)"),
        ));
    }
    Ok(())
}
