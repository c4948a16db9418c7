#!/bin/bash
# Shard speed-up on the local SLURM cluster (scripts/slurm/local-cluster.sh): the rd file
# speedup.toml as an array of N = 1, 2, 3 tasks, each --threads 1, then merge; prints the
# seconds from submission until no task is queued. Needs a release build of experiments.
cd "$(dirname "$0")/../.."
export EXPERIMENTS_BIN="${EXPERIMENTS_BIN:-$PWD/target/release/experiments}"
for n in 1 2 3; do
  out=${TMPDIR:-/tmp}/flatbtf-speedup/out$n; rm -rf $out ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n; mkdir -p ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n
  start=$(date +%s.%N)
  id=$(sbatch --parsable --array=0-$((n-1)) -o ${TMPDIR:-/tmp}/flatbtf-speedup/logs$n/%A_%a.out scripts/slurm/sweep.sbatch scripts/slurm/speedup.toml $out --threads 1)
  while [ -n "$(squeue -h -j $id -o %i 2>/dev/null)" ]; do sleep 0.2; done
  mid=$(date +%s.%N)
  $EXPERIMENTS_BIN merge scripts/slurm/speedup.toml --out $out > /dev/null 2>&1 || echo "merge $n failed"
  end=$(date +%s.%N)
  echo "shards=$n array_s=$(awk "BEGIN {print $mid - $start}") merge_s=$(awk "BEGIN {print $end - $mid}")"
done
