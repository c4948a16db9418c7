#!/usr/bin/env python3
"""Timing of render_slices.py on a ~20k-triangle bumpy tile (run: python3 bench_timing.py).

Generates a periodic height field (100 x 100 grid = 20,000 triangles, amplitude 0.1),
renders V x L slices at N x N, S spp, for each requested views-per-launch setting and
prints one JSON line per setting, with the extrapolation to the paper's 81 x 81 = 6561
slices. Slices are not kept (a 6561-slice 256^2 stack would be 5.2 GB).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import render_slices as rs  # noqa: E402
import tiles  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", type=int, default=100, help="height field grid (2 n^2 triangles)")
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--views", default="ubo81")
    ap.add_argument("--lights", default="45,0")
    ap.add_argument("--batch", default="0,1", help="comma list of views per launch (0 = auto)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()
    views = rs.parse_directions(args.views, "--views")
    lights = rs.parse_directions(args.lights, "--lights")
    with tempfile.TemporaryDirectory() as d:
        mesh = Path(d) / "bumpy.obj"
        pos, nrm, uv, faces = tiles.heightfield_tile(args.grid, 0.1, 1)
        tiles.write_obj(mesh, pos, nrm, uv, faces)
        for b in [int(x) for x in args.batch.split(",")]:
            _, info = rs.render_slices(
                mesh, views, lights, args.res, args.spp, variant=args.variant,
                keep=False, batch=b,
            )
            info["triangles"] = int(len(faces))
            info["extrapolated_6561_seconds"] = info["per_slice_ms"] * 6561 / 1e3
            print(json.dumps(info), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
