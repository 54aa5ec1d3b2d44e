#!/bin/bash
# Submit a dfc campaign to Slurm: an array of M shards, then the merge step that
# depends on the whole array (afterok: it runs only if every shard succeeded).
#
#   scripts/slurm/submit.sh M OUTDIR CONTROLLER INCLINATION SEQUENCES SEED [MAX_SECONDS] [EXTRA]
#
# Prints the two job ids ("ARRAY_ID MERGE_ID"). DFC (the binary) is taken from the
# environment, default `dfc` on PATH. Needs sbatch (SLURM_CONF if not the default).
set -euo pipefail
if [ $# -lt 6 ]; then
  sed -n '2,10p' "$0" >&2
  exit 2
fi
M=$1 OUTDIR=$2 CONTROLLER=$3 INCLINATION=$4 SEQUENCES=$5 SEED=$6
MAX_SECONDS=${7:-600} EXTRA=${8:-}
DFC=${DFC:-dfc}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUTDIR"
export DFC CONTROLLER INCLINATION SEQUENCES SEED MAX_SECONDS OUTDIR EXTRA M
array=$(sbatch --parsable --array="0-$((M - 1))" --export=ALL \
  --output="$OUTDIR/campaign-%A_%a.out" "$here/campaign.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --export=ALL \
  --output="$OUTDIR/merge-%j.out" "$here/merge.sbatch")
merge=${merge%%;*}
echo "$array $merge"
