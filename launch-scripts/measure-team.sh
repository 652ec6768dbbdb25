#!/usr/bin/env bash
# Measures team.sh: for each team size, R lockstep episodes of the default scenario.
#
#   [POLICY=greedy|hybrid-q] ./launch-scripts/measure-team.sh [R] [SIZES...]
#                                                  (default: R=5, sizes 3 8 16, hybrid-q)
#
# Prints, per size, the median over R runs of: the wall time of the whole team.sh run
# after the build (process start-up, episode and shutdown), the world-server's own episode
# wall time, and lockstep ticks per second (ticks / episode wall time). Seeds 1..R.
# Needs python3 for the JSON summaries.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="${1:-5}"
shift || true
sizes=("$@")
[[ ${#sizes[@]} -gt 0 ]] || sizes=(3 8 16)

die() {
  echo "measure-team.sh: $*" >&2
  exit 2
}
# A whole number within [min, max] (no leading sign; at most 4 digits, so no overflow).
in_range() { [[ "$2" =~ ^0*([0-9]{1,4})$ ]] && ((10#${BASH_REMATCH[1]} >= $3 && 10#${BASH_REMATCH[1]} <= $4)) ||
  die "$1: '$2' is outside the allowed range [$3, $4]"; }
in_range R "$runs" 1 1000
for n in "${sizes[@]}"; do in_range SIZE "$n" 1 32; done
case "${POLICY:-hybrid-q}" in hybrid-q | greedy | cbba) ;; *) die "POLICY: '${POLICY}' is not hybrid-q, greedy or cbba" ;; esac

# The same build as the README's and team.sh's, so that team.sh rebuilds nothing.
(cd "$here" && cargo build --release --quiet)
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

printf '%-6s %-8s %-14s %-16s %-14s %-10s\n' robots runs team.sh_wall_s episode_wall_s ticks_per_s sim_time_s
for n in "${sizes[@]}"; do
  for seed in $(seq 1 "$runs"); do
    start=$(date +%s.%N)
    "$here/launch-scripts/team.sh" "$n" --seed "$seed" --policy "${POLICY:-hybrid-q}" \
      >"$tmp/$n-$seed.json" 2>"$tmp/$n-$seed.err" ||
      die "team.sh $n --seed $seed failed (exit $?): $(tail -n 1 "$tmp/$n-$seed.err")"
    end=$(date +%s.%N)
    echo "$start $end" >"$tmp/$n-$seed.time"
  done
  python3 - "$tmp" "$n" "$runs" <<'PY'
import json, statistics, sys
tmp, n, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
walls, episodes, rates, sims = [], [], [], []
for seed in range(1, runs + 1):
    s = json.load(open(f"{tmp}/{n}-{seed}.json"))
    assert s["completed"], f"team {n} seed {seed} did not complete"
    start, end = map(float, open(f"{tmp}/{n}-{seed}.time").read().split())
    walls.append(end - start)
    episodes.append(s["wall_time_s"])
    rates.append(s["ticks"] / s["wall_time_s"])
    sims.append(s["sim_time_s"])
m = statistics.median
print(f"{n:<6} {runs:<8} {m(walls):<14.3f} {m(episodes):<16.3f} {m(rates):<14.0f} {m(sims):<10.1f}")
PY
done
