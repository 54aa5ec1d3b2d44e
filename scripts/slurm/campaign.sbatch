#!/bin/bash
# One shard of a dfc campaign per array task (docs/campaign.md, "Slurm").
#
#   sbatch --array=0-$((M-1)) --export=ALL,DFC=...,CONTROLLER=...,INCLINATION=5,SEQUENCES=1000,SEED=1,OUTDIR=... \
#          scripts/slurm/campaign.sbatch
#
# Task K of M runs `dfc campaign --shard K/M` into $OUTDIR/shard-K-of-M.jsonl; a task
# that is requeued (node failure, preemption) finds its file and continues it with
# --resume. Slurm's SIGTERM at a time limit leaves the file resumable too.
# scripts/slurm/submit.sh submits the array and the merge step after it.
#
# Environment (with --export):
#   DFC          the dfc binary (default: dfc on PATH)
#   CONTROLLER   an architecture file, or --scripted
#   INCLINATION  degrees (default 5)
#   SEQUENCES    sequences in the whole campaign (default 1000)
#   SEED         campaign seed (default 1)
#   MAX_SECONDS  per-sequence cap, simulated s (default 600)
#   OUTDIR       where the shard files go (default: the submit directory)
#   EXTRA        more dfc campaign arguments (e.g. "--world-file my/plane.toml")
#SBATCH --job-name=dfc-campaign
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=dfc-campaign-%A_%a.out
set -euo pipefail

DFC=${DFC:-dfc}
CONTROLLER=${CONTROLLER:?set CONTROLLER to an architecture file or --scripted}
INCLINATION=${INCLINATION:-5}
SEQUENCES=${SEQUENCES:-1000}
SEED=${SEED:-1}
MAX_SECONDS=${MAX_SECONDS:-600}
OUTDIR=${OUTDIR:-${SLURM_SUBMIT_DIR:-.}}

K=${SLURM_ARRAY_TASK_ID:?not an array task}
M=${SLURM_ARRAY_TASK_COUNT:-$((SLURM_ARRAY_TASK_MAX + 1))}
out="$OUTDIR/shard-$K-of-$M.jsonl"
resume=()
if [ -e "$out" ]; then resume=(--resume); fi

# shellcheck disable=SC2086  # EXTRA is a list of arguments
exec "$DFC" campaign $CONTROLLER --inclination "$INCLINATION" --sequences "$SEQUENCES" \
  --seed "$SEED" --max-seconds "$MAX_SECONDS" --shard "$K/$M" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$out" "${resume[@]}" ${EXTRA:-}
