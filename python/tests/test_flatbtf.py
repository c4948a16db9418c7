"""Tests of the flatbtf Python module (issue 15): synthesis against `experiments export`,
codec round trips within each codec's conformance promise, CIEDE2000 against an independent
numpy implementation, and errors as ValueError."""

import math
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import flatbtf

ROOT = pathlib.Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------------------------------------
# The module's surface


def test_models_and_codecs():
    assert flatbtf.models() == ["button", "isba", "pulli", "sponge"]
    codecs = flatbtf.codecs()
    for name in ["abrdf-image", "lafortune", "normal-diffuse", "pca-global", "pca-view", "raw"]:
        assert name in codecs, name
        assert isinstance(codecs[name]["description"], str) and codecs[name]["description"]
        assert isinstance(codecs[name]["params"], dict)
    assert codecs["raw"]["params"] == {"precision": "f16"}


def test_every_function_has_a_docstring():
    for name in ["models", "codecs", "synthesize", "flat_btf", "encode", "decode", "read_exr",
                 "rgb_to_lab", "delta_e76", "delta_e2000", "run"]:
        doc = getattr(flatbtf, name).__doc__
        assert doc and len(doc) > 40, name


# ---------------------------------------------------------------------------------------------
# Synthesis against `experiments export`


def experiments_binary():
    """The experiments binary: $FLATBTF_EXPERIMENTS (CI sets it: then it must exist), else a
    built one under target/, else None (the test skips, saying so)."""
    env = os.environ.get("FLATBTF_EXPERIMENTS")
    if env:
        assert pathlib.Path(env).is_file(), f"FLATBTF_EXPERIMENTS={env} does not exist"
        return env
    for profile in ["debug", "release"]:
        p = ROOT / "target" / profile / "experiments"
        if p.is_file():
            return str(p)
    return None


@pytest.mark.parametrize(
    "model,view,light,resolution,extra",
    [
        ("button", (30.0, 60.0), (45.0, 120.0), 32, []),
        ("isba", (0.0, 0.0), (60.0, 200.0), 24, ["--spp", "2"]),
    ],
)
def test_synthesize_matches_export_reference(tmp_path, model, view, light, resolution, extra):
    exe = experiments_binary()
    if exe is None:
        pytest.skip("no experiments binary (cargo build -p experiments, or set FLATBTF_EXPERIMENTS)")
    out = tmp_path / "export"
    cmd = [exe, "export", "--model", model, "--view", f"{view[0]},{view[1]}",
           "--light", f"{light[0]},{light[1]}", "--resolution", str(resolution),
           "--albedo-resolution", str(resolution), "--out", str(out)] + extra
    subprocess.run(cmd, check=True, capture_output=True)
    reference = flatbtf.read_exr(out / "reference.exr")
    spp = int(extra[1]) if extra else 1
    s = flatbtf.synthesize(model, resolution, views=[view], lights=[light], spp=spp)
    assert s.values.dtype == np.float32
    assert s.values.shape == (1, 1, resolution, resolution, 3)
    assert reference.shape == (resolution, resolution, 3)
    np.testing.assert_allclose(s.values[0, 0], reference, rtol=0, atol=1e-5)
    np.testing.assert_allclose(s.views, [view], atol=1e-9)
    np.testing.assert_allclose(s.lights, [light], atol=1e-9)
    # The Flat-BTF and the VDIM of the same call, against flat.exr and vdim.exr.
    f = flatbtf.flat_btf(model, resolution, views=[view], lights=[light], spp=spp,
                         wrap_vdim=False)
    np.testing.assert_allclose(f.values[0, 0], flatbtf.read_exr(out / "flat.exr"), atol=1e-5)
    np.testing.assert_allclose(f.vdim[0], flatbtf.read_exr(out / "vdim.exr")[..., :2], atol=1e-5)
    assert f.mask.dtype == np.bool_ and f.mask.shape == (1, resolution, resolution)


def test_synthesize_sampling_names_and_layout():
    s = flatbtf.synthesize("pulli", 8, views="grid:2x3", lights=np.array([[0.0, 0.0], [45.0, 90.0]]))
    assert s.values.shape == (6, 2, 8, 8, 3)
    assert s.views.shape == (6, 2) and s.lights.shape == (2, 2)
    # The array owns no copy: its base chain ends in the Rust buffer, and it is C-contiguous.
    assert s.values.flags["C_CONTIGUOUS"]
    assert not s.values.flags["OWNDATA"]
    # View-major layout: one view alone gives the same numbers as its slice of the whole.
    one = flatbtf.synthesize("pulli", 8, views=[tuple(s.views[4])], lights=s.lights)
    np.testing.assert_array_equal(one.values[0], s.values[4])


def test_flat_btf_wrapped_vdim_in_unit_square():
    f = flatbtf.flat_btf("button", 16, views=[(60.0, 30.0)], lights="list:0,0;45,90")
    assert f.values.shape == (1, 2, 16, 16, 3) and f.vdim.shape == (1, 16, 16, 2)
    assert f.vdim.min() >= 0.0 and f.vdim.max() < 1.0
    assert 0 < f.mask.sum() <= f.mask.size


# ---------------------------------------------------------------------------------------------
# Codecs: round trip within each codec's conformance promise (codecs/*/tests)


def kit_directions(n):
    """btf_codec::fixtures::directions: theta_i = 75 i / max(n - 1, 1), phi_i = 137.5 i."""
    return [(75.0 * i / max(n - 1, 1), 137.5 * i) for i in range(n)]


def unit(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def smooth_fixture(views=3, lights=4, rows=6, cols=5):
    """The conformance kit's smooth fixture (btf_codec::fixtures::smooth), in numpy."""
    vd, ld = kit_directions(views), kit_directions(lights)
    out = np.zeros((views, lights, rows, cols, 3), np.float32)
    for r in range(rows):
        for c in range(cols):
            x, y = np.float32(c * 0.7), np.float32(r * 0.9)
            a = np.array([0.5 + 0.4 * (np.sin(x) * np.cos(y)),
                          0.5 + 0.4 * np.cos((x + y) * 0.5),
                          0.5 + 0.4 * np.sin(x * 0.3 - y * 0.8)], np.float32)
            for v, (tv, pv) in enumerate(vd):
                for l, (tl, pl) in enumerate(ld):
                    h = ((unit(tv, pv) @ unit(tl, pl) + 1.0) * 0.5) ** 8 * 0.3
                    cl, cv = math.cos(math.radians(tl)), math.cos(math.radians(tv))
                    out[v, l, r, c] = a * (0.15 + 0.85 * cl) * (0.8 + 0.2 * cv) + h
    return out, vd, ld


# The promise of each codec's default parameters on the smooth fixture, from its
# tests/conformance.rs (raw: tests/raw.rs, abrdf-image: tests/abrdf_image.rs):
# ("bounded", abs, rel): |decoded - x| <= abs + rel |x|; ("rmse", f): RMSE <= f * RMS(x).
PROMISES = {
    "raw": ("bounded", 6e-8, 1.0 / 2048.0),
    "pca-view": ("rmse", 0.01),
    "pca-global": ("rmse", 0.01),
    "lafortune": ("rmse", 0.1),
    "normal-diffuse": ("rmse", 0.3),
    # 6e-3 of each texel's white (its largest value over views, lights and channels)
    "abrdf-image": ("texel-white", 6e-3),
    # lpca at the kit's 4 clusters x 4 components (its defaults ask for more clusters than
    # the fixture's 30 texels hold), tucker at its defaults (full rank on this shape).
    "lpca": ("rmse", 1e-3),
    "tucker": ("rmse", 2e-3),
    # colour model 11 clamps at 1 (Bonn's decoder), and the fixture reaches 1.2
    "dfmf": ("rmse", 0.04),
}

# Parameters of the round trip where a codec's promise is not stated at its defaults.
PARAMS = {"lpca": {"clusters": 4, "components": 4}}


def check_promise(name, x, y):
    kind = PROMISES[name]
    if kind[0] == "bounded":
        bound = kind[1] + kind[2] * np.abs(x)
        assert np.all(np.abs(y - x) <= bound + 1e-12), (name, np.abs(y - x).max())
    elif kind[0] == "rmse":
        rmse = np.sqrt(np.mean((y.astype(np.float64) - x) ** 2))
        rms = np.sqrt(np.mean(x.astype(np.float64) ** 2))
        assert rmse <= kind[1] * rms + 1e-12, (name, rmse / rms)
    else:
        white = x.max(axis=(0, 1, 4), keepdims=True)
        assert np.all(np.abs(y - x) <= kind[1] * white + 1e-7), (name, np.abs(y - x).max())


@pytest.mark.parametrize("name", sorted(flatbtf.codecs()))
def test_round_trip_within_promise(name):
    x, vd, ld = smooth_fixture()
    params = PARAMS.get(name, {})
    stream = flatbtf.encode(name, params, x, views=vd, lights=ld, seed=3)
    assert isinstance(stream, bytes) and len(stream) > 0
    y = flatbtf.decode(stream)
    assert y.dtype == np.float32 and y.shape == x.shape
    assert np.all(np.isfinite(y))
    # Deterministic for a seed.
    assert flatbtf.encode(name, params, x, views=vd, lights=ld, seed=3) == stream
    if name not in PROMISES:
        pytest.skip(f"codec {name}: no promise recorded in this test (finite, shape checked)")
    check_promise(name, x, y)


def test_round_trip_with_mask_and_params():
    x, vd, ld = smooth_fixture()
    mask = np.ones((3, 6, 5), bool)
    mask[1, 2:4, 1:3] = False
    garbage = x.copy()
    garbage[1, :, 2:4, 1:3] = 1e3  # masked-out values are "don't care"
    p = {"components": 12, "precision": "f32"}
    y = flatbtf.decode(flatbtf.encode("pca-view", p, garbage, mask=mask, views=vd, lights=ld))
    sel = np.broadcast_to(mask[:, None, :, :, None], x.shape)
    err = np.abs(y - x)[sel]
    assert err.max() <= 1e-5 + 1e-5 * np.abs(x[sel]).max()
    # float64 input is converted to float32 first: the same stream as from float32
    assert flatbtf.encode("raw", {"precision": "f16"}, x.astype(np.float64), views=vd,
                          lights=ld) == flatbtf.encode("raw", {}, x, views=vd, lights=ld)


# ---------------------------------------------------------------------------------------------
# Errors


def test_bad_parameter_names_it():
    x, vd, ld = smooth_fixture()
    with pytest.raises(ValueError, match="precision") as e:
        flatbtf.encode("raw", {"precision": "f7"}, x, views=vd, lights=ld)
    assert "f7" in str(e.value) and "panicked" not in str(e.value)
    with pytest.raises(ValueError, match="unknown codec `zip`"):
        flatbtf.encode("zip", {}, x, views=vd, lights=ld)
    with pytest.raises(ValueError, match="components"):
        flatbtf.encode("pca-view", {"components": 0}, x, views=vd, lights=ld)
    with pytest.raises(ValueError, match="views"):
        flatbtf.encode("raw", {}, x)  # 3 views: directions needed
    with pytest.raises(ValueError, match="values: shape"):
        flatbtf.encode("raw", {}, x[..., :2], views=vd, lights=ld)
    with pytest.raises(ValueError, match="values: shape"):
        flatbtf.encode("raw", {}, x[0], views=vd, lights=ld)
    with pytest.raises(ValueError, match="mask"):
        flatbtf.encode("raw", {}, x, mask=np.ones((3, 5, 5), bool), views=vd, lights=ld)


def test_truncated_and_corrupt_streams_name_the_stream():
    x, vd, ld = smooth_fixture()
    stream = flatbtf.encode("pca-view", {}, x, views=vd, lights=ld)
    for cut in [0, 3, len(stream) // 2, len(stream) - 1]:
        with pytest.raises(ValueError, match="stream"):
            flatbtf.decode(stream[:cut])
    flipped = bytearray(stream)
    flipped[len(flipped) // 2] ^= 0x40
    with pytest.raises(ValueError, match="stream"):
        flatbtf.decode(bytes(flipped))


def test_bad_synthesis_arguments():
    with pytest.raises(ValueError, match="resolution"):
        flatbtf.synthesize("button", 3, views="ubo81", lights="ubo81")
    with pytest.raises(ValueError, match="resolution -5"):
        flatbtf.synthesize("button", -5, views="ubo81", lights="ubo81")
    with pytest.raises(ValueError, match="mesh_resolution"):
        flatbtf.flat_btf("button", 8, views=[(0, 0)], lights=[(0, 0)], mesh_resolution=-1)
    with pytest.raises(ValueError, match="mesh_resolution 2000: invalid resolution 2000"):
        flatbtf.synthesize("button", 8, views=[(0, 0)], lights=[(0, 0)], mesh_resolution=2000)
    with pytest.raises(ValueError, match="spp"):
        flatbtf.synthesize("button", 8, views=[(0, 0)], lights=[(0, 0)], spp=99)
    with pytest.raises(ValueError, match="views"):
        flatbtf.synthesize("button", 8, views="grid:0x0", lights=[(0, 0)])
    with pytest.raises(ValueError, match="lights"):
        flatbtf.synthesize("button", 8, views=[(0, 0)], lights=[(95.0, 0.0)])
    with pytest.raises(ValueError, match="teapot"):
        flatbtf.synthesize("teapot", 8, views=[(0, 0)], lights=[(0, 0)])
    with pytest.raises(ValueError, match="brdf"):
        flatbtf.synthesize("button", 8, views=[(0, 0)], lights=[(0, 0)], brdf="ggx")
    with pytest.raises(ValueError, match="missing.obj"):
        flatbtf.synthesize("mesh:missing.obj", 8, views=[(0, 0)], lights=[(0, 0)])
    with pytest.raises(ValueError, match="nope.exr"):
        flatbtf.read_exr("nope.exr")
    with pytest.raises(ValueError, match="nope.toml"):
        flatbtf.run("nope.toml", out="/tmp/flatbtf-nope")


# ---------------------------------------------------------------------------------------------
# Colour: CIELAB and CIEDE2000 against an independent numpy implementation

# Linear sRGB (D65) to XYZ from the primaries and white of IEC 61966-2-1, derived here.
def rgb_to_xyz_matrix():
    xy = np.array([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]])
    prim = np.stack([xy[:, 0] / xy[:, 1], np.ones(3), (1 - xy[:, 0] - xy[:, 1]) / xy[:, 1]])
    w = np.array([0.3127 / 0.3290, 1.0, (1 - 0.3127 - 0.3290) / 0.3290])
    return prim * np.linalg.solve(prim, w)


M = rgb_to_xyz_matrix()


def np_rgb_to_lab(rgb):
    rgb = np.asarray(rgb, np.float32).astype(np.float64)
    xyz = rgb @ M.T
    white = M.sum(axis=1)  # XYZ of RGB (1, 1, 1)
    t = np.clip(xyz / white, 0.0, None)
    d = 6.0 / 29.0
    f = np.where(t > d ** 3, np.cbrt(t), t / (3 * d * d) + 4.0 / 29.0)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


def np_ciede2000(lab1, lab2):
    """CIEDE2000 after Sharma, Wu and Dalal (2005), equations (1)-(17), kL = kC = kH = 1."""
    L1, a1, b1 = np.moveaxis(np.asarray(lab1, np.float64), -1, 0)
    L2, a2, b2 = np.moveaxis(np.asarray(lab2, np.float64), -1, 0)
    C1, C2 = np.hypot(a1, b1), np.hypot(a2, b2)
    Cbar = (C1 + C2) / 2
    G = 0.5 * (1 - np.sqrt(Cbar ** 7 / (Cbar ** 7 + 25.0 ** 7)))
    a1p, a2p = (1 + G) * a1, (1 + G) * a2
    C1p, C2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.where((a1p == 0) & (b1 == 0), 0.0, np.degrees(np.arctan2(b1, a1p)) % 360)
    h2p = np.where((a2p == 0) & (b2 == 0), 0.0, np.degrees(np.arctan2(b2, a2p)) % 360)
    dLp = L2 - L1
    dCp = C2p - C1p
    dh = h2p - h1p
    dhp = np.where(C1p * C2p == 0, 0.0,
                   np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh)))
    dHp = 2 * np.sqrt(C1p * C2p) * np.sin(np.radians(dhp / 2))
    Lbp = (L1 + L2) / 2
    Cbp = (C1p + C2p) / 2
    hsum = h1p + h2p
    hbp = np.where(C1p * C2p == 0, hsum,
                   np.where(np.abs(h1p - h2p) <= 180, hsum / 2,
                            np.where(hsum < 360, (hsum + 360) / 2, (hsum - 360) / 2)))
    T = (1 - 0.17 * np.cos(np.radians(hbp - 30)) + 0.24 * np.cos(np.radians(2 * hbp))
         + 0.32 * np.cos(np.radians(3 * hbp + 6)) - 0.20 * np.cos(np.radians(4 * hbp - 63)))
    dtheta = 30 * np.exp(-(((hbp - 275) / 25) ** 2))
    RC = 2 * np.sqrt(Cbp ** 7 / (Cbp ** 7 + 25.0 ** 7))
    SL = 1 + 0.015 * (Lbp - 50) ** 2 / np.sqrt(20 + (Lbp - 50) ** 2)
    SC = 1 + 0.045 * Cbp
    SH = 1 + 0.015 * Cbp * T
    RT = -np.sin(np.radians(2 * dtheta)) * RC
    return np.sqrt((dLp / SL) ** 2 + (dCp / SC) ** 2 + (dHp / SH) ** 2
                   + RT * (dCp / SC) * (dHp / SH))


# Sharma, Wu and Dalal (2005), Table 1: (L1, a1, b1, L2, a2, b2, dE00).
SHARMA = np.array([
    [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
    [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
    [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
    [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
    [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
    [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
    [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
    [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
    [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
    [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
    [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
    [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
    [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
    [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
    [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
    [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
    [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
    [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
    [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
    [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
])


def test_ciede2000_published_pairs():
    lab1, lab2, expected = SHARMA[:, 0:3], SHARMA[:, 3:6], SHARMA[:, 6]
    np.testing.assert_allclose(np_ciede2000(lab1, lab2), expected, atol=5e-5)
    np.testing.assert_allclose(flatbtf.delta_e2000(lab1, lab2, space="lab"), expected, atol=5e-5)
    # symmetric
    np.testing.assert_allclose(flatbtf.delta_e2000(lab2, lab1, space="lab"), expected, atol=5e-5)


def test_rgb_to_lab_known_colours_and_random():
    np.testing.assert_allclose(flatbtf.rgb_to_lab([1.0, 1.0, 1.0]), [100.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(flatbtf.rgb_to_lab([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0], atol=1e-9)
    rng = np.random.default_rng(7)
    rgb = rng.uniform(0.0, 1.5, size=(50, 40, 3)).astype(np.float32)
    lab = flatbtf.rgb_to_lab(rgb)
    assert lab.shape == (50, 40, 3)
    np.testing.assert_allclose(lab, np_rgb_to_lab(rgb), atol=1e-9)


def test_delta_e_on_random_rgb_pairs():
    rng = np.random.default_rng(11)
    a = rng.uniform(0.0, 1.2, size=(20000, 3)).astype(np.float32)
    b = np.clip(a + rng.normal(0, 0.05, size=a.shape), 0, None).astype(np.float32)
    # a second half of unrelated pairs (large differences, hue wrap-arounds)
    b[10000:] = rng.uniform(0.0, 1.2, size=(10000, 3))
    la, lb = np_rgb_to_lab(a), np_rgb_to_lab(b)
    de00 = flatbtf.delta_e2000(a, b)
    assert de00.shape == (20000,)
    np.testing.assert_allclose(de00, np_ciede2000(la, lb), rtol=0, atol=1e-4)
    np.testing.assert_allclose(flatbtf.delta_e76(a, b), np.linalg.norm(la - lb, axis=-1),
                               rtol=0, atol=1e-4)
    # random Lab pairs, including neutral and near-neutral colours
    l1 = np.stack([rng.uniform(0, 100, 5000), rng.normal(0, 40, 5000), rng.normal(0, 40, 5000)], -1)
    l2 = l1 + rng.normal(0, 5, size=l1.shape)
    l1[:50, 1:] = 0.0
    np.testing.assert_allclose(flatbtf.delta_e2000(l1, l2, space="lab"), np_ciede2000(l1, l2),
                               rtol=0, atol=1e-4)
    with pytest.raises(ValueError, match="shapes"):
        flatbtf.delta_e2000(a, b[:10])
    with pytest.raises(ValueError, match="space"):
        flatbtf.delta_e76(a, b, space="xyz")


# ---------------------------------------------------------------------------------------------
# The experiment runner


def test_run_quick_table3(tmp_path):
    rows = flatbtf.run(ROOT / "experiments" / "table3.toml", out=tmp_path, scale="quick")
    assert rows and set(rows[0]) == {"table", "model", "representation", "codec", "setting",
                                     "metric", "value"}
    assert all(r["table"] == "table3" for r in rows)
    assert (tmp_path / "table3.csv").is_file()
    shutil.rmtree(tmp_path, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# The GIL and Ctrl-C


def test_gil_is_released_during_synthesis():
    import threading
    import time

    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    t = threading.Thread(target=ticker)
    t.start()
    start = time.perf_counter()
    flatbtf.synthesize("button", 48, views="grid:3x6", lights="grid:3x6")
    elapsed = time.perf_counter() - start
    done.set()
    t.join()
    during = [x for x in ticks if start <= x <= start + elapsed]
    # With the GIL held the ticker would not run at all while synthesize works.
    assert len(during) >= max(3, int(0.3 * elapsed / 0.005)), (len(during), elapsed)


def test_ctrl_c_interrupts_a_long_synthesis():
    import signal
    import sys
    import time

    # A parent started in the background without job control passes SIGINT on as ignored,
    # and Python then installs no handler: restore the default one so the test does not
    # depend on how it was launched.
    code = ("import flatbtf, signal, sys\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "print('start', flush=True)\n"
            "try:\n"
            "    flatbtf.synthesize('isba', 128, views='ubo81', lights='ubo81')\n"
            "except KeyboardInterrupt:\n"
            "    print('interrupted', flush=True)\n"
            "    sys.exit(7)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.5)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError("synthesize did not stop within 60 s of SIGINT")
    assert p.returncode == 7, (p.returncode, out, err)
    assert "interrupted" in out
    assert time.perf_counter() - sent < 60


def test_gpu_experiment_needs_the_gpu_feature(tmp_path):
    # The module is built without experiments' `gpu` feature (no wgpu in it).
    with pytest.raises(ValueError, match="built without the gpu feature"):
        flatbtf.run(ROOT / "experiments" / "gpu.toml", out=tmp_path, scale="quick")
