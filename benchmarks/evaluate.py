"""Coupled evaluator speed (motor -> trajectory -> cost).

    python benchmarks/evaluate.py [--json] [--reference-designs 5]

Prints the batch rate for 10,000 random Table 3 designs, the median time of one design
with full time histories (the explorer's slider path), and the speed ratio against the
REFERENCE integrator (scipy DOP853, model/reference.py) evaluating flying designs one
by one. JSON keys: designs_per_s_10000, single_design_ms_median, speedup_vs_reference.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from model.design import DESIGN_SPACE
from model.jsonio import dumps
from model.evaluate import evaluate, evaluate_design
from model.presets import get_preset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--reference-designs", type=int, default=5)
    a = ap.parse_args()
    prop = "lox-wax"
    lo, hi = DESIGN_SPACE.bounds(prop)
    X = lo + np.random.default_rng(0).random((10000, 16)) * (hi - lo)
    evaluate(X[:16], prop)
    ts = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        evaluate(X, prop)
        ts.append(time.perf_counter() - t)
    rate = 10000 / float(np.median(ts))
    d = get_preset(f"paper-{prop}")
    evaluate_design(d)
    ts1 = []
    for _ in range(50):
        t = time.perf_counter()
        evaluate_design(d, record=True)
        ts1.append(time.perf_counter() - t)
    single_ms = float(np.median(ts1)) * 1e3
    # reference: flying designs near the paper's, one by one, vs the fast path on the same designs
    from model.reference import reference_evaluate

    base = d.to_array()
    Y = np.clip(base * (1 + 0.05 * np.random.default_rng(5).standard_normal((400, 16))), lo, hi)
    ev = evaluate(Y, prop)
    fly = Y[(ev.motor.reason == 0) & (ev.flight.reason == 0)][: a.reference_designs]
    t = time.perf_counter()
    for row in fly:
        reference_evaluate(row, prop)
    t_ref = (time.perf_counter() - t) / len(fly)
    t = time.perf_counter()
    for _ in range(5):
        for row in fly:
            evaluate(row, prop)
    t_fast_one = (time.perf_counter() - t) / (5 * len(fly))
    out = {"designs_per_s_10000": rate, "batch_10000_median_s": float(np.median(ts)),
           "single_design_ms_median": single_ms, "reference_s_per_design": t_ref,
           "fast_one_by_one_ms": t_fast_one * 1e3, "speedup_vs_reference": t_ref / t_fast_one,
           "speedup_vs_reference_batched": t_ref / (1.0 / rate), "load_avg_1min": os.getloadavg()[0]}
    if a.json:
        print(dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:<32}{v:>14.4g}")


if __name__ == "__main__":
    main()
