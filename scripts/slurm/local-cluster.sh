#!/bin/bash
# A one-node Slurm cluster on this machine, a campaign run on it as a job array,
# and the check that it gives what the single-machine run gives (docs/campaign.md).
#
#   scripts/slurm/local-cluster.sh [CONTROLLER] [SEQUENCES] [SHARDS] [INCLINATIONS]
#
#   CONTROLLER    architecture file or --scripted (default tests/arch/plane_follow.toml)
#   SEQUENCES     per inclination (default 40)
#   SHARDS        array tasks per inclination (default 4)
#   INCLINATIONS  e.g. "5 10" (default)
# Environment: SEED (1), MAX_SECONDS (600), EXTRA (more dfc campaign arguments),
# DFC (a dfc binary; default: cargo build --release), WORK (default /tmp/dfc-slurm).
#
# Steps: install Debian's slurm-wlm and munge if missing (as root), start munged,
# slurmctld and slurmd with the configuration of /work/shared/reference/slurm.md
# (no systemd, no cgroups), run each inclination once on this machine
# (`dfc campaign`, all cores) and once as an array of SHARDS tasks plus a merge
# step depending on it, compare the two summaries and result files (identical,
# or the script fails), and stop the daemons it started. Needs root.
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
CONTROLLER=${1:-tests/arch/plane_follow.toml}
SEQUENCES=${2:-40}
SHARDS=${3:-4}
INCLINATIONS=${4:-"5 10"}
SEED=${SEED:-1}
MAX_SECONDS=${MAX_SECONDS:-600}
EXTRA=${EXTRA:-}
WORK=${WORK:-/tmp/dfc-slurm}
cd "$root"

say() { printf '== %s\n' "$*"; }

if [ "$(id -u)" != 0 ]; then
  echo "local-cluster.sh starts slurmctld, slurmd and munged: run it as root" >&2
  exit 2
fi
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
  say "installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge > /dev/null
fi

if [ -z "${DFC:-}" ]; then
  say "building dfc (release)"
  cargo build --release --quiet --bin dfc
  DFC=$root/target/release/dfc
fi
[ "${CONTROLLER#--}" = "$CONTROLLER" ] && CONTROLLER=$(realpath "$CONTROLLER")

rm -rf "$WORK"
mkdir -p "$WORK/state" "$WORK/spool"
host=$(hostname)
conf=$WORK/slurm.conf
cat > "$conf" << EOF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/ctld.log
SlurmdLogFile=$WORK/d.log
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$conf

munge_pid=
stop_daemons() {
  say "stopping the daemons"
  for f in "$WORK/slurmd.pid" "$WORK/slurmctld.pid"; do
    if [ -s "$f" ]; then kill "$(cat "$f")" 2> /dev/null || true; fi
  done
  if [ -n "$munge_pid" ]; then kill "$munge_pid" 2> /dev/null || true; fi
}
trap stop_daemons EXIT

say "starting munged, slurmctld, slurmd"
if [ ! -e /etc/munge/munge.key ]; then
  mungekey -c
  chown munge:munge /etc/munge/munge.key
  chmod 400 /etc/munge/munge.key
fi
mkdir -p /run/munge && chown munge:munge /run/munge
if [ -s /run/munge/munged.pid ] && kill -0 "$(cat /run/munge/munged.pid)" 2> /dev/null; then
  echo "munged already runs (pid $(cat /run/munge/munged.pid)); using it"
else
  su -s /bin/sh munge -c munged
  munge_pid=$(cat /run/munge/munged.pid)
fi
slurmctld -f "$conf"
slurmd -f "$conf"
for _ in $(seq 60); do
  if sinfo -h -o %t 2> /dev/null | grep -qE '^(idle|mix|alloc)'; then break; fi
  sleep 1
done
sinfo

fail=0
for incl in $INCLINATIONS; do
  dir=$WORK/incl$incl
  mkdir -p "$dir"
  say "$incl°: single machine, $SEQUENCES sequences"
  t0=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$DFC" campaign $CONTROLLER --inclination "$incl" --sequences "$SEQUENCES" --seed "$SEED" \
    --max-seconds "$MAX_SECONDS" --out "$dir/single.jsonl" $EXTRA > "$dir/single.txt"
  t1=$(date +%s.%N)
  cat "$dir/single.txt"
  say "$incl°: Slurm array of $SHARDS shards + merge"
  read -r array merge < <(DFC=$DFC "$root/scripts/slurm/submit.sh" "$SHARDS" "$dir/slurm" \
    "$CONTROLLER" "$incl" "$SEQUENCES" "$SEED" "$MAX_SECONDS" "$EXTRA")
  echo "array job $array, merge job $merge (afterok:$array)"
  while squeue -h -j "$array,$merge" 2> /dev/null | grep -q .; do sleep 1; done
  t2=$(date +%s.%N)
  state=$(sacct -n -X -j "$merge" -o State 2> /dev/null | head -1 | tr -d ' ' || true)
  if [ ! -s "$dir/slurm/summary.txt" ]; then
    echo "the merge step wrote no summary (state: ${state:-unknown}); logs in $dir/slurm" >&2
    fail=1
    continue
  fi
  cat "$dir/slurm/summary.txt"
  awk -v a="$t0" -v b="$t1" -v c="$t2" \
    'BEGIN { printf "wall: single machine %.1f s, Slurm array + merge %.1f s\n", b - a, c - b }'
  if cmp -s "$dir/single.txt" "$dir/slurm/summary.txt" \
    && cmp -s "$dir/single.jsonl" "$dir/slurm/merged.jsonl"; then
    say "$incl°: identical (summary and every result line)"
  else
    say "$incl°: DIFFERENT"
    diff "$dir/single.txt" "$dir/slurm/summary.txt" || true
    fail=1
  fi
done
exit $fail
