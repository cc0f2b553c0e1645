"""Command-line options for the evaluation backend (shared by `optimize` and the study).

Usage in a sub-command module::

    from explorer.cli.backend import add_backend_arguments, evaluator_from_args

    def add_parser(sub):
        p = sub.add_parser("optimize", ...)
        add_backend_arguments(p)

    def run(args):
        problem = AscentProblem(args.propellant)
        evaluator = evaluator_from_args(args, problem)   # None -> in-process default
        try:
            ... run_optimization(..., evaluator=evaluator)
        finally:
            if evaluator is not None:
                evaluator.close()                        # stops a --workers cluster

See docs/cluster.md.
"""
from __future__ import annotations

import argparse


def add_backend_arguments(parser: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    """Add ``--dask ADDRESS``, ``--workers N`` and ``--chunk-size ROWS`` to ``parser``."""
    from model.optim.backends import DEFAULT_CHUNK_SIZE, DEFAULT_RETRIES

    g = parser.add_argument_group(
        "evaluation backend",
        "default: in-process vectorised numpy. Dask needs `pip install lunar-ascent[cluster]` (docs/cluster.md)")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="evaluate on a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    where.add_argument("--workers", metavar="N", type=int, default=None,
                       help="start a local Dask cluster of N single-threaded worker processes")
    g.add_argument("--chunk-size", metavar="ROWS", type=int, default=None,
                   help=f"designs per Dask task (default {DEFAULT_CHUNK_SIZE}; with --workers N, the population / N: "
                        "one task per local worker); without --dask/--workers, "
                        "evaluate in-process in chunks of ROWS (same results as Dask with that chunk size)")
    g.add_argument("--retries", metavar="K", type=int, default=DEFAULT_RETRIES,
                   help=f"re-runs of a Dask task that raised (default {DEFAULT_RETRIES}); "
                        "tasks of a lost worker are re-run by the scheduler anyway")
    return g


def evaluator_from_args(args: argparse.Namespace, problem, batch: int | None = None):
    """The evaluator chosen by the options, or None for the in-process default.

    ``batch``: the designs per evaluation (the population), if known. With ``--workers N``
    and no ``--chunk-size`` the chunks are then ceil(batch / N) rows, one task per local
    worker: each task costs the Dask path ~20 ms here, so 10 tasks of 1,000 rows took
    ~21 % of a 10,000-particle PSOGA iteration and 2 tasks ~7 % (docs/benchmarks.md,
    "Per-iteration breakdown"). The model is row-wise, so the results are the same bits.

    ``--dask``/``--workers`` give a :class:`model.optim.backends.DaskEvaluator` (the caller
    must ``close()`` it); ``--chunk-size`` alone gives a chunked
    :class:`model.optim.backends.InProcessEvaluator`. Bad values raise ValueError.
    """
    from model.optim.backends import DEFAULT_CHUNK_SIZE, DEFAULT_RETRIES, DaskEvaluator, InProcessEvaluator

    address = getattr(args, "dask", None)
    workers = getattr(args, "workers", None)
    chunk = getattr(args, "chunk_size", None)
    retries = getattr(args, "retries", DEFAULT_RETRIES)
    if address is not None and workers is not None:
        raise ValueError(f"--dask {address} and --workers {workers} were both given; use one of them")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers = {workers} is not allowed; expected a positive number of processes")
    if chunk is not None and chunk < 1:
        raise ValueError(f"--chunk-size = {chunk} is not allowed; expected a positive number of rows")
    if retries is not None and retries < 0:
        raise ValueError(f"--retries = {retries} is not allowed; expected an integer >= 0")
    if address is None and workers is None:
        return None if chunk is None else InProcessEvaluator(problem, chunk_size=chunk)
    if address is not None and "://" not in address and ":" not in address:
        raise ValueError(f"--dask = {address!r} is not allowed; expected a scheduler address such as tcp://host:8786")
    if chunk is None:
        chunk = DEFAULT_CHUNK_SIZE
        if workers is not None and batch:
            chunk = -(-int(batch) // int(workers))
    return DaskEvaluator(problem, address=address, workers=workers, chunk_size=chunk, retries=retries)
