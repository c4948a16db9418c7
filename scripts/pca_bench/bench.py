#!/usr/bin/env python3
"""numpy/LAPACK side of the PCA benchmark (see codecs/pca-view/examples/pca_bench.rs).

Loads X.npy written by the Rust example, times (best of 3) the same computation:
mean removal + Gram Xc^T Xc + np.linalg.eigh (top k) + projection Xc V_k, in float32 (as the
Rust side stores X) and in float64; also np.linalg.svd(Xc, full_matrices=False) as a second
reference. Prints seconds and the relative difference of the leading eigenvalues against the
Rust ones (eig_rust.txt) and against the float64 SVD.

usage: bench.py DIR [k]
"""
import sys
import time

import numpy as np


def best_of(n, f):
    best, out = float("inf"), None
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def eigh_pca(x, k):
    mu = x.mean(axis=0)
    xc = x - mu
    g = xc.T @ xc
    w, v = np.linalg.eigh(g)
    w, v = w[::-1], v[:, ::-1]
    weights = xc @ v[:, :k]
    return w, weights


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "target/pca_bench"
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    x = np.load(f"{d}/X.npy")
    rust = np.loadtxt(f"{d}/eig_rust.txt")
    n, m = x.shape
    print(f"numpy {np.__version__}, X {n} x {m} {x.dtype}, k {k}")
    t32, (w32, _) = best_of(3, lambda: eigh_pca(x, k))
    x64 = x.astype(np.float64)
    t64, (w64, _) = best_of(3, lambda: eigh_pca(x64, k))
    xc64 = x64 - x64.mean(axis=0)
    tsvd, s = best_of(1, lambda: np.linalg.svd(xc64, full_matrices=False)[1])
    xc32 = x - x.mean(axis=0)
    tsvd32, s32 = best_of(1, lambda: np.linalg.svd(xc32, full_matrices=False)[1])
    ref = s.astype(np.float64) ** 2

    def rel(a, top=k):
        return np.max(np.abs(a[:top] - ref[:top]) / ref[:top])

    print(f"numpy f32 mean+Gram+eigh+projection: {t32:.4f} s  (max rel. diff. of top {k} eigenvalues vs f64 SVD {rel(w32):.2e})")
    print(f"numpy f64 mean+Gram+eigh+projection: {t64:.4f} s  ({rel(w64):.2e})")
    print(f"numpy f64 svd(Xc, full_matrices=False): {tsvd:.4f} s  (the reference)")
    print(f"numpy f32 svd(Xc, full_matrices=False): {tsvd32:.4f} s  ({rel(s32.astype(np.float64) ** 2):.2e})")
    print(f"rust eigenvalues: max rel. diff. of top {k} vs f64 SVD {rel(rust):.2e}, vs numpy f32 eigh {np.max(np.abs(rust[:k] - w32[:k]) / np.abs(w32[:k])):.2e}")
    print(f"leading eigenvalues  rust {rust[0]:.9e}  numpy-f32 {w32[0]:.9e}  numpy-f64 {w64[0]:.9e}  svd^2 {ref[0]:.9e}")


if __name__ == "__main__":
    main()
