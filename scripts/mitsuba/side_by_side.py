#!/usr/bin/env python3
"""flatbtf against Mitsuba 3 on the same exported tile: pixels of one slice, then the time of
all ubo81 x ubo81 slices at 256 x 256, 1 sample per texel.

Needs the release binary and example of flatbtf:
    cargo build --release -p experiments && cargo build --release -p btf-synth --example paper_scale
Usage:
    python3 scripts/mitsuba/side_by_side.py --model isba [--mesh-resolution 96] [--shadow-map 256]
        [--skip-timing]
Prints one JSON object with the pixel comparison and the timings: Mitsuba, flatbtf's fast mode
alone in a fresh process ("flatbtf_fast_alone"), and one flatbtf run with the exact reference,
the fast mode compared against it and the Flat-BTF pipeline ("flatbtf").
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))


def run(cmd):
    t = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out.stdout, time.perf_counter() - t


def lab(rgb):
    """Linear sRGB (D65) to CIELAB with white = XYZ of RGB (1, 1, 1), as btf-core does."""
    m = np.array([[0.4123908, 0.3575843, 0.1804808],
                  [0.2126390, 0.7151687, 0.0721923],
                  [0.0193308, 0.1191948, 0.9505322]])
    xyz = np.clip(rgb, 0, None) @ m.T
    white = m.sum(axis=1)
    f = xyz / white
    d = 6 / 29
    f = np.where(f > d ** 3, np.cbrt(f), f / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="isba")
    ap.add_argument("--mesh-resolution", type=int, default=96)
    ap.add_argument("--view", default="45,30")
    ap.add_argument("--light", default="30,200")
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--shadow-map", type=int, default=256, help="fast mode map resolution")
    ap.add_argument("--skip-timing", action="store_true")
    a = ap.parse_args()
    import mitsuba as mi
    from render_slices import parse_directions, render_slices

    work = Path(tempfile.mkdtemp(prefix="flatbtf-sbs-"))
    exe = ROOT / "target/release/experiments"
    run([str(exe), "export", "--model", a.model, "--mesh-resolution", str(a.mesh_resolution),
         "--view", a.view, "--light", a.light, "--brdf", "lambert", "--resolution", str(a.res),
         "--out", str(work)])
    stats = json.loads((work / "stats.json").read_text())
    mi.set_variant("llvm_ad_rgb")
    ours = np.array(mi.Bitmap(str(work / "reference.exr")), dtype=np.float64)[..., :3]
    view = tuple(float(x) for x in a.view.split(","))
    light = tuple(float(x) for x in a.light.split(","))
    theirs, _ = render_slices(work / "mesh.obj", [view], [light], res=a.res, spp=1,
                              albedo_exr=str(work / "albedo.exr"))
    theirs = theirs[0, 0].astype(np.float64)
    de = np.linalg.norm(lab(ours) - lab(theirs), axis=-1)
    diff = np.abs(ours - theirs).max(axis=-1)
    result = {
        "model": a.model,
        "triangles": stats["triangles"],
        "slice_textured": {"view": view, "light": light, "resolution": a.res,
                           "note": "flatbtf evaluates the procedural albedo at the hit point; Mitsuba "
                                   "samples albedo.exr (N x N, bilinear)",
                           "de_mean": float(de.mean()), "de_p99": float(np.percentile(de, 99)),
                           "pixels_within_1e-3": float((diff < 1e-3).mean())},
    }
    # The same tile with a constant albedo 0.8 (an OBJ tile gets Lambert, albedo 0.8): pure geometry.
    plain = work / "plain"
    run([str(exe), "export", "--mesh", str(work / "mesh.obj"), "--view", a.view, "--light", a.light,
         "--resolution", str(a.res), "--out", str(plain)])
    ours = np.array(mi.Bitmap(str(plain / "reference.exr")), dtype=np.float64)[..., :3]
    theirs, _ = render_slices(plain / "mesh.obj", [view], [light], res=a.res, spp=1, albedo=(0.8, 0.8, 0.8))
    theirs = theirs[0, 0].astype(np.float64)
    de = np.linalg.norm(lab(ours) - lab(theirs), axis=-1)
    diff = np.abs(ours - theirs).max(axis=-1)
    result["slice_constant_albedo"] = {
        "de_mean": float(de.mean()), "de_p99": float(np.percentile(de, 99)),
        "pixels_within_1e-3": float((diff < 1e-3).mean()), "pixels_differing_over_0.05": int((diff > 0.05).sum())}
    if not a.skip_timing:
        _, info = render_slices(work / "mesh.obj", parse_directions("ubo81"), parse_directions("ubo81"), res=a.res, spp=1,
                                albedo_exr=str(work / "albedo.exr"), keep=False)
        result["mitsuba"] = {"seconds": info["seconds"], "per_slice_ms": info["per_slice_ms"],
                             "variant": info["variant"]}
        example = ROOT / "target/release/examples/paper_scale"
        common = ["--models", a.model, "--mesh-resolution", str(a.mesh_resolution),
                  "--resolution", str(a.res), "--views", "ubo81", "--lights", "ubo81"]
        # The fast mode alone, from a fresh process (shadow maps built inside the timing).
        js = work / "fast.json"
        run([str(example), *common, "--visibility", f"shadowmap:{a.shadow_map}", "--reference-only",
             "--json", str(js)])
        result["flatbtf_fast_alone"] = json.loads(js.read_text())
        # One run: the exact reference, then the fast (shadow-map) one compared against it,
        # then the Flat-BTF, VDIM and reconstruction.
        js = work / "ours.json"
        run([str(example), *common, "--visibility", "exact", "--compare-shadowmap", str(a.shadow_map),
             "--json", str(js)])
        result["flatbtf"] = json.loads(js.read_text())
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
