"""The generic optimiser layer: it knows a problem only through its bounds and a batch
cost function (:class:`~model.optim.types.Problem`) and never imports the physics
(an import-rule test enforces it, tests/test_architecture.py).

* :mod:`~model.optim.types` - Problem, EvalResult, Population, IterationState, OptimizeResult;
* :mod:`~model.optim.stepper` - the run loop, scaling, batch evaluation, checkpoints;
* :mod:`~model.optim.checkpoint` - the one checkpoint container, tagged with the algorithm;
* :mod:`~model.optim.psoga`, :mod:`~model.optim.cmaes` - the algorithms;
* :mod:`~model.optim.registry` - name -> class, options, population field, checkpoint reader;
* :mod:`~model.optim.backends` - batch evaluators of a problem object (in-process, Dask).
"""
