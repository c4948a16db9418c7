#!/usr/bin/env python3
"""Checks of render_slices.py against closed forms (run: python3 check_plane.py).

1. flat plane z = 0, constant albedo: every pixel = albedo * cos(theta_l), any view.
2. textured plane at z = h, albedo R = s, G = t (linear EXR in parameter space): pixel
   (x, y) shows the point (x, y) + h tan(theta_v) (cos phi_v, sin phi_v), so the red
   and green channels measure the parallax shift: sign of the shear, row order and the
   EXR row orientation all at once.
3. raised box on a floor: each slice against an analytic ray caster (numpy slab test
   over the periodic copies, shadows included); the box top must appear shifted by
   -h tan(theta_v) and the shadow band must be h tan(theta_l) wide.
4. batch sensor (many views per launch, a direction repeated) == one orthographic
   sensor per slice.

Prints one JSON line with the measured numbers and exits non-zero on a failed check.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import render_slices as rs  # noqa: E402
import tiles  # noqa: E402

RES = 64
VARIANT = "llvm_ad_rgb"
FAILS: list[str] = []


def check(name: str, ok: bool, detail: str) -> None:
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}", file=sys.stderr)
    if not ok:
        FAILS.append(name)


def pixel_centres(n: int):
    c = (np.arange(n) + 0.5) / n
    x, y = np.meshgrid(c, c, indexing="xy")  # [row j][col i]: x from column, y from row
    return x, y


# ----------------------------------------------------------------- 1. flat plane


def check_flat_plane(tmp: Path, results: dict) -> None:
    mesh = tmp / "plane.obj"
    tiles.write_obj(mesh, *tiles.plane_tile(0.0))
    albedo = np.array([0.2, 0.5, 0.8])
    views = [(0, 0), (30, 45), (60, 200), (75, 300)]
    lights = [(0, 0), (45, 90), (70, 10)]
    stack, _ = rs.render_slices(mesh, views, lights, RES, 1, albedo, variant=VARIANT)
    worst = 0.0
    for b, l in enumerate(lights):
        expect = albedo * math.cos(math.radians(l[0]))
        rel = np.abs(stack[:, b] - expect) / expect
        worst = max(worst, float(rel.max()))
    results["flat_plane_max_rel_err"] = worst
    check("flat plane = albedo cos(theta_l)", worst <= 0.01, f"max relative error {worst:.2e}")


# ----------------------------------------------------------------- 2. textured plane at z = h


def check_parallax_texture(tmp: Path, results: dict) -> None:
    h = 0.15
    mesh = tmp / "plane_h.obj"
    tiles.write_obj(mesh, *tiles.plane_tile(h))
    m = 128
    c = (np.arange(m) + 0.5) / m
    tex = np.zeros((m, m, 3), np.float32)
    tex[:, :, 0] = c[None, :]  # R = s (column)
    tex[:, :, 1] = c[:, None]  # G = t (row, row 0 at t ~ 0)
    tex[:, :, 2] = 1.0
    exr = tmp / "albedo.exr"
    import mitsuba as mi

    mi.set_variant(VARIANT)
    mi.Bitmap(tex).write(str(exr))
    views = [(0, 0), (40, 0), (40, 90), (55, 210), (70, 320)]
    lights = [(0, 0)]
    stack, _ = rs.render_slices(mesh, views, lights, RES, 1, albedo_exr=exr, variant=VARIANT)
    x, y = pixel_centres(RES)
    worst = 0.0
    shifts = {}
    for a, v in enumerate(views):
        t = math.tan(math.radians(v[0]))
        sx = h * t * math.cos(math.radians(v[1]))
        sy = h * t * math.sin(math.radians(v[1]))
        s_exp = np.mod(x + sx, 1.0)
        t_exp = np.mod(y + sy, 1.0)
        # away from the texture's wrap seam, bilinear lookup of a ramp is exact
        ok = (np.minimum(s_exp, 1 - s_exp) > 1.5 / m) & (np.minimum(t_exp, 1 - t_exp) > 1.5 / m)
        err = max(
            float(np.abs(stack[a, 0, :, :, 0] - s_exp)[ok].max()),
            float(np.abs(stack[a, 0, :, :, 1] - t_exp)[ok].max()),
        )
        worst = max(worst, err)
        # measured shift: median of (R - x) wrapped to (-0.5, 0.5]
        meas = np.mod(stack[a, 0, :, :, 0] - x + 0.5, 1.0) - 0.5
        meas_y = np.mod(stack[a, 0, :, :, 1] - y + 0.5, 1.0) - 0.5
        shifts[f"{v[0]},{v[1]}"] = {
            "expected": [round(sx, 5), round(sy, 5)],
            "measured": [round(float(np.median(meas[ok])), 5),
                         round(float(np.median(meas_y[ok])), 5)],
        }
    results["textured_plane_h"] = h
    results["textured_plane_max_abs_err"] = worst
    results["textured_plane_shifts"] = shifts
    check(
        "plane at z=h shows (x,y) + h tan(theta_v)(cos phi, sin phi); EXR rows at t",
        worst <= 2e-3,
        f"max |(s,t) - expected| {worst:.2e} over {len(views)} views",
    )


# ----------------------------------------------------------------- 3. raised box


def _slab(o, d, lo, hi, tmin):
    """Entry distance of rays o + t d (t > tmin) into the box [lo, hi]; inf on a miss.

    Returns (t_enter, axis of the entry face, sign of the entry face normal).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (lo - o) * inv
        t1 = (hi - o) * inv
    tn = np.minimum(t0, t1)
    tf = np.maximum(t0, t1)
    axis = np.argmax(tn, axis=-1)
    t_near = np.take_along_axis(tn, axis[..., None], -1)[..., 0]
    t_far = tf.min(axis=-1)
    hit = (t_near <= t_far) & (t_far > tmin)
    t_enter = np.where(hit, np.maximum(t_near, tmin), np.inf)
    sign = -np.sign(np.take_along_axis(d, axis[..., None], -1)[..., 0])
    return t_enter, axis, sign


def analytic_box(v, l, lo, hi, h, albedo, n):
    """Reference slice of the periodic box tile (same conventions as render_slices)."""
    vv = rs.direction_vector(*v)
    ll = rs.direction_vector(*l)
    x, y = pixel_centres(n)
    big = 10.0
    o = np.stack([x, y, np.zeros_like(x)], -1) + big * vv
    d = np.broadcast_to(-vv, o.shape)
    t_best = np.full(x.shape, big)  # the floor z = 0 is reached at t = big
    normal = np.zeros(o.shape)
    normal[..., 2] = 1.0
    copies = range(-4, 5)
    for kx in copies:
        for ky in copies:
            blo = np.array([lo[0] + kx, lo[1] + ky, 0.0])
            bhi = np.array([hi[0] + kx, hi[1] + ky, h])
            t, axis, sign = _slab(o, d, blo, bhi, 0.0)
            closer = t < t_best
            t_best = np.where(closer, t, t_best)
            nn = np.zeros(o.shape)
            np.put_along_axis(nn, axis[..., None], sign[..., None], -1)
            normal = np.where(closer[..., None], nn, normal)
    p = o + t_best[..., None] * d
    cos_l = np.maximum(0.0, normal @ ll)
    lit = np.ones(x.shape, bool)
    sd = np.broadcast_to(ll, o.shape)
    for kx in copies:
        for ky in copies:
            blo = np.array([lo[0] + kx, lo[1] + ky, 0.0])
            bhi = np.array([hi[0] + kx, hi[1] + ky, h])
            t, _, _ = _slab(p + 1e-6 * normal, sd, blo, bhi, 1e-6)
            lit &= ~np.isfinite(t)
    return (albedo * cos_l * lit)[..., None] * np.ones(3)


def check_box(tmp: Path, results: dict) -> None:
    lo, hi, h = (0.25, 0.25), (0.75, 0.75), 0.2
    mesh = tmp / "box.obj"
    tiles.write_obj(mesh, *tiles.box_tile(lo, hi, h))
    albedo = 0.7
    views = [(0, 0), (45, 0), (45, 90), (30, 135), (60, 250)]
    lights = [(0, 0), (45, 0), (50, 300)]
    stack, info = rs.render_slices(mesh, views, lights, RES, 1, [albedo] * 3, variant=VARIANT)
    worst_frac = 0.0
    per = {}
    for a, v in enumerate(views):
        for b, l in enumerate(lights):
            ref = analytic_box(v, l, lo, hi, h, albedo, RES)
            bad = np.abs(stack[a, b] - ref).max(-1) > 1e-3
            frac = float(bad.mean())
            worst_frac = max(worst_frac, frac)
            per[f"v{v[0]},{v[1]} l{l[0]},{l[1]}"] = int(bad.sum())
    results["box_mismatch_pixels"] = per
    results["box_worst_mismatch_fraction"] = worst_frac
    check(
        "box slices = analytic ray caster",
        worst_frac <= 0.005,
        f"worst slice has {worst_frac * 100:.3f}% pixels off by > 1e-3 ({RES}x{RES})",
    )
    # Explicit parallax: view (45, 0), zenith light. Along a middle row the +x wall
    # (black) spans x in [0.75 - h tan45, 0.75]: top right edge shifted by -h.
    row = stack[views.index((45, 0)), 0, RES // 2, :, 0]
    x = (np.arange(RES) + 0.5) / RES

    def dark_band(key: str, name: str, what: str, dark, edge: float) -> None:
        """Checks that the dark pixels `dark` span x in [edge - h, edge] within a pixel."""
        band = (float(dark.min()) - 0.5 / RES, float(dark.max()) + 0.5 / RES)
        results[key] = band
        check(
            name,
            abs(band[0] - (edge - h)) <= 1.0 / RES and abs(band[1] - edge) <= 1.0 / RES,
            f"{what} x in [{band[0]:.4f}, {band[1]:.4f}], expected [{edge - h:.4f}, {edge:.4f}]",
        )

    dark_band(
        "box_wall_band_view45",
        "box top shifted by h tan(theta_v)",
        "dark wall band",
        x[row < 0.5 * albedo],
        hi[0],
    )
    # Shadow: zenith view, light (45, 0): floor x in [0.25 - h tan45, 0.25] is shadowed.
    row = stack[0, lights.index((45, 0)), RES // 2, :, 0]
    dark_band(
        "box_shadow_band_light45",
        "box shadow h tan(theta_l) wide",
        "shadow band",
        x[row < 0.5 * albedo * math.cos(math.radians(45))],
        lo[0],
    )
    results["box_tile_copies"] = info["tile_copies"]


# ----------------------------------------------------------------- 4. batch == single


def check_batch_equals_single(tmp: Path, results: dict) -> None:
    mesh = tmp / "hf.obj"
    tiles.write_obj(mesh, *tiles.heightfield_tile(24, 0.1, 3))
    # a repeated direction (as in the pole row of grid:PxA) must stay its own sub-sensor
    views = [(0, 0), (30, 60), (0, 0), (60, 170), (75, 285)]
    lights = [(20, 10), (65, 200)]
    one, _ = rs.render_slices(mesh, views, lights, 32, 1, variant=VARIANT, batch=1)
    many, _ = rs.render_slices(mesh, views, lights, 32, 1, variant=VARIANT, batch=0)
    diff = float(np.abs(one - many).max())
    results["batch_vs_single_max_abs_diff"] = diff
    check("batch sensor == one sensor per slice", diff <= 1e-5, f"max |diff| {diff:.2e}")


def main() -> int:
    results: dict = {"res": RES, "variant": VARIANT}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        check_flat_plane(tmp, results)
        check_parallax_texture(tmp, results)
        check_box(tmp, results)
        check_batch_equals_single(tmp, results)
    results["failed"] = FAILS
    print(json.dumps(results))
    return 1 if FAILS else 0


if __name__ == "__main__":
    sys.exit(main())
