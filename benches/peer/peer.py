"""The peer benchmark: tsfc's own SDPs solved by cvxpy + Clarabel, the stack a user would
otherwise run, on identical problems (same variables, normalization, objective, margins).

Not part of CI. Setup (once):

    python3 -m venv /tmp/peer && /tmp/peer/bin/pip install cvxpy clarabel numpy scipy
    cargo build --release

Run:

    /tmp/peer/bin/python benches/peer/peer.py specs/quad.toml:attitude_tw,attitude_pdlf
    /tmp/peer/bin/python benches/peer/peer.py --scaling 2,4,8,16,32,64   # rule-count series
    /tmp/peer/bin/python benches/peer/peer.py --states 2,4,6,8,10,12     # state-count series, 8 rules

For each design, `tsfc synth --solver S --export-sdp` (S = --solver, default auto: tsfc's dense
interior-point method) writes every SDP tsfc solved (a decay search
solves several; the last one is timed). The script rebuilds each as

    min c'x  s.t.  F0_k + sum_j x_j F_jk >> 0

in cvxpy and solves it with Clarabel (cvxpy's defaults), `--repeat` times. It prints, per
problem: tsfc's Clarabel time (the solver's own, from the export), the peer's Clarabel time
(solver_stats.solve_time) and wall time (cvxpy canonicalization included), both medians,
the ratio, and both objectives with their relative difference (they must agree to the
solvers' tolerance, 1e-6, or 1e-4 when either stopped at reduced accuracy: the script exits 1
when they do not). Add --markdown for the table in docs/benchmarks.md.
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]


SOLVER = "auto"


def export(tsfc, spec, designs, folder):
    args = [str(tsfc), "synth", str(spec), "--solver", SOLVER, "--export-sdp", str(folder)]
    for d in designs:
        args += ["--design", d]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True)
    if done.returncode not in (0, 1):
        sys.exit(f"tsfc synth failed ({done.returncode}): {done.stderr}")
    return [json.loads(p.read_text()) for p in sorted(pathlib.Path(folder).glob("*.sdp.json"))]


def tsfc_times(tsfc, spec, design, repeat):
    """tsfc's solver time of the design's last SDP, `repeat` runs (the export's own record)."""
    times = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            out = export(tsfc, spec, [design], pathlib.Path(d) / "sdp")
            times.append(out[0]["solves"][-1]["tsfc"]["solve_time_s"])
    return times


def build(problem):
    """The cvxpy problem of one export: one PSD constraint per LMI, symmetric by construction."""
    import cvxpy as cp
    import scipy.sparse as sp

    n = problem["variables"]
    x = cp.Variable(n)
    constraints = []
    for lmi in problem["constraints"]:
        s = lmi["size"]
        rows, cols, vals = [], [], []

        def put(triplets, column):
            for i, j, v in triplets:
                for a, b in {(i, j), (j, i)}:
                    rows.append(a * s + b)
                    cols.append(column)
                    vals.append(v)

        put(lmi["constant"], n)
        for j, triplets in lmi["terms"]:
            put(triplets, j)
        m = sp.csc_matrix((vals, (rows, cols)), shape=(s * s, n + 1))
        affine = m[:, :n] @ x + np.asarray(m[:, n].todense()).ravel()
        f = cp.reshape(affine, (s, s), order="C")
        constraints.append((f + f.T) / 2 >> 0)
    c = np.zeros(n)
    for j, w in problem["objective"]:
        c[j] += w
    return cp.Problem(cp.Minimize(c @ x), constraints)


def peer(problem, repeat):
    import cvxpy as cp

    solve, wall, objective, status = [], [], None, None
    for _ in range(repeat):
        start = time.perf_counter()
        prob = build(problem)
        prob.solve(solver=cp.CLARABEL)
        wall.append(time.perf_counter() - start)
        solve.append(prob.solver_stats.solve_time)
        objective, status = prob.value, prob.status
    return solve, wall, objective, status


def random_vertex_spec(rules, seed, folder, n=6):
    """The scaling model: n states (6 for the rule series), 2 inputs, every vertex's A and B
    random around a controllable nominal (two chains of integrators, n//2 and n - n//2 long),
    so no pair condition is implied (B differs per rule)."""
    rng = np.random.default_rng(seed)
    m = 2
    first = n // 2
    vertices = []
    for _ in range(rules):
        # two chains of integrators, u1 driving the end of the first, u2 of the second
        a = 0.1 * rng.uniform(-1, 1, (n, n))
        for i in [*range(first - 1), *range(first, n - 1)]:
            a[i, i + 1] += 1.0
        b = 0.1 * rng.uniform(-1, 1, (n, m))
        b[first - 1, 0] += 1.0
        b[n - 1, 1] += 1.0
        vertices.append(
            "  { A = %s, B = %s }," % (json.dumps(a.tolist()), json.dumps(b.tolist()))
        )
    states = json.dumps([f"x{i + 1}" for i in range(n)])
    text = "\n".join(
        [
            f'[spec]\nname = "random-{rules}-{n}"\n',
            "[signals]",
            f"states = {states}",
            'inputs = ["u1", "u2"]\n',
            "[subsystems.random]",
            f"states = {states}",
            'inputs = ["u1", "u2"]',
            "vertices = [",
            *vertices,
            "]\n",
            "[designs.tw]",
            'subsystem = "random"',
            'theorem = "tanaka-wang"',
        ]
    )
    path = pathlib.Path(folder) / f"random-{rules}-{n}.toml"
    path.write_text(text + "\n")
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("targets", nargs="*", help="SPEC[:design,design...]")
    ap.add_argument("--scaling", help="rule counts of the random Tanaka-Wang series, e.g. 2,4,8")
    ap.add_argument("--states", help="state counts of the random Tanaka-Wang series at 8 rules, e.g. 2,4,8,12")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tsfc", default=str(ROOT / "target/release/tsfc"))
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--solver", default="auto", help="tsfc's --solver: auto, clarabel or ipm")
    args = ap.parse_args()
    global SOLVER
    SOLVER = args.solver

    work = tempfile.TemporaryDirectory()
    targets = [(t.split(":")[0], t.split(":")[1].split(",") if ":" in t else []) for t in args.targets]
    if args.scaling:
        for r in args.scaling.split(","):
            targets.append((str(random_vertex_spec(int(r), 7, work.name)), ["tw"]))
    if args.states:
        for n in args.states.split(","):
            targets.append((str(random_vertex_spec(8, 7, work.name, int(n))), ["tw"]))

    rows, agree = [], True
    for spec, designs in targets:
        for e in export(args.tsfc, spec, designs, pathlib.Path(work.name) / "sdp"):
            problem = e["solves"][-1]
            ours = statistics.median(tsfc_times(args.tsfc, spec, e["design"], args.repeat))
            solve, wall, objective, status = peer(problem, args.repeat)
            theirs, their_wall = statistics.median(solve), statistics.median(wall)
            obj = problem["tsfc"]["objective"]
            # Clarabel's full accuracy (gap 1e-8) when both solved; its reduced accuracy
            # (gap 5e-5) when either stopped at "almost solved" / "optimal_inaccurate".
            reduced = problem["tsfc"]["status"] != "solved" or status != "optimal"
            if objective is not None and not np.isfinite(objective):
                objective = None
            if obj is None or objective is None:
                # no objective to compare: both must have found the problem infeasible
                rel = float("nan")
                ok = problem["tsfc"]["status"].endswith("infeasible") and status == "infeasible"
            else:
                rel = abs(objective - obj) / (1 + abs(obj))
                ok = rel <= (1e-4 if reduced else 1e-6)
            agree &= ok
            rows.append(
                (
                    f"{pathlib.Path(spec).stem}:{e['design']}",
                    problem["variables"],
                    len(problem["constraints"]),
                    problem["tsfc"]["status"],
                    ours,
                    status,
                    theirs,
                    their_wall,
                    theirs / ours,
                    obj,
                    objective,
                    rel,
                    ok,
                )
            )
    head = ("problem", "vars", "LMIs", "tsfc status", "tsfc solve s", "peer status",
            "peer solve s", "peer wall s", "peer/tsfc", "tsfc objective", "peer objective",
            "rel. diff", "agree")
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + " --- |" * len(head))
    for r in rows:
        cells = [r[0], r[1], r[2], r[3], f"{r[4]:.4f}", r[5], f"{r[6]:.4f}", f"{r[7]:.4f}",
                 f"{r[8]:.2f}", "-" if r[9] is None else f"{r[9]:.6g}", "-" if r[10] is None else f"{r[10]:.6g}",
                 f"{r[11]:.1e}", r[12]]
        print(("| " + " | ".join(map(str, cells)) + " |") if args.markdown else "  ".join(map(str, cells)))
    sys.exit(0 if agree else 1)


if __name__ == "__main__":
    main()
