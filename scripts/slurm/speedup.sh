#!/bin/bash
# Shard speed-up on the local SLURM cluster (scripts/slurm/local-cluster.sh): an rd file
# (default scripts/slurm/speedup.toml, 32²; scripts/slurm/speedup_paper.toml is paper scale)
# as an array of N = 1, 2, 3 tasks, each --threads 1, then merge; prints the seconds from
# submission until no task is queued. Needs a release build of experiments.
#   scripts/slurm/speedup.sh [FILE.toml]
# SPEEDUP_SHARDS="3" runs only those counts; sbatch's own environment passes through
# (SBATCH_MEM_PER_NODE=10G is --mem=10G: paper scale needs it, see README.md here).
cd "$(dirname "$0")/../.."
toml="${1:-scripts/slurm/speedup.toml}"
export EXPERIMENTS_BIN="${EXPERIMENTS_BIN:-$PWD/target/release/experiments}"
for n in ${SPEEDUP_SHARDS:-1 2 3}; do
  out=${TMPDIR:-/tmp}/flatbtf-speedup/out$n; rm -rf $out ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n; mkdir -p ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n
  start=$(date +%s.%N)
  id=$(sbatch --parsable --array=0-$((n-1)) -o ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n/%A_%a.out scripts/slurm/sweep.sbatch "$toml" $out --threads 1)
  while [ -n "$(squeue -h -j $id -o %i 2>/dev/null)" ]; do sleep 0.2; done
  mid=$(date +%s.%N)
  $EXPERIMENTS_BIN merge "$toml" --out $out > /dev/null 2>&1 || echo "merge $n failed"
  end=$(date +%s.%N)
  rm -rf $out/.*.jobs/inputs   # the cached model inputs (GBs at paper scale); rows and CSVs stay
  echo "shards=$n array_s=$(awk "BEGIN {print $mid - $start}") merge_s=$(awk "BEGIN {print $end - $mid}")"
done
