#!/bin/sh
# Re-draw docs/hitting/*.png — the equivalents of thesis Figs. 4.20-4.30 — from
# fresh `dfc run` traces of the five hitting scenarios (seed 1, noise on), and
# docs/hitting.svg, the architecture drawn from the file (needs Graphviz's `dot`).
# Usage: docs/hitting/figures.sh   (from anywhere; a few seconds after the build)
set -eu
cd "$(dirname "$0")/../.."
cargo build --release --quiet
dfc=target/release/dfc
out=docs/hitting
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

for s in success reflect reactivate deviate multi; do
  "$dfc" run architectures/hitting.toml --world plane --scenario "$s" --seed 1 \
    --out "$tmp/$s.mcap" >/dev/null 2>&1
done

# plot SCENARIO FIGURE CHANNELS [EXTRA ARGS]
plot() {
  s=$1 f=$2 c=$3
  shift 3
  "$dfc" plot "$tmp/$s.mcap" --out "$out/$f.png" --channels "$c" --width 900 --panel-height 170 "$@"
}

# The ball (truth) and the racket in the plane, and the hitting point.
trajectory='world.truth.ball.x,world.truth.ball.y,ball.x_hp,racket.x_eef,racket.y_eef'
# Fig. 4.21's panels: reachability, time-to-impact and t_thr, the four higher-level
# intention nodes, the three end-effector components.
variables='ball.b_reachable,ball.b_tim,stroke.t_thr,mtb.int,mhf.int,mhb.int,mtbl.int,racket.phi_eef'
higher='task,mtb.*,mtbl.*,mhf.*,mhb.*'
perception='ball.b_reachable,perception'
unperturbed="--against $tmp/success.mcap"

plot success fig4_20_success_trajectory "$trajectory"
plot success fig4_21_success_variables "$variables"
plot success fig4_21_success_higher "$higher"
plot success fig4_21_success_perception "$perception"
plot reflect fig4_22_reflect_trajectory "$trajectory" $unperturbed
plot reflect fig4_23_reflect_variables "$variables"
plot reactivate fig4_24_reactivate_trajectory "$trajectory" $unperturbed
plot reactivate fig4_25_reactivate_variables "$variables"
plot deviate fig4_26_deviate_trajectory "$trajectory" $unperturbed
plot deviate fig4_27_deviate_variables "$variables"
plot deviate fig4_28_deviate_perception "$perception"
plot multi fig4_29_multi_trajectory "$trajectory" $unperturbed
plot multi fig4_30_multi_variables "$variables"
if command -v dot >/dev/null; then
  "$dfc" graph architectures/hitting.toml | dot -Tsvg > docs/hitting.svg
fi
echo "figures: $out/fig4_*.png"
