//! The `flatbtf` Python module: synthesis (reference BTF, Flat-BTF + VDIM), the codecs of the
//! workspace, CIELAB / ΔE and the experiment runner, speaking numpy.
//!
//! Conventions for every function:
//! - arrays are handed to Python without a copy where the layout allows (a `Vec` filled in the
//!   Rust layout becomes the numpy array's buffer); inputs are read in place where the library
//!   takes slices and copied once where it takes ownership (`encode`);
//! - long work runs with the GIL released; synthesis and decoding check for Ctrl-C between
//!   views;
//! - every error is a `ValueError` carrying the CLI's one-line message; a panic inside the
//!   library is caught and raised as `RuntimeError`, never unwinding into the interpreter.

mod convert;

use convert::{
    directions_array, from_py_params, parse_directions, py_value_error, to_py_table, value_error,
};
use numpy::ndarray::{Axis, IxDyn};
use numpy::prelude::*;
use numpy::{AllowTypeChange, PyArray1, PyArrayDyn, PyArrayLikeDyn, PyReadonlyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use btf_codec::{EncodeInput, Registry};
use btf_core::{Btf, BtfShape, Direction, Mask};
use btf_meso::Brdf;
use btf_meso::models::{MesoTile, Model, ModelParams};
use experiments::runner::model_spec::ModelSpec;

/// Runs `f`, turning a panic into a `RuntimeError` (the interpreter never sees an unwind).
fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!(
                "internal error in flatbtf (please report): {msg}"
            )))
        }
    }
}

/// Asks Python whether Ctrl-C (or another signal) is pending, from a thread that released
/// the GIL; the error is stored in `pending` and `Err(())` stops the caller's loop.
fn signals(pending: &mut Option<PyErr>) -> Result<(), ()> {
    match Python::attach(|py| py.check_signals()) {
        Ok(()) => Ok(()),
        Err(e) => {
            *pending = Some(e);
            Err(())
        }
    }
}

fn registry() -> Registry {
    experiments::codecs::registry()
}

/// Names of the built-in procedural models (`button`, `isba`, `pulli`, `sponge`).
///
/// Every function taking a `model` also accepts `"mesh:PATH"`, an OBJ tile (DESIGN §3 exchange
/// file; PATH relative to the working directory), shaded as a Lambertian of albedo 0.8.
#[pyfunction]
fn models() -> Vec<&'static str> {
    Model::ALL.iter().map(|m| m.name()).collect()
}

/// The registered codecs and their parameters with defaults.
///
/// Returns `{name: {"description": str, "params": {key: default}}}`; the `params` dict is what
/// `encode(name, params, ...)` takes (keys left out keep their defaults).
#[pyfunction]
fn codecs(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    guard(|| {
        let r = registry();
        let out = PyDict::new(py);
        for name in r.names() {
            let codec = r.create(name, toml::Table::new()).map_err(value_error)?;
            let entry = PyDict::new(py);
            entry.set_item("description", r.description(name).unwrap_or(""))?;
            entry.set_item("params", to_py_table(py, &codec.params_toml())?)?;
            out.set_item(name, entry)?;
        }
        Ok(out)
    })
}

/// Checks the grid arguments (Python ints, so a negative one is a ValueError too) and returns
/// (resolution, spp, mesh_resolution) as sizes.
fn check_grid(resolution: i64, spp: i64, mesh_resolution: i64) -> PyResult<(usize, usize, usize)> {
    if !(8..=4096).contains(&resolution) {
        return Err(py_value_error(format!(
            "invalid resolution {resolution} (expected 8..=4096)"
        )));
    }
    if !(1..=16).contains(&spp) {
        return Err(py_value_error(format!(
            "invalid spp {spp} (expected 1..=16)"
        )));
    }
    // btf-meso checks the upper bound (and says which) for built-in models.
    let mesh = usize::try_from(mesh_resolution).map_err(|_| {
        py_value_error(format!(
            "invalid mesh_resolution {mesh_resolution} (expected a positive number of cells)"
        ))
    })?;
    Ok((resolution as usize, spp as usize, mesh))
}

/// The number of values `views × lights × n² × 3`, or a ValueError when it overflows.
fn value_count(views: usize, lights: usize, n: usize) -> PyResult<usize> {
    views
        .checked_mul(lights)
        .and_then(|x| x.checked_mul(n))
        .and_then(|x| x.checked_mul(n))
        .and_then(|x| x.checked_mul(3))
        .ok_or_else(|| py_value_error("the requested array is too large"))
}

/// A synthesized reference BTF.
#[pyclass(frozen, module = "flatbtf")]
struct Synthesis {
    /// float32 [views, lights, rows, cols, 3], linear RGB reflectance factors.
    #[pyo3(get)]
    values: Py<PyAny>,
    /// float64 [views, 2]: (θ, φ) of each view in degrees.
    #[pyo3(get)]
    views: Py<PyAny>,
    /// float64 [lights, 2]: (θ, φ) of each light in degrees.
    #[pyo3(get)]
    lights: Py<PyAny>,
}

#[pymethods]
impl Synthesis {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.values.bind(py).getattr("shape")?.repr()?.to_string();
        Ok(format!("Synthesis(values: float32 {shape})"))
    }
}

/// A synthesized Flat-BTF with its mask and VDIM.
#[pyclass(frozen, module = "flatbtf")]
struct FlatBtf {
    /// float32 [views, lights, rows, cols, 3]: push-pull filled Flat-BTF values.
    #[pyo3(get)]
    values: Py<PyAny>,
    /// bool [views, rows, cols]: true where the texel is visible from the view.
    #[pyo3(get)]
    mask: Py<PyAny>,
    /// float32 [views, rows, cols, 2]: (s, t) of each reference texel.
    #[pyo3(get)]
    vdim: Py<PyAny>,
    /// float64 [views, 2]: (θ, φ) of each view in degrees.
    #[pyo3(get)]
    views: Py<PyAny>,
    /// float64 [lights, 2]: (θ, φ) of each light in degrees.
    #[pyo3(get)]
    lights: Py<PyAny>,
}

#[pymethods]
impl FlatBtf {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.values.bind(py).getattr("shape")?.repr()?.to_string();
        Ok(format!("FlatBtf(values: float32 {shape})"))
    }
}

/// Synthesizes the reference BTF of a model (ray casting of the periodic tile).
///
/// Defaults are those of `experiments export`: resolution 256 (N x N texels), spp 1 (S x S
/// samples per texel), brdf "model" (or "lambert"), mesh_resolution 96, seed 1, exact shadows.
/// `views` and `lights` are required: a sampling name ("ubo81", "grid:8x16", "list:45,0;...")
/// or a sequence / array of (theta, phi) pairs in degrees (0 <= theta < 90).
///
/// Returns an object with `.values` (float32 [views, lights, N, N, 3], linear RGB, the
/// array's buffer is the one Rust filled: no copy), `.views` and `.lights` (float64 [n, 2],
/// theta and phi in degrees). Runs with the GIL released; Ctrl-C is honoured between views
/// (KeyboardInterrupt). Bad arguments raise ValueError.
#[pyfunction]
#[pyo3(signature = (model, resolution=256, *, views, lights, spp=1, brdf="model", mesh_resolution=96, seed=1))]
#[allow(clippy::too_many_arguments)]
fn synthesize(
    py: Python<'_>,
    model: &str,
    resolution: i64,
    views: &Bound<'_, PyAny>,
    lights: &Bound<'_, PyAny>,
    spp: i64,
    brdf: &str,
    mesh_resolution: i64,
    seed: u64,
) -> PyResult<Synthesis> {
    guard(|| {
        let (resolution, spp, mesh_resolution) = check_grid(resolution, spp, mesh_resolution)?;
        let vdirs = parse_directions(views, "views")?;
        let ldirs = parse_directions(lights, "lights")?;
        let total = value_count(vdirs.len(), ldirs.len(), resolution)?;
        let model = model.to_string();
        let brdf = brdf.to_string();
        let mut pending = None;
        let result = py.detach(|| -> anyhow::Result<Option<Vec<f32>>> {
            let tile = load_tile_detached(&model, mesh_resolution, seed, &brdf)?;
            let scene = btf_synth::Scene::new(&tile.mesh, tile.material.clone())?;
            let params = btf_synth::reference::ReferenceParams {
                resolution,
                samples_per_axis: spp,
                ..Default::default()
            };
            let mut all: Vec<f32> = Vec::new();
            all.try_reserve_exact(total)
                .map_err(|_| anyhow::anyhow!("cannot allocate {} bytes for the BTF", 4 * total))?;
            let mut interrupted = false;
            let r = btf_synth::reference::reference_btf(&scene, &vdirs, &ldirs, &params, |b| {
                all.extend_from_slice(b.values.as_flattened());
                if signals(&mut pending).is_err() {
                    interrupted = true;
                    return Err("interrupted");
                }
                Ok(())
            });
            if interrupted {
                return Ok(None);
            }
            r?;
            Ok(Some(all))
        });
        if let Some(e) = pending {
            return Err(e);
        }
        let all = result.map_err(|e| value_error_anyhow(&e))?;
        let Some(all) = all else {
            return Err(PyRuntimeError::new_err("interrupted"));
        };
        let n = resolution;
        let values = PyArray1::from_vec(py, all).reshape([vdirs.len(), ldirs.len(), n, n, 3])?;
        Ok(Synthesis {
            values: values.into_any().unbind(),
            views: directions_array(py, &vdirs).into_any().unbind(),
            lights: directions_array(py, &ldirs).into_any().unbind(),
        })
    })
}

/// The tile of a model spec (`button`, `mesh:PATH`), as `experiments export` loads it
/// (called with the GIL released).
fn load_tile_detached(
    model: &str,
    mesh_resolution: usize,
    seed: u64,
    brdf: &str,
) -> anyhow::Result<MesoTile> {
    let spec = ModelSpec::parse(model, std::path::Path::new("")).map_err(anyhow::Error::msg)?;
    let mut tile = spec
        .tile(&ModelParams {
            resolution: mesh_resolution,
            seed,
        })
        .map_err(|e| anyhow::anyhow!("model {model}, mesh_resolution {mesh_resolution}: {e}"))?;
    match brdf {
        "lambert" => tile.material.brdf = Brdf::Lambert,
        "model" => {}
        other => anyhow::bail!("invalid brdf {other:?} (expected lambert or model)"),
    }
    btf_meso::validate::validate(&tile.mesh)
        .map_err(|e| anyhow::anyhow!("mesh of {} is not a valid tile: {e}", tile.name))?;
    Ok(tile)
}

fn value_error_anyhow(e: &anyhow::Error) -> PyErr {
    PyValueError::new_err(experiments::one_line(e))
}

/// Synthesizes the Flat-BTF of a model (mean value coordinates), its mask and its VDIM.
///
/// Same arguments and defaults as `synthesize`, plus `wrap_vdim` (default True). Returns an
/// object with `.values` (float32 [views, lights, N, N, 3]: the Flat-BTF, holes filled by
/// push-pull, as `experiments export` writes flat.exr), `.mask` (bool [views, N, N]: True
/// where the texel is visible from the view), `.vdim` (float32 [views, N, N, 2]: the (s, t)
/// each reference texel reads, wrapped to [0, 1); with wrap_vdim=False the unwrapped,
/// continuous coordinates of DESIGN §3), `.views` and `.lights` (float64 [n, 2], degrees).
#[pyfunction]
#[pyo3(signature = (model, resolution=256, *, views, lights, spp=1, brdf="model", mesh_resolution=96, seed=1, wrap_vdim=true))]
#[allow(clippy::too_many_arguments)]
fn flat_btf(
    py: Python<'_>,
    model: &str,
    resolution: i64,
    views: &Bound<'_, PyAny>,
    lights: &Bound<'_, PyAny>,
    spp: i64,
    brdf: &str,
    mesh_resolution: i64,
    seed: u64,
    wrap_vdim: bool,
) -> PyResult<FlatBtf> {
    guard(|| {
        let (resolution, spp, mesh_resolution) = check_grid(resolution, spp, mesh_resolution)?;
        let vdirs = parse_directions(views, "views")?;
        let ldirs = parse_directions(lights, "lights")?;
        let total = value_count(vdirs.len(), ldirs.len(), resolution)?;
        let n = resolution;
        let model = model.to_string();
        let brdf = brdf.to_string();
        let mut pending = None;
        type Out = (Vec<f32>, Vec<bool>, Vec<f32>);
        let result = py.detach(|| -> anyhow::Result<Option<Out>> {
            let tile = load_tile_detached(&model, mesh_resolution, seed, &brdf)?;
            let param = btf_param::mvc::mean_value(&tile.mesh)?;
            let gi = btf_param::geometry_image::geometry_image(
                &tile.mesh,
                &param,
                &tile.material.albedo,
                n,
                2,
            )?;
            let scene = btf_synth::Scene::new(&tile.mesh, tile.material.clone())?;
            let vparams = btf_synth::vdim::VdimParams {
                resolution: n,
                samples_per_axis: spp,
            };
            let pipeline = btf_synth::flat_pipeline::FlatPipeline::new(
                &scene, &gi, &param.uv, &ldirs, vparams,
            )?;
            let mut values: Vec<f32> = Vec::new();
            values.try_reserve_exact(total).map_err(|_| {
                anyhow::anyhow!("cannot allocate {} bytes for the Flat-BTF", 4 * total)
            })?;
            let mut mask = Vec::with_capacity(vdirs.len() * n * n);
            let mut vdim = Vec::with_capacity(vdirs.len() * n * n * 2);
            for &v in &vdirs {
                let (flat, filled) = pipeline.flat_view(v)?;
                values.extend_from_slice(filled.as_flattened());
                mask.extend_from_slice(&flat.mask);
                let vd = pipeline.vdim_view(v)?;
                for c in &vd.coords {
                    let (s, t) = if wrap_vdim {
                        (c[0].rem_euclid(1.0), c[1].rem_euclid(1.0))
                    } else {
                        (c[0], c[1])
                    };
                    // rem_euclid can round up to exactly 1.0 for tiny negative inputs.
                    let fix = |x: f64| if wrap_vdim && x >= 1.0 { 0.0 } else { x };
                    vdim.push(fix(s) as f32);
                    vdim.push(fix(t) as f32);
                }
                if signals(&mut pending).is_err() {
                    return Ok(None);
                }
            }
            Ok(Some((values, mask, vdim)))
        });
        if let Some(e) = pending {
            return Err(e);
        }
        let Some((values, mask, vdim)) = result.map_err(|e| value_error_anyhow(&e))? else {
            return Err(PyRuntimeError::new_err("interrupted"));
        };
        let nv = vdirs.len();
        Ok(FlatBtf {
            values: PyArray1::from_vec(py, values)
                .reshape([nv, ldirs.len(), n, n, 3])?
                .into_any()
                .unbind(),
            mask: PyArray1::from_vec(py, mask)
                .reshape([nv, n, n])?
                .into_any()
                .unbind(),
            vdim: PyArray1::from_vec(py, vdim)
                .reshape([nv, n, n, 2])?
                .into_any()
                .unbind(),
            views: directions_array(py, &vdirs).into_any().unbind(),
            lights: directions_array(py, &ldirs).into_any().unbind(),
        })
    })
}

/// Directions for `encode`: given, or ubo81 when the count is 81.
fn directions_for(
    obj: Option<&Bound<'_, PyAny>>,
    count: usize,
    what: &str,
) -> PyResult<Vec<Direction>> {
    match obj {
        Some(o) if !o.is_none() => {
            let d = parse_directions(o, what)?;
            if d.len() != count {
                return Err(py_value_error(format!(
                    "{what}: {} directions given for {count} {what} of the values",
                    d.len()
                )));
            }
            Ok(d)
        }
        _ if count == 81 => Ok(btf_core::Sampling::Ubo81.directions()),
        _ => Err(py_value_error(format!(
            "{what}: the values have {count} {what}; pass {what}=... (a sampling name or (θ, φ) pairs)"
        ))),
    }
}

/// Encodes a BTF or Flat-BTF with a registered codec; returns the stream (bytes).
///
/// `values`: float32 (other float dtypes are converted) [views, lights, rows, cols, 3];
/// `params`: a dict of codec parameters (see `codecs()`; None or {} for the defaults);
/// `mask`: optional bool [views, rows, cols] (False = "don't care", a Flat-BTF's holes);
/// `views` / `lights`: the directions (sampling name or (theta, phi) pairs), optional when
/// there are 81 (ubo81); `seed`: seed of randomized steps. The values are copied once (the
/// codec input owns its storage); encoding runs with the GIL released. A bad codec name or
/// parameter raises ValueError naming it.
#[pyfunction]
#[pyo3(signature = (codec, params, values, mask=None, views=None, lights=None, seed=0))]
#[allow(clippy::too_many_arguments)]
fn encode<'py>(
    py: Python<'py>,
    codec: &str,
    params: Option<&Bound<'py, PyDict>>,
    values: PyArrayLikeDyn<'py, f32, AllowTypeChange>,
    mask: Option<PyReadonlyArray3<'py, bool>>,
    views: Option<&Bound<'py, PyAny>>,
    lights: Option<&Bound<'py, PyAny>>,
    seed: u64,
) -> PyResult<Bound<'py, PyBytes>> {
    guard(|| {
        let table = match params {
            Some(p) => from_py_params(p)?,
            None => toml::Table::new(),
        };
        let r = registry();
        let c = r.create(codec, table).map_err(value_error)?;
        let arr = values.as_array();
        let sh = arr.shape();
        if sh.len() != 5 || sh[4] != 3 {
            return Err(py_value_error(format!(
                "values: shape {sh:?} (expected [views, lights, rows, cols, 3])"
            )));
        }
        let shape = BtfShape::new(sh[0], sh[1], sh[2], sh[3]).map_err(value_error)?;
        let vdirs = directions_for(views, sh[0], "views")?;
        let ldirs = directions_for(lights, sh[1], "lights")?;
        // The one copy: Btf owns its storage.
        let data: Vec<f32> = match arr.as_slice() {
            Some(s) => s.to_vec(),
            None => arr.iter().copied().collect(),
        };
        let btf = Btf::from_f32(shape, data).map_err(value_error)?;
        let mask = match mask {
            None => None,
            Some(m) => {
                let m = m.as_array();
                let ms = m.shape();
                if ms != [sh[0], sh[2], sh[3]] {
                    return Err(py_value_error(format!(
                        "mask: shape {ms:?} (expected [views, rows, cols] = [{}, {}, {}])",
                        sh[0], sh[2], sh[3]
                    )));
                }
                let mut mk = Mask::new(sh[0], sh[2], sh[3], false).map_err(value_error)?;
                for (v, view) in m.axis_iter(Axis(0)).enumerate() {
                    let bools: Vec<bool> = view.iter().copied().collect();
                    mk.set_view_bools(v, &bools).map_err(value_error)?;
                }
                Some(mk)
            }
        };
        let stream = py.detach(|| -> btf_codec::Result<Vec<u8>> {
            let mut input = EncodeInput::new(&btf, &vdirs, &ldirs)?.with_seed(seed);
            if let Some(m) = &mask {
                input = input.with_mask(m)?;
            }
            c.encode(&input)
        });
        let stream = stream.map_err(value_error)?;
        Ok(PyBytes::new(py, &stream))
    })
}

/// Decodes a stream of any registered codec into float32 [views, lights, rows, cols, 3].
///
/// The codec is read from the stream's header. A truncated or corrupt stream raises
/// ValueError ("corrupt stream: ..."). Runs with the GIL released, Ctrl-C checked per view.
#[pyfunction]
fn decode<'py>(py: Python<'py>, stream: &[u8]) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    guard(|| {
        let r = registry();
        let mut pending = None;
        let result = py.detach(|| -> btf_codec::Result<Option<(BtfShape, Vec<f32>)>> {
            let decoded = r.open(stream)?;
            let shape = decoded.shape();
            let view = btf_codec::view_len(shape);
            let mut out = vec![0.0f32; shape.values()];
            for (v, chunk) in out.chunks_mut(view.max(1)).enumerate().take(shape.views) {
                decoded.decode_view(v, chunk)?;
                if signals(&mut pending).is_err() {
                    return Ok(None);
                }
            }
            Ok(Some((shape, out)))
        });
        if let Some(e) = pending {
            return Err(e);
        }
        let Some((s, out)) = result.map_err(value_error)? else {
            return Err(PyRuntimeError::new_err("interrupted"));
        };
        PyArray1::from_vec(py, out).reshape(IxDyn(&[s.views, s.lights, s.rows, s.cols, 3]))
    })
}

/// Reads an RGB EXR image (e.g. `experiments export`'s reference.exr) into float32
/// [rows, cols, 3], row 0 first (btf-core's EXR reader). A missing or bad file raises
/// ValueError.
#[pyfunction]
fn read_exr(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArrayDyn<f32>>> {
    guard(|| {
        let img = py
            .detach(|| btf_core::io::read_exr_rgb(&path))
            .map_err(value_error)?;
        let (w, h) = (img.width, img.height);
        let flat: Vec<f32> = img.data.into_iter().flatten().collect();
        PyArray1::from_vec(py, flat).reshape(IxDyn(&[h, w, 3]))
    })
}

/// Applies `f` to every colour of an array [..., 3], giving [..., K] (or [...] for K = 0).
fn per_colour<'py, const K: usize>(
    py: Python<'py>,
    a: &PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    what: &str,
    f: impl Fn([f64; 3]) -> [f64; K] + Send + Sync,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let arr = a.as_array();
    let shape = arr.shape().to_vec();
    if shape.last() != Some(&3) {
        return Err(py_value_error(format!(
            "{what}: shape {shape:?} (expected [..., 3])"
        )));
    }
    let out = py.detach(|| {
        let mut out = Vec::with_capacity(arr.len() / 3 * K.max(1));
        for lane in arr.lanes(Axis(shape.len() - 1)) {
            let c = [lane[0], lane[1], lane[2]];
            out.extend_from_slice(&f(c));
        }
        out
    });
    let mut oshape = shape[..shape.len() - 1].to_vec();
    oshape.push(K);
    PyArray1::from_vec(py, out).reshape(IxDyn(&oshape))
}

fn lab_of(c: [f64; 3]) -> [f64; 3] {
    btf_core::rgb_to_lab(c.map(|x| x as f32))
}

/// Linear RGB [..., 3] → CIELAB [..., 3] (float64).
///
/// sRGB primaries and D65; the reference white is the XYZ of RGB (1, 1, 1), so white is
/// (100, 0, 0) (DESIGN §3). Values are converted to float32 first, as the library's metrics do.
#[pyfunction]
fn rgb_to_lab<'py>(
    py: Python<'py>,
    rgb: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    guard(|| per_colour(py, &rgb, "rgb", lab_of))
}

/// A colour difference over two arrays [..., 3] of the same shape → [...].
fn difference<'py>(
    py: Python<'py>,
    a: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    b: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    space: &str,
    de: fn([f64; 3], [f64; 3]) -> f64,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let lab = match space {
        "rgb" => true,
        "lab" => false,
        other => {
            return Err(py_value_error(format!(
                "invalid space {other:?} (expected \"rgb\" or \"lab\")"
            )));
        }
    };
    let (aa, ba) = (a.as_array(), b.as_array());
    if aa.shape() != ba.shape() {
        return Err(py_value_error(format!(
            "a and b: shapes {:?} and {:?} differ",
            aa.shape(),
            ba.shape()
        )));
    }
    let shape = aa.shape().to_vec();
    if shape.last() != Some(&3) {
        return Err(py_value_error(format!(
            "a: shape {shape:?} (expected [..., 3])"
        )));
    }
    let out = py.detach(|| {
        let ax = Axis(shape.len() - 1);
        aa.lanes(ax)
            .into_iter()
            .zip(ba.lanes(ax))
            .map(|(x, y)| {
                let x = [x[0], x[1], x[2]];
                let y = [y[0], y[1], y[2]];
                if lab {
                    de(lab_of(x), lab_of(y))
                } else {
                    de(x, y)
                }
            })
            .collect::<Vec<f64>>()
    });
    PyArray1::from_vec(py, out).reshape(IxDyn(&shape[..shape.len() - 1]))
}

/// CIE76 colour difference of two arrays [..., 3] of the same shape → float64 [...].
///
/// The inputs are linear RGB (default, `space="rgb"`, converted as `rgb_to_lab` does) or
/// CIELAB (`space="lab"`).
#[pyfunction]
#[pyo3(signature = (a, b, space="rgb"))]
fn delta_e76<'py>(
    py: Python<'py>,
    a: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    b: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    space: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    guard(|| difference(py, a, b, space, btf_core::delta_e76))
}

/// CIEDE2000 colour difference (kL = kC = kH = 1; Sharma, Wu and Dalal 2005) of two arrays
/// [..., 3] of the same shape → float64 [...].
///
/// The inputs are linear RGB (default, `space="rgb"`) or CIELAB (`space="lab"`).
#[pyfunction]
#[pyo3(signature = (a, b, space="rgb"))]
fn delta_e2000<'py>(
    py: Python<'py>,
    a: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    b: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    space: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    guard(|| difference(py, a, b, space, btf_core::delta_e2000))
}

/// Runs an experiment file like `experiments run FILE --out OUT`; returns the result rows.
///
/// The rows are dicts with the CSV's columns (table, model, representation, codec, setting,
/// metric, value): `pandas.DataFrame(flatbtf.run(...))` takes them. The outputs (CSV,
/// Markdown, figures) are written under `out` as the CLI writes them. `scale` is "paper" or
/// "quick"; `resume` skips finished jobs. Runs with the GIL released (no Ctrl-C check inside
/// a run). Bad files raise ValueError with the CLI's message (file, line, key).
#[pyfunction]
#[pyo3(signature = (path, out=PathBuf::from("results"), *, scale="paper", resume=false))]
fn run<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    scale: &str,
    resume: bool,
) -> PyResult<Bound<'py, PyList>> {
    use experiments::runner::schema::Scale;
    guard(|| {
        let scale = match scale {
            "paper" => Scale::Paper,
            "quick" => Scale::Quick,
            other => {
                return Err(py_value_error(format!(
                    "invalid scale {other:?} (expected \"paper\" or \"quick\")"
                )));
            }
        };
        let mut options = experiments::runner::RunOptions::new(out);
        options.resume = resume;
        options.scale = scale;
        options.print_report = false;
        let r = registry();
        let rows = py
            .detach(|| experiments::runner::run_file(&path, &options, &r))
            .map_err(|e| value_error_anyhow(&e))?
            .1;
        let list = PyList::empty(py);
        for row in rows {
            let d = PyDict::new(py);
            d.set_item("table", &row.table)?;
            d.set_item("model", &row.model)?;
            d.set_item("representation", &row.representation)?;
            d.set_item("codec", &row.codec)?;
            d.set_item("setting", row.setting.to_string())?;
            d.set_item("metric", &row.metric)?;
            d.set_item("value", row.value)?;
            list.append(d)?;
        }
        Ok(list)
    })
}

/// flatbtf: Flat-BTF and View-Dependent Indirection Maps, a BTF compression framework.
#[pymodule]
fn flatbtf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(codecs, m)?)?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(flat_btf, m)?)?;
    m.add_function(wrap_pyfunction!(encode, m)?)?;
    m.add_function(wrap_pyfunction!(decode, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(rgb_to_lab, m)?)?;
    m.add_function(wrap_pyfunction!(delta_e76, m)?)?;
    m.add_function(wrap_pyfunction!(delta_e2000, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_class::<Synthesis>()?;
    m.add_class::<FlatBtf>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
