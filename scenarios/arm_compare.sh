#!/usr/bin/env bash
# The paper's arm experiments (section 4.4, Tables 5 and 6): the five daily-living tasks with
# four obstacle variants each, planned by the fPC planner and by the DMP, executed by the
# simulated human arm under the computed-torque controller. Prints one row per run and the
# medians: reference jerk (Table 5), arm jerk in translation, orientation and joints
# (Table 6), final hand errors, and link collisions.
#
# Usage: scenarios/arm_compare.sh [BIN]   (default target/release/humotion; cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/humotion}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
value() { awk -F' = ' -v k="$1" '$1 == k { print $2 }' "$2"; }
median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
echo "| scenario | planner | status | plan goal error (m) | arm final error (m) | tracking RMS (m) | ref jerk (m/s³, rad/s³) | arm jerk (m/s³, rad/s³) | joint jerk (rad/s³) | min link clearance (m) | collided |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for file in scenarios/daily_living/*.toml; do
  name=$(basename "$file" .toml)
  for planner in fpc dmp; do
    config="$work/$name-$planner.toml"
    if [[ $planner == fpc ]]; then
      cp "$file" "$config"
    else
      sed -e 's/^plugin = "fpc"/plugin = "dmp"/' "$file" > "$config"
    fi
    out="$work/$name-$planner"
    # Exit 1 with a summary is a run that did not do what was asked (a joint past its
    # limit, a collision, ...): measured and listed with its status. No summary: no run.
    "$bin" sim "$config" --out "$out" >"$out.log" 2>"$out.err" || true
    s="$out/summary.toml"
    if [[ ! -f $s ]]; then
      echo "| $name | $planner | error: $(tr '\n' ' ' < "$out.err" | cut -c1-80) |"
      continue
    fi
    status=$(value status "$s" | tr -d '"')
    [[ $status == ok ]] || status="failed: $(grep '^  - ' "$out.log" | sed 's/^  - //' | paste -sd ';' | cut -c1-90 || true)"
    printf "| %s | %s | %s | %.2e | %.2e | %.2e | %.3f, %.3f | %.3f, %.3f | %.3f | %.4f | %s |\n" "$name" "$planner" "$status" \
      "$(value plan_final_error_m "$s")" "$(value final_position_error_m "$s")" "$(value tracking_rms_position_m "$s")" \
      "$(value reference_jerk_translation_m_s3 "$s")" "$(value reference_jerk_orientation_rad_s3 "$s")" \
      "$(value mean_jerk_translation_m_s3 "$s")" "$(value mean_jerk_orientation_rad_s3 "$s")" \
      "$(value mean_jerk_joints_rad_s3 "$s")" "$(value min_clearance_m "$s")" "$(value collided "$s")"
    echo "$planner $(value plan_final_error_m "$s") $(value reference_jerk_translation_m_s3 "$s") $(value reference_jerk_orientation_rad_s3 "$s") $(value mean_jerk_translation_m_s3 "$s") $(value mean_jerk_orientation_rad_s3 "$s") $(value mean_jerk_joints_rad_s3 "$s") $(value collided "$s") $(value status "$s" | tr -d '"') $(value max_limit_excursion_rad "$s")" >> "$work/all"
  done
done
echo
echo "| planner | runs | runs ok | median plan goal error (m) | median ref jerk (m/s³, rad/s³) | median arm jerk (m/s³, rad/s³) | median joint jerk (rad/s³) | runs with a link collision | largest joint-limit excursion (rad) |"
echo "|---|---|---|---|---|---|---|---|---|"
for planner in fpc dmp; do
  col() { awk -v p="$planner" -v c="$1" '$1 == p { print $c }' "$work/all" | median; }
  runs=$(awk -v p="$planner" '$1 == p' "$work/all" | wc -l)
  collided=$(awk -v p="$planner" '$1 == p && $8 == "true"' "$work/all" | wc -l)
  ok=$(awk -v p="$planner" '$1 == p && $9 == "ok"' "$work/all" | wc -l)
  excursion=$(awk -v p="$planner" '$1 == p { print $10 }' "$work/all" | sort -g | tail -1)
  printf "| %s | %d | %d | %.2e | %.3f, %.3f | %.3f, %.3f | %.3f | %d | %.4f |\n" "$planner" "$runs" "$ok" "$(col 2)" "$(col 3)" "$(col 4)" "$(col 5)" "$(col 6)" "$(col 7)" "$collided" "$excursion"
done
