#!/usr/bin/env bash
# The paper's sampling-density experiment (section 4.1, Fig. 1; Tables 3 and 4, fPC column):
# for each obstacle class and number of via-point samples, plan 1000 random scenes with the
# fPC plugin and report failure rate, planning time, final error and median mean jerk.
#
# Usage: scenarios/evaluate.sh [COUNT] [BASIS]   (default 1000 scenes, embedded basis)
# Needs a release build: cargo build --release
set -euo pipefail
cd "$(dirname "$0")/.."
count=${1:-1000}
basis=${2:-}
bin=target/release/humotion
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| class | samples | failed | failure rate | mean plan time | median plan time | mean final error | median mean jerk |"
echo "|---|---|---|---|---|---|---|---|"
for class in 1 2 3 4; do
  for samples in 10 100 1000 10000; do
    "$bin" scenes --class "$class" --count "$count" --seed 1 --samples "$samples" --out "$work/scenes.toml" >/dev/null
    if [[ -n "$basis" ]]; then
      sed -i "s|^seed = 1$|seed = 1\nbasis = \"$(realpath "$basis")\"|" "$work/scenes.toml"
    fi
    "$bin" batch "$work/scenes.toml" --out "$work/out" >/dev/null
    summary="$work/out/summary.csv"
    median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
    median_time=$(awk -F, 'NR > 1 && $2 == "ok" { print $3 }' "$summary" | median)
    median_jerk=$(awk -F, 'NR > 1 && $2 == "ok" { print $7 }' "$summary" | median)
    awk -F, -v class="$class" -v samples="$samples" -v mt="$median_time" -v mj="$median_jerk" 'NR > 1 {
        n++
        if ($2 == "ok") { ok++; sum += $3; err += $4 } else { failed++ }
      } END {
        printf "| %d | %d | %d / %d | %.1f %% | %.1f µs | %.1f µs | %.2e m | %.3f m/s³ |\n",
          class, samples, failed, n, 100 * failed / n, sum / ok, mt, err / ok, mj
      }' "$summary"
  done
done
