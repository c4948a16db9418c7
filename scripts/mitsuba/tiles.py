"""Procedural meso-geometry tiles written as OBJ files, in the flatbtf frame.

Every tile follows /work/shared/DESIGN.md section 3: it covers x, y in [0, 1]
(period 1), z is up, the geometry lies in 0 <= z <= H, `vn` holds the shading
normals and `vt` the (s, t) parameterization (here simply s = x, t = y for the
height fields; the box walls get the (s, t) of their footprint edge).

Functions:
    write_obj(path, positions, normals, uvs, faces)    faces index all three arrays alike
    plane_tile(height=0.0)                              flat square at z = height
    box_tile(lo, hi, height)                            floor at z = 0 with a raised box
    heightfield_tile(n, amplitude, seed)                periodic bumpy height field, 2 n^2 triangles
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def write_obj(path, positions, normals, uvs, faces) -> None:
    """Write an OBJ whose faces use the same index for v, vt and vn (1-based on disk)."""
    positions = np.asarray(positions, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    uvs = np.asarray(uvs, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if not (len(positions) == len(normals) == len(uvs)):
        raise ValueError(
            f"write_obj: {len(positions)} positions, {len(normals)} normals and "
            f"{len(uvs)} uvs (expected equal counts)"
        )
    if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
        raise ValueError(f"write_obj: face index out of range 0..{len(positions) - 1}")
    lines = ["# flatbtf tile (x, y in [0,1], z up)"]
    lines += [f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in positions]
    lines += [f"vt {t[0]:.9g} {t[1]:.9g}" for t in uvs]
    lines += [f"vn {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}" for n in normals]
    for f in faces + 1:
        lines.append("f " + " ".join(f"{k}/{k}/{k}" for k in f))
    Path(path).write_text("\n".join(lines) + "\n")


def _quad(positions, normals, uvs, faces, corners, normal, corner_uvs):
    """Append a planar quad (4 corners, counter-clockwise seen from `normal`) as 2 triangles."""
    base = len(positions)
    for c, t in zip(corners, corner_uvs):
        positions.append(c)
        normals.append(normal)
        uvs.append(t)
    faces.append([base, base + 1, base + 2])
    faces.append([base, base + 2, base + 3])


def plane_tile(height: float = 0.0):
    """Flat unit square at z = height, normal +z. Returns (positions, normals, uvs, faces)."""
    p, n, t, f = [], [], [], []
    _quad(
        p, n, t, f,
        [(0, 0, height), (1, 0, height), (1, 1, height), (0, 1, height)],
        (0, 0, 1),
        [(0, 0), (1, 0), (1, 1), (0, 1)],
    )
    return p, n, t, f


def box_tile(lo=(0.25, 0.25), hi=(0.75, 0.75), height: float = 0.2):
    """Floor z = 0 over the tile with a box [lo, hi] x [0, height] standing on it.

    The floor is split into the 8 rectangles around the box footprint, so the
    mesh has no hidden floor under the box. Walls have flat outward normals.
    Returns (positions, normals, uvs, faces).
    """
    x0, y0 = lo
    x1, y1 = hi
    if not (0 < x0 < x1 < 1 and 0 < y0 < y1 < 1 and height > 0):
        raise ValueError(f"box_tile: bad box lo={lo} hi={hi} height={height}")
    p, n, t, f = [], [], [], []
    xs = [0.0, x0, x1, 1.0]
    ys = [0.0, y0, y1, 1.0]
    for a in range(3):
        for b in range(3):
            if a == 1 and b == 1:
                continue
            xa, xb, ya, yb = xs[a], xs[a + 1], ys[b], ys[b + 1]
            corners = [(xa, ya, 0), (xb, ya, 0), (xb, yb, 0), (xa, yb, 0)]
            _quad(p, n, t, f, corners, (0, 0, 1), [c[:2] for c in corners])
    h = height
    top = [(x0, y0, h), (x1, y0, h), (x1, y1, h), (x0, y1, h)]
    _quad(p, n, t, f, top, (0, 0, 1), [c[:2] for c in top])
    # walls, counter-clockwise seen from outside
    walls = [
        ([(x0, y0, 0), (x1, y0, 0), (x1, y0, h), (x0, y0, h)], (0, -1, 0)),
        ([(x1, y0, 0), (x1, y1, 0), (x1, y1, h), (x1, y0, h)], (1, 0, 0)),
        ([(x1, y1, 0), (x0, y1, 0), (x0, y1, h), (x1, y1, h)], (0, 1, 0)),
        ([(x0, y1, 0), (x0, y0, 0), (x0, y0, h), (x0, y1, h)], (-1, 0, 0)),
    ]
    for corners, normal in walls:
        _quad(p, n, t, f, corners, normal, [c[:2] for c in corners])
    return p, n, t, f


def heightfield_tile(n: int = 100, amplitude: float = 0.1, seed: int = 1):
    """Periodic bumpy height field on an n x n grid (2 n^2 triangles, (n+1)^2 vertices).

    z(x, y) = amplitude * (0.5 + 0.5 * S(x, y) / max|S|) with S a sum of a few
    periodic sinusoids (integer frequencies, random phases from `seed`), so
    0 <= z <= amplitude and the tile repeats seamlessly. Normals are analytic.
    Returns (positions, normals, uvs, faces).
    """
    if n < 1 or amplitude < 0:
        raise ValueError(f"heightfield_tile: bad n={n} amplitude={amplitude}")
    rng = np.random.default_rng(seed)
    terms = []
    for kx, ky in [(1, 0), (0, 1), (1, 1), (2, 1), (1, -2), (3, 2), (4, -3), (5, 5)]:
        terms.append((kx, ky, rng.uniform(0, 2 * math.pi), 1.0 / math.hypot(kx, ky)))
    g = np.linspace(0.0, 1.0, n + 1)
    x, y = np.meshgrid(g, g, indexing="xy")  # x varies along columns
    s = np.zeros_like(x)
    sx = np.zeros_like(x)
    sy = np.zeros_like(x)
    for kx, ky, ph, a in terms:
        arg = 2 * math.pi * (kx * x + ky * y) + ph
        s += a * np.sin(arg)
        sx += a * 2 * math.pi * kx * np.cos(arg)
        sy += a * 2 * math.pi * ky * np.cos(arg)
    bound = sum(a for *_, a in terms)
    scale = 0.5 * amplitude / bound
    z = 0.5 * amplitude + scale * s
    dzdx, dzdy = scale * sx, scale * sy
    normals = np.stack([-dzdx, -dzdy, np.ones_like(z)], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    positions = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    uvs = np.stack([x, y], axis=-1).reshape(-1, 2)
    idx = np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)  # [row=y][col=x]
    a = idx[:-1, :-1].ravel()
    b = idx[:-1, 1:].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return positions, normals.reshape(-1, 3), uvs, faces
