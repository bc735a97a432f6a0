"""Table of ocp against the fastest CasADi + IPOPT method per problem (compare.sh).

Reads OUT/ocp.jsonl (one record per mission and round, from benches/solve_classic.rs with
OCP_BENCH_JSON) and OUT/round*/<problem>.json (the peer scripts, one repeat per round), and
prints Markdown: per problem our median CPU and wall time over the rounds, iterations and
error against the published value; the peer method with the least median CPU time among those
that succeeded in every round it ran at that grid, its times, iterations and error; and the ratios
ours / peer (CPU, wall). The peer's times are its solve only (t_proc_total / t_wall_total,
construction excluded); ours are the whole `ocp solve` stage (check, transcribe with the guess
simulation, every solve step, verification), and beside them the SQP alone (`sqp_wall`: the
wall time inside the SQP solver, its QPs and NLP evaluations; the part that does what the
peer's timed part does) with its own wall-time ratio.
"""
import glob
import json
import os
import statistics
import sys

# mission -> (peer result tag, published value, the peer's reported key of that quantity)
PEER = {
    'brachistochrone': ('brachistochrone_pwlinear', 0.824759143, 'rep_J'),
    'goddard': ('goddard', 1.01283, 'rep_hf'),
    'orbit_raising': ('orbit_raising', 1.5252777, 'rep_J'),
    'moon_lander': ('moon_lander', 0.3953, 'rep_J'),
    'bryson_denham': ('bryson_denham', 4.0, 'rep_J'),
    'hypersensitive': ('hypersensitive_pwlinear', 1.6730939784, 'rep_J'),
    'delta3': ('delta3', 7529.712, 'rep_mf_kg'),
    'ascent2d': ('ascent2d', 2592.7, 'rep_mf_kg'),
}


def main(out):
    ours = {}
    with open(os.path.join(out, 'ocp.jsonl')) as fh:
        for line in fh:
            rec = json.loads(line)
            ours.setdefault(rec['mission'], []).append(rec)
    peers = {}   # (tag, method) -> list of records over rounds
    rounds = sorted(glob.glob(os.path.join(out, 'round*')))
    for rd in rounds:
        for fn in glob.glob(os.path.join(rd, '*.json')):
            for rec in json.load(open(fn)):
                peers.setdefault((rec['problem'], rec['method']), []).append(rec)
    info = open(os.path.join(out, 'run_info.txt')).read().strip().splitlines()
    print('# ocp against CasADi + IPOPT (benches/peers/compare.sh)\n')
    for ln in info:
        print(ln + '  ')
    print()
    print('Times in ms, medians over the rounds; ratio = ours / peer (below 1: ocp faster). '
          'Peer: the converged method with the least median CPU time at the same grid.\n')
    print('| problem | N | ocp CPU | ocp wall | ocp SQP wall | ocp it | ocp rel. err | peer method '
          '| peer CPU | peer wall | peer it | peer rel. err | ratio CPU | ratio wall '
          '| ratio SQP wall |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    med = statistics.median
    for mission, (tag, published, key) in PEER.items():
        if mission not in ours:
            continue
        o = ours[mission]
        o_cpu, o_wall = med(r['cpu'] for r in o), med(r['wall'] for r in o)
        sqp = [r['sqp_wall'] for r in o if 'sqp_wall' in r]
        o_sqp = med(sqp) if sqp else float('nan')
        best = None
        grid = None
        for (t, method), recs in peers.items():
            if t != tag or any('error' in r or not r['success'] for r in recs):
                continue
            cpu = med(r['t_proc_total'] for r in recs)
            wall = med(r['t_wall_total'] for r in recs)
            if best is None or cpu < best[1]:
                best = (method, cpu, wall, recs[-1])
                grid = recs[-1]['grid']
        row = (f"| {mission} | {grid or ''} | {o_cpu * 1e3:.0f} | {o_wall * 1e3:.0f} | "
               f"{o_sqp * 1e3:.0f} | {o[-1]['iterations']} | {(o[-1]['objective'] - published) / published:+.1e} | ")
        if best is None:
            print(row + 'none converged | | | | | | | |')
            continue
        method, cpu, wall, last = best
        value = last[key]
        row += (f"{method} | {cpu * 1e3:.0f} | {wall * 1e3:.0f} | {last['iters']} | "
                f"{(value - published) / published:+.1e} | {o_cpu / cpu:.2f} | "
                f"{o_wall / wall:.2f} | {o_sqp / wall:.2f} |")
        print(row)
    print('\nEvery peer method (median CPU / wall ms, iterations, status):\n')
    for (tag, method), recs in sorted(peers.items()):
        if any('error' in r for r in recs):
            print(f"- {tag} N={recs[-1]['grid']} {method}: error {recs[-1].get('error', '')}")
            continue
        print(f"- {tag} N={recs[-1]['grid']} {method}: "
              f"{med(r['t_proc_total'] for r in recs) * 1e3:.0f} / "
              f"{med(r['t_wall_total'] for r in recs) * 1e3:.0f} ms, "
              f"{recs[-1]['iters']} it, {recs[-1]['status']}")


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else 'results/compare')
