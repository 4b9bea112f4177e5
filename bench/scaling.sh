#!/usr/bin/env bash
# Time per step and peak memory against ball count (issue 8's scaling and memory figures), on the bench's
# bonded FCC block (parallel bonds plus the linear contacts of touching balls; it needs no settling, so a
# million balls build in seconds):
#
#   bench/scaling.sh [OUT_DIR]
#
# Runs 1e3 to 1e6 balls at one thread (about 2e7 ball-steps each, at least 20 steps), and 1e5 balls at two
# threads; writes OUT_DIR/scaling.json (every run's bench report), OUT_DIR/scaling.svg (log-log time per step
# against balls, with the fitted exponent) and prints the fit, the two-thread speed-up at 1e5 balls and the
# bytes per ball (with its share of bonds and contacts) from a line fitted through peak RSS against balls.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$here/target/scaling}
mkdir -p "$out"
cd "$here"
cargo build --release --example bench -p rockdem >&2
bench=$here/target/release/examples/bench
runs=()
for n in 1000 3000 10000 30000 100000 300000 1000000; do
  steps=$(( 20000000 / n )); [ $steps -lt 20 ] && steps=20
  echo "bonded block, $n balls, $steps steps, 1 thread" >&2
  runs+=("$("$bench" --scene bonded --balls $n --steps $steps --threads 1 --json)")
done
echo "bonded block, 100000 balls, 200 steps, 2 threads" >&2
runs+=("$("$bench" --scene bonded --balls 100000 --steps 200 --threads 2 --json)")
printf '%s\n' "${runs[@]}" > "$out/scaling.json"
python3 "$here/bench/scaling_plot.py" "$out/scaling.json" "$out/scaling.svg"
