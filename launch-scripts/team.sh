#!/usr/bin/env bash
# Runs one foraging episode as a team of processes: one world-server and N robot-agents.
#
#   ./launch-scripts/team.sh N [--seed S] [--scenario FILE] [--policy NAME]
#                              [--realtime [--speedup X]] [--namespace NS] [--summary-file F]
#                              [--switch-goal TICK:GOAL] [--profile DIR] [--record FILE]
#                              [--view [--view-port P]]
#                              [--respawn never|on-failure] [--max-restarts K]
#                              [--restart-world [--snapshot-every T]] [--link-faults SPEC]
#                              [--consensus MODE] [--noise-sigma M] [--robot-noise-sigma M]
#                              [--miss-probability P] [--role-misread-probability P]
#
# It builds the workspace (release; `cargo build --release`, as the README does, so that a
# build made by hand is reused), checks every flag and the scenario before it starts any
# process (`robot-agent --check`, `world-server --check`: bad input exits 2, the error as
# the last line, nothing started and no shared memory), starts the world-server and N
# robot-agent processes in their own iceoryx2 namespace, waits, prints the JSON summary
# and exits 0 only if the episode completed. Without --scenario it uses
# scenarios/default.toml with the default team for N robots (about two thirds P2, the rest
# S/P1); with --scenario, the file's robots are used and N must match them. Every child is
# ended by pid on exit, on Ctrl-C and on failure, and the namespace's shared-memory files
# are removed. With --profile DIR every process records its spans and latencies, and at
# the end DIR holds trace.json (open it in https://ui.perfetto.dev), latency.csv and
# latency.md (`forage-lab profile DIR` merges them). The team runs under `supervisor`:
# a robot that fails is restarted (--respawn, default on-failure, at most --max-restarts
# times, default 3, with doubling backoff) and rejoins; with --restart-world a failed
# world-server resumes from its last snapshot (every --snapshot-every ticks, default 100).
# --link-faults SPEC makes the links lossy (docs/RELIABILITY.md). The perception-noise
# flags and --consensus (none, filter, leader; default leader) go to every robot-agent.
# --record FILE records the episode (every sensation, command and team message, streamed);
# `forage-lab replay FILE` checks it tick for tick, `forage-lab view FILE --out DIR` shows it.
# --view serves the field live on 127.0.0.1 (best with --realtime; the URL is printed): a
# read-only viewer process that nobody waits for; it ends with the team.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  sed -n '2,34p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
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
# The protocol's team sizes (protocol::limits::MAX_ROBOTS); world-server checks it again.
[[ "$team_size" =~ ^[0-9]+$ ]] || die "N: '$team_size' is not a whole number of robots in [1, 32]"
[[ "$team_size" =~ ^0*([0-9]{1,3})$ ]] && ((10#${BASH_REMATCH[1]} >= 1 && 10#${BASH_REMATCH[1]} <= 32)) ||
  die "N: $team_size is outside the allowed range [1, 32]"
team_size=$((10#${BASH_REMATCH[1]}))

seed=""
scenario=""
policy="hybrid-q"
realtime=()
namespace="team-$$"
summary_file=""
switch_goal=()
profile=""
record=""
view=0
view_port=0
link_faults=""
supervisor_args=()
robot_flags=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seed) [[ $# -ge 2 ]] || die "--seed needs a value"; seed="$2"; shift 2 ;;
    --scenario) [[ $# -ge 2 ]] || die "--scenario needs a file"; scenario="$2"; shift 2 ;;
    --policy) [[ $# -ge 2 ]] || die "--policy needs a name"; policy="$2"; shift 2 ;;
    --realtime) realtime+=(--realtime); shift ;;
    --speedup) [[ $# -ge 2 ]] || die "--speedup needs a value"; realtime+=(--speedup "$2"); shift 2 ;;
    --namespace) [[ $# -ge 2 ]] || die "--namespace needs a value"; namespace="$2"; shift 2 ;;
    --summary-file) [[ $# -ge 2 ]] || die "--summary-file needs a path"; summary_file="$2"; shift 2 ;;
    # The world announces a team goal switch (GOAL: time or energy) ahead of tick TICK.
    --switch-goal) [[ $# -ge 2 ]] || die "--switch-goal needs TICK:GOAL"; switch_goal=(--switch-goal "$2"); shift 2 ;;
    --profile)
      [[ $# -ge 2 && -n "$2" ]] || die "--profile needs a directory"
      profile="$2"; shift 2 ;;
    --respawn) [[ $# -ge 2 ]] || die "--respawn needs never or on-failure"; supervisor_args+=(--respawn "$2"); shift 2 ;;
    --max-restarts) [[ $# -ge 2 ]] || die "--max-restarts needs a count"; supervisor_args+=(--max-restarts "$2"); shift 2 ;;
    --restart-world) supervisor_args+=(--restart-world); shift ;;
    --snapshot-every) [[ $# -ge 2 ]] || die "--snapshot-every needs a number of ticks"; supervisor_args+=(--snapshot-every "$2"); shift 2 ;;
    --link-faults) [[ $# -ge 2 ]] || die "--link-faults needs a spec"; link_faults="$2"; shift 2 ;;
    --record)
      [[ $# -ge 2 && -n "$2" ]] || die "--record needs a file"
      record="$2"; shift 2 ;;
    --view) view=1; shift ;;
    --view-port)
      [[ $# -ge 2 ]] || die "--view-port needs a port"
      [[ "$2" =~ ^[0-9]{1,5}$ ]] && ((10#$2 <= 65535)) || die "--view-port: '$2' is not a port in [0, 65535]"
      view_port="$((10#$2))"; shift 2 ;;
    # The robots' own flags; robot-agent --check checks their values below.
    --consensus | --noise-sigma | --robot-noise-sigma | --miss-probability | --role-misread-probability)
      [[ $# -ge 2 ]] || die "$1 needs a value"; robot_flags+=("$1" "$2"); shift 2 ;;
    -h | --help) usage 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
done
# What a shell can check before the build; the binaries check every value (ranges too)
# below, before any process starts.
[[ -z "$seed" || "$seed" =~ ^[0-9]+$ ]] || die "--seed: '$seed' is not a whole number in [0, 18446744073709551615]"
[[ -z "$scenario" || -f "$scenario" ]] || die "--scenario: no such file '$scenario'"
if [[ -n "$profile" ]]; then
  mkdir -p "$profile" 2>/dev/null || die "--profile: cannot create the directory '$profile'"
  # Parts of an earlier profile in DIR would be merged into this one.
  rm -rf "$profile/parts"
fi
[[ "$namespace" =~ ^[A-Za-z0-9-]{1,48}$ ]] ||
  die "--namespace: '$namespace' may only hold letters, digits and '-' (1 to 48 of them)"

echo "team.sh: building (release)..." >&2
# Exactly the README's build: the same packages, hence the same features, so that nothing
# is rebuilt after it (building only `-p world-server -p robot-agent` unifies features
# differently and rebuilds both binaries).
(cd "$here" && cargo build --release --quiet) || die "build failed"
bin="${CARGO_TARGET_DIR:-$here/target}/release"

world_own=("${realtime[@]}")
[[ -n "$seed" ]] && world_own+=(--seed "$seed")
if [[ -n "$scenario" ]]; then
  world_own+=(--scenario "$scenario" --expect-robots "$team_size")
else
  world_own+=(--scenario "$here/scenarios/default.toml" --team-size "$team_size")
fi
world_own+=("${switch_goal[@]}")
robot_own=(--policy "$policy" "${robot_flags[@]}")
if [[ -n "$profile" ]]; then
  world_own+=(--profile "$profile")
  robot_own+=(--profile "$profile")
fi
if [[ -n "$record" ]]; then
  mkdir -p "$(dirname "$record")" 2>/dev/null || die "--record: cannot create the directory of '$record'"
  world_own+=(--record "$record")
fi
if [[ -n "$link_faults" ]]; then
  world_own+=(--link-faults "$link_faults")
  robot_own+=(--link-faults "$link_faults")
fi

# Secrets come from this script alone: a stale exported one must not fail the checks.
unset THINKALIKE_ROBOT_SECRETS THINKALIKE_ROBOT_SECRET

# Check before starting anything: the robots' flags (as the highest id gets them), then
# the scenario and the world's flags, with the very arguments of the run. Each binary
# prints its one-line error; exiting at once keeps it the last line. Neither creates an
# iceoryx2 node or shared memory, so there is nothing to clean up yet.
"$bin/robot-agent" --id "$((team_size - 1))" --namespace "$namespace" "${robot_own[@]}" --check ||
  exit 2
"$bin/world-server" --namespace "$namespace" "${world_own[@]}" --check || exit 2
"$bin/supervisor" --robots "$team_size" --namespace "$namespace" "${supervisor_args[@]}" --check || exit 2

status=0
summary_args=()
[[ -n "$summary_file" ]] && summary_args=(--summary-file "$summary_file")
supervisor_pid=""
viewer_pid=""
url_file=""

cleanup() {
  trap - EXIT INT TERM
  # The viewer first: nobody waits for it, and it holds a node in the namespace.
  if [[ -n "$viewer_pid" ]] && kill -0 "$viewer_pid" 2>/dev/null; then
    kill -TERM "$viewer_pid" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$viewer_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$viewer_pid" 2>/dev/null || true
  fi
  if [[ -n "$url_file" ]]; then rm -f "$url_file"; fi
  # The supervisor ends its children and removes the namespace's files itself; if it is
  # somehow still here, end it by pid (SIGTERM: it stops the team), then SIGKILL (its
  # children die with it: PR_SET_PDEATHSIG).
  if [[ -n "$supervisor_pid" ]] && kill -0 "$supervisor_pid" 2>/dev/null; then
    kill -TERM "$supervisor_pid" 2>/dev/null || true
    for _ in $(seq 1 100); do kill -0 "$supervisor_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$supervisor_pid" 2>/dev/null || true
  fi
  wait 2>/dev/null || true
  # Every process of the namespace is gone: its iceoryx2 files can go too (protocol knows
  # where they are).
  "$bin/world-server" --namespace "$namespace" --remove-namespace-files || true
}
trap cleanup EXIT
interrupted=0
# On Ctrl-C or SIGTERM: the supervisor stops the team, and still prints the summary.
trap 'interrupted=1; [[ -n "$supervisor_pid" ]] && kill -TERM "$supervisor_pid" 2>/dev/null' INT TERM

if ((view)); then
  url_file="$(mktemp "${TMPDIR:-/tmp}/thinkalike-view-XXXXXX")"
  "$bin/viewer" --namespace "$namespace" --port "$view_port" --url-file "$url_file" >/dev/null &
  viewer_pid=$!
  for _ in $(seq 1 100); do [[ -s "$url_file" ]] && break; kill -0 "$viewer_pid" 2>/dev/null || break; sleep 0.1; done
  [[ -s "$url_file" ]] || die "--view: the viewer did not start (port $view_port)"
  echo "team.sh: live view at $(cat "$url_file")" >&2
fi

# The supervisor starts the world-server and the robots (with a fresh per-robot secret
# each: docs/ARCHITECTURE.md, Identity), restarts them as --respawn and --restart-world
# say, prints the world's JSON summary and exits with the world's code.
"$bin/supervisor" --robots "$team_size" --namespace "$namespace" "${supervisor_args[@]}" \
  "${summary_args[@]}" --world "${world_own[@]}" ";" --robot "${robot_own[@]}" ";" &
supervisor_pid=$!
set +e
wait "$supervisor_pid"
status=$?
if ((interrupted)); then
  echo "team.sh: interrupted; stopping the team" >&2
  wait "$supervisor_pid"
  status=130
fi
set -e
if [[ -n "$profile" ]]; then
  "$bin/forage-lab" profile "$profile" >&2 || echo "team.sh: merging the profile failed" >&2
fi
if ((status == 0)); then
  echo "team.sh: episode completed" >&2
else
  echo "team.sh: episode did not complete (exit $status)" >&2
fi
exit "$status"
