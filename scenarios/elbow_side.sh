#!/usr/bin/env bash
# Whole-arm avoidance on random reaches with an obstacle beside the upper arm or forearm,
# away from the hand's path (issue 14): generates COUNT scenes
# (framework/sim/examples/elbow_side.rs), runs `humotion sim` with its defaults on each,
# and counts the runs with no link collision and the hand within 5 mm of the goal.
#
# Usage: scenarios/elbow_side.sh [COUNT] [BIN]   (default 200, target/release/humotion)
set -euo pipefail
cd "$(dirname "$0")/.."
count=${1:-200}
bin=${2:-target/release/humotion}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo run --release -q -p humotion-sim --example elbow_side -- "$count" "$work/scenes" >&2
value() { awk -F' = ' -v k="$1" '$1 == k { print $2 }' "$2"; }
good=0 collided=0 missed=0 errors=0
for file in "$work"/scenes/*.toml; do
  name=$(basename "$file" .toml)
  out="$work/$name"
  "$bin" sim "$file" --out "$out" >"$out.log" 2>"$out.err" || true
  s="$out/summary.toml"
  if [[ ! -f $s ]]; then
    errors=$((errors + 1))
    echo "$name: error: $(tr '\n' ' ' < "$out.err" | cut -c1-200)"
    continue
  fi
  error=$(value final_position_error_m "$s")
  if [[ $(value collided "$s") == true ]]; then
    collided=$((collided + 1))
    echo "$name: link collision, min link clearance $(value min_clearance_m "$s") m"
  elif awk -v e="$error" 'BEGIN { exit !(e > 0.005) }'; then
    missed=$((missed + 1))
    echo "$name: hand $error m from the goal"
  else
    good=$((good + 1))
  fi
done
echo "scenes: $count; clear with the hand within 5 mm: $good ($(awk -v g="$good" -v n="$count" 'BEGIN { printf "%.1f", 100 * g / n }') %); link collisions: $collided; hand off the goal: $missed; no run: $errors"
