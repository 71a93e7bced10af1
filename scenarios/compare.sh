#!/usr/bin/env bash
# Side by side, the paper's Tables 3 and 4: both planners on the four obstacle classes
# (1000 random scenes each, clearance 0.2 m). fPC with 1000 samples on the published basis
# (or the embedded one when the file is missing); the DMP with its defaults, and two
# variants that separate the causes of its jerk: the field gain of Ginesi's reference code
# (λ = 1) and Gaussian instead of mollifier basis functions.
#
# Usage: scenarios/compare.sh [COUNT] [BASIS]   (needs: cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
count=${1:-1000}
basis=${2:-../shared/data/fPC_dataset.mat}
bin=target/release/humotion
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
clearance=0.2
# name|plugin|extra parameter lines (separated by ';'), added to [planner.params]
variants=(
  "fpc|fpc|"
  "dmp|dmp|"
  "dmp, λ = 1|dmp|lambda = 1.0"
  "dmp, Gaussians|dmp|basis = \"gaussian\""
)
median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
echo "| class | planner | failed | enters clearance | touches obstacle | final error (mean ± sd) | median mean jerk | median plan time |"
echo "|---|---|---|---|---|---|---|---|"
for class in 1 2 3 4; do
  "$bin" scenes --class "$class" --count "$count" --seed 1 --samples 1000 --clearance "$clearance" --out "$work/fpc.toml" >/dev/null
  if [[ -f "$basis" ]]; then
    sed -i "s|^seed = 1$|seed = 1\nbasis = \"$(realpath "$basis")\"|" "$work/fpc.toml"
  fi
  for index in "${!variants[@]}"; do
    IFS='|' read -r name plugin extra <<<"${variants[$index]}"
    config="$work/$index.toml"
    if [[ $plugin == fpc ]]; then
      cp "$work/fpc.toml" "$config"
    else
      sed -e 's/^plugin = "fpc"/plugin = "dmp"/' "$work/fpc.toml" | awk -v extra="$extra" '{ print } /^\[planner.params\]$/ && extra != "" {
          n = split(extra, lines, ";"); for (i = 1; i <= n; i++) print lines[i] }' > "$config"
    fi
    # Each planner writes its own samples, so that planning times compare like for like.
    "$bin" batch "$config" --out "$work/$index" --form samples >/dev/null
    summary="$work/$index/summary.csv"
    jerk=$(awk -F, 'NR > 1 && $2 == "ok" { print $7 }' "$summary" | median)
    time=$(awk -F, 'NR > 1 && $2 == "ok" { print $3 }' "$summary" | median)
    awk -F, -v class="$class" -v planner="$name" -v c="$clearance" -v jerk="$jerk" -v time="$time" 'NR > 1 {
        n++
        if ($2 != "ok") { failed++; next }
        ok++; e = $4; sum += e; sq += e * e
        if ($6 < c - 1e-6) inside++
        if ($6 <= 0) touch++
      } END {
        mean = sum / ok; sd = sqrt(sq / ok - mean * mean)
        printf "| %d | %s | %.1f %% | %.1f %% | %.1f %% | %.2e ± %.2e m | %.3f m/s³ | %.1f µs |\n",
          class, planner, 100 * failed / n, 100 * inside / n, 100 * touch / n, mean, sd, jerk, time
      }' "$summary"
  done
done
