#!/bin/bash
# The merge step after a campaign array (submitted with --dependency=afterok:ARRAY_JOB_ID
# by scripts/slurm/submit.sh): joins $OUTDIR/shard-*-of-$M.jsonl into
# $OUTDIR/merged.jsonl, draws the histograms into $OUTDIR/figures and writes the
# summary (the two lines the unsplit run prints) to $OUTDIR/summary.txt.
#SBATCH --job-name=dfc-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=dfc-merge-%j.out
set -euo pipefail

DFC=${DFC:-dfc}
OUTDIR=${OUTDIR:-${SLURM_SUBMIT_DIR:-.}}
M=${M:?set M, the number of shards}

shards=()
for ((k = 0; k < M; k++)); do shards+=("$OUTDIR/shard-$k-of-$M.jsonl"); done
"$DFC" campaign merge "${shards[@]}" --out "$OUTDIR/merged.jsonl" \
  --figures "$OUTDIR/figures" > "$OUTDIR/summary.txt"
cat "$OUTDIR/summary.txt"
