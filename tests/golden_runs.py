"""Golden optimisation runs: small seeded runs whose result.json must stay bitwise the same.

``tests/test_golden.py`` re-runs every case of :data:`CASES` through the CLI
(``lunar-ascent optimize ... --out DIR``) and compares the result.json with the stored
``tests/data/golden/<case>.json``, timings aside (every key with "wall" in its name, and
``settings.out``). Refactoring must not change them.

A deliberate change of the numerics (a new kernel, a new default) changes them too;
then regenerate them with the one command

    python tests/golden_runs.py

and commit the new files together with the change, saying why in the commit message.
``python tests/golden_runs.py --changes`` only lists how the current results differ from
the stored ones (e.g. that a change only added keys and left every value bitwise equal).
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

GOLDEN_DIR = Path(__file__).resolve().parent / "data" / "golden"
REGENERATE = "python tests/golden_runs.py"

#: case name -> ``lunar-ascent optimize`` arguments (tiny populations: ~1 s each)
CASES: dict[str, list[str]] = {
    # PSOGA's first reading (preset "paper"): the default of version 0.1, unchanged since
    "psoga_lox-wax_N40_K4_s3": ["--propellant", "lox-wax", "--algorithm", "psoga", "--preset", "paper",
                                "--particles", "40", "--iterations", "4", "--seed", "3"],
    "psoga_h2o2-hdpe_N60_K4_s2": ["--propellant", "h2o2-hdpe", "--algorithm", "psoga", "--preset", "paper",
                                  "--particles", "60", "--iterations", "4", "--seed", "2", "--set", "bounds=reflect"],
    # the repaired PSOGA and the default method (PSOGA -> CMA-ES), issue 10
    "psoga-repaired_lox-wax_N40_K6_s1": ["--propellant", "lox-wax", "--algorithm", "psoga", "--particles", "40",
                                         "--iterations", "6", "--seed", "1"],
    "default_h2o2-hdpe_N40_K8_s0": ["--propellant", "h2o2-hdpe", "--particles", "40", "--iterations", "8",
                                    "--seed", "0"],
    "cmaes_lox-wax_P24_K4_s2": ["--propellant", "lox-wax", "--algorithm", "cmaes", "--particles", "24",
                                "--iterations", "4", "--seed", "2"],
}


def strip_timings(v):
    """The result without what legitimately changes from run to run: wall-clock times
    (keys containing "wall") and the output folder (``settings.out``)."""
    if isinstance(v, dict):
        return {k: strip_timings(x) for k, x in v.items() if "wall" not in k and k != "out"}
    if isinstance(v, list):
        return [strip_timings(x) for x in v]
    return v


def run_case(name: str, out_dir: Path) -> dict:
    """Run case ``name`` through the CLI into ``out_dir`` and return its result.json, stripped."""
    from explorer.cli import main

    out = Path(out_dir) / name
    rc = main(["optimize", *CASES[name], "--out", str(out), "--quiet"])
    if rc != 0:
        raise RuntimeError(f"lunar-ascent optimize {' '.join(CASES[name])} exited with {rc}")
    return strip_timings(json.loads((out / "result.json").read_text()))


def changes(a, b, path: str = "") -> tuple[list[str], list[str]]:
    """(added or removed keys, changed values) between two JSON values."""
    keys, values = [], []
    if isinstance(a, dict) and isinstance(b, dict):
        keys += [f"{path}/{k}" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            ks, vs = changes(a[k], b[k], f"{path}/{k}")
            keys += ks
            values += vs
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            ks, vs = changes(x, y, f"{path}[{i}]")
            keys += ks
            values += vs
    elif a != b:
        values.append(f"{path}: {b!r} -> {a!r}")
    return keys, values


def main() -> int:
    if "--changes" in sys.argv[1:]:
        with tempfile.TemporaryDirectory() as tmp:
            for name in CASES:
                keys, values = changes(run_case(name, Path(tmp)), json.loads((GOLDEN_DIR / f"{name}.json").read_text()))
                print(f"{name}: {len(keys)} keys added or removed, {len(values)} values changed")
                for line in sorted({k.split("[")[0] for k in keys}) + values[:20]:
                    print(f"  {line}")
        return 0
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in CASES:
            res = run_case(name, Path(tmp))
            path = GOLDEN_DIR / f"{name}.json"
            path.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
            print(f"wrote {path} (lambda {res['lambda']:.6f}, best cost {res['best_cost']:.6f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
