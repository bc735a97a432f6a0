#!/usr/bin/env bash
# The Ariane missions against a baseline build, alternated in one run (issue 22).
# Usage (from anywhere):  bash benches/ariane_ratio.sh
#   BASE=c20751f (default)  the baseline commit; it is built once in
#                           target/ariane-baseline/<commit> (a git worktree, its own target)
#   ROUNDS=1 (default)      rounds; each round runs, per mission, the baseline's solve then
#                           ours, so that load changes on a shared machine hit both alike
#   ONLY="single_a case1"   a subset (default: single_a single_b single_c single_d
#                           single_free case1 case1a case2)
#   OUT=target/ariane-ratio where the raw results (one JSON line per solve) and table.md go
#   OURS_SET="mesh.refine=false" (default) `--set` items for our side only: the baseline
#                           has no mesh refinement, so ours solves the same grids (OURS_SET=""
#                           measures ours with the refinement on)
# Each side solves the mission file of its own commit (`ocp solve FILE --json`, the whole
# process timed: user + system CPU of the child, from getrusage). The table gives per mission
# the median CPU of each side, the ratio baseline / ours (the speed-up), both statuses, both
# objectives and their relative difference, and our verification; one `ratio` line per
# mission is printed for docs/performance.md.
set -u
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
BASE=${BASE:-c20751f}
ROUNDS=${ROUNDS:-1}
export OURS_SET=${OURS_SET-mesh.refine=false}
MISSIONS=${ONLY:-"single_a single_b single_c single_d single_free case1 case1a case2"}
OUT=${OUT:-target/ariane-ratio}
BASE_FULL=$(git rev-parse --verify "$BASE^{commit}") || { echo "no commit $BASE"; exit 1; }
BASE_DIR="target/ariane-baseline/$BASE_FULL"
if [ ! -x "$BASE_DIR/target/release/ocp" ]; then
  if [ ! -d "$BASE_DIR" ]; then
    git worktree add --detach "$BASE_DIR" "$BASE_FULL" || exit 1
  fi
  (cd "$BASE_DIR" && cargo build --release --bin ocp) || { echo "the baseline does not build"; exit 1; }
fi
cargo build --release --bin ocp || exit 1
OURS="$ROOT/target/release/ocp"
THEIRS="$ROOT/$BASE_DIR/target/release/ocp"
mkdir -p "$OUT"
RAW="$OUT/raw.jsonl"
: > "$RAW"
{ echo "started $(date -u '+%Y-%m-%d %H:%M:%S UTC'); baseline $BASE_FULL; ours $(git rev-parse HEAD)$(git diff --quiet || echo ' (with uncommitted changes)'); ROUNDS=$ROUNDS"
  echo "machine: $(getconf _NPROCESSORS_ONLN) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); uptime at start: $(uptime)"
} | tee "$OUT/run_info.txt"

# One timed solve: side, binary, working directory, mission -> one JSON line in $RAW.
solve() {
  python3 - "$@" >> "$RAW" <<'PY'
import json, os, resource, subprocess, sys
side, binary, cwd, mission, rnd = sys.argv[1:6]
before = resource.getrusage(resource.RUSAGE_CHILDREN)
extra = os.environ.get("OURS_SET", "").split() if side == "ours" else []
args = [binary, "solve", f"models/ariane5/{mission}.ocp", "--json"]
for item in extra:
    args += ["--set", item]
p = subprocess.run(args, cwd=cwd,
                   stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
after = resource.getrusage(resource.RUSAGE_CHILDREN)
cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
row = {"side": side, "mission": mission, "round": int(rnd), "exit": p.returncode, "cpu": cpu}
try:
    d = json.loads(p.stdout)
    v = d.get("verification") or {}
    row.update(status=d.get("status"), objective=d.get("objective"),
               verified=v.get("passed"), iterations=d.get("iterations"))
except ValueError:
    row.update(status="no JSON", objective=None, verified=None, iterations=None)
print(json.dumps(row))
PY
}

for r in $(seq 1 "$ROUNDS"); do
  for m in $MISSIONS; do
    echo "== round $r: $m ($(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg))"
    solve baseline "$THEIRS" "$ROOT/$BASE_DIR" "$m" "$r"
    solve ours "$OURS" "$ROOT" "$m" "$r"
    tail -2 "$RAW"
  done
done

python3 - "$RAW" "$OUT/table.md" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
missions = list(dict.fromkeys(r["mission"] for r in rows))
lines = ["| mission | baseline CPU [s] | ours CPU [s] | ratio (speed-up) | baseline status | our status "
         "| baseline objective | our objective | rel. difference | our verification |",
         "|---|---|---|---|---|---|---|---|---|---|"]
ratios = []
for m in missions:
    side = lambda s: [r for r in rows if r["mission"] == m and r["side"] == s]
    b, o = side("baseline"), side("ours")
    bc = statistics.median(r["cpu"] for r in b)
    oc = statistics.median(r["cpu"] for r in o)
    bo, oo = b[-1].get("objective"), o[-1].get("objective")
    rel = (oo - bo) / abs(bo) if bo and oo is not None else float("nan")
    ver = {True: "passed", False: "FAILED", None: "-"}[o[-1].get("verified")]
    lines.append(f"| {m} | {bc:.2f} | {oc:.2f} | {bc / oc:.2f} | {b[-1]['status']} | {o[-1]['status']} "
                 f"| {bo} | {oo} | {rel:+.2e} | {ver} |")
    ratios.append(f"ratio {m}: {bc / oc:.2f} (baseline {bc:.2f} s, ours {oc:.2f} s, objective {rel:+.2e}, {o[-1]['status']}, verification {ver})")
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
print()
print("\n".join(ratios))
PY
