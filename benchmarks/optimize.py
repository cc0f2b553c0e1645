"""Default optimisation for both propellants: lambda, feasibility, wall time, evaluations.

    python benchmarks/optimize.py --json            # one JSON object on stdout
    python benchmarks/optimize.py --seeds 0,1,2,3,4 # the 5-seed success table (docs/reproduction.md)

A run "succeeds" when its best design meets every terminal tolerance and the 5 g limit,
and its best lambda came within 1 % of its final value in under ``--limit-s`` (120 s)
of optimiser wall time (``convergence`` in result.json).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from model.jsonio import dumps, write_json_atomic  # noqa: E402
from model.study import DEFAULT_ITERATIONS, DEFAULT_PARTICLES, run_optimization  # noqa: E402

PROPELLANTS = ("lox-wax", "h2o2-hdpe")


def one(propellant: str, particles: int, iterations: int, seed: int, limit_s: float, out: Path | None) -> dict:
    r = run_optimization(propellant, particles=particles, iterations=iterations, seed=seed)
    if out is not None:
        write_json_atomic(out / f"{propellant}_N{particles}_K{iterations}_s{seed}.json", r)
    c = r["convergence"]
    ok = bool(r["feasible"] and c["converged_wall_s"] is not None and c["converged_wall_s"] < limit_s)
    return {"lambda": r["lambda"], "feasible": r["feasible"], "wall_s": round(r["wall_s"], 2),
            "evaluations": r["evaluations"], "seed": seed, "best_cost": r["best_cost"],
            "converged_wall_s": c["converged_wall_s"], "first_feasible_evaluations": c["first_feasible_evaluations"],
            "a_x_max_g": r["report"]["a_x_max_g"], "success": ok}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print only one JSON object")
    p.add_argument("--particles", type=int, default=DEFAULT_PARTICLES)
    p.add_argument("--iterations", type=int, default=DEFAULT_ITERATIONS)
    p.add_argument("--seeds", default="0", help="comma-separated seeds (default 0)")
    p.add_argument("--propellants", default=",".join(PROPELLANTS))
    p.add_argument("--limit-s", type=float, default=120.0)
    p.add_argument("--out", default=None, help="also keep every result.json in this folder")
    a = p.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]
    out = Path(a.out) if a.out else None
    res = {"particles": a.particles, "iterations": a.iterations}
    for prop in a.propellants.split(","):
        runs = []
        for s in seeds:
            r = one(prop, a.particles, a.iterations, s, a.limit_s, out)
            runs.append(r)
            if not a.json:
                print(f"{prop} seed {s}: lambda {r['lambda']:.4f} feasible {r['feasible']} wall {r['wall_s']:.1f} s "
                      f"({r['evaluations']:,} evaluations), within 1 % at {r['converged_wall_s']} s, "
                      f"success {r['success']}", file=sys.stderr, flush=True)
        if len(runs) == 1:
            res[prop] = runs[0]
        else:
            res[prop] = {"runs": runs, "successes": sum(r["success"] for r in runs),
                         "lambda": max(r["lambda"] for r in runs if r["feasible"]) if any(r["feasible"] for r in runs) else None}
    print(dumps(res, indent=None if a.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
