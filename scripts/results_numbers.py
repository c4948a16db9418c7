#!/usr/bin/env python3
"""The numbers that results/README.md and BENCHMARKS.md quote, computed from results/*.csv.

    python3 scripts/results_numbers.py           # print every generated block
    python3 scripts/results_numbers.py --write   # rewrite the blocks in the Markdown files
    python3 scripts/results_numbers.py --check   # exit 1 if a block differs from the CSVs

A block is the text between `<!-- BEGIN generated: NAME -->` and `<!-- END generated -->`;
prose outside the blocks quotes no number that a CSV holds. The CSVs are written by
`experiments run FILE.toml` (and their Markdown, results/NAME.md, by `experiments report`).
Standard library only.
"""

import csv
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RES = ROOT / "results"
DOCS = [RES / "README.md", ROOT / "BENCHMARKS.md"]
MODELS = ["sponge", "button", "isba", "pulli"]
ALPHABETICAL = sorted(MODELS)  # the order of the paper-scale tables and the jobs table

# The report's (RR-7144) values, typed from the paper: no CSV holds them.
REPORT_T1 = {  # mean / max / variance of ΔE
    "sponge": (10.23, 15.10, 0.63),
    "button": (3, 8.17, 0.46),
    "isba": (2.91, 9.56, 2.41),
    "pulli": (5.46, 9.12, 0.30),
}
REPORT_T2 = {  # btf / filled / visible
    "sponge": (39.82, 18.95, 5.19),
    "button": (35.38, 16.87, 7.14),
    "isba": (14.29, 8.75, 5.12),
    "pulli": (23.20, 7.83, 1.38),
}


def load(name):
    with open(RES / f"{name}.csv", newline="") as f:
        return list(csv.DictReader(f))


def parse_setting(s):
    """`a=1;b=x` → {"a": "1", "b": "x"}."""
    return dict(kv.split("=", 1) for kv in s.split(";")) if s else {}


def setting(row):
    return parse_setting(row["setting"])


def cap(m):
    return m.capitalize()


def job_seconds(rows, model):
    return next(float(r["value"]) for r in rows
                if r["model"] == model and r["setting"] == "stage=job")


def table1():
    out = ["| model | ours, M = 512 | ours, M = 256 | report | job s, M = 512 / 256 |",
           "| --- | --- | --- | --- | ---: |",
           "| | mean / max / var | mean / max / var | mean / max / var | |"]
    runs = {"512": load("table1"), "256": load("table1_flat256")}
    stats = {}
    for m in MODELS:
        for k, rows in runs.items():
            v = {r["metric"]: float(r["value"]) for r in rows
                 if r["model"] == m and r["representation"] == "fbtf-vdim"
                 and setting(r).get("filter") == "bilinear"}
            stats[m, k] = (v["de_mean"], v["de_max"], v["de_var"])
        a, b, rep = stats[m, "512"], stats[m, "256"], REPORT_T1[m]
        out.append(f"| {cap(m)} | {a[0]:.2f} / {a[1]:.1f} / {a[2]:.1f} "
                   f"| {b[0]:.2f} / {b[1]:.1f} / {b[2]:.1f} "
                   f"| {rep[0]:g} / {rep[1]:.2f} / {rep[2]:.2f} "
                   f"| {job_seconds(runs['512'], m):.0f} / {job_seconds(runs['256'], m):.0f} |")
    below = [REPORT_T1[m][0] / stats[m, "512"][0] for m in MODELS]
    gain = [100 * (1 - stats[m, "512"][0] / stats[m, "256"][0]) for m in MODELS]
    rings = defaultdict(dict)
    for r in runs["512"]:
        s = setting(r)
        if r["metric"] == "de_mean" and "theta" in s:
            rings[r["model"]][float(s["theta"])] = float(r["value"])
    grows = all(v[max(v)] > v[min(v)] for v in rings.values())
    out += ["",
            f"- Report mean ÷ our mean (M = 512): {min(below):.1f}–{max(below):.1f}×.",
            f"- M = 512 against M = 256: mean ΔE lower by {min(gain):.0f}–{max(gain):.0f} %.",
            "- Mean ΔE at the most grazing view ring above the zenith ring on every model: "
            f"{'yes' if grows else 'no'} ("
            + ", ".join(f"{cap(m)} {rings[m][min(rings[m])]:.2f} → {rings[m][max(rings[m])]:.2f}"
                        for m in MODELS) + ")."]
    return out


def table2():
    rows = load("table2")
    v = {(r["model"], r["representation"], r["metric"]): float(r["value"])
         for r in rows if r["representation"]}
    out = ["| model | btf mean | fbtf-filled mean (÷ btf) | fbtf-visible mean (÷ btf) "
           "| report btf / filled / visible |",
           "| --- | ---: | ---: | ---: | --- |"]
    for m in MODELS:
        b, f, s = (v[m, rep, "var_mean"] for rep in ("btf", "fbtf-filled", "fbtf-visible"))
        rep = REPORT_T2[m]
        out.append(f"| {cap(m)} | {b:.1f} | {f:.1f} ({f / b:.2f}) | {s:.2f} ({s / b:.2f}) "
                   f"| {rep[0]:.2f} / {rep[1]:.2f} / {rep[2]:.2f} |")
    ratio = [v[m, "btf", "var_mean"] / REPORT_T2[m][0] for m in MODELS]
    failing = [m for m in MODELS
               if v[m, "fbtf-filled", "var_mean"] > 0.5 * v[m, "btf", "var_mean"]
               or v[m, "fbtf-visible", "var_mean"] > v[m, "btf", "var_mean"] / 3]
    out += ["",
            "- Models where filled > ½ btf or visible > ⅓ btf: "
            + (", ".join(cap(m) for m in failing) or "none") + ".",
            "- Texels defined in fewer than 2 views (skipped by fbtf-visible): "
            + ", ".join(f"{cap(m)} {v[m, 'fbtf-visible', 'skipped_texels']:.0f}" for m in MODELS)
            + ".",
            f"- Our btf variance ÷ the report's: {min(ratio):.0f}–{max(ratio):.0f}×."]
    return out


def table3():
    rows = load("table3")
    b, undef = {}, {}
    for r in rows:
        t = setting(r).get("texel")
        if r["metric"] == "bytes":
            b[r["model"], t, r["representation"], r["codec"]] = int(float(r["value"]))
        elif r["metric"] == "undefined_views" and r["representation"] == "fbtf":
            undef[r["model"], t] = int(float(r["value"]))
    order = ALPHABETICAL
    out = ["| model | PNG texel 1 fbtf / viewfill / btf | PNG texel 2 fbtf / viewfill / btf "
           "| JPEG texel 1 | JPEG texel 2 | undefined views texel 1 / 2 |",
           "| --- | --- | --- | --- | --- | ---: |"]
    for m in order:
        cells = [" / ".join(str(b[m, t, rep, c]) for rep in ("fbtf", "fbtf-viewfill", "btf"))
                 for c in ("png", "jpeg") for t in ("1", "2")]
        out.append(f"| {cap(m)} | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} "
                   f"| {undef[m, '1']} / {undef[m, '2']} |")
    cases = [(m, t, c) for m in order for t in ("1", "2") for c in ("png", "jpeg")]
    r_pp = {k: b[k[0], k[1], "fbtf", k[2]] / b[k[0], k[1], "btf", k[2]] for k in cases}
    r_vf = {k: b[k[0], k[1], "fbtf-viewfill", k[2]] / b[k[0], k[1], "btf", k[2]] for k in cases}
    best = min(r_pp, key=r_pp.get)
    worse = [f"{cap(m)} texel {t} {c.upper()} {r_pp[m, t, c]:.2f}×"
             for (m, t, c) in cases if r_pp[m, t, c] >= 1]
    out += ["",
            f"- Push-pull rows: Flat-BTF smaller in {sum(x < 1 for x in r_pp.values())} of "
            f"{len(cases)} cases, by up to {1 / r_pp[best]:.1f}× ({cap(best[0])} texel {best[1]} "
            f"{best[2].upper()}); larger: {', '.join(worse) or 'none'}.",
            f"- View-filled rows: Flat-BTF smaller in {sum(x < 1 for x in r_vf.values())} of "
            f"{len(cases)} cases ({min(r_vf.values()):.2f}× to {max(r_vf.values()):.2f}×); "
            "smallest PNGs "
            f"{min(b[k] for k in b if k[2] == 'fbtf-viewfill' and k[3] == 'png')}–"
            f"{max(b[m, '1', 'fbtf-viewfill', 'png'] for m in ('pulli', 'sponge', 'isba'))} bytes "
            "(Pulli, Sponge, Isba texel 1)."]
    return out


def fig10():
    rows = load("fig10")
    acc = defaultdict(list)
    for r in rows:
        if r["metric"] == "indirection_err_mean":
            acc[r["model"], setting(r)["sampling"]].append(float(r["value"]))
    samplings = ["grid:8x32", "grid:16x16", "ubo81"]
    out = ["| model | " + " | ".join(samplings) + " |", "| --- |" + " ---: |" * len(samplings)]
    for m in MODELS:
        out.append(f"| {cap(m)} | "
                   + " | ".join(f"{sum(acc[m, s]) / len(acc[m, s]):.2f}" for s in samplings)
                   + " |")
    return out


def rd_points(name):
    """{(model, codec, representation): [(k-or-setting, bytes, de_mean)]} sorted by bytes."""
    rows = load(name)
    pts = defaultdict(dict)
    for r in rows:
        if r["codec"] and r["metric"] in ("bytes", "de_mean"):
            pts[r["model"], r["codec"], r["representation"], r["setting"]][r["metric"]] = \
                float(r["value"])
    curves = defaultdict(list)
    for (m, c, rep, s), v in pts.items():
        if "bytes" in v:
            curves[m, c, rep].append((s, v["bytes"], v["de_mean"]))
    for k in curves:
        curves[k].sort(key=lambda p: p[1])
    return curves


def best_point(named, m, ratio, raw8):
    """Model m's lowest-ΔE codec point at ≥ 1:ratio of raw 8-bit over the curve sets `named`
    ({file: rd_points(file)}): (ΔE, codec, setting, representation, bytes, file)."""
    return min((e, codec, s, rep, b, name) for name, c in named.items()
               for (mm, codec, rep), curve in c.items() if mm == m and codec != "none"
               for s, b, e in curve if raw8[m] / b >= ratio)


def at_equal_bytes(curve, x):
    """The BTF curve's ΔE at `x` bytes, linear in log bytes; None outside its range."""
    for (_, b0, e0), (_, b1, e1) in zip(curve, curve[1:]):
        if b0 <= x <= b1:
            t = (math.log(x) - math.log(b0)) / (math.log(b1) - math.log(b0)) if b1 > b0 else 0
            return e0 + t * (e1 - e0)
    return None


def ratios(name, codec, model):
    c = rd_points(name)
    btf = c[model, codec, "btf"]
    out = []
    for s, b, e in c[model, codec, "fbtf-vdim"]:
        e_btf = at_equal_bytes(btf, b)
        out.append((int(dict(kv.split("=") for kv in s.split(";"))["components"]),
                    None if e_btf is None else e / e_btf))
    return sorted(out)


def rd():
    rows = load("rd")
    per = {(r["model"], r["metric"]): float(r["value"]) for r in rows
           if r["metric"] in ("vdim_bytes", "mask_bytes")}
    # The "preconditioning alone" row: codec `none`, uncompressed Flat-BTF ∘ stored VDIM.
    floor = {r["model"]: float(r["value"]) for r in rows
             if r["codec"] == "none" and r["metric"] == "de_mean"}
    floor_same = {r["model"]: float(r["value"]) for r in load("rd_same_res")
                  if r["codec"] == "none" and r["metric"] == "de_mean"}
    raw8 = next(float(r["value"]) for r in rows if r["metric"] == "raw8_bytes")
    points = sum(1 for r in rows if r["model"] == "button" and r["metric"] == "bytes")
    secs = job_seconds(rows, "button")
    ks = sorted({k for m in MODELS for k, _ in ratios("rd", "pca-global", m)})
    fmt = lambda x: "—" if x is None else f"{x:.2f}"  # noqa: E731
    out = [f"- The Button job: {secs:.0f} s for {points} points (≈ {secs / points:.0f} s a point).",
           "- Stored VDIM + mask (of which mask): "
           + ", ".join(f"{cap(m)} {per[m, 'vdim_bytes'] / 1e6:.2f} MB "
                       f"({per[m, 'mask_bytes'] / 1e3:.0f} KB)" for m in MODELS) + ".",
           "- Resampling floor (uncompressed Flat-BTF ∘ stored VDIM, ΔE mean): "
           + ", ".join(f"{cap(m)} {floor[m]:.2f}" for m in MODELS) + "; with M = N: "
           + ", ".join(f"{cap(m)} {floor_same[m]:.2f}" for m in sorted(floor_same)) + ".",
           "",
           "`pca-global`, ΔE ratio fbtf-vdim / btf at equal bytes (— : outside the BTF curve):",
           "",
           "| run | model | " + " | ".join(f"k = {k}" for k in ks) + " |",
           "| --- | --- |" + " ---: |" * len(ks)]
    for name, models in (("rd", MODELS), ("rd_same_res", ["button", "pulli"])):
        for m in models:
            r = dict(ratios(name, "pca-global", m))
            out.append(f"| {name} | {cap(m)} | " + " | ".join(fmt(r.get(k)) for k in ks) + " |")
    pv = [x for name, models in (("rd", MODELS), ("rd_same_res", ["button", "pulli"]))
          for m in models for _, x in ratios(name, "pca-view", m) if x is not None]
    cross = []
    for m in MODELS:
        c = rd_points("rd")
        first = next((b for (_, b, e), (_, x) in zip(c[m, "pca-global", "fbtf-vdim"],
                                                     ratios("rd", "pca-global", m))
                      if x is not None and x < 1), None)
        cross.append(f"{cap(m)} {'—' if first is None else f'{first / 1e6:.2f} MB'}")
    out += ["",
            f"- `pca-view` ratios (rd and rd_same_res): {min(pv):.2f}–{max(pv):.2f}.",
            "- `pca-global`: smallest Flat-BTF point that beats BTF at equal bytes: "
            + ", ".join(cross) + ".",
            f"- Raw 8-bit BTF: {raw8 / 1e6:.1f} MB."]
    c = rd_points("rd")

    def best(m, codec, rep, key=None):
        pts = [p for p in c[m, codec, rep] if key is None or key in p[0]]
        return min(pts, key=lambda p: p[2])

    for codec, key, label in (("normal-diffuse", "specular=phong", "normal-diffuse (Phong)"),
                              ("lafortune", "lobes=2", "Lafortune (2 lobes)")):
        cells = []
        for m in MODELS:
            f, b = best(m, codec, "fbtf-vdim", key), best(m, codec, "btf", key)
            cells.append(f"{cap(m)} {f[2]:.1f} vs {b[2]:.1f} ({f[1] / 1e6:.2f} MB vs "
                         f"{b[1] / 1e6:.2f} MB)")
        out.append(f"- {label}, ΔE mean Flat-BTF vs BTF: " + "; ".join(cells) + ".")
    jp = []
    for m in MODELS:
        pts = ratios_generic(c, m, "abrdf-image")
        jp.append(f"{cap(m)} " + " / ".join(fmt(x) for _, x in pts))
    out.append("- `abrdf-image` (JPEG q50 / 75 / 90 / 100) ratios at equal bytes: "
               + "; ".join(jp) + ".")
    return out


def short(codec, setting):
    """A point's setting in a few words: `lpca 32 × 8`, `tucker r_t = 16`, `pca-global k = 8`."""
    kv = parse_setting(setting)
    if codec == "lpca":
        return f"lpca {kv['clusters']} × {kv['components']}"
    if codec == "tucker":
        return f"tucker r_t = {kv['texels']}"
    if "components" in kv:
        return f"{codec} k = {kv['components']}"
    return codec


def floor(name, m):
    """Model m's floor in file `name` (codec `none`, Flat-BTF ∘ VDIM uncompressed); None if
    the file has no such row."""
    return next((float(r["value"]) for r in load(name) if r["model"] == m
                 and r["codec"] == "none" and r["metric"] == "de_mean"), None)


def words(codec, s):
    """`short` with the point's precision and transform: `lpca 32 × 16 q8 sqrt`."""
    kv = parse_setting(s)
    return f"{short(codec, s)} {kv.get('precision', 'f16')} {kv.get('transform', 'linear')}"


def rd_paper():
    """Issue 11's and 13's goals and issue 12's time goals, from rd_paper.csv."""
    rows = load("rd_paper")
    c = rd_points("rd_paper")
    order = ALPHABETICAL
    raw8 = {r["model"]: float(r["value"]) for r in rows if r["metric"] == "raw8_bytes"}
    floor = {r["model"]: float(r["value"]) for r in rows
             if r["codec"] == "none" and r["metric"] == "de_mean"}
    label = {"btf": "BTF", "fbtf-vdim": "Flat-BTF"}

    def best_at(m, ratio):
        e, codec, s, rep, b, _ = best_point({"rd_paper": c}, m, ratio, raw8)
        return f"{e:.2f} ({short(codec, s)}, {label[rep]}, 1:{raw8[m] / b:.0f})"

    out = ["| model | pca-global ratio fbtf / btf at equal bytes, k = 1, 2, 4, 8 | floor ΔE "
           "| best ΔE at ≥ 1:100 | best ΔE at ≥ 1:500 |", "| --- | --- | ---: | --- | --- |"]
    for m in order:
        r = dict(ratios("rd_paper", "pca-global", m))
        cells = ", ".join("—" if r.get(k) is None else f"{r[k]:.2f}" for k in (1, 2, 4, 8))
        out.append(f"| {cap(m)} | {cells} | {floor[m]:.2f} | {best_at(m, 100)} | "
                   f"{best_at(m, 500)} |")
    # Time: every job's seconds (the model job and one job a point).
    job = {(r["model"], r["setting"]): float(r["value"]) for r in rows
           if r["setting"].startswith("stage=job")}
    total = {m: sum(v for (mm, _), v in job.items() if mm == m) for m in order}
    points = {k: v for k, v in job.items() if "job=" in k[1]}
    slow = sorted(((v, s.split("job=")[1].removeprefix("rd_paper/"))
                   for (_, s), v in points.items() if v > 60), reverse=True)
    enc = [float(r["value"]) for r in rows if r["codec"] == "pca-global"
           and r["representation"] == "btf" and r["metric"] == "encode_seconds"]
    out += ["",
            f"- Job time: {sum(total.values()) / 60:.1f} min in all ("
            + ", ".join(f"{cap(m)} {total[m]:.0f} s" for m in order) + "); the slowest point "
            f"{max(points.values()):.1f} s; {len(slow)} of {len(points)} points above 60 s"
            + (": " + ", ".join(f"{j} {v:.1f} s" for v, j in slow[:6])
               + (" …" if len(slow) > 6 else "") if slow else "") + ".",
            f"- `pca-global` encode of the BTF, k = 1 … 32: {min(enc):.1f}–{max(enc):.1f} s."]
    return out


def rd_paper_sqrt():
    """The PCA codecs fitted to square roots (rd_paper_sqrt.csv) against rd_paper.csv's linear
    points, and Button's lpca near 1:100 (rd_paper_lpca.csv): issue 11's ratios and issue 13's
    best ΔE at ≥ 1:100, all on the same inputs."""
    rows = load("rd_paper_sqrt")
    lin, sq, lp = rd_points("rd_paper"), rd_points("rd_paper_sqrt"), rd_points("rd_paper_lpca")
    raw8 = {r["model"]: float(r["value"]) for r in rows if r["metric"] == "raw8_bytes"}
    label = {"btf": "BTF", "fbtf-vdim": "Flat-BTF"}
    fmt = lambda x: "—" if x is None else f"{x:.2f}"  # noqa: E731

    def transform(s):
        return parse_setting(s).get("transform", "linear")

    def lpca(c, m, rep):
        return next(e for s, _, e in c[m, "lpca", rep] if "components=8" in s
                    and "clusters=32" in s)

    def best(m, ratio):
        named = {"rd_paper": lin, "rd_paper_sqrt": sq, "rd_paper_lpca": lp}
        e, codec, s, rep, b, _ = best_point(named, m, ratio, raw8)
        extra = f", reduced_dims {parse_setting(s)['reduced_dims']}" if codec == "lpca" else ""
        return (f"{e:.3f} ({short(codec, s)} {transform(s)}{extra}, {label[rep]}, "
                f"1:{raw8[m] / b:.1f})")

    out = ["| model | pca-global ratio fbtf / btf, k = 1, 2, 4, 8: sqrt (linear) "
           "| lpca 32 × 8 ΔE Flat-BTF / BTF: sqrt (linear) | best ΔE at ≥ 1:100, any file |",
           "| --- | --- | --- | --- |"]
    for m in ALPHABETICAL:
        r, q = dict(ratios("rd_paper_sqrt", "pca-global", m)), dict(ratios("rd_paper",
                                                                          "pca-global", m))
        cells = ", ".join(f"{fmt(r.get(k))} ({fmt(q.get(k))})" for k in (1, 2, 4, 8))
        lpc = (f"{lpca(sq, m, 'fbtf-vdim'):.2f} / {lpca(sq, m, 'btf'):.2f} "
               f"({lpca(lin, m, 'fbtf-vdim'):.2f} / {lpca(lin, m, 'btf'):.2f})")
        out.append(f"| {cap(m)} | {cells} | {lpc} | {best(m, 100)} |")
    job = [float(r["value"]) for r in rows if r["setting"].startswith("stage=job")]
    points = [float(r["value"]) for r in rows if r["setting"].startswith("stage=job;job=")]
    enc = [float(r["value"]) for r in rows if r["codec"] == "pca-global"
           and r["representation"] == "btf" and r["metric"] == "encode_seconds"]
    out += ["",
            f"- rd_paper_sqrt job time: {sum(job) / 60:.1f} min for {len(points)} points and 4 "
            f"model jobs; the slowest point {max(points):.1f} s; `pca-global` sqrt encode of "
            f"the BTF, k = 1 … 16: {min(enc):.1f}–{max(enc):.1f} s.",
            "- rd_paper_lpca (Button, Flat-BTF), ΔE mean at 1:ratio: "
            + "; ".join(f"{short('lpca', s)} {transform(s)}, reduced_dims "
                        f"{parse_setting(s)['reduced_dims']}: {e:.3f} at 1:{raw8['button'] / b:.1f}"
                        for s, b, e in lp["button", "lpca", "fbtf-vdim"]) + "."]
    return out


def rd_paper_q8():
    """The fitted Flat-BTF (`flat_fit = 8`) with q8 factors (rd_paper_q8{,b,c}.csv: Pulli and
    Sponge, then Button and Isba) against the point-shaded f16 runs: the floor, lpca 32 × 8,
    and issue 13's best ΔE at ≥ 1:100 and ≥ 1:500 over every paper-scale file."""
    q8 = ["rd_paper_q8", "rd_paper_q8b", "rd_paper_q8c"]
    files = ["rd_paper", "rd_paper_sqrt", "rd_paper_lpca"] + q8
    curves = {f: rd_points(f) for f in files}
    raw8 = {r["model"]: float(r["value"]) for r in load("rd_paper")
            if r["metric"] == "raw8_bytes"}
    label = {"btf": "BTF", "fbtf-vdim": "Flat-BTF"}
    # The file that built each model's fitted inputs (its floor and lpca 32 × 8 f16).
    home = {m: f for f in ("rd_paper_q8", "rd_paper_q8c") for (m, _, _) in curves[f]}

    def lpca32x8(name, m):
        return next(e for s, _, e in curves[name][m, "lpca", "fbtf-vdim"]
                    if parse_setting(s)["components"] == "8"
                    and parse_setting(s)["clusters"] == "32"
                    and parse_setting(s)["precision"] == "f16")

    def best(m, ratio):
        e, codec, s, rep, b, f = best_point(curves, m, ratio, raw8)
        return f"{e:.3f} ({words(codec, s)}, {label[rep]}, 1:{raw8[m] / b:.1f}, {f})"

    out = ["| model | floor ΔE: point-shaded → fitted | lpca 32 × 8 f16 sqrt, Flat-BTF: "
           "point-shaded → fitted | best ΔE at ≥ 1:100, any file | best ΔE at ≥ 1:500, any "
           "file |", "| --- | --- | --- | --- | --- |"]
    for m in ALPHABETICAL:
        out.append(f"| {cap(m)} | {floor('rd_paper', m):.2f} → {floor(home[m], m):.2f} | "
                   f"{lpca32x8('rd_paper_sqrt', m):.3f} → {lpca32x8(home[m], m):.3f} | "
                   f"{best(m, 100)} | {best(m, 500)} |")
    out.append("")
    enc = {(r["model"], r["codec"], r["setting"], r["representation"]): float(r["value"])
           for f in q8 for r in load(f) if r["metric"] == "encode_seconds"}
    for m in ALPHABETICAL:
        pts = sorted((b, e, codec, s, rep, enc[m, codec, s, rep]) for f in q8
                     for (mm, codec, rep), curve in curves[f].items() if mm == m
                     and codec != "none" for s, b, e in curve)
        out.append(f"- {cap(m)}, ΔE mean at 1:ratio, encode seconds (fitted Flat-BTF; BTF "
                   "input marked): "
                   + "; ".join(f"{words(codec, s)}{' BTF' if rep == 'btf' else ''}: {e:.3f} "
                               f"at 1:{raw8[m] / b:.0f}, {t:.0f} s"
                               for b, e, codec, s, rep, t in pts) + ".")
    return out


def rd_paper_shading():
    """The Flat-BTF divided by the decoder's geometric term (`flat_shading = "geometric"`):
    issue 11's equal-bytes ratios at M = N (rd_paper_shading_n.csv, against its own BTF points)
    and issue 13's best ΔE at ≥ 1:100 and ≥ 1:500 with M = 1.75 N (rd_paper_shading.csv), the
    latter over every paper-scale file."""
    n_file, m_file = "rd_paper_shading_n", "rd_paper_shading"
    files = ["rd_paper", "rd_paper_sqrt", "rd_paper_lpca", "rd_paper_q8", "rd_paper_q8b",
             "rd_paper_q8c", n_file, m_file]
    curves = {f: rd_points(f) for f in files}
    raw8 = {r["model"]: float(r["value"]) for r in load("rd_paper")
            if r["metric"] == "raw8_bytes"}
    label = {"btf": "BTF", "fbtf-vdim": "Flat-BTF"}

    def best(m, ratio, named):
        e, codec, s, rep, b, f = best_point(named, m, ratio, raw8)
        return f"{e:.3f} ({words(codec, s)}, {label[rep]}, 1:{raw8[m] / b:.0f}, {f})"

    out = ["| model | floor ΔE at M = N: plain → geometric | ratio fbtf / btf at equal bytes, "
           "pca-global f16, k = 1, 2, 4, 8 (M = N, geometric) | floor ΔE at M = 1.75 N "
           "(geometric) | best ΔE at ≥ 1:100, any file | best ΔE at ≥ 1:500, any file |",
           "| --- | --- | --- | --- | --- | --- |"]
    for m in ALPHABETICAL:
        r = dict(ratios(n_file, "pca-global", m))
        cells = ", ".join("—" if r.get(k) is None else f"{r[k]:.2f}" for k in (1, 2, 4, 8))
        f0, fn, fm = (floor(f, m) for f in ("rd_paper", n_file, m_file))
        out.append(f"| {cap(m)} | {f0:.2f} → {'—' if fn is None else f'{fn:.2f}'} | "
                   f"{cells} | {'—' if fm is None else f'{fm:.2f}'} | "
                   f"{best(m, 100, curves)} | {best(m, 500, curves)} |")
    out.append("")
    enc = {(r["model"], r["codec"], r["setting"], r["representation"]): float(r["value"])
           for f in (n_file, m_file) for r in load(f) if r["metric"] == "encode_seconds"}
    for name, what in ((m_file, "M = 1.75 N, q8"), (n_file, "M = N, f16")):
        for m in ALPHABETICAL:
            pts = [(b, e, codec, s, rep) for (mm, codec, rep), curve in curves[name].items()
                   if mm == m and codec != "none" and rep == "fbtf-vdim" for s, b, e in curve]
            if not pts:
                continue
            out.append(f"- {cap(m)}, {what}, Flat-BTF ÷ G, ΔE mean at 1:ratio, encode seconds: "
                       + "; ".join(f"{short(codec, s)}: {e:.3f} at 1:{raw8[m] / b:.0f}, "
                                   f"{enc[m, codec, s, rep]:.0f} s"
                                   for b, e, codec, s, rep in sorted(pts)) + ".")
    return out


def ratios_generic(c, m, codec):
    btf = c[m, codec, "btf"]
    res = []
    for s, b, e in c[m, codec, "fbtf-vdim"]:
        e_btf = at_equal_bytes(btf, b)
        res.append((s, None if e_btf is None else e / e_btf))
    return sorted(res, key=lambda p: int(re.search(r"quality=(\d+)", p[0]).group(1)))


def jobs():
    files = [("table1.toml (M = 512)", "table1"), ("table1_flat256.toml (M = 256)",
             "table1_flat256"), ("table2.toml", "table2"), ("table3.toml", "table3"),
             ("fig10.toml", "fig10"), ("rd.toml", "rd"), ("rd_paper.toml", "rd_paper")]
    order = ALPHABETICAL
    out = ["| file | " + " | ".join(order) + " |", "| --- |" + " ---: |" * len(order)]
    for label, name in files:
        rows = load(name)
        if name == "rd":
            n = sum(1 for r in rows if r["model"] == "button" and r["metric"] == "bytes")
            label = f"rd.toml (64², {n} points a model)"
        if name == "rd_paper":
            # Its model job and every point's job (one job a point, run one after another).
            n = sum(1 for r in rows if r["model"] == "button" and r["metric"] == "bytes")
            total = {m: sum(float(r["value"]) for r in rows if r["model"] == m
                            and r["setting"].startswith("stage=job")) for m in order}
            out.append(f"| rd_paper.toml (256², {n} points a model, all jobs) | "
                       + " | ".join(f"{total[m]:.0f} s" for m in order) + " |")
            continue
        out.append(f"| {label} | "
                   + " | ".join(f"{job_seconds(rows, m):.0f} s" for m in order) + " |")
    return out


BLOCKS = {"table1": table1, "table2": table2, "table3": table3, "fig10": fig10, "rd": rd,
          "rd_paper": rd_paper, "rd_paper_sqrt": rd_paper_sqrt, "rd_paper_q8": rd_paper_q8,
          "rd_paper_shading": rd_paper_shading, "jobs": jobs}
PATTERN = re.compile(r"(<!-- BEGIN generated: (\w+) -->\n)(.*?)(<!-- END generated -->)", re.S)


def render(text):
    return PATTERN.sub(lambda m: m.group(1) + "\n".join(BLOCKS[m.group(2)]()) + "\n"
                       + m.group(4), text)


def main(argv):
    if len(argv) == 1:
        for name, f in BLOCKS.items():
            print(f"## {name}\n")
            print("\n".join(f()) + "\n")
        return 0
    mode = argv[1]
    stale = []
    for doc in DOCS:
        text = doc.read_text()
        new = render(text)
        if new != text:
            stale.append(doc)
            if mode == "--write":
                doc.write_text(new)
    if mode == "--check" and stale:
        for doc in stale:
            print(f"{doc.relative_to(ROOT)}: generated numbers differ from the CSVs "
                  "(run scripts/results_numbers.py --write)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
