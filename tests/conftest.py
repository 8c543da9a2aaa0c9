import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def bang_bang_reached(A, B, w_max, k, n=20001):
    """|x_k(T)| reached from x(0) = 0 by the input that maximises it, w_j = w_max_j
    sign(h_kj(T - t)) with h = e^(A t) B, integrated by scipy's lsim (a second method beside
    the L1 bound's quadrature); T = 40 / (slowest decay rate)."""
    from scipy import linalg, signal

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    wv = np.asarray(w_max, float)
    T = 40.0 / -np.linalg.eigvals(A).real.max()
    t = np.linspace(0.0, T, n)
    Phi = linalg.expm(A * (t[1] - t[0]))
    h = np.empty((t.size, B.shape[1]))
    x = B.copy()
    for i in range(t.size):
        h[i] = x[k]
        x = Phi @ x  # e^(A t_{i+1}) B
    u = np.sign(h[::-1]) * wv
    n_x = A.shape[0]
    _, y, _ = signal.lsim((A, B, np.eye(n_x)[k:k + 1], np.zeros((1, B.shape[1]))), u, t,
                          interp=False)
    return abs(float(np.ravel(y)[-1]))


#: Modules that take longest from a fresh clone (compiling their own kernels, subprocesses),
#: heaviest first: with ``--dist loadscope`` each worker takes whole modules in this order, so
#: the long ones start at once and the short ones fill in behind them.
#: ``test_plant_levels`` and ``test_sampling`` compile the rigid, rotors and sampled kernels
#: early, so that the other modules on those levels (last, in file order) load them from the
#: disk cache instead of compiling them a second time on the other worker.
HEAVY_FIRST = ("test_report", "test_lane_cache", "test_reference", "test_lanes",
               "test_plant_levels", "test_slack_cable_files", "test_slack_cable",
               "test_user_controllers", "test_findings", "test_sampling", "test_hygiene",
               "test_study_records", "test_beyond_levels",
               "test_loops", "test_bounds", "test_dynamics", "test_montecarlo", "test_wind",
               "test_vecmath")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}

    def key(item):
        return rank.get(item.module.__name__.rsplit(".", 1)[-1], len(rank))

    items.sort(key=key)  # stable: the order within a module is kept


def target_has(feature: str) -> bool:
    """Whether the CPU numba compiles for has ``feature`` (``"+avx2"``, ...): numba's feature
    string when one is set (``NUMBA_CPU_NAME``/``NUMBA_CPU_FEATURES``, as in an emulated other
    CPU: an empty string is a baseline x86-64), else the host's."""
    import numba

    feats = numba.config.CPU_FEATURES
    if feats is not None:
        return feature in [f.strip() for f in feats.split(",")]
    import llvmlite.binding as llvm

    return feature in llvm.get_host_cpu_features().flatten()
