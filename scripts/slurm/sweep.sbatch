#!/usr/bin/env bash
# One shard of a sharded experiment sweep per SLURM array task. See README.md here.
#
#   sbatch --array=0-$((N-1)) scripts/slurm/sweep.sbatch EXPERIMENT.toml OUT_DIR [run arguments...]
#   ... later, once every task finished:
#   experiments merge EXPERIMENT.toml --out OUT_DIR
#
# Array task I of N runs
#   $EXPERIMENTS_BIN run EXPERIMENT.toml --out OUT_DIR --shard I/N [run arguments...]
# where N is the array's task count. The array must be 0-based with step 1 (--array=0-7,
# optionally with a %limit: --array=0-7%2), so that the task ids are exactly the shards 0..N-1.
# Submitted without --array, the job runs the whole sweep as shard 0/1.
#
# EXPERIMENTS_BIN (exported to the job, as sbatch exports the submitting environment by
# default) names the binary; without it: `experiments` on PATH, else target/release/experiments,
# else target/debug/experiments under the submit directory ($SLURM_SUBMIT_DIR). Relative
# EXPERIMENT.toml and OUT_DIR paths are relative to the submit directory, where the job runs.
#
# Pass --threads T among the run arguments to match --cpus-per-task (default 1 here).
# Paper-scale models (256², ubo81 × ubo81) need about 10 GB a task: sbatch --mem=10G (README.md).
#SBATCH --job-name=flatbtf-sweep
#SBATCH --output=slurm-%x-%A_%a.out
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ "$#" -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 EXPERIMENT.toml OUT_DIR [run arguments...]" >&2
  exit 2
fi
experiment="$1"
out="$2"
shift 2

submit_dir="${SLURM_SUBMIT_DIR:-$PWD}"
cd "$submit_dir"

bin="${EXPERIMENTS_BIN:-}"
if [ -z "$bin" ]; then
  if command -v experiments >/dev/null 2>&1; then
    bin=experiments
  elif [ -x "$submit_dir/target/release/experiments" ]; then
    bin="$submit_dir/target/release/experiments"
  elif [ -x "$submit_dir/target/debug/experiments" ]; then
    bin="$submit_dir/target/debug/experiments"
  else
    echo "sweep.sbatch: no experiments binary: set EXPERIMENTS_BIN, put experiments on PATH," \
      "or build it (cargo build --release -p experiments) under $submit_dir" >&2
    exit 2
  fi
fi

if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  id="$SLURM_ARRAY_TASK_ID"
  count="${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset (SLURM older than 18.08?)}"
  if [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ] || [ "${SLURM_ARRAY_TASK_MAX:-}" != $((count - 1)) ] ||
    [ "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ]; then
    echo "sweep.sbatch: the array must be 0-(N-1) with step 1 (got min=${SLURM_ARRAY_TASK_MIN:-?}" \
      "max=${SLURM_ARRAY_TASK_MAX:-?} step=${SLURM_ARRAY_TASK_STEP:-?} count=$count):" \
      "task ids must be the shards 0..N-1" >&2
    exit 2
  fi
else
  id=0
  count=1
fi

echo "sweep.sbatch: job ${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-?}}${SLURM_ARRAY_TASK_ID:+_$SLURM_ARRAY_TASK_ID} on $(hostname -s): $bin run $experiment --out $out --shard $id/$count $*" >&2
exec "$bin" run "$experiment" --out "$out" --shard "$id/$count" "$@"
