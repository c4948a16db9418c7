#!/usr/bin/env python3
"""Mitsuba 3 reference renderer for rectified BTF slices of a periodic meso-geometry tile.

Renders, for every (view v, light l) pair, the N x N rectified orthographic slice of
the flatbtf conventions (/work/shared/DESIGN.md section 3):

  * pixel (i = column, j = row) shows the first intersection of the line through
    (x = (i + .5) / N, y = (j + .5) / N, z = 0) with direction -v, coming from the
    viewer's side, over the periodic repetition of the tile (period 1 in x and y);
  * value = pi * f_r * max(0, n_s . l) * visibility (linear RGB reflectance factor:
    a white Lambertian lit from the zenith renders 1.0);
  * output array index order is view, light, row, column, channel; row 0 is y ~ 0.

Mitsuba set-up (the conventions the flatbtf side must match):

  * sensor: `orthographic`, film N x N, box filter, `stratified` sampler without
    jitter (1 spp = the pixel centre exactly; S spp = a regular sqrt(S) x sqrt(S) grid).
    For speed, up to --batch views are rendered in one launch by a `batch` sensor that
    holds one such orthographic sub-sensor per view (film width batch * N); Mitsuba's
    per-launch cost (~10 ms of kernel tracing here) is then paid once per light and
    batch instead of once per slice. The pixels equal the one-sensor-per-slice render.
    Its to_world is the affine map (columns a, b, c, o)
        a = (-1/2, 0, 0),  b = (0, -1/2, 0),  c = -v,  o = (1/2, 1/2, 0) + D v
    Mitsuba's camera space has x in [-1, 1] mapped to film u = (1 - x) / 2 and
    y to film v = (1 - y) / 2 (row 0 at the top, i.e. first in memory), and the rays
    start at camera z = near_clip going along +z. With the map above, film
    coordinates (u, v) land exactly on the reference plane point (u, v, 0) at camera
    depth z = D, and the ray runs along -v: the *shear* is in the third column
    (c = -v is not orthogonal to the image plane z = 0); D is chosen so the rays
    start above the tallest geometry, D = near_clip + (H + margin) / v_z.
  * emitter: `directional`, direction = -l, irradiance = pi (so a Lambertian of
    albedo rho lit at angle theta_l gives rho cos theta_l).
  * geometry: the OBJ in a `shapegroup`, instanced on a K x K grid of integer
    translations large enough to cover every camera-ray and shadow-ray footprint
    (computed from the tile height H and the steepest directions).
  * BSDF: `diffuse` (one-sided: a back-facing shading normal renders black), albedo
    a constant RGB or a linear EXR in (s, t) parameter space (`vt` of the OBJ).
  * integrator: `direct` (1 emitter sample, 0 BSDF samples) or `path` max_depth 2.

Usage:
    python3 render_slices.py mesh.obj --views ubo81 --lights ubo81 --res 256 --spp 1 \
        --out slices.npy
Direction lists: a sampling name (`ubo81`, `grid:PxA`, `grid:PxA@THETAMAX`), an inline
list `theta,phi;theta,phi;...` (degrees), or a file (.json: [[theta, phi], ...];
other: one `theta phi` or `theta,phi` pair a line, `#` comments).

Prints one JSON line on stdout: {"slices", "seconds", "per_slice_ms", "variant", ...};
seconds exclude scene loading and one warm-up (JIT-compiling) launch unless
--no-warmup is given.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

#: Distance above the tallest geometry where camera rays start (tile units).
RAY_START_MARGIN = 0.05


class RenderError(ValueError):
    """Bad user input: names the thing, the value and what was expected."""


# --------------------------------------------------------------------------- directions


def _ring_sampling(rings):
    out = []
    for theta, count in rings:
        for k in range(count):
            out.append((float(theta), 360.0 * k / count))
    return out


def parse_directions(spec: str, what: str = "directions"):
    """Parse a direction list into [(theta_deg, phi_deg), ...] (see module docs)."""
    spec = spec.strip()
    if spec == "ubo81":
        return _ring_sampling([(0, 1), (15, 6), (30, 12), (45, 18), (60, 20), (75, 24)])
    if spec.startswith("grid:"):
        body = spec[5:]
        theta_max = 80.0
        if "@" in body:
            body, tm = body.split("@", 1)
            try:
                theta_max = float(tm)
            except ValueError:
                raise RenderError(f"{what}: bad theta max {tm!r} in {spec!r} (expected degrees)")
        try:
            p_str, a_str = body.lower().split("x")
            polar, azim = int(p_str), int(a_str)
        except ValueError:
            raise RenderError(f"{what}: bad grid {spec!r} (expected grid:PxA, e.g. grid:16x16)")
        if polar < 2 or azim < 1:
            raise RenderError(f"{what}: grid {spec!r} needs P >= 2 and A >= 1")
        out = []
        for r in range(polar):
            theta = theta_max * r / (polar - 1)
            for k in range(azim):
                out.append((theta, 360.0 * k / azim))
        return _check_directions(out, what, spec)
    path = Path(spec)
    if path.is_file():
        text = path.read_text()
        if path.suffix.lower() == ".json":
            try:
                pairs = [tuple(map(float, p)) for p in json.loads(text)]
            except (ValueError, TypeError) as e:
                raise RenderError(f"{what}: {path}: expected a JSON list of [theta, phi] ({e})")
        else:
            pairs = []
            for n, line in enumerate(text.splitlines(), 1):
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.replace(",", " ").split()
                try:
                    if len(parts) != 2:
                        raise ValueError
                    pairs.append((float(parts[0]), float(parts[1])))
                except ValueError:
                    raise RenderError(
                        f"{what}: {path}:{n}: bad line {line!r} (expected `theta phi` in degrees)"
                    )
        return _check_directions(pairs, what, spec)
    pairs = []
    for item in spec.split(";"):
        item = item.strip()
        if not item:
            continue
        try:
            t, p = item.split(",")
            pairs.append((float(t), float(p)))
        except ValueError:
            raise RenderError(
                f"{what}: {item!r} in {spec!r} is not a sampling name, a file or `theta,phi`"
            )
    return _check_directions(pairs, what, spec)


def _check_directions(pairs, what, spec):
    if not pairs:
        raise RenderError(f"{what}: {spec!r} holds no direction")
    for t, p in pairs:
        if not (0.0 <= t < 90.0) or not math.isfinite(p):
            raise RenderError(f"{what}: theta {t} phi {p} (expected 0 <= theta < 90 degrees)")
    return pairs


def direction_vector(theta_deg: float, phi_deg: float) -> np.ndarray:
    """Unit vector for (theta from +z, phi from +x towards +y), degrees."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


# --------------------------------------------------------------------------- transforms


def sensor_to_world(view: np.ndarray, height: float, near_clip: float) -> np.ndarray:
    """4x4 camera-to-world matrix of the rectified orthographic slice (see module docs)."""
    v = np.asarray(view, dtype=np.float64)
    depth = near_clip + (height + RAY_START_MARGIN) / v[2]
    m = np.zeros((4, 4))
    m[:3, 0] = (-0.5, 0.0, 0.0)
    m[:3, 1] = (0.0, -0.5, 0.0)
    m[:3, 2] = -v
    m[:3, 3] = np.array([0.5, 0.5, 0.0]) + depth * v
    m[3, 3] = 1.0
    return m


def emitter_to_world(light: np.ndarray) -> np.ndarray:
    """4x4 frame whose +z column is the propagation direction -l (Mitsuba `directional`)."""
    d = -np.asarray(light, dtype=np.float64)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, d)
    x /= np.linalg.norm(x)
    y = np.cross(d, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, d
    return m


def tile_copies(height: float, directions) -> tuple[range, range]:
    """Integer tile offsets covering [0,1]^2 swept by every direction up to height H.

    A camera ray for pixel (x, y) crosses heights 0..H at (x, y) + z tan(theta) (cos phi,
    sin phi); a shadow ray from a hit point runs the same way towards l. Both footprints
    are covered by the union over all directions plus one tile of margin.
    """
    lo = np.zeros(2)
    hi = np.ones(2)
    for d in directions:
        reach = 2.0 * height * d[:2] / d[2]  # camera sweep + shadow sweep (upper bound)
        lo = np.minimum(lo, reach)
        hi = np.maximum(hi, 1.0 + reach)
    lo = np.floor(lo) - 1
    hi = np.ceil(hi) + 1
    return range(int(lo[0]), int(hi[0])), range(int(lo[1]), int(hi[1]))


# --------------------------------------------------------------------------- scene


def _mesh_bbox(mi, mesh_path: Path):
    try:
        shape = mi.load_dict({"type": "obj", "filename": str(mesh_path)})
    except RuntimeError as e:
        raise RenderError(f"mesh {mesh_path}: Mitsuba cannot load it as OBJ ({e})") from e
    bb = shape.bbox()
    return np.array(bb.min), np.array(bb.max), shape


def _albedo_dict(mi, albedo, albedo_exr):
    if albedo_exr is None:
        return {"type": "rgb", "value": [float(a) for a in albedo]}
    path = Path(albedo_exr)
    if not path.is_file():
        raise RenderError(f"--albedo-exr: {path} does not exist (expected a linear EXR)")
    bmp = mi.Bitmap(str(path))
    data = np.array(bmp, dtype=np.float32)
    if data.ndim == 2:
        data = data[:, :, None]
    if data.shape[2] == 1:
        data = np.repeat(data, 3, axis=2)
    data = data[:, :, :3]
    # Files store row 0 first at t ~ 0 (DESIGN §3). Mitsuba's OBJ loader flips the
    # texture coordinate (uv.y = 1 - t) and its bitmap puts row 0 at uv.y = 0, so the
    # rows are flipped here to make texel row 0 land at t ~ 0.
    data = np.ascontiguousarray(data[::-1])
    return {
        "type": "bitmap",
        "data": mi.TensorXf(data),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
    }


def build_scene(
    mi,
    mesh_path: Path,
    views,
    lights,
    res: int,
    spp: int,
    albedo=(1.0, 1.0, 1.0),
    albedo_exr=None,
    integrator: str = "direct",
):
    """Load the tile, instance it periodically, return (scene, params, height, copies, near).

    The scene holds the geometry, the BSDF, the emitter and the integrator; sensors
    are made per batch of views by `_batch_sensor` and passed to `mi.render`.
    """
    if not mesh_path.is_file():
        raise RenderError(f"mesh: {mesh_path} does not exist (expected an OBJ tile)")
    if not (1 <= res <= 8192):
        raise RenderError(f"invalid resolution {res} (expected 1..=8192)")
    if not (1 <= spp <= 65536):
        raise RenderError(f"invalid samples per pixel {spp} (expected 1..=65536)")
    lo, hi, _ = _mesh_bbox(mi, mesh_path)
    eps = 1e-4
    if lo[0] < -eps or lo[1] < -eps or hi[0] > 1 + eps or hi[1] > 1 + eps or lo[2] < -eps:
        raise RenderError(
            f"mesh {mesh_path}: bounding box {lo.tolist()}..{hi.tolist()} "
            "(expected x, y in [0, 1] and z >= 0)"
        )
    height = float(max(hi[2], 0.0))
    dirs = [direction_vector(*d) for d in list(views) + list(lights)]
    xs, ys = tile_copies(height, dirs)
    near_clip = 1e-3
    scene = {
        "type": "scene",
        "tile": {
            "type": "shapegroup",
            "mesh": {
                "type": "obj",
                "filename": str(mesh_path),
                "face_normals": False,
                "bsdf": {"type": "diffuse", "reflectance": _albedo_dict(mi, albedo, albedo_exr)},
            },
        },
        "light": {
            "type": "directional",
            "irradiance": {"type": "rgb", "value": [math.pi] * 3},
            "to_world": mi.ScalarTransform4f(emitter_to_world(direction_vector(0, 0)).tolist()),
        },
    }
    if integrator == "direct":
        scene["integrator"] = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    elif integrator == "path":
        scene["integrator"] = {"type": "path", "max_depth": 2}
    else:
        raise RenderError(f"invalid integrator {integrator!r} (expected direct or path)")
    for kx in xs:
        for ky in ys:
            scene[f"copy_{kx - xs.start}_{ky - ys.start}"] = {
                "type": "instance",
                "shapegroup": {"type": "ref", "id": "tile"},
                "to_world": mi.ScalarTransform4f().translate([float(kx), float(ky), 0.0]),
            }
    loaded = mi.load_dict(scene)
    return loaded, mi.traverse(loaded), height, (len(xs), len(ys)), near_clip


def _sensor_key(k: int, count: int) -> str:
    """Parameter name of view k's to_world in a sensor made by `_batch_sensor`."""
    return "to_world" if count == 1 else f"view_{k:04d}.to_world"


def _batch_sensor(mi, views, height, near_clip, res, spp, jitter):
    """One N x N `orthographic` sensor per view; several views side by side in a `batch`.

    A single view gets a plain orthographic sensor (the `batch` wrapper adds nothing then).
    """
    sub_film = {"type": "hdrfilm", "width": res, "height": res, "pixel_format": "rgb",
                "component_format": "float32", "rfilter": {"type": "box"}}
    sampler = {"type": "stratified", "sample_count": spp, "jitter": jitter}
    if len(views) == 1:
        return mi.load_dict({
            "type": "orthographic",
            "near_clip": near_clip,
            "far_clip": 1e4,
            "to_world": mi.ScalarTransform4f(
                sensor_to_world(direction_vector(*views[0]), height, near_clip).tolist()
            ),
            "sampler": sampler,
            "film": sub_film,
        })
    d = {
        "type": "batch",
        "sampler": sampler,
        "film": {
            "type": "hdrfilm",
            "width": res * len(views),
            "height": res,
            "pixel_format": "rgb",
            "component_format": "float32",
            "rfilter": {"type": "box"},
        },
    }
    for k in range(len(views)):
        # Distinct placeholder transforms: Mitsuba's loader merges identical plugin
        # dictionaries (a repeated direction, e.g. the pole row of grid:PxA), which
        # would drop sub-sensors. The real transforms are set through the parameters.
        d[f"view_{k:04d}"] = {
            "type": "orthographic",
            "near_clip": near_clip,
            "far_clip": 1e4,
            "to_world": mi.ScalarTransform4f().translate([float(k), 0.0, 0.0]),
            "film": sub_film,
        }
    sensor = mi.load_dict(d)
    sparams = mi.traverse(sensor)
    for k, v in enumerate(views):
        key = _sensor_key(k, len(views))
        if key not in sparams.keys():
            raise RuntimeError(f"batch sensor lost sub-sensor {key} ({len(views)} views)")
        sparams[key] = mi.ScalarTransform4f(
            sensor_to_world(direction_vector(*v), height, near_clip).tolist()
        )
    sparams.update()
    return sensor


def auto_batch(res: int, n_views: int, max_pixels: int = 1 << 23) -> int:
    """Views per launch: all of them, capped at `max_pixels` film pixels per launch."""
    return max(1, min(n_views, max_pixels // (res * res)))


def render_slices(
    mesh_path,
    views,
    lights,
    res: int = 256,
    spp: int = 1,
    albedo=(1.0, 1.0, 1.0),
    albedo_exr=None,
    variant: str = "llvm_ad_rgb",
    integrator: str = "direct",
    jitter: bool = False,
    warmup: bool = True,
    keep: bool = True,
    batch: int = 0,
):
    """Render every (view, light) slice. Returns (array [V, L, N, N, 3] float32 or None, info).

    `views` and `lights` are lists of (theta_deg, phi_deg). Views are rendered `batch`
    at a time (0 = auto) by one `batch` sensor per launch, one launch per light; the
    result is identical to one N x N `orthographic` sensor per slice (see check_plane.py).
    `info` holds the timing (seconds exclude scene loading and, with `warmup`, one
    untimed launch per distinct batch size, which compiles the kernels) and the scene
    facts (height, tile copies, variant).
    """
    import mitsuba as mi

    if variant not in mi.variants():
        raise RenderError(f"invalid variant {variant!r} (expected one of {mi.variants()})")
    mi.set_variant(variant)
    if batch < 0:
        raise RenderError(f"invalid batch {batch} (expected 0 = auto or a view count >= 1)")
    if not (1 <= res <= 8192):
        raise RenderError(f"invalid resolution {res} (expected 1..=8192)")
    if not (1 <= spp <= 65536):
        raise RenderError(f"invalid samples per pixel {spp} (expected 1..=65536)")
    batch = auto_batch(res, len(views)) if batch == 0 else min(batch, len(views))
    t_load = time.perf_counter()
    scene, params, height, copies, near_clip = build_scene(
        mi, Path(mesh_path), views, lights, res, spp, albedo, albedo_exr, integrator
    )
    chunks = [list(range(k, min(k + batch, len(views)))) for k in range(0, len(views), batch)]
    # One batch sensor per distinct chunk size, re-aimed per chunk through its
    # parameters: a new sensor object would compile a new kernel (~0.5 s each).
    sensors = {}
    for c in chunks:
        if len(c) not in sensors:
            s = _batch_sensor(mi, [views[a] for a in c], height, near_clip, res, spp, jitter)
            sensors[len(c)] = (s, mi.traverse(s))
    load_s = time.perf_counter() - t_load

    def aim(chunk):
        sensor, sparams = sensors[len(chunk)]
        for k, a in enumerate(chunk):
            sparams[_sensor_key(k, len(chunk))] = mi.ScalarTransform4f(
                sensor_to_world(direction_vector(*views[a]), height, near_clip).tolist()
            )
        sparams.update()
        return sensor

    def set_light(l):
        params["light.to_world"] = mi.ScalarTransform4f(
            emitter_to_world(direction_vector(*l)).tolist()
        )
        params.update()

    def launch(sensor, seed):
        img = mi.render(scene, sensor=sensor, spp=spp, seed=seed)
        return np.array(img, dtype=np.float32)[:, :, :3]

    warm_s = 0.0
    if warmup:
        t0 = time.perf_counter()
        set_light(lights[0])
        seen = set()
        for c in chunks:
            if len(c) not in seen:
                seen.add(len(c))
                launch(aim(c), 0)
        warm_s = time.perf_counter() - t0

    out = np.zeros((len(views), len(lights), res, res, 3), np.float32) if keep else None
    checksum = 0.0
    seed = 0
    t0 = time.perf_counter()
    for c in chunks:
        s = aim(c)
        for b, l in enumerate(lights):
            set_light(l)
            img = launch(s, seed)
            seed += 1
            if keep:
                for k, a in enumerate(c):
                    out[a, b] = img[:, k * res:(k + 1) * res]
            else:
                checksum += float(img[res // 2, res // 2, 0])
    seconds = time.perf_counter() - t0
    n = len(views) * len(lights)
    info = {
        "slices": n,
        "seconds": seconds,
        "per_slice_ms": 1e3 * seconds / n,
        "variant": variant,
        "integrator": integrator,
        "res": res,
        "spp": spp,
        "views_per_launch": batch,
        "launches": len(chunks) * len(lights),
        "load_seconds": load_s,
        "warmup_seconds": warm_s,
        "height": height,
        "tile_copies": list(copies),
        "threads": _thread_count(mi),
    }
    return out, info


def _thread_count(mi):
    try:
        import drjit as dr

        return int(dr.thread_count())
    except Exception:  # noqa: BLE001 - informative only
        return None


def _write_exr_dir(mi, out_dir: Path, stack, views, lights):
    out_dir.mkdir(parents=True, exist_ok=True)
    for a, v in enumerate(views):
        for b, l in enumerate(lights):
            name = f"v{a:03d}_l{b:03d}_tv{v[0]:g}_pv{v[1]:g}_tl{l[0]:g}_pl{l[1]:g}.exr"
            mi.Bitmap(stack[a, b]).write(str(out_dir / name))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mesh", type=Path, help="tile OBJ (x, y in [0,1], z up, with vn)")
    ap.add_argument("--views", default="0,0", help="view directions (see module docs)")
    ap.add_argument("--lights", default="0,0", help="light directions (see module docs)")
    ap.add_argument("--res", type=int, default=256, help="slice resolution N (N x N)")
    ap.add_argument("--spp", type=int, default=1, help="samples per pixel (stratified)")
    ap.add_argument("--albedo", default="1,1,1", help="constant albedo: r,g,b or one value")
    ap.add_argument("--albedo-exr", default=None, help="albedo EXR in (s, t) parameter space")
    ap.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant")
    ap.add_argument("--integrator", default="direct", choices=["direct", "path"])
    ap.add_argument("--jitter", action="store_true", help="jitter the stratified samples")
    ap.add_argument("--no-warmup", action="store_true", help="time the first launch too")
    ap.add_argument("--batch", type=int, default=0,
                    help="views per launch (batch sensor); 0 = auto (all, <= 8 Mpixel), 1 = one "
                         "orthographic sensor launch per slice")
    ap.add_argument("--out", type=Path, default=None,
                    help="output: FILE.npy (stack [V, L, N, N, 3]) or a folder for EXR slices")
    args = ap.parse_args(argv)
    try:
        views = parse_directions(args.views, "--views")
        lights = parse_directions(args.lights, "--lights")
        parts = [p for p in args.albedo.split(",") if p.strip()]
        try:
            albedo = [float(p) for p in parts]
        except ValueError:
            raise RenderError(f"--albedo: {args.albedo!r} (expected r,g,b or one number)")
        if len(albedo) == 1:
            albedo *= 3
        if len(albedo) != 3 or not all(0.0 <= a <= 1.0 for a in albedo):
            raise RenderError(f"--albedo: {args.albedo!r} (expected 1 or 3 values in [0, 1])")
        stack, info = render_slices(
            args.mesh, views, lights, args.res, args.spp, albedo, args.albedo_exr,
            args.variant, args.integrator, args.jitter, warmup=not args.no_warmup,
            keep=args.out is not None, batch=args.batch,
        )
    except RenderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.out is not None:
        if args.out.suffix.lower() == ".npy":
            tmp = args.out.with_name(args.out.name + ".tmp.npy")
            np.save(tmp, stack)
            os.replace(tmp, args.out)
        else:
            import mitsuba as mi

            _write_exr_dir(mi, args.out, stack, views, lights)
        info["out"] = str(args.out)
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
