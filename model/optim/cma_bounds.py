"""A faster, bit-identical stand-in for pycma's box transformation of one solution.

pycma maps every sampled solution into the bounds with
``BoxConstraintsLinQuadTransformation.__call__``: a dozen numpy operations on a 16-element
vector, about 26 us of Python overhead per solution, which made ``ask()`` most of a
CMA-ES iteration at 10,000 solutions (docs/benchmarks.md, "Per-iteration breakdown").
:class:`FastLinQuad` does the same arithmetic element by element in one compiled loop:
the same operations in the same order in IEEE double (no fastmath), so every bit of every
solution is the same (tested against pycma's own method, points far outside the box
included). One-sided or missing bounds are left to pycma's code.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from cma.transformations import BoxConstraintsLinQuadTransformation


@nb.njit(cache=True, error_model="numpy")
def _linquad(y_in, lb, ub, al, au, out):
    """pycma's lin-quad steps per element; False if a bound is not finite (pycma's code then)."""
    for i in range(y_in.shape[0]):
        y = y_in[i]
        if not (np.isfinite(lb[i]) and np.isfinite(ub[i])):
            return False  # a one-sided bound: pycma's code
        if (y < lb[i] - 2 * al[i] - (ub[i] - lb[i]) / 2.0) or (y > ub[i] + 2 * au[i] + (ub[i] - lb[i]) / 2.0):
            # periodic shift; numba's float floor division is CPython's divmod algorithm,
            # the same as numpy's floor_divide (tested bit for bit against pycma)
            r = 2 * (ub[i] - lb[i] + al[i] + au[i])
            s = lb[i] - 2 * al[i] - (ub[i] - lb[i]) / 2.0
            y -= r * ((y - s) // r)
        if y > ub[i] + au[i]:
            y -= 2 * (y - ub[i] - au[i])
        if y < lb[i] - al[i]:
            y += 2 * (lb[i] - al[i] - y)
        if y < lb[i] + al[i]:
            d = y - (lb[i] - al[i])
            y = lb[i] + d * d / 4 / al[i]
        if y > ub[i] - au[i]:
            d = y - (ub[i] + au[i])
            y = ub[i] - d * d / 4 / au[i]
        out[i] = y
    return True


class FastLinQuad(BoxConstraintsLinQuadTransformation):
    """pycma's transformation with :func:`_linquad` for the common case."""

    def __call__(self, solution_genotype, copy=True):
        if len(self._lb) != len(solution_genotype):
            self.initialize(len(solution_genotype))
        y = np.asarray(solution_genotype, dtype=float)
        if y.ndim == 1:
            out = np.empty_like(y)
            if _linquad(y, self._lb, self._ub, self._al, self._au, out):
                return out
        return BoxConstraintsLinQuadTransformation.__call__(self, solution_genotype, copy)

    transform = __call__


def use_fast_bounds(es) -> None:
    """Switch a pycma strategy's box transformation to :class:`FastLinQuad` (same state,
    same results); a strategy without one is left as it is."""
    tf = getattr(getattr(es, "boundary_handler", None), "bounds_tf", None)
    if type(tf) is BoxConstraintsLinQuadTransformation:
        tf.__class__ = FastLinQuad
