//! `codec-lafortune`: the `lafortune` codec of flatbtf — per-texel Lafortune lobe fits, the
//! spatially varying BRDF model of McAllister, Lastra and Heidrich (2002, "Efficient rendering
//! of spatial bidirectional reflectance distribution functions") with the lobes of Lafortune
//! et al. (1997).
//!
//! Each texel (or, with `fit = "per-view"`, each texel in each view) stores a diffuse RGB
//! factor and K lobes; the decoded reflectance factor (DESIGN §3, tile normal z) is
//!
//! `value_c(v, l) = l.z · (ρ_d,c + Σ_k ρ_k,c · max(0, Cxy_k (v.x l.x + v.y l.y) + Cz_k v.z l.z)^n_k)`
//!
//! with `max(|Cxy_k|, |Cz_k|) = 1` (the amplitude/length redundancy of a lobe removed; ρ_k is then
//! the lobe's peak: the mirror lobe Cxy = −1, Cz = 1 has base 1 at every mirror pair) and
//! `n_k ∈ [1, exponent_max]`. The fit (see [`fit`]) is variable projection: Levenberg–Marquardt
//! (written here, on `nalgebra` fixed-size matrices) on the lobe shapes with the luminance,
//! non-negative least squares for the amplitudes, then per channel for RGB.
//!
//! # Parameters
//!
//! | key | type | default | unit / range | meaning |
//! | --- | --- | --- | --- | --- |
//! | `lobes` | integer | 1 | 1..=3 | lobes K per texel |
//! | `fit` | string | `"all"` | `"all"` \| `"per-view"` | one parameter set per texel over every defined (v, l), or per (texel, view) over the lights |
//! | `iterations` | integer | 30 | 0..=1000 | most LM iterations per lobe stage (0: best grid start only) |
//! | `exponent_max` | float | 500 | [1, 10000] | exponents lie in [1, exponent_max]: n = 1 + (exponent_max − 1)·σ(x) |
//! | `precision` | string | `"f16"` | `"f16"` \| `"f32"` | storage of the parameters (the per-unit scale is always f32) |
//!
//! Stream size per unit: 4 + (2 or 4)·(3 + 6K) bytes (K = 1, f16: 22 bytes a texel), plus the
//! directions (8 bytes per view and per light); see [`payload`].
//!
//! # Invariants
//!
//! - Architecture invariant: every stored parameter is finite and in range: amplitudes in
//!   [0, 1000 × the unit's largest sample], `Cxy, Cz ∈ [−1, 1]`, `n ∈ [1, exponent_max]`; the
//!   decoder rejects a stream that breaks this, so decoded values are always finite.
//! - Architecture invariant: masked-out samples never reach the fit; a texel defined in no view
//!   (or a black one) gets the zero model; a texel defined in one view is fitted with its lights.
//! - Architecture invariant: samples are divided by the unit's largest magnitude before the fit
//!   and the amplitudes are stored that way, so any value range (1e-6..1e4) fits alike.
//!
//! # Example
//!
//! ```
//! use btf_codec::{Codec, EncodeInput, fixtures};
//! use btf_core::BtfShape;
//! use codec_lafortune::{Lafortune, LafortuneParams};
//!
//! let f = fixtures::smooth(BtfShape::new(4, 5, 2, 3).unwrap());
//! let codec = Lafortune::new(LafortuneParams::default()).unwrap();
//! let stream = codec.encode(&EncodeInput::new(&f.values, &f.views, &f.lights).unwrap()).unwrap();
//! let decoded = Lafortune::decode(&stream).unwrap();
//! let e = btf_codec::compare(&f.values, &decoded, None);
//! assert!(e.rmse < 0.1 * e.rms_reference);
//! ```

pub mod decode;
pub mod encode;
pub mod fit;
pub mod model;
pub mod params;
pub mod payload;

pub use decode::LafortuneDecoded;
pub use fit::{FitSettings, ScaledFit, fit_scaled, fit_texel};
pub use model::{Lobe, PairGeometry, TexelModel};
pub use params::{FitMode, LafortuneParams, Precision};

use btf_codec::stream::ByteWriter;
use btf_codec::{Codec, Decoded, EncodeInput, Result};
use btf_core::BtfShape;

/// The registry name of the codec.
pub const NAME: &str = "lafortune";

/// The `lafortune` codec (checked parameters).
#[derive(Debug, Clone)]
pub struct Lafortune {
    params: LafortuneParams,
}

impl Lafortune {
    /// The fit settings of the parameters.
    pub fn settings(&self) -> FitSettings {
        FitSettings {
            lobes: self.params.lobes,
            iterations: self.params.iterations,
            exponent_max: self.params.exponent_max,
        }
    }

    /// Parses a payload into the concrete decoder (for inspecting fitted parameters).
    pub fn decode_payload_typed(shape: BtfShape, payload: &[u8]) -> Result<LafortuneDecoded> {
        Ok(LafortuneDecoded::new(shape, payload::read(shape, payload)?))
    }
}

impl Codec for Lafortune {
    type Params = LafortuneParams;
    const NAME: &'static str = NAME;
    const DESCRIPTION: &'static str =
        "per-texel Lafortune lobes (diffuse + K lobes, variable-projection LM fit)";

    fn new(params: LafortuneParams) -> Result<Self> {
        params.validate()?;
        Ok(Lafortune { params })
    }

    fn params(&self) -> &LafortuneParams {
        &self.params
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let fits = encode::fit_all(input, self.params.fit, &self.settings());
        payload::write(
            out,
            self.params.lobes,
            self.params.fit,
            self.params.precision,
            input.views,
            input.lights,
            &fits,
        );
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        Ok(Box::new(Self::decode_payload_typed(shape, payload)?))
    }
}
