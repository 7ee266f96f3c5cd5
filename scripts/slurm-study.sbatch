#!/usr/bin/env bash
# A pivotal study as a Slurm job array: task I of N runs `pivotal run CONFIG
# --out OUT --shard I/N` (subjects I, I+N, I+2N, ... in config order), and a
# job without an array task id (the merge job) runs the same command without
# --shard: every subject a shard finished is skipped as unchanged, and the
# study's index.html and run.json are written from every subject's run.json.
#
#   job=$(sbatch --parsable --array=1-8 scripts/slurm-study.sbatch study.json /shared/out/study 8)
#   sbatch --dependency=afterany:$job scripts/slurm-study.sbatch study.json /shared/out/study
#
# N (the third argument) defaults to the array's highest task id; give it when
# you submit only some tasks again (e.g. --array=3,7 of 8). OUT must be a
# folder every node sees (a shared file system). PIVOTAL names the program
# (default: pivotal on PATH). Each task uses its allocated CPUs for its subjects
# (--jobs). Exit code: pivotal run's (0 complete, 1 a check failed, 2 bad input).
#SBATCH --job-name=pivotal-study
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=pivotal-study-%A_%a.out
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "usage: sbatch --array=1-N slurm-study.sbatch CONFIG OUT [N]  (the merge job: without --array)" >&2
  exit 2
fi
config=$1
out=$2
pivotal=${PIVOTAL:-pivotal}
jobs=${SLURM_CPUS_PER_TASK:-1}
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  shards=${3:-${SLURM_ARRAY_TASK_MAX:?not a job array: give N}}
  exec "$pivotal" run "$config" --out "$out" --shard "$SLURM_ARRAY_TASK_ID/$shards" --jobs "$jobs"
fi
exec "$pivotal" run "$config" --out "$out" --jobs "$jobs"
