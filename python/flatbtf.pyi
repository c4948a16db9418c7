"""flatbtf: Flat-BTF and View-Dependent Indirection Maps, a BTF compression framework.

Arrays follow the Rust layout (DESIGN §3): view-major, then light, then row, then column,
then RGB. Directions are (theta, phi) in degrees. Errors are ValueError with the messages of
the `experiments` command line.
"""

from os import PathLike
from typing import Any, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: A sampling name ("ubo81", "grid:8x16", "grid:8x16@85", "list:45,0;30,90") or a sequence
#: (or float array [n, 2]) of (theta, phi) pairs in degrees, 0 <= theta < 90.
Directions = Union[str, Sequence[Sequence[float]], npt.ArrayLike]

class Synthesis:
    """A synthesized reference BTF."""

    @property
    def values(self) -> npt.NDArray[np.float32]:
        """float32 [views, lights, rows, cols, 3], linear RGB reflectance factors."""
    @property
    def views(self) -> npt.NDArray[np.float64]:
        """float64 [views, 2]: (theta, phi) of each view in degrees."""
    @property
    def lights(self) -> npt.NDArray[np.float64]:
        """float64 [lights, 2]: (theta, phi) of each light in degrees."""

class FlatBtf:
    """A synthesized Flat-BTF with its mask and its VDIM."""

    @property
    def values(self) -> npt.NDArray[np.float32]:
        """float32 [views, lights, rows, cols, 3]: Flat-BTF values, holes filled by push-pull."""
    @property
    def mask(self) -> npt.NDArray[np.bool_]:
        """bool [views, rows, cols]: True where the texel is visible from the view."""
    @property
    def vdim(self) -> npt.NDArray[np.float32]:
        """float32 [views, rows, cols, 2]: the (s, t) each reference texel reads."""
    @property
    def views(self) -> npt.NDArray[np.float64]:
        """float64 [views, 2]: (theta, phi) of each view in degrees."""
    @property
    def lights(self) -> npt.NDArray[np.float64]:
        """float64 [lights, 2]: (theta, phi) of each light in degrees."""

def models() -> list[str]:
    """Names of the built-in procedural models (button, isba, pulli, sponge).

    Every `model` argument also accepts "mesh:PATH", an OBJ tile (Lambertian, albedo 0.8).
    """

def codecs() -> dict[str, dict[str, Any]]:
    """The registered codecs: {name: {"description": str, "params": {key: default}}}."""

def synthesize(
    model: str,
    resolution: int = 256,
    *,
    views: Directions,
    lights: Directions,
    spp: int = 1,
    brdf: str = "model",
    mesh_resolution: int = 96,
    seed: int = 1,
) -> Synthesis:
    """The reference BTF of `model` with the defaults of `experiments export`.

    resolution: N (N x N texels, 8..=4096); spp: S x S samples per texel (1..=16); brdf:
    "model" or "lambert"; mesh_resolution and seed: of a built-in model. The GIL is released
    during the work and Ctrl-C interrupts it between views. Raises ValueError on bad input.
    """

def flat_btf(
    model: str,
    resolution: int = 256,
    *,
    views: Directions,
    lights: Directions,
    spp: int = 1,
    brdf: str = "model",
    mesh_resolution: int = 96,
    seed: int = 1,
    wrap_vdim: bool = True,
) -> FlatBtf:
    """The Flat-BTF (mean value coordinates), mask and VDIM of `model`.

    Same arguments as `synthesize`. `.vdim` holds (s, t) wrapped to [0, 1), or the unwrapped,
    continuous coordinates with wrap_vdim=False.
    """

def encode(
    codec: str,
    params: dict[str, Any] | None,
    values: npt.ArrayLike,
    mask: npt.NDArray[np.bool_] | None = None,
    views: Directions | None = None,
    lights: Directions | None = None,
    seed: int = 0,
) -> bytes:
    """Encodes values [views, lights, rows, cols, 3] with codec `codec`; returns the stream.

    mask: optional bool [views, rows, cols] (False = don't care). views / lights may be left
    out when there are 81 (ubo81). Raises ValueError naming a bad codec or parameter.
    """

def decode(stream: bytes) -> npt.NDArray[np.float32]:
    """Decodes a stream of any registered codec into float32 [views, lights, rows, cols, 3].

    Raises ValueError ("corrupt stream: ...") on a truncated or damaged stream.
    """

def read_exr(path: str | PathLike[str]) -> npt.NDArray[np.float32]:
    """Reads an RGB EXR image into float32 [rows, cols, 3], row 0 first."""

def rgb_to_lab(rgb: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Linear RGB [..., 3] (sRGB primaries, D65, white = RGB (1, 1, 1)) to CIELAB [..., 3]."""

def delta_e76(a: npt.ArrayLike, b: npt.ArrayLike, space: str = "rgb") -> npt.NDArray[np.float64]:
    """CIE76 difference of two arrays [..., 3] (linear RGB, or CIELAB with space="lab") -> [...]."""

def delta_e2000(a: npt.ArrayLike, b: npt.ArrayLike, space: str = "rgb") -> npt.NDArray[np.float64]:
    """CIEDE2000 difference (kL = kC = kH = 1) of two arrays [..., 3] -> [...]."""

def run(
    path: str | PathLike[str],
    out: str | PathLike[str] = "results",
    *,
    scale: str = "paper",
    resume: bool = False,
) -> list[dict[str, Any]]:
    """Runs an experiment file like `experiments run`; returns its rows.

    Each row is a dict with the CSV's columns (table, model, representation, codec, setting,
    metric, value), so pandas.DataFrame(rows) takes the list. Outputs are written under `out`.
    """
