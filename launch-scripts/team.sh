#!/usr/bin/env bash
# Runs one foraging episode as a team of processes: one world-server and N robot-agents.
#
#   ./launch-scripts/team.sh N [--seed S] [--scenario FILE] [--policy NAME]
#                              [--realtime [--speedup X]] [--namespace NS] [--summary-file F]
#
# It builds the workspace (release; `cargo build --release`, as the README does, so that a
# build made by hand is reused), starts the world-server and N robot-agent processes
# in their own iceoryx2 namespace, waits, prints the JSON summary and exits 0 only if the
# episode completed. Without --scenario it uses scenarios/default.toml with the default
# team for N robots (about two thirds P2, the rest S/P1); with --scenario, the file's
# robots are used and N must match them. Every child is ended by pid on exit, on Ctrl-C
# and on failure, and the namespace's shared-memory files are removed.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
  exit "${1:-2}"
}

die() {
  echo "team.sh: $*" >&2
  exit 2
}

[[ $# -ge 1 ]] || usage 2
case "$1" in -h | --help) usage 0 ;; esac
team_size="$1"
shift
[[ "$team_size" =~ ^[0-9]+$ ]] && ((team_size >= 1 && team_size <= 32)) ||
  die "N must be a number of robots within 1..32 (got '$team_size')"

seed=""
scenario=""
policy="hybrid-q"
realtime=()
namespace="team-$$"
summary_file=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seed) [[ $# -ge 2 ]] || die "--seed needs a value"; seed="$2"; shift 2 ;;
    --scenario) [[ $# -ge 2 ]] || die "--scenario needs a file"; scenario="$2"; shift 2 ;;
    --policy) [[ $# -ge 2 ]] || die "--policy needs a name"; policy="$2"; shift 2 ;;
    --realtime) realtime+=(--realtime); shift ;;
    --speedup) [[ $# -ge 2 ]] || die "--speedup needs a value"; realtime+=(--speedup "$2"); shift 2 ;;
    --namespace) [[ $# -ge 2 ]] || die "--namespace needs a value"; namespace="$2"; shift 2 ;;
    --summary-file) [[ $# -ge 2 ]] || die "--summary-file needs a path"; summary_file="$2"; shift 2 ;;
    -h | --help) usage 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
done
[[ -z "$seed" || "$seed" =~ ^[0-9]+$ ]] || die "--seed must be a non-negative integer (got '$seed')"
[[ -z "$scenario" || -f "$scenario" ]] || die "--scenario: no such file '$scenario'"
[[ "$namespace" =~ ^[A-Za-z0-9_-]{1,48}$ ]] ||
  die "--namespace may only hold letters, digits, '-' and '_' (at most 48)"

echo "team.sh: building (release)..." >&2
# Exactly the README's build: the same packages, hence the same features, so that nothing
# is rebuilt after it (building only `-p world-server -p robot-agent` unifies features
# differently and rebuilds both binaries).
(cd "$here" && cargo build --release --quiet) || die "build failed"
bin="${CARGO_TARGET_DIR:-$here/target}/release"
"$bin/robot-agent" --id 0 --policy "$policy" --check || die "--policy: see the error above"

world_args=(--namespace "$namespace" "${realtime[@]}")
[[ -n "$seed" ]] && world_args+=(--seed "$seed")
if [[ -n "$scenario" ]]; then
  world_args+=(--scenario "$scenario" --expect-robots "$team_size")
else
  world_args+=(--scenario "$here/scenarios/default.toml" --team-size "$team_size")
fi
[[ -n "$summary_file" ]] && world_args+=(--summary-file "$summary_file")

pids=()
summary="$(mktemp)"

# Waits up to 2 s for every child to be gone.
wait_for_children() {
  for _ in $(seq 1 40); do
    local alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    ((alive)) || return 0
    sleep 0.05
  done
}

cleanup() {
  trap - EXIT INT TERM
  # Robots leave by themselves once the episode is over; give them a moment, then
  # SIGTERM (they shut down cleanly), then SIGKILL whatever is left.
  wait_for_children
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  wait_for_children
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  # Every process of the namespace is gone: its iceoryx2 files can go too (protocol knows
  # where they are).
  "$bin/world-server" --namespace "$namespace" --remove-namespace-files || true
  rm -f "$summary"
}
trap cleanup EXIT
interrupted=0
# On Ctrl-C or SIGTERM: stop the episode, but still print what the world-server reports.
trap 'interrupted=1' INT TERM

"$bin/world-server" "${world_args[@]}" >"$summary" &
world_pid=$!
pids+=("$world_pid")
for ((id = 0; id < team_size; id++)); do
  "$bin/robot-agent" --id "$id" --namespace "$namespace" --policy "$policy" &
  pids+=("$!")
done

set +e
wait "$world_pid"
status=$?
if ((interrupted)); then
  echo "team.sh: interrupted; stopping the team" >&2
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  wait "$world_pid"
  status=130
fi
set -e
cat "$summary"
if ((status == 0)); then
  echo "team.sh: episode completed" >&2
else
  echo "team.sh: episode did not complete (world-server exit $status)" >&2
fi
exit "$status"
