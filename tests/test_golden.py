"""Behaviour preserved: seeded runs give bitwise the same result.json (timings aside).

The stored results were written by ``python tests/golden_runs.py``; see that module for
when (and how) to regenerate them.
"""
from __future__ import annotations

import json

import pytest

from golden_runs import CASES, GOLDEN_DIR, REGENERATE, changes, run_case


@pytest.mark.parametrize("name", list(CASES))
def test_result_json_is_bitwise_the_golden_one(name, tmp_path):
    golden = json.loads((GOLDEN_DIR / f"{name}.json").read_text())
    got = run_case(name, tmp_path)
    keys, values = changes(got, golden)
    diff = [f"{k}: only in one" for k in keys] + values
    assert not diff, (
        f"result.json of golden case {name} differs from tests/data/golden/{name}.json at "
        f"{len(diff)} place(s), e.g. {diff[:5]}. A refactoring must not change it. If the "
        f"numerics changed on purpose (a new kernel or default), regenerate with `{REGENERATE}` "
        f"and commit the new files with the reason.")
