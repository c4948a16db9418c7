#!/usr/bin/env python3
"""scikit-learn side of the randomized-SVD anchor of pca-global (issue 12 item 1).

Loads X.npy (texels x views*lights*3, float32) and our model (mean.npy, basis.npy,
weights.npy, rust.txt) written by the Rust example
codecs/pca-global/examples/randomized_svd_anchor.rs, then, in the same run on the same
machine: centres X (column means, float32) and runs
sklearn.utils.extmath.randomized_svd(Xc, k, n_oversamples=p, n_iter=q, random_state=0) with
our k, p, q (power_iteration_normalizer "QR", as ours, and sklearn's default "auto"), best of 3.
Prints the seconds and the relative Frobenius error ||Xc - U S Vt||_F / ||Xc||_F of sklearn and
||Xc - W B||_F / ||Xc||_F of ours (W, B: our weights and components, Xc centred by our mean),
both computed here in float64 over row blocks, and the exact truncated-SVD optimum when
--exact is given (LAPACK, slow).

Ours is timed by the Rust example (fit only: mean, range finder, power iterations, SVD of B,
projection weights); sklearn's seconds are randomized_svd alone and centring + randomized_svd.

usage: bench.py [DIR] [--exact]      (run.sh builds DIR first)
"""
import sys
import time

import numpy as np
import sklearn
from sklearn.utils.extmath import randomized_svd
from threadpoolctl import threadpool_info


def best_of(n, f):
    best, out, runs = float("inf"), None, []
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        runs.append(time.perf_counter() - t)
        best = min(best, runs[-1])
    return best, out, runs


def rel_error(xc, recon_rows, block=2048):
    """||xc - recon||_F / ||xc||_F in float64, recon_rows(a, b) giving rows a..b."""
    num = den = 0.0
    for a in range(0, xc.shape[0], block):
        b = min(a + block, xc.shape[0])
        x = xc[a:b].astype(np.float64)
        r = recon_rows(a, b).astype(np.float64)
        num += float(np.sum((x - r) ** 2))
        den += float(np.sum(x ** 2))
    return (num / den) ** 0.5


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    d = args[0] if args else "target/randomized_svd"
    x = np.load(f"{d}/X.npy")
    k, p, q, rust_best, *rust_runs = open(f"{d}/rust.txt").read().split()
    k, p, q, rust_best = int(k), int(p), int(q), float(rust_best)
    mean = np.load(f"{d}/mean.npy")[0]
    basis = np.load(f"{d}/basis.npy")
    weights = np.load(f"{d}/weights.npy")
    blas = ", ".join(f"{i['internal_api']} {i.get('version')} {i['num_threads']} threads" for i in threadpool_info())
    print(f"sklearn {sklearn.__version__}, numpy {np.__version__} ({blas})")
    print(f"X {x.shape[0]} x {x.shape[1]} {x.dtype}, k {k}, n_oversamples {p}, n_iter {q}")

    def centre():
        return x - x.mean(axis=0)

    t_centre, xc, _ = best_of(3, centre)
    results = {}
    for norm in ["QR", "auto"]:
        t, (u, s, vt), runs = best_of(
            3,
            lambda: randomized_svd(
                xc, k, n_oversamples=p, n_iter=q, power_iteration_normalizer=norm, random_state=0
            ),
        )
        us = u * s
        err = rel_error(xc, lambda a, b: us[a:b] @ vt)
        results[norm] = (t, err)
        print(
            f"sklearn randomized_svd (normalizer {norm}): best of 3 {t:.3f} s "
            f"(+ centring {t_centre:.3f} s = {t + t_centre:.3f} s; runs {', '.join(f'{r:.3f}' for r in runs)}), "
            f"rel. Frobenius error {err:.6e}"
        )
    xo = x - mean
    ours = rel_error(xo, lambda a, b: weights[a:b] @ basis)
    print(
        f"ours (pca-global fit, Rust): best of 3 {rust_best:.3f} s (runs {', '.join(f'{float(r):.3f}' for r in rust_runs)}), "
        f"rel. Frobenius error {ours:.6e}"
    )
    t_qr, e_qr = results["QR"]
    print(
        f"ours / sklearn (QR, with centring): time {rust_best / (t_qr + t_centre):.2f}, "
        f"error {ours / e_qr:.4f}"
    )
    if "--exact" in sys.argv:
        t, s_all, _ = best_of(1, lambda: np.linalg.svd(xc.astype(np.float64), compute_uv=False))
        tail = float(np.sum(s_all[k:] ** 2)) / float(np.sum(s_all ** 2))
        print(f"exact truncated SVD (LAPACK f64, {t:.1f} s): rel. Frobenius error {tail ** 0.5:.6e}")


if __name__ == "__main__":
    main()
