"""Generic types of the optimiser layer: the problem protocol, a batch result, the state
after one iteration and the outcome of a run (pygmo's problem / population split).

Nothing here knows an algorithm or the physics. An optimiser minimises a
:class:`Problem` through its bounds and a batch cost; it reports each iteration as an
:class:`IterationState` whose fields every algorithm fills the same way, with its own
diagnostics in ``extras`` and its populations under names of its choosing.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["DEFAULT_NAN_COST", "EvalResult", "IterationState", "OptimizeResult", "Population", "Problem",
           "json_scalar"]

#: Fallback for the finite cost given to non-finite evaluations, when neither the options
#: nor the problem (attribute ``infeasible_cost``) name one.
DEFAULT_NAN_COST = 1.0e6


@dataclass
class EvalResult:
    """Batch evaluation result: ``cost`` (N,) and optional ``info`` of (N,) arrays.

    Any object with a ``.cost`` attribute (and optionally ``.info``) is accepted by the
    optimisers; this class is a convenience for problems that have none of their own.
    Typical info keys of the ascent problem: ``lambda``, ``dh``, ``dv``, ``dtheta``,
    ``feasible``, ``reason``.
    """

    cost: np.ndarray
    info: dict = field(default_factory=dict)


@runtime_checkable
class Problem(Protocol):
    """What an optimiser needs of a problem (pygmo / scipy style).

    Attributes
    ----------
    lower, upper : ndarray (d,)
        Bounds in physical units.

    Methods
    -------
    evaluate(x) : x (N, d) physical -> cost (N,) or an object with ``.cost`` (N,) and
        ``.info`` (dict of (N,) arrays).

    An optional attribute ``infeasible_cost`` (float) is used as the replacement cost for
    non-finite results when the algorithm's option ``nan_cost`` is None. An optional
    method ``identity()`` returns plain JSON data naming the problem (e.g. its propellant
    and mission); it is written into checkpoints, and resuming refuses a checkpoint of
    a problem with another identity.

    Constraint handling (optional): an info key ``violation`` (N,) >= 0 says how far a
    design that cannot be scored is from being scored (0: ``cost`` is the objective; inf:
    nothing to measure). With the option ``constraints = "graded"`` (PSOGA, the hybrid)
    such rows cost :func:`model.optim.stepper.graded_cost` in [``penalty_floor``, the flat
    cost); ``penalty_floor`` is an optional attribute (default half the flat cost) that
    must lie above every objective value that matters.
    """

    lower: np.ndarray
    upper: np.ndarray

    def evaluate(self, x: np.ndarray) -> Any: ...


@dataclass
class Population:
    """One population of an iteration (arrays are copies: callbacks may keep them).

    ``x_scaled`` (n, d) in the unit box [0, 1]^d, ``x`` (n, d) in physical units,
    ``cost`` (n,) after non-finite replacement.
    """

    x_scaled: np.ndarray
    x: np.ndarray
    cost: np.ndarray


@dataclass
class IterationState:
    """Snapshot after one iteration, the same for every algorithm.

    ``best_x`` is physical. ``populations`` maps a name to each population the algorithm
    keeps (PSOGA: ``"pso"`` swarm positions and ``"ga"`` generation; CMA-ES: ``"cmaes"``,
    the sampled generation), in a fixed order. ``mean_cost`` / ``median_cost`` are over
    all of them. ``extras`` holds the algorithm's own diagnostics (PSOGA: the swarm and GA
    bests, stall counters, challengers; CMA-ES: step sizes). ``wall_s`` is the cumulative
    wall time of the optimisation (over resumes), ``iteration_wall_s`` this iteration's, of
    which ``eval_wall_s`` in the evaluator. ``nonfinite`` counts (cumulatively) the
    non-finite costs replaced by the algorithm's ``nan_cost``.
    """

    iteration: int
    evaluations: int
    best_x: np.ndarray
    best_cost: float
    best_info: dict
    mean_cost: float
    median_cost: float
    feasible_share: float | None
    nonfinite: int
    populations: dict[str, Population]
    wall_s: float
    iteration_wall_s: float
    eval_wall_s: float
    extras: dict = field(default_factory=dict)


@dataclass
class OptimizeResult:
    """Outcome of a run. ``history`` holds one JSON-ready dict per iteration."""

    best_x: np.ndarray
    best_cost: float
    best_info: dict
    history: list
    evaluations: int
    wall_s: float
    status: str  # "finished" | "stopped"
    iterations: int
    nonfinite: int


def json_scalar(v):
    """Python scalar for JSON (numpy scalars, bools, strings)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return str(v)
