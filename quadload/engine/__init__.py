"""The simulator's engine: the closed loop both engines run and the two step loops over it.

Modules (imports go downwards only; :mod:`quadload.simulate` is the public entry point):

``layout``
    Named layouts of a log row, the metrics, the held wind, a run's status.
``args``
    The named argument bundles of the kernels (named tuples numba passes as structs).
``binding``
    Binding a controller's law, a plant level's step or a sampler into a kernel.
``closed_loop``
    RK4, log row, metrics and the step phases (held mass, gust and wind force, divergence),
    each written once as a scalar kernel.
``scalar``
    The scalar step loop (one run per thread) and the selection of its kernels.
``_lanify``, ``_lanemath``, ``lanes``
    The lane engine: the closed loop's kernels generated in lanes, the lane step loop.
``result``
    :class:`SimResult`.
"""
