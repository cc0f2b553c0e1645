"""model.optim.cma_bounds: the compiled stand-in for pycma's box transformation gives
every bit pycma's own method gives, and a strategy using it runs and pickles unchanged."""
from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

cma = pytest.importorskip("cma")
from cma.transformations import BoxConstraintsLinQuadTransformation  # noqa: E402

from model.optim.cma_bounds import FastLinQuad, use_fast_bounds  # noqa: E402


def _pair(bounds):
    tf = BoxConstraintsLinQuadTransformation(bounds)
    tf([0.5] * len(bounds))
    fast = pickle.loads(pickle.dumps(tf))
    fast.__class__ = FastLinQuad
    return tf, fast


@pytest.mark.parametrize("bounds", [[[0.0, 1.0]] * 16, [[-2.0, 3.0], [0.0, 1e-3], [5.0, 7.5]], [[0.0, None], [None, 1.0]]])
def test_same_bits_as_pycma_on_near_and_far_points(bounds):
    tf, fast = _pair(bounds)
    d = len(bounds)
    rng = np.random.default_rng(7)
    for scale in (1e-3, 0.1, 0.5, 2.0, 50.0):
        for _ in range(2000):
            x = 0.5 + scale * rng.standard_normal(d)
            a, b = np.asarray(tf(x.copy()), dtype=float), np.asarray(fast(x.copy()), dtype=float)
            assert a.tobytes() == b.tobytes(), x
    special = np.array([np.nan, np.inf, -np.inf] + [0.0] * (d - 3)) if d >= 3 else np.array([np.nan] * d)
    np.testing.assert_array_equal(np.asarray(tf(special.copy())), np.asarray(fast(special.copy())))


def test_a_strategy_with_fast_bounds_runs_bitwise_as_pycma_and_pickles():
    warnings.simplefilter("ignore")

    def run(fast):
        rs = np.random.RandomState(5)
        es = cma.CMAEvolutionStrategy([0.5] * 6, 0.4, {"popsize": 200, "bounds": [0.0, 1.0], "seed": np.nan,
                                                      "randn": rs.randn, "verbose": -9, "verb_log": 0, "verb_disp": 0})
        if fast:
            use_fast_bounds(es)
            assert type(es.boundary_handler.bounds_tf) is FastLinQuad
        out = []
        for _ in range(5):
            sols = es.ask()
            es.tell(sols, [float(np.sum((np.asarray(s) - 0.95) ** 2)) for s in sols])
            out.append(np.array(sols))
        return np.array(out), es

    a, _ = run(False)
    b, es = run(True)
    assert a.tobytes() == b.tobytes()
    assert type(pickle.loads(pickle.dumps(es)).boundary_handler.bounds_tf) is FastLinQuad
