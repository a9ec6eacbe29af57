#!/bin/bash
#SBATCH --job-name=floodsph
#SBATCH --output=floodsph-%j.log
# A scene through the whole pipeline on a Slurm cluster, each frame's reconstruct and export a
# job step of their own (pipelines/slurm.md). From the repository root, on a file system every
# node sees, after `make build`:
#
#   sbatch --ntasks=16 --cpus-per-task=2 pipelines/frames.sbatch pipelines/city.mk [VAR=value ...]
#
# The simulation runs first, in the batch step; then Make keeps one frame stage per task running
# (`-j` the allocation's tasks), each an `srun --exact` step of one task on its CPUs, with as many
# threads. VAR=value pairs go to Make (OUT=..., BIN=..., a target other than dae as the last).
set -euo pipefail
pipeline=${1:?usage: sbatch [options] pipelines/frames.sbatch PIPELINE.mk [VAR=value ...] [TARGET]}
shift
cpus=${SLURM_CPUS_PER_TASK:-1}
target=dae
if [ $# -gt 0 ] && [[ ${!#} != *=* ]]; then
  target=${!#}
  set -- "${@:1:$#-1}"
fi
make --no-print-directory -f "$pipeline" "$@" frames
make --no-print-directory -f "$pipeline" "$@" -j "${SLURM_NTASKS:-1}" \
  RUN="srun --exact -N1 -n1 -c $cpus env RAYON_NUM_THREADS=$cpus" "$target"
