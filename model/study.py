"""Optimisation runs and studies shared by the CLI (``lunar-ascent optimize`` /
``sensitivity``) and the benchmarks.

:func:`run_optimization` drives :class:`model.psoga.PSOGA` on the coupled problem of
Sec. 3.4 (:class:`model.evaluate.AscentProblem`) and returns the ``result.json`` object
(docs/reproduction.md, "result.json"). :func:`sensitivity` repeats it over particle counts
and seeds (the paper's Fig. 8 study). Nothing here draws random numbers itself: the
optimiser's seeded generator does.
"""
from __future__ import annotations

import json
import math
import os
import threading
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .atomic import atomic_write
from .design import Design
from .evaluate import AscentProblem, evaluate
from .mission import DEFAULT_MISSION, Mission
from .propellants import PROPELLANTS
from .cmaes import CMAES, CMAESOptions, is_cmaes_checkpoint
from .psoga import PSOGA, IterationState, PSOGAOptions
from .stepper import _check_count, check_resumed

__all__ = [
    "DEFAULT_PARTICLES",
    "DEFAULT_ITERATIONS",
    "ALGORITHMS",
    "RESULT_FORMAT",
    "default_options",
    "run_optimization",
    "convergence",
    "write_json_atomic",
    "sensitivity",
]

#: Default population and iteration count of a run. Measured (docs/reproduction.md,
#: "Choosing the defaults"): feasible and within 1 % of the final lambda in < 2 min on
#: the 2-core reference machine for both propellants, >= 4 of 5 seeds.
DEFAULT_PARTICLES = 2000
DEFAULT_ITERATIONS = 200

RESULT_FORMAT = "lunar-ascent-result-1"

#: Optimisers of :func:`run_optimization`: the paper's PSOGA (default) and CMA-ES, kept
#: because it beats PSOGA on our model (docs/benchmarks.md, docs/reproduction.md).
ALGORITHMS = ("psoga", "cmaes")


def default_options(particles: int = DEFAULT_PARTICLES, **changes) -> PSOGAOptions:
    """PSOGA options of a default run (PSOGAOptions defaults, ``particles`` set)."""
    return PSOGAOptions(**{**PSOGAOptions(particles=particles).to_dict(), **changes})


def _check_propellant(propellant: str) -> None:
    if propellant not in PROPELLANTS:
        raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")




def write_json_atomic(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as JSON to a temporary file in the same folder, fsync, ``os.replace``:
    a reader never sees a half-written file. Non-finite floats are written as null."""
    def write(f):
        json.dump(_sanitize(obj), f, indent=1, allow_nan=False, default=_json_default)
        f.write("\n")

    return atomic_write(path, write, binary=False)


def _sanitize(v):
    """JSON has no NaN/inf (an infeasible design's report can hold them): None instead."""
    if isinstance(v, dict):
        return {k: _sanitize(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_sanitize(x) for x in v]
    if isinstance(v, np.ndarray):
        return _sanitize(v.tolist())
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    return v


def _json_default(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"{type(v).__name__} is not JSON serialisable")


def _finite(v):
    """JSON has no NaN/inf: map them to None."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _augment(opt: PSOGA, st: IterationState) -> None:
    """Add the best design's feasibility and terminal errors to the optimiser's history
    entry of this iteration. The history travels inside checkpoints, so a resumed run
    keeps them for the iterations before the stop."""
    h = opt.history[-1]
    bi = st.best_info
    h["best_feasible"] = bool(bi.get("feasible", False))
    for k_in, k_out in (("dh", "best_dh"), ("dv", "best_dv"), ("dtheta", "best_dtheta"),
                        ("a_x_max_g", "best_a_x_max_g"), ("reason", "best_reason")):
        if k_in in bi:
            h[k_out] = _finite(bi[k_in])


def convergence(history: Sequence[dict], rtol: float = 0.01) -> dict:
    """When the run was "done": the first iteration whose best design is feasible and has
    lambda within ``rtol`` of the final best lambda, and that of the first feasible design
    in any batch. Returns iteration, evaluations and wall time of both (None if never)."""
    out = dict(first_feasible_iteration=None, first_feasible_evaluations=None, first_feasible_wall_s=None,
               converged_iteration=None, converged_evaluations=None, converged_wall_s=None, rtol=rtol)
    if not history:
        return out
    for h in history:
        if (h.get("feasible_share") or 0.0) > 0.0:
            out.update(first_feasible_iteration=h["iteration"], first_feasible_evaluations=h["evaluations"],
                       first_feasible_wall_s=h["wall_s"])
            break
    last = history[-1]
    lam_f = last.get("best_lambda")
    if not last.get("best_feasible") or not lam_f:
        return out
    for h in history:
        lam = h.get("best_lambda")
        if h.get("best_feasible") and lam and abs(lam - lam_f) <= rtol * abs(lam_f):
            out.update(converged_iteration=h["iteration"], converged_evaluations=h["evaluations"],
                       converged_wall_s=h["wall_s"])
            break
    return out


def run_optimization(propellant: str, particles: int | None = None, iterations: int = DEFAULT_ITERATIONS,
                     seed: int | None = None, options: PSOGAOptions | None = None,
                     callback: Callable[[IterationState], Any] | None = None,
                     callbacks: Iterable[Callable[[IterationState], Any]] = (),
                     stop: threading.Event | None = None,
                     checkpoint: str | os.PathLike | None = None, checkpoint_every: int = 10,
                     resume: str | os.PathLike | None = None,
                     evaluator: Callable[[np.ndarray], Any] | None = None,
                     mission: Mission = DEFAULT_MISSION, extra_settings: dict | None = None,
                     algorithm: str | None = None, cmaes_options: CMAESOptions | None = None) -> dict:
    """Run PSOGA (or CMA-ES) on the ascent problem of ``propellant`` and return the result.json object.

    Parameters
    ----------
    propellant : "lox-wax" | "h2o2-hdpe".
    particles : population N; default ``options.particles`` if options are given, else
        :data:`DEFAULT_PARTICLES`. With ``options`` it must agree with ``options.particles``.
    iterations : TOTAL update iterations after the initial evaluation (iteration 0); a
        resumed run continues up to this total, so it ends where an uninterrupted run would.
    seed : seed of the optimiser's generator.
    callback, callbacks : called with the :class:`IterationState` after every iteration (the
        progress bar, rerun streaming, ...). Any of them returning True stops the run.
    stop : a set event stops the run after the current iteration (status "stopped").
    checkpoint, checkpoint_every : write the optimiser state atomically to ``checkpoint``
        (.npz) every ``checkpoint_every`` iterations and at the end.
    resume : a checkpoint to continue from (its seed, options and particle count are used;
        given ``seed``/``particles``/``options`` must agree with it).
    evaluator : replaces ``problem.evaluate`` (a parallel backend; must be row-wise).
    algorithm : "psoga" (default, the paper's) or "cmaes" (:class:`model.cmaes.CMAES`); when
        resuming, None takes it from the checkpoint. For "cmaes", ``particles`` is the
        population per generation (``cmaes_options.popsize``), ``options`` must be None,
        and the checkpoint is a pickle (:meth:`model.cmaes.CMAES.save_checkpoint`).
    cmaes_options : CMA-ES options (default :class:`model.cmaes.CMAESOptions` with
        ``popsize = particles``).

    Returns
    -------
    dict with ``format``, ``settings`` (every PSOGA option, seed, propellant, particles,
    iterations, mission), ``design`` (best, :meth:`Design.to_dict`), ``report``
    (:meth:`Evaluation.report` of the best re-evaluated alone), ``history`` (per iteration),
    ``convergence`` (:func:`convergence`), ``best_cost``, ``lambda``, ``feasible``,
    ``iterations``, ``wall_s`` (optimiser wall time, cumulative over resumes),
    ``evaluations``, ``nonfinite``, ``status`` ("finished" | "stopped").
    """
    _check_propellant(propellant)
    iterations = _check_count("iterations", iterations, 0)
    checkpoint_every = _check_count("checkpoint_every", checkpoint_every, 1)
    problem = AscentProblem(propellant, mission)
    cbs = ([callback] if callback is not None else []) + list(callbacks)
    if algorithm is not None and algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm = {algorithm!r} is not known; allowed: {', '.join(ALGORITHMS)}")
    if resume is not None and Path(resume).exists():
        found = "cmaes" if is_cmaes_checkpoint(resume) else "psoga"
        if algorithm is not None and algorithm != found:
            raise ValueError(f"algorithm = {algorithm!r} differs from the checkpoint's ({found!r}); "
                             "omit it when resuming")
        algorithm = found
    algorithm = algorithm or "psoga"
    if algorithm == "cmaes":
        if options is not None:
            raise ValueError("options (PSOGAOptions) given with algorithm = 'cmaes'; use cmaes_options")
        opt = _make_cmaes(problem, particles, seed, cmaes_options, resume, iterations, evaluator)
    elif cmaes_options is not None:
        raise ValueError("cmaes_options given with algorithm = 'psoga'; use options")
    elif resume is not None:
        opt = PSOGA.from_checkpoint(resume, problem, evaluator=evaluator)
        check_resumed(opt, size_name="particles", size=opt.options.particles, given_size=particles, options=options,
                      seed=seed, iterations=iterations)
    else:
        if options is None:
            options = default_options(particles if particles is not None else DEFAULT_PARTICLES)
        elif particles is not None and particles != options.particles:
            raise ValueError(f"particles = {particles} differs from options.particles = {options.particles}")
        seed = _check_count("seed", 0 if seed is None else seed, 0)
        opt = PSOGA(problem, options, seed=seed, evaluator=evaluator)

    def each_iteration(st):
        _augment(opt, st)
        request = False
        for cb in cbs:  # every callback sees every state, even after one asks to stop
            ret = cb(st)
            request |= isinstance(ret, (bool, np.bool_)) and bool(ret)
        return request

    done = opt.iteration if opt.initialized else 0
    res = opt.run(max(0, iterations - done), callback=each_iteration, stop=stop, checkpoint_path=checkpoint,
                  checkpoint_every=checkpoint_every)

    ev = evaluate(res.best_x[None, :], propellant, mission)
    report = ev.report(0)
    history = [{k: _finite(v) for k, v in h.items()} for h in res.history]
    pop = opt.options.popsize if algorithm == "cmaes" else opt.options.particles
    settings = dict(propellant=propellant, particles=pop, iterations=iterations, algorithm=algorithm,
                    seed=opt.seed, options=opt.options.to_dict(), mission=mission.to_dict(),
                    resumed_from=str(resume) if resume is not None else None)
    if extra_settings:
        settings.update(extra_settings)
    return dict(
        format=RESULT_FORMAT,
        settings=settings,
        design=Design.from_array(res.best_x, propellant).to_dict(),
        report=report,
        history=history,
        convergence=convergence(history),
        best_cost=float(res.best_cost),
        **{"lambda": float(report["lambda"])},
        feasible=bool(report["feasible"]),
        iterations=int(res.iterations),
        wall_s=float(res.wall_s),
        evaluations=int(res.evaluations),
        nonfinite=int(res.nonfinite),
        status=res.status,
    )


def _make_cmaes(problem, particles, seed, cmaes_options, resume, iterations, evaluator) -> CMAES:
    """The CMA-ES optimiser of :func:`run_optimization`: new, or resumed from a checkpoint."""
    if resume is not None:
        opt = CMAES.from_checkpoint(resume, problem, evaluator=evaluator)
        check_resumed(opt, size_name="popsize", size=opt.options.popsize, given_size=particles,
                      options=cmaes_options, seed=seed, iterations=iterations)
        return opt
    if cmaes_options is None:
        cmaes_options = CMAESOptions() if particles is None else CMAESOptions(popsize=particles)
    elif particles is not None and particles != cmaes_options.popsize:
        raise ValueError(f"particles = {particles} differs from cmaes_options.popsize = {cmaes_options.popsize}")
    seed = _check_count("seed", 0 if seed is None else seed, 0)
    return CMAES(problem, cmaes_options, seed=seed, evaluator=evaluator)


# --------------------------------------------------------------------------------------
# Sensitivity study (Fig. 8)
# --------------------------------------------------------------------------------------
def sensitivity(propellant: str, particles: Sequence[int], seeds: Sequence[int], iterations: int,
                options: PSOGAOptions | None = None, out_dir: str | os.PathLike | None = None,
                callbacks_for: Callable[[int, int], Iterable[Callable]] | None = None,
                stop: threading.Event | None = None, evaluator=None,
                mission: Mission = DEFAULT_MISSION, client=None) -> dict:
    """Run every (particle count, seed) pair for ``iterations`` and collect the best-cost
    curves (paper Fig. 8: cost versus iteration for several population sizes).

    ``client`` (a ``distributed.Client``): run the pairs as independent tasks on that
    Dask cluster (:func:`model.backends.run_many`) instead of one after the other here;
    each task is a whole :func:`run_optimization`, the results are the same.

    ``options`` (particles ignored) apply to every run. ``callbacks_for(N, seed)`` may return
    callbacks for that run (e.g. a progress bar). With ``out_dir``, writes
    ``sensitivity.json``, ``sensitivity.csv`` and ``sensitivity.png`` there (and each run's
    result as ``run_N<N>_s<seed>.json``). Returns the sensitivity.json object.
    """
    _check_propellant(propellant)
    if not particles:
        raise ValueError("particles is empty; give at least one particle count")
    if not seeds:
        raise ValueError("seeds is empty; give at least one seed")
    base = (options or PSOGAOptions()).to_dict()
    runs = []
    out = Path(out_dir) if out_dir is not None else None
    status = "finished"
    pairs = [(int(n), int(s)) for n in particles for s in seeds]
    if client is not None:
        from .backends import RunTask, run_many, run_study_task

        if mission != DEFAULT_MISSION:
            raise ValueError("mission: the cluster path runs the default mission only")
        tasks = [RunTask(propellant, n, s, int(iterations), options={k: v for k, v in base.items() if k != "particles"})
                 for n, s in pairs]
        results = iter(run_many(tasks, client, runner=run_study_task))
    else:
        results = None
    for n, s in pairs:
        if True:  # one run per (N, seed): here, or its result from the cluster
            if results is not None:
                r = next(results)
            else:
                o = PSOGAOptions.from_dict({**base, "particles": int(n)})
                cbs = list(callbacks_for(n, s)) if callbacks_for is not None else []
                r = run_optimization(propellant, iterations=iterations, seed=int(s), options=o, callbacks=cbs,
                                     stop=stop, evaluator=evaluator, mission=mission)
            if out is not None:
                write_json_atomic(out / f"run_N{n}_s{s}.json", r)
            runs.append(dict(
                particles=int(n), seed=int(s), status=r["status"], wall_s=r["wall_s"],
                evaluations=r["evaluations"], best_cost=r["best_cost"], **{"lambda": r["lambda"]},
                feasible=r["feasible"], convergence=r["convergence"],
                iteration=[h["iteration"] for h in r["history"]],
                curve_best_cost=[h["best_cost"] for h in r["history"]],
                curve_best_lambda=[h.get("best_lambda") for h in r["history"]],
                curve_evaluations=[h["evaluations"] for h in r["history"]],
                curve_wall_s=[h["wall_s"] for h in r["history"]],
            ))
            if r["status"] == "stopped":
                status = "stopped"
                break
    data = dict(format="lunar-ascent-sensitivity-1", propellant=propellant, particles=[int(n) for n in particles],
                seeds=[int(s) for s in seeds], iterations=int(iterations), options=base, status=status, runs=runs)
    if out is not None:
        write_json_atomic(out / "sensitivity.json", data)
        write_sensitivity_csv(out / "sensitivity.csv", data)
        plot_sensitivity(out / "sensitivity.png", data)
    return data


def write_sensitivity_csv(path: str | os.PathLike, data: dict) -> Path:
    """Long-format CSV: particles, seed, iteration, evaluations, wall_s, best_cost, best_lambda."""
    path = Path(path)
    lines = ["particles,seed,iteration,evaluations,wall_s,best_cost,best_lambda"]
    for r in data["runs"]:
        for it, ev, w, c, lam in zip(r["iteration"], r["curve_evaluations"], r["curve_wall_s"],
                                     r["curve_best_cost"], r["curve_best_lambda"]):
            lam_s = "" if lam is None else f"{lam:.10g}"
            lines.append(f"{r['particles']},{r['seed']},{it},{ev},{w:.4f},{c:.10g},{lam_s}")
    return atomic_write(path, lambda f: f.write("\n".join(lines) + "\n"), binary=False)


def plot_sensitivity(path: str | os.PathLike, data: dict) -> Path:
    """PNG of best cost versus iteration, one colour per particle count (Fig. 8)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    counts = sorted({r["particles"] for r in data["runs"]})
    cmap = plt.get_cmap("viridis")
    for r in data["runs"]:
        k = counts.index(r["particles"])
        col = cmap(k / max(1, len(counts) - 1) * 0.9)
        c = np.asarray(r["curve_best_cost"], float)
        ax.plot(r["iteration"], c, color=col, lw=1.2,
                label=f"N = {r['particles']}" if r["seed"] == data["seeds"][0] else None,
                ls=["-", "--", ":", "-."][data["seeds"].index(r["seed"]) % 4])
    ax.set_yscale("log")
    finite = [min(r["curve_best_cost"]) for r in data["runs"] if r["curve_best_cost"]]
    if finite:
        lo = min(finite)
        ax.set_ylim(lo * 0.98, lo * 1.6)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost f (Eq. 34)")
    ax.set_title(f"PSOGA sensitivity to the population size ({data['propellant']}; line style = seed)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
