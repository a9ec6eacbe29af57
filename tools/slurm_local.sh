#!/bin/bash
# The frame stages on a real Slurm: `make slurm-test` (and `make test`) runs this.
#
# Starts Debian's Slurm on this machine alone (munged, slurmctld and slurmd, with their state
# in a temporary directory and on free ports), runs the frame stages of a small dam break
# (tests/data/scenes/pipeline: 5 frames) through pipelines/scene.mk with the batch script
# pipelines/frames.sbatch, each reconstruct and export recipe a job step (pipelines/slurm.md),
# and checks that every surface and document is the same bytes as
# plain `make` gives from the same frames, and that the steps ran under slurmd. Stops the daemons
# it started, whatever happens.
#
# With MPI_BIN_DIR (the `mpi` feature's binaries, e.g. target/mpi/release), it also runs the
# simulation of the batch script on MPI ranks (`SIM_RUN=mpirun`, one rank per task of the
# allocation) and checks that its frames are the bytes of the one-process run.
#
# Usage: tools/slurm_local.sh BIN_DIR [MPI_BIN_DIR]   (BIN_DIR: the release binaries)
# Exit 0 when all holds, 1 otherwise (with what failed on stderr).
set -euo pipefail

bin=$(realpath "${1:?usage: tools/slurm_local.sh BIN_DIR [MPI_BIN_DIR]}")
mpi_bin=${2:+$(realpath "$2")}
repo=$(realpath "$(dirname "$0")/..")
data=$repo/tests/data/scenes
work=$(mktemp -d /tmp/floodsph-slurm.XXXXXX)
started_munged=""

fail() { echo "slurm-test: $*" >&2; exit 1; }

stop() {
  local pids=""
  for pidfile in "$work"/run/slurmd.pid "$work"/run/slurmctld.pid; do
    [ -f "$pidfile" ] && pids="$pids $(cat "$pidfile")"
  done
  [ -n "$started_munged" ] && pids="$pids $(pgrep -x munged || true)"
  for pid in $pids; do kill "$pid" 2>/dev/null || true; done
  # slurmctld saves its state on the way out: let it finish before its directory goes.
  for _ in $(seq 100); do
    alive=""
    for pid in $pids; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ -z "$alive" ] && break
    sleep 0.1
  done
  rm -rf "$work"
}
trap stop EXIT

for tool in munged slurmctld slurmd sbatch srun sinfo; do
  command -v "$tool" >/dev/null || fail "$tool not found (Debian packages slurm-wlm and munge)"
done

# munge: the daemon Slurm authenticates with, on its default socket (the package made the key).
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  [ -f /etc/munge/munge.key ] || fail "no /etc/munge/munge.key (reinstall the munge package)"
  munged --force 2>/dev/null
  started_munged=1
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
  munge -n | unmunge >/dev/null || fail "munged did not start"
fi

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
mkdir -p "$work"/{state,spool,log,run}
cpus=$(nproc)
cat > "$work/slurm.conf" <<EOF
ClusterName=floodsph-local
SlurmctldHost=localhost
SlurmUser=$(id -un)
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -i || fail "slurmctld did not start ($(tail -n 3 "$work/log/slurmctld.log" 2>/dev/null))"
slurmd -N localhost || fail "slurmd did not start ($(tail -n 3 "$work/log/slurmd.log" 2>/dev/null))"
# The node registers within a second here; a loaded CI machine gets 30.
for _ in $(seq 300); do
  [ "$(sinfo -h -o %t 2>/dev/null)" = "idle" ] && break
  sleep 0.1
done
[ "$(sinfo -h -o %t)" = "idle" ] || fail "the node is not idle: $(sinfo -h 2>&1)"

# The scene, simulated once; two copies of its frames and grid (mtimes kept, so Make does not
# simulate again), one for plain make and one for Slurm.
scene=$work/scene
mkdir -p "$scene"
cp "$data/pipeline/tank_dam.toml" "$data/pipeline/grid.mk" "$data/validation/small_tank.obj" "$scene/"
cd "$scene"
export SOURCE_DATE_EPOCH=1767225600
stages=(make --no-print-directory -f "$repo/pipelines/scene.mk" "BIN=$bin" SCENE=tank_dam.toml
  MESH=small_tank.obj GRID_PARAMS=grid.mk)
"${stages[@]}" OUT=local -s frames >/dev/null 2>&1 || fail "simulate failed"
cp -a local slurm
frames=$(ls local/frames/frame_*.parquet | wc -l)

"${stages[@]}" OUT=local -s -j "$cpus" dae >/dev/null 2>&1 || fail "plain make of the frame stages failed"
start=$(date +%s.%N)
# The documented batch script, one CPU per task: the steps run single-threaded, plain make's
# with every core, and the bytes must not care.
sbatch --wait --quiet -N 1 --ntasks="$cpus" --cpus-per-task=1 -o "$work/job.log" \
  "$repo/pipelines/frames.sbatch" "$repo/pipelines/scene.mk" "BIN=$bin" SCENE=tank_dam.toml \
  MESH=small_tank.obj GRID_PARAMS=grid.mk OUT=slurm dae \
  || fail "the batch job failed: $(tail -n 5 "$work/job.log")"
wall=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')

# Each recipe a job step: slurmd logs one launch per step.
steps=$(grep -c 'launch task StepId=' "$work/log/slurmd.log" || true)
[ "$steps" -eq $((2 * frames)) ] || fail "$steps job steps for $frames frames (expected $((2 * frames)): a reconstruct and an export each)"
for stage in surfaces dae; do
  [ "$(ls local/$stage | wc -l)" -eq "$frames" ] || fail "plain make left $(ls local/$stage | wc -l) files in $stage"
  for f in local/$stage/*; do
    cmp -s "$f" "slurm/$stage/$(basename "$f")" || fail "slurm/$stage/$(basename "$f") differs from plain make's"
  done
  [ -f "slurm/$stage/.complete" ] || fail "slurm/$stage not stamped complete"
done
mpi=""
if [ -n "$mpi_bin" ]; then
  # The simulation of the batch script on the allocation's tasks, one MPI rank each (Open MPI
  # refuses root without the two variables, which sbatch passes on with the environment).
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 RAYON_NUM_THREADS=1 \
    sbatch --wait --quiet -N 1 --ntasks=2 --cpus-per-task=1 -o "$work/mpi.log" \
    "$repo/pipelines/frames.sbatch" "$repo/pipelines/scene.mk" "BIN=$mpi_bin" SIM_RUN=mpirun \
    SCENE=tank_dam.toml MESH=small_tank.obj GRID_PARAMS=grid.mk OUT=mpi frames \
    || fail "the MPI batch job failed: $(tail -n 5 "$work/mpi.log")"
  grep -q "2 ranks (slabs" "$work/mpi.log" || fail "the batch simulation did not run on 2 ranks: $(tail -n 3 "$work/mpi.log")"
  for f in local/frames/frame_*.parquet; do
    cmp -s "$f" "mpi/frames/$(basename "$f")" || fail "mpi/frames/$(basename "$f") differs from the one-process run's"
  done
  mpi="; the batch simulation on 2 MPI ranks (mpirun in the allocation) wrote the one-process frames"
fi
echo "slurm-test: $frames frames as $steps job steps in one sbatch allocation on localhost ($cpus CPUs, $wall s): every surface and document the same bytes as plain make$mpi"
