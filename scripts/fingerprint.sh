#!/usr/bin/env bash
# Behaviour fingerprint: the numbers a refactor must not change.
#
#   bash scripts/fingerprint.sh DIR [--quick]
#
# writes into DIR:
#   validate.json      `surfvib validate --json` (wall-clock fields removed)
#   bench-control.json `surfvib bench control` on the default grid (machine,
#                      date and timing fields removed); --quick: 3 x 2 grid
#   digests.txt        for every library scenario: run it (lockstep), replay
#                      the recording, the replay's digest and sample count;
#                      a scenario with launcher events (controller_kill,
#                      controller_hang) is listed without a digest: the
#                      launcher acts when its monitor sees the trigger, on the
#                      wall clock, so two runs of one binary differ
# Compare two fingerprints with `diff -r BEFORE AFTER`.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/fingerprint.sh DIR [--quick]}
quick=${2:-}
mkdir -p "$out"
# $SURFVIB_BIN: a built launcher to use instead (its sibling plant and
# controller binaries are the ones it starts).
if [ -z "${SURFVIB_BIN:-}" ]; then cargo build --release -q; fi
bin=${SURFVIB_BIN:-target/release/surfvib}
strip_volatile='walk(if type == "object" then with_entries(select(.key | test("wall|elapsed|machine|cpu|date|host|duration_ms|seconds_taken|jobs|out_dir|path|git_commit") | not)) else . end)'

$bin validate --json | jq -S "$strip_volatile" >"$out/validate.json"

grid=()
if [ "$quick" = --quick ]; then grid=(--amplitudes 10,30,50 --frequencies 2,10); fi
$bin bench control "${grid[@]}" --json | jq -S "$strip_volatile" >"$out/bench-control.json"

scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
: >"$out/digests.txt"
for scenario in configs/scenarios/*.toml; do
  name=$(basename "$scenario" .toml)
  if grep -Eq '^kind = "controller_(kill|hang)"' "$scenario"; then
    echo "$name launcher events: no digest (wall-clock timing)" >>"$out/digests.txt"
    continue
  fi
  # A scenario may end in a planned failure (a controller crash): the
  # recording is what counts, so the run's exit status is not.
  $bin run "$scenario" --out "$scratch/$name" --instance "fp_$name" --json >/dev/null 2>&1 || true
  digest=$($bin replay "$scratch/$name/recording.mcap" --json | jq -c '{digest, identical, samples}')
  echo "$name $digest" >>"$out/digests.txt"
done
