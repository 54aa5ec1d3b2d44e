#!/bin/sh
# Re-draw docs/catching/*.png — the equivalents of thesis Figs. 3.12-3.29 — from
# fresh `dfc run` traces of the four catching scenarios (seed 1, noise on).
# Usage: docs/catching/figures.sh   (from anywhere; takes a few seconds after the build)
set -eu
cd "$(dirname "$0")/../.."
cargo build --release --quiet
dfc=target/release/dfc
out=docs/catching
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

for s in success reflect reactivate deviate; do
  "$dfc" run architectures/catching.toml --world catching --scenario "$s" --seed 1 \
    --out "$tmp/$s.mcap" >/dev/null 2>&1
done

# plot SCENARIO FIGURE CHANNELS [EXTRA ARGS]
plot() {
  s=$1 f=$2 c=$3
  shift 3
  "$dfc" plot "$tmp/$s.mcap" --out "$out/$f.png" --channels "$c" --width 900 --panel-height 170 "$@"
}

trajectory='arm.x,ball.catch_point,mm.timing.x_target,world.ball.z'
# The perturbed runs' trajectories are drawn over the unperturbed one (dashed).
unperturbed="--against $tmp/success.mcap"

perception='ball.catchable,perception'
higher='task,mtc.*,mtb.*,interrupt'
module='mm.up.*,mm.move.*,mm.fix.*'

# 3.5.1 a successful catch (Figs. 3.12-3.17)
plot success fig3_12_success_trajectory "$trajectory"
plot success fig3_13_success_perception "$perception"
plot success fig3_14_success_higher "$higher"
plot success fig3_15_success_update 'mm.up.*,mm.timing.x_init'
plot success fig3_16_success_move 'mm.move.*,mm.timing.x'
plot success fig3_17_success_fix 'mm.fix.*,mm.post'
# 3.5.2 the catch aborted after a reflection (Figs. 3.18-3.21)
plot reflect fig3_18_reflect_trajectory "$trajectory" $unperturbed
plot reflect fig3_19_reflect_perception "$perception"
plot reflect fig3_20_reflect_higher "$higher"
plot reflect fig3_21_reflect_module "$module"
# 3.5.3 a catching sequence reactivated (Figs. 3.22-3.25)
plot reactivate fig3_22_reactivate_trajectory "$trajectory" $unperturbed
plot reactivate fig3_23_reactivate_perception "$perception"
plot reactivate fig3_24_reactivate_higher "$higher"
plot reactivate fig3_25_reactivate_module "$module"
# 3.5.4 the catch point deviated (Figs. 3.26-3.29)
plot deviate fig3_26_deviate_trajectory "$trajectory" $unperturbed
plot deviate fig3_27_deviate_perception "$perception"
plot deviate fig3_28_deviate_higher "$higher"
plot deviate fig3_29_deviate_module "$module"
echo "figures: $out/fig3_*.png"
