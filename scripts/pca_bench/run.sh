#!/usr/bin/env bash
# PCA benchmark: faer (Rust) vs numpy/LAPACK on the same 65536 × 243 f32 matrix, same machine,
# same run. Usage: scripts/pca_bench/run.sh [OUT_DIR [texels lights k]]
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-target/pca_bench}"
texels="${2:-65536}"
lights="${3:-81}"
k="${4:-8}"
python3 -c "import numpy" 2>/dev/null || pip install numpy
cargo run --release -q -p codec-pca-view --example pca_bench -- "$out" "$texels" "$lights" "$k"
python3 scripts/pca_bench/bench.py "$out" "$k"
