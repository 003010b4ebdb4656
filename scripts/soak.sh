#!/usr/bin/env bash
# Soak: one real-time `surfvib run` (default 600 s), the resident memory
# (VmRSS) of the plant and the controller sampled every 10 s, then checks
# that every tick the plant ran is in the recording, with no gap.
# Not part of the tests (it takes the whole duration in wall time).
#
#   scripts/soak.sh [DURATION_S] [OUT_DIR] [-- extra `surfvib run` flags]
#
# Writes OUT_DIR/rss.csv, OUT_DIR/soak.txt (the summary) and the run's own
# files; exit 0 only if the run succeeded and every tick was recorded.
set -uo pipefail
dur=${1:-600}
out=${2:-runs/soak-$(date -u +%Y%m%dT%H%M%SZ)}
shift $(($# < 2 ? $# : 2))
[ "${1:-}" = "--" ] && shift
B=${SURFVIB:-target/release/surfvib}
[ -x "$B" ] || { echo "soak: no binary at $B (cargo build --release)" >&2; exit 2; }
mkdir -p "$out"

"$B" run --real-time --duration "$dur" --out "$out" --json "$@" >"$out/run-stdout.json" 2>"$out/run-stderr.log" &
launcher=$!
rss() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null; }
echo "t_s,plant_rss_kb,controller_rss_kb" >"$out/rss.csv"
start=$(date +%s)
while kill -0 "$launcher" 2>/dev/null; do
  plant='' ctrl=''
  for c in $(pgrep -P "$launcher"); do
    case "$(cat "/proc/$c/comm" 2>/dev/null)" in
      surfvib-plant) plant=$(rss "$c") ;;
      surfvib-control*) ctrl=$(rss "$c") ;;
    esac
  done
  [ -n "$plant$ctrl" ] && echo "$(($(date +%s) - start)),$plant,$ctrl" >>"$out/rss.csv"
  sleep 10
done
wait "$launcher"
rc=$?

report="$out/plant-report.json"
[ -f "$report" ] || { echo "soak: the run failed (exit $rc), no plant report; see $out/run-stderr.log" >&2; exit 1; }
csv=$(mktemp -d "${TMPDIR:-/tmp}/surfvib-soak.XXXXXX")
trap 'rm -rf "$csv"' EXIT
"$B" export "$out/recording.mcap" --csv "$csv" >/dev/null || { echo "soak: export failed" >&2; exit 1; }
python3 - "$report" "$csv/samples.csv" "$out/rss.csv" "$rc" "$dur" >"$out/soak.txt" <<'PY'
import csv, json, sys
report, samples, rss_csv, rc, dur = sys.argv[1:]
r = json.load(open(report))
# The plant publishes tick 0 (the initial state) to tick `ticks`.
ticks_seen, gaps, first, prev = 0, 0, None, None
with open(samples) as f:
    for row in csv.DictReader(f):
        t = int(row["tick"])
        if prev is not None and t != prev + 1:
            gaps += 1
        first = t if first is None else first
        prev, ticks_seen = t, ticks_seen + 1
rows = [x for x in csv.DictReader(open(rss_csv))]
def col(name):
    return [int(x[name]) for x in rows if x[name]]
plant, ctrl = col("plant_rss_kb"), col("controller_rss_kb")
ok = (rc == "0" and first == 0 and prev == r["ticks"] and ticks_seen == r["ticks"] + 1
      and gaps == 0 and r["dropped_records"] == 0)
# Memory after the first minute (start-up: the model, the recorder queue and
# iceoryx2's segments being touched). The plant may grow by the MCAP
# writer's chunk index only: about 0.4 kB per 0.5 s chunk, so at most
# 2 kB per second of run allowed here (a leak of 2 bytes per 1 ms tick
# would exceed it); the controller by at most 64 kB.
def growth(v):
    if len(v) < 8:
        return None
    return v[-1] - v[min(6, len(v) - 1)]
budget = {"plant": 2.0 * max(float(dur) - 60.0, 0.0), "controller": 64.0}
print(f"soak: {dur} s real time, launcher exit {rc}")
print(f"ticks run {r['ticks']} (samples 0..={r['ticks']}), samples recorded {ticks_seen} (ticks {first}..={prev}), gaps {gaps}, dropped records {r['dropped_records']}")
print(f"overruns {r['overruns']}, slipped ticks {r['slipped_ticks']}, wall {r['wall_time_s']:.1f} s, realtime factor {r['realtime_factor']:.4f}")
tc = r["latency_us"]["tick_compute"]
print(f"tick compute us: p50 {tc['p50']}, p99.9 {tc['p999']}, max {tc['max']}")
for name, v in (("plant", plant), ("controller", ctrl)):
    if len(v) >= 2:
        # Growth after the first minute: start-up (page faults of the model,
        # iceoryx2 segments) is not a leak.
        later = [x for i, x in enumerate(v) if i >= min(6, len(v) - 1)]
        print(f"{name} VmRSS kB: first {v[0]}, after 60 s {later[0]}, last {v[-1]}, max {max(v)} ({len(v)} samples)")
    g = growth(v)
    if g is not None:
        within = g <= budget[name]
        print(f"{name} growth after 60 s: {g} kB (allowed {budget[name]:.0f} kB): {'ok' if within else 'TOO MUCH'}")
        ok = ok and within
print("PASS" if ok else "FAIL")
sys.exit(0 if ok else 1)
PY
status=$?
cat "$out/soak.txt"
exit $status
