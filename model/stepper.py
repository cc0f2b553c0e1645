"""The run loop shared by the optimisers (PSOGA, CMA-ES): one ``step()`` per iteration,
a callback after each, a stop event, atomic checkpoints every K iterations and at the end.

A subclass provides ``step() -> IterationState``, ``save_checkpoint(path)`` and the
attributes ``initialized``, ``iteration``, ``best_x`` (unit box), ``best_cost``,
``best_info``, ``history``, ``evaluations``, ``wall_s``, ``nonfinite``, ``to_physical``.
"""
from __future__ import annotations

import os
import threading
from dataclasses import asdict, fields
from typing import Any, Callable, Mapping

import numpy as np


def _check_count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} = {value!r} is not allowed; need an integer >= {minimum}")
    return int(value)


class OptionsMixin:
    """``to_dict`` / ``from_dict`` for the optimisers' frozen option dataclasses; an unknown
    field is a ValueError naming it and the known ones."""

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping):
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} field(s) {unknown}; known: {', '.join(sorted(known))}")
        return cls(**dict(d))


def check_resumed(opt, *, size_name: str, size, given_size, options, seed, iterations) -> None:
    """A resumed optimiser must agree with what the caller also passed (None = not given)."""
    if given_size is not None and given_size != size:
        raise ValueError(f"particles = {given_size} differs from the checkpoint's {size_name} ({size}); "
                         f"omit it when resuming")
    if options is not None and options != opt.options:
        raise ValueError("options differ from the checkpoint's; omit them when resuming")
    if seed is not None and seed != opt.seed:
        raise ValueError(f"seed = {seed} differs from the checkpoint's ({opt.seed}); omit it when resuming")
    if opt.iteration > iterations:
        raise ValueError(f"iterations = {iterations} is below the checkpoint's iteration "
                         f"({opt.iteration}); give the total iteration count")


class SteppingOptimizer:
    _last_state = None

    def _setup(self, problem, seed, evaluator, nan_cost, min_dims: int = 1) -> None:
        """Checks and state common to the optimisers: seed, box bounds, evaluator, the
        finite cost that replaces non-finite ones (option, else problem.infeasible_cost)."""
        from .psoga import DEFAULT_NAN_COST

        self.problem = problem
        self.seed = _check_count("seed", seed, 0)
        lo = np.asarray(problem.lower, dtype=float).reshape(-1)
        hi = np.asarray(problem.upper, dtype=float).reshape(-1)
        if lo.shape != hi.shape or lo.size < min_dims:
            raise ValueError(f"problem.lower (shape {lo.shape}) and problem.upper (shape {hi.shape}) "
                             f"must be of equal shape (d,) with d >= {min_dims}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
            raise ValueError(f"problem bounds must be finite with upper >= lower; got lower = {lo}, upper = {hi}")
        self.lower, self.upper = lo, hi
        self.d = lo.size
        self._evaluator = evaluator if evaluator is not None else problem.evaluate
        self.nan_cost = float(nan_cost) if nan_cost is not None else \
            float(getattr(problem, "infeasible_cost", DEFAULT_NAN_COST))

    @property
    def state(self):
        """The last iteration's state (None before the first step)."""
        return self._last_state

    def result(self, status: str = "finished"):
        from .psoga import OptimizeResult

        if not self.initialized:
            raise ValueError("no result yet: the optimiser has not run an iteration")
        return OptimizeResult(
            best_x=self.to_physical(self.best_x), best_cost=self.best_cost,
            best_info=dict(self.best_info), history=[dict(h) for h in self.history],
            evaluations=self.evaluations, wall_s=self.wall_s, status=status,
            iterations=self.iteration, nonfinite=self.nonfinite,
        )

    def run(self, iterations: int, callback: Callable[[Any], Any] | None = None,
            stop: threading.Event | None = None, checkpoint_path: str | os.PathLike | None = None,
            checkpoint_every: int = 10):
        """Run ``iterations`` more update iterations (after iteration 0, if not done yet).

        ``callback(state)`` is called after every iteration, including iteration 0; if it
        returns True (a bool; other truthy values are ignored, so a lambda returning e.g. a
        tuple cannot stop a run by accident), or ``stop`` is set, the run ends after the
        current iteration with status "stopped". With ``checkpoint_path``, a checkpoint is
        written every ``checkpoint_every`` iterations and when the run ends.
        """
        iterations = _check_count("iterations", iterations, 0)
        checkpoint_every = _check_count("checkpoint_every", checkpoint_every, 1)
        status = "finished"
        saved_at = None
        target = (self.iteration if self.initialized else 0) + iterations
        while not self.initialized or self.iteration < target:
            st = self.step()
            ret = callback(st) if callback is not None else None
            request = isinstance(ret, (bool, np.bool_)) and bool(ret)
            if checkpoint_path is not None and st.iteration % checkpoint_every == 0:
                self.save_checkpoint(checkpoint_path)
                saved_at = st.iteration
            if request or (stop is not None and stop.is_set()):
                status = "stopped"
                break
        if checkpoint_path is not None and saved_at != self.iteration:
            self.save_checkpoint(checkpoint_path)
        return self.result(status)
