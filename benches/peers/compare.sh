#!/usr/bin/env bash
# ocp against CasADi + IPOPT in one session on one machine (docs/performance.md, issue 6).
# Usage (from anywhere):  bash benches/peers/compare.sh
#   ROUNDS=3 (default)   rounds; each round runs, per problem, our solve then the peer's, so
#                        that load changes on a shared machine hit both sides alike
#   ONLY="goddard delta3"  a subset of the missions (default: all eight)
#   METHODS="ms_rk4_ipopt ms_rk4_ipopt_lbfgs coll_ipopt"  the peer methods tried (default:
#                        these three; the CVODES and qpOASES methods were never the fastest,
#                        see results/table.md)
#   SKIP="delta3:coll_ipopt goddard:ms_rk4_ipopt_lbfgs"  (default) mission:method pairs left
#                        out: never the fastest and slow (Delta III collocation 17 s at N = 100
#                        on a quiet machine, 120 s under load; Goddard L-BFGS 1176 iterations)
#   OUT=results/compare  where the raw results and table.md go
# Creates ./venv on first use (python3 -m venv; pip install casadi numpy), builds the
# `solve_classic` bench and runs its binary (REPEATS=1 per round) and the peer script of each
# mission at the mission's own grid, then writes $OUT/table.md (compare.py): per problem our
# median CPU and wall time, the fastest converged peer method by median CPU time, the ratio.
set -u
cd "$(dirname "$0")"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1   # deterministic MUMPS/BLAS, one thread
# The peers solve the mission's own grid: so do we (the mesh refinement, on by default,
# solves finer grids; its cost is benches/grid_study.rs's, docs/performance.md).
export OCP_BENCH_SET=${OCP_BENCH_SET:-mesh.refine=false}
ROUNDS=${ROUNDS:-3}
METHODS=${METHODS:-"ms_rk4_ipopt ms_rk4_ipopt_lbfgs coll_ipopt"}
CASADI=${CASADI:-3.8.2}
OUT=${OUT:-results/compare}
SKIP=${SKIP-"delta3:coll_ipopt goddard:ms_rk4_ipopt_lbfgs"}
PY="$PWD/venv/bin/python"
if ! $PY -c "import casadi, numpy" 2>/dev/null; then
  python3 -m venv venv || exit 1
  ./venv/bin/pip install -q "casadi==$CASADI" numpy || exit 1
fi
# build once; the rounds run the binary itself (no cargo between the timed runs)
BENCH=$(cd ../.. && cargo bench --bench solve_classic --no-run --message-format=json |
  $PY -c 'import json, sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "solve_classic":
        print(m["executable"])')
[ -x "$BENCH" ] || { echo "could not build the solve_classic bench"; exit 1; }

# mission : peer script : peer variant (empty = default) : peer grid (the mission's own:
# brachistochrone 40 linear pieces; hypersensitive 100 linear control pieces on 50 shooting
# intervals, the peer has 100 of both; delta3 20/20/20/40, the peer's N = 100 split)
PROBLEMS="brachistochrone:brachistochrone:pwlinear:40 goddard:goddard::100
orbit_raising:orbit_raising::150 moon_lander:moon_lander::50 bryson_denham:bryson_denham::100
hypersensitive:hypersensitive:pwlinear:100 delta3:delta3::100 ascent2d:ascent2d::100"

rm -rf "$OUT"
mkdir -p "$OUT"
{ echo "started $(date -u '+%Y-%m-%d %H:%M:%S UTC'); ROUNDS=$ROUNDS; $($PY -c 'import casadi; print("casadi", casadi.__version__)'); peer methods: $METHODS; skipped: $SKIP"
  echo "machine: $(getconf _NPROCESSORS_ONLN) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); uptime at start: $(uptime)"
} > "$OUT/run_info.txt"
for r in $(seq 1 "$ROUNDS"); do
  mkdir -p "$OUT/round$r"
  for p in $PROBLEMS; do
    IFS=: read -r mission script variant grid <<< "$p"
    case " ${ONLY:-$mission} " in *" $mission "*) ;; *) continue ;; esac
    echo "== round $r: $mission ($(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg))"
    OCP_BENCH_JSON="$OUT/ocp.jsonl" REPEATS=1 "$BENCH" --bench "$mission" | grep "^| $mission "
    methods=""
    for m in $METHODS; do
      case " $SKIP " in *" $mission:$m "*) ;; *) methods="$methods $m" ;; esac
    done
    $PY "$script.py" ${variant:+--variant "$variant"} --grids "$grid" --methods $methods \
      --repeats 1 --out "$OUT/round$r" 2>&1 | grep -E '^[a-z_0-9]+ +N='
  done
done
echo "finished $(date -u '+%Y-%m-%d %H:%M:%S UTC'); uptime at the end: $(uptime)" >> "$OUT/run_info.txt"
$PY compare.py "$OUT" > "$OUT/table.md"
cat "$OUT/table.md"
