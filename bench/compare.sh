#!/usr/bin/env bash
# Runs rockdem's benchmark scenes beside the peer DEM codes in one go, on the same inputs, and prints one
# markdown table of particle-steps/s with the ratios (docs/performance.md explains the method).
#
#   bench/compare.sh [--base REV] [--skip-peers] [--skip-tests] [--repeat N]
#
# --base REV   also build REV (default: the commit before the performance work) in a scratch worktree and time
#              the virtual tests (3D and 2D UCS of calib/examples/table2.toml) on both builds
# --skip-peers run only ours (the peers need: apt-get install -y lammps liggghts yade openmpi-bin)
# --all-peers  also LIGGGHTS and YADE on S1 (the goals compare S1 with LAMMPS, S2 with YADE and LAMMPS)
# --repeat N   run each throughput measurement N times and keep the median (default 3: on these machines one
#              run of the same binary varies by 10-20% within minutes)
#
# Needs ../shared/bench (the shared scenes and the peers' scripts) beside the repository, or BENCH_SHARED set.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${BENCH_SHARED:-$here/../shared/bench}
base=0dafe93
peers=1 tests=1 repeat=3 all=0
while [ $# -gt 0 ]; do
  case $1 in
    --base) base=$2; shift 2 ;;
    --skip-peers) peers=0; shift ;;
    --skip-tests) tests=0; shift ;;
    --all-peers) all=1; shift ;;
    --repeat) repeat=$2; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
common=$shared/peers/common
[ -f "$common/s1_settled.txt" ] || { echo "no shared scenes at $shared (set BENCH_SHARED)" >&2; exit 2; }
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT

cd "$here"
cargo build --release --example bench -p rockdem >&2
cargo build --release -p rockdem-calib --bin calibrate >&2
bench=$here/target/release/examples/bench

# The median of N runs of a command that prints particle_steps_per_s=... or "particle_steps_per_s":...
median() {
  local runs=()
  for _ in $(seq "$repeat"); do
    runs+=("$("$@" 2>/dev/null | grep -o 'particle_steps_per_s[=":]*[0-9.e+-]*' | tail -1 | grep -o '[0-9.e+-]*$')")
  done
  printf '%s\n' "${runs[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'
}

ours() { median "$bench" --scene "$1" --input "$common/$2" --steps "$3" --threads "$4" --sort --json; }
peer() { median "$shared/peers/run.sh" "$1" "$2" "$3"; }

declare -A r
for t in 1 2; do
  r[ours_s1_$t]=$(ours s1 s1_settled.txt 5000 "$t")
  r[ours_s2_$t]=$(ours s2 s2_cyl_typed.txt 10000 "$t")
  if [ "$peers" = 1 ]; then
    r[lammps_s1_$t]=$(peer lammps s1 "$t")
    if [ "$all" = 1 ]; then
      r[liggghts_s1_$t]=$(peer liggghts s1 "$t")
      r[yade_s1_$t]=$(peer yade s1 "$t")
    fi
    r[yade_s2_$t]=$(peer yade s2 "$t")
    r[lammps_s2_$t]=$(peer lammps s2 "$t")
  fi
  if [ -d "$shared/roofline" ]; then
    [ -d "$out/roofline" ] || cp -r "$shared/roofline" "$out/roofline"
    cargo build --release --quiet --manifest-path "$out/roofline/Cargo.toml" >&2
    r[roofline_s1_$t]=$(median "$out/roofline/target/release/roofline" "$common/s1_settled.txt" 5000 "$t")
  fi
done

ratio() { python3 -c "a,b='$1','$2'; print(f'{float(a)/float(b):.2f}' if a and b else '-')"; }
echo "| scene | code | 1 thread | 2 threads | ours / this (1 / 2 threads) |"
echo "|---|---|---|---|---|"
for s in s1 s2; do
  for c in ours lammps liggghts yade roofline; do
    a=${r[${c}_${s}_1]:-} b=${r[${c}_${s}_2]:-}
    [ -z "$a$b" ] && continue
    rel="-"
    [ "$c" != ours ] && rel="$(ratio "${r[ours_${s}_1]}" "$a") / $(ratio "${r[ours_${s}_2]}" "$b")"
    echo "| $s | $c | $a | $b | $rel |"
  done
done
hot=$("$bench" --scene s1 --input "$common/s1_settled.txt" --steps 1 --warmup 0 --json | grep -o '"hot_loops":"[a-z0-9]*"' | cut -d'"' -f4)
echo
echo "Ours ran the $hot copy of its hot loops (rockdem::cpu; the base commit's build has only the baseline one)."

if [ "$tests" = 1 ]; then
  # Virtual tests: the same calibrate command on this build and on the base commit's.
  git worktree add --detach "$out/base" "$base" >/dev/null 2>&1
  (cd "$out/base" && cargo build --release -p rockdem-calib --bin calibrate >&2)
  echo
  echo "| virtual test | seeds | base $base [s] | this [s] | speed-up | steps base / this | speed-up per step | E base / this [GPa] | UCS base / this [MPa] |"
  echo "|---|---|---|---|---|---|---|---|---|"
  # 3D: the shipped seed; 2D: eight seeds, since one 300-ball specimen's UCS moves by 10-20% with any change
  # of rounding (a different specimen comes out of genesis), and only the means can agree within 1%.
  for dim in 3 2; do
    seeds=1; [ $dim = 2 ] && seeds="1 2 3 4 5 6 7 8"
    for build in base this; do
      bin=$here/target/release/calibrate; [ $build = base ] && bin=$out/base/target/release/calibrate
      for seed in $seeds; do
        sed "s/^seed = .*/seed = $seed/" "$here/calib/examples/table2.toml" > "$out/micro_$seed.toml"
        start=$(date +%s.%N)
        "$bin" measure ucs --micro "$out/micro_$seed.toml" --dim $dim --threads 2 --json > "$out/ucs_${dim}_${build}_$seed.json"
        end=$(date +%s.%N)
        echo "$start $end" > "$out/time_${dim}_${build}_$seed"
      done
    done
    python3 - "$out" "$dim" "$base" $seeds <<'EOF'
import json, statistics, sys
out, dim, base, *seeds = sys.argv[1:]
def load(b):
    runs = []
    for s in seeds:
        j = json.load(open(f"{out}/ucs_{dim}_{b}_{s}.json"))
        t0, t1 = map(float, open(f"{out}/time_{dim}_{b}_{s}").read().split())
        runs.append((j["young_modulus_pa"] / 1e9, j["ucs_pa"] / 1e6, t1 - t0, j["steps"]))
    return runs
def show(values):
    m = statistics.mean(values)
    if len(values) < 2:
        return f"{m:.4f}"
    return f"{m:.3f} +- {statistics.stdev(values) / len(values) ** 0.5:.3f}"
a, b = load("base"), load("this")
ta, tb = sum(r[2] for r in a), sum(r[2] for r in b)
# Genesis and the test stop on what the specimen does, so the two builds need not take the same steps (a
# change of genesis, or of rounding, makes another specimen): the time per step, averaged over each build's own
# mix of genesis and test steps, tells more of the kernel's share than the time alone.
na, nb = sum(r[3] for r in a), sum(r[3] for r in b)
col = lambda runs, k: [r[k] for r in runs]
print(f"| {dim}D UCS, table2.toml | {len(seeds)} | {ta:.1f} | {tb:.1f} | {ta / tb:.2f}x | {na:,} / {nb:,} | "
      f"{(ta / na) / (tb / nb):.2f}x | {show(col(a, 0))} / {show(col(b, 0))} | {show(col(a, 1))} / {show(col(b, 1))} |")
EOF
  done
  git worktree remove --force "$out/base"
fi
