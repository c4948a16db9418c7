#!/usr/bin/env bash
# pca-global's randomized SVD against scikit-learn's randomized_svd on the same matrix, same
# machine, same run (issue 12 item 1): the Rust example writes the matrix and our model, then
# bench.py runs sklearn and compares time and relative Frobenius error.
# Usage: scripts/randomized_svd/run.sh [OUT_DIR [VIEWS LIGHTS ROWS COLS [K]]] [--exact]
# (default target/randomized_svd, 81 81 64 64, K = 16; X.npy is texels × 19683 f32: 322 MB at
# 64², 1.3 GB at 128²).
set -euo pipefail
cd "$(dirname "$0")/../.."
flags=()
pos=()
for a in "$@"; do
  if [[ "$a" == --* ]]; then flags+=("$a"); else pos+=("$a"); fi
done
out="${pos[0]:-target/randomized_svd}"
shape=("${pos[@]:1:4}")
[[ ${#shape[@]} -eq 4 ]] || shape=(81 81 64 64)
k="${pos[5]:-16}"
python3 -c "import sklearn, threadpoolctl" 2>/dev/null || pip install scikit-learn
cargo run --release -q -p codec-pca-global --example randomized_svd_anchor -- "${shape[@]}" "$k" "$out"
python3 scripts/randomized_svd/bench.py "$out" "${flags[@]}"
