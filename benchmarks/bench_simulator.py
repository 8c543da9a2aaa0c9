"""Simulator speed, measured against baselines in the same process (not part of the tests).

Usage::

    python benchmarks/bench_simulator.py [--quick] [--json FILE] [--skip-iosys] [--sizes 1 16 256]
        [--sections scalar cold_start ...] [--baseline DIR]

Sections:

* open loop: 40 s at dt = 1e-3 with a swinging payload under hover thrust, one run
  and a batch of 256, against ``scipy.integrate.solve_ivp`` (RK45, rtol = 1e-9) on the same
  right-hand side (the compiled ``closed_loop_rhs`` called through Python);
* closed loop: Scenario 3 without wind randomness differences (wind off, payload
  schedule on) for one run against ``solve_ivp`` and python-control's
  ``input_output_response`` on the I/O system of :mod:`analysis.linear.loops` (same equations);
* batch throughput of Scenario 3 with wind for 1, 16, 256, 1024 runs (simulated s per wall s),
  each size in a fresh subprocess for its peak memory (max RSS);
* user controllers: per-run cost of a user numba controller running the paper's law
  (the same arithmetic as the built-in), of the example's PD law, and of a python-control
  ``NonlinearIOSystem`` PD through the slower path, against the built-in, Scenario 3 dynamics;
* scalar path: a 40-s Scenario 3 run (designed, dt = 1 ms, payload schedule), wind
  off and on, one run and a batch of 16, best of 5 per process, per-run wall time; with
  ``--baseline DIR`` (a copy of an older version, e.g. ``git archive 5dc3794 | tar -x -C DIR``)
  the same measurement of that version in alternating subprocesses, and the ratio old / new;
* cold start: first call in a fresh process with an empty numba cache vs a warm cache, and the
  CPU time of compiling the default kernels (one run, then a batch of 2; with ``--baseline``
  also that version's);
* the default ``quadload report``: total and per-stage wall time;
* vector maths: ns per element of :mod:`quadload.vecmath`'s ``sin``, ``cos``,
  ``sincos``, ``asin``, ``atan2`` in compiled loops (with and without fastmath) against numpy's
  ufuncs and against a compiled loop calling numpy's function, on arrays of 8 (a lane block;
  repeated inside the compiled loop) and of 1e6 elements;
* plant levels: a 40-s Scenario 3 run (designed, Dryden wind, payload schedule) on the
  ``paper``, ``rigid`` and ``rotors`` levels, and on ``paper`` with 50-Hz sampled control,
  5 ms delay and sensor noise (the designed law diverges on ``rotors`` at 50 Hz, so that
  run would not last 40 s); best of 5, CPU time of one run (one thread), in one process;
* lanes: the lane engine (``simulate(engine="lanes")``) on Scenario 3 with wind:
  compile time, one block of 8 on one thread and a batch on both threads against the scalar
  path, the 1024-run study, runs per second, and the block right-hand side's GFLOP/s (its
  packed operations counted in its assembly) against one core's FMA-loop peak.

Every ratio is measured in this run; nothing is compared with a stored number.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from quadload.controllers import make_controller  # noqa: E402
from quadload.params import PlantParams  # noqa: E402
from quadload.simulate import STATE_SIZE, closed_loop_rhs, simulate  # noqa: E402
from quadload.trajectory import REF_SIZE, Helix, MassSchedule  # noqa: E402

PLANT = PlantParams()
Q0 = np.array([0, 0, 0, 0.5, -0.3, 0, 0, 0.0])
QD0 = np.array([0, 0, 0, 0.4, 0.2, 0, 0, 0.0])


def _rhs_for(ctrl, plant=PLANT, reference=None, m_l=None, fw=None):
    """A Python callable f(t, s) around the compiled closed-loop right-hand side."""
    reference = reference or Helix()
    P = ctrl.pack(plant)
    traj = reference.pack()
    plant_p = np.array([plant.m_q, plant.l, plant.g, *plant.inertia, 1.0])
    fw = np.zeros(8) if fw is None else fw
    ref = np.empty(REF_SIZE)
    aux = np.empty(ctrl.outputs.size)
    sched = m_l or (lambda t: plant.m_l)

    def f(t, s):
        ds = np.empty(STATE_SIZE)
        closed_loop_rhs(t, np.ascontiguousarray(s), sched(t), fw, P, traj, plant_p, ref, ds, aux)
        return ds

    return f


def timed(fn, repeat=3):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def open_loop(t_final=40.0, dt=1e-3, batch=256):
    from scipy.integrate import solve_ivp

    ctrl = make_controller("open_loop", open_loop_thrust=(0, 0, PLANT.m_total * PLANT.g))
    kw = dict(plant=PLANT, t_final=t_final, dt=dt, q0=Q0, qd0=QD0, log_every=1000)
    simulate(ctrl, **{**kw, "t_final": 0.01})  # compile (or load the cache) outside the timing
    t1, r1 = timed(lambda: simulate(ctrl, **kw))
    tb, rb = timed(lambda: simulate([ctrl] * batch, **kw), repeat=1)
    f = _rhs_for(ctrl)
    s0 = np.zeros(STATE_SIZE)
    s0[:8], s0[8:16] = Q0, QD0
    ti, sol = timed(lambda: solve_ivp(f, (0, t_final), s0, method="RK45", rtol=1e-9,
                                      atol=1e-12), repeat=1)
    diff = np.abs(r1.last_state[0, :16] - sol.y[:16, -1]).max()
    return {"t_final_s": t_final, "dt_s": dt,
            "toolkit_one_run_s": t1, "toolkit_batch_s": tb, "batch": batch,
            "solve_ivp_rk45_s": ti, "solve_ivp_nfev": int(sol.nfev),
            "ratio_solve_ivp_over_toolkit_one_run": ti / t1,
            "ratio_solve_ivp_x_batch_over_toolkit_batch": ti * batch / tb,
            "final_state_max_abs_diff": float(diff)}


def closed_loop_single(t_final=40.0, dt=1e-3, iosys=True):
    """Scenario 3 dynamics without wind (both integrators see the same deterministic loop)."""
    from scipy.integrate import solve_ivp

    sched = MassSchedule(times=(0.0, 10.0, 20.0), masses=(1.5, 1.0, 0.5))
    ctrl = make_controller("designed")
    kw = dict(plant=PLANT, t_final=t_final, dt=dt, mass_schedule=sched, log_every=10)
    simulate(ctrl, **{**kw, "t_final": 0.01})
    t1, r1 = timed(lambda: simulate(ctrl, **kw))
    f = _rhs_for(ctrl, m_l=lambda t: float(sched.at(t)))
    s0 = np.zeros(STATE_SIZE)
    s0[16:] = ctrl.initial_state(np.zeros(8), np.zeros(8), PLANT, 1.5)
    t_eval = r1.t
    ti, sol = timed(lambda: solve_ivp(f, (0, t_final), s0, method="RK45", rtol=1e-9,
                                      atol=1e-12, t_eval=t_eval), repeat=1)
    q_tk = r1.series("q")[0, :, :3]
    out = {"t_final_s": t_final, "toolkit_one_run_s": t1, "solve_ivp_rk45_s": ti,
           "ratio_solve_ivp_over_toolkit": ti / t1,
           "max_position_diff_vs_solve_ivp_m": float(np.abs(q_tk - sol.y[:3].T).max())}
    if iosys:
        import control

        from analysis.linear.loops import closed_loop_iosys, interconnected_loop

        T = np.arange(0, t_final + dt / 2, dt)
        # one callback around the compiled right-hand side, and the loop as a python-control
        # user builds it (plant and controller I/O systems joined by interconnect); RK45 at the
        # same tolerances for both
        for tag, sys_ in (("compiled_rhs", closed_loop_iosys(ctrl, PLANT, reference=Helix(),
                                                             mass_schedule=sched)),
                          ("interconnect", interconnected_loop(ctrl, PLANT, Helix(),
                                                               mass_schedule=sched))):
            tio, resp = timed(lambda s=sys_: control.input_output_response(
                s, T, 0.0, X0=s0, solve_ivp_method="RK45",
                solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-12}), repeat=1)
            qi = np.asarray(resp.states)[:3, ::10].T
            out.update({f"input_output_response_{tag}_s": tio,
                        f"ratio_input_output_response_{tag}_over_toolkit": tio / t1,
                        f"max_position_diff_vs_input_output_response_{tag}_m":
                            float(np.abs(q_tk - qi[: len(q_tk)]).max())})
    return out


def user_controllers(t_final=40.0, iosys_t_final=2.0):
    """Per-run cost of users' controllers against the built-in (Scenario 3 dynamics, no wind)."""
    import importlib.util

    import numba

    from quadload.controllers import Controller, IOSystemController
    from quadload.controllers.backstepping import backstepping_law

    sched = MassSchedule(times=(0.0, 10.0, 20.0), masses=(1.5, 1.0, 0.5))
    kw = dict(plant=PLANT, t_final=t_final, mass_schedule=sched, log_every=10)
    designed = make_controller("designed")

    class SameArithmetic(Controller):  # a user's kernel doing exactly the built-in's arithmetic
        states = designed.states
        diagnostics = designed.diagnostics
        label = "user_backstepping"
        # the law's body compiled as a user's NumbaController compiles a law (inlined)
        kernel = staticmethod(numba.njit(inline="always", error_model="numpy")(
            backstepping_law.py_func))

        def pack(self, plant):
            return designed.pack(plant)

        def initial_state(self, q0, qd0, plant, m_l0):
            return designed.initial_state(q0, qd0, plant, m_l0)

    spec = importlib.util.spec_from_file_location(
        "custom_controller",
        os.path.join(os.path.dirname(HERE), "examples", "custom_controller.py"))
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    out = {"t_final_s": t_final}
    simulate(designed, **{**kw, "t_final": 0.01})
    out["builtin_designed_one_run_s"] = timed(lambda: simulate(designed, **kw), repeat=5)[0]
    for tag, c in (("user_numba_same_arithmetic", SameArithmetic()), ("user_numba_pd", ex.PD)):
        t0 = time.perf_counter()
        simulate(c, **{**kw, "t_final": 0.01})
        out[f"{tag}_first_call_s"] = time.perf_counter() - t0  # compiles the batch kernel
        out[f"{tag}_one_run_s"] = timed(lambda c=c: simulate(c, **kw), repeat=5)[0]
    # a single run runs on this thread, a batch over threads (sensitive to other load on the
    # cores): a batch of 2 puts the user's and the built-in kernel on the same footing
    same = SameArithmetic()
    simulate([same, same], **{**kw, "t_final": 0.01})
    out["builtin_designed_batch2_per_run_s"] = timed(
        lambda: simulate([designed, designed], **kw), repeat=5)[0] / 2
    out["user_numba_same_arithmetic_batch2_per_run_s"] = timed(
        lambda: simulate([same, same], **kw), repeat=5)[0] / 2
    out["ratio_user_same_arithmetic_over_builtin"] = (out["user_numba_same_arithmetic_one_run_s"]
                                                      / out["builtin_designed_one_run_s"])
    out["ratio_user_same_arithmetic_over_builtin_batch2"] = (
        out["user_numba_same_arithmetic_batch2_per_run_s"]
        / out["builtin_designed_batch2_per_run_s"])
    import control

    g = ex.PDGains()
    m = PLANT.m_q + PLANT.m_l

    def pd_out(t, x, u, params):
        q, qd, ref = u[:8], u[8:16], u[16:]
        U = m * (ref[6:9] + np.asarray(g.kp) * (ref[0:3] - q[0:3])
                 + np.asarray(g.kd) * (ref[3:6] - qd[0:3]))
        U[2] += m * PLANT.g
        tgt = np.array([0.0, 0.0, ref[9]])
        tau = np.asarray(PLANT.inertia) * (np.asarray(g.kp_att) * (tgt - q[5:8])
                                           - np.asarray(g.kd_att) * qd[5:8])
        return np.concatenate([U, tau])

    io = IOSystemController(control.nlsys(None, pd_out, inputs=28, outputs=6, name="pd_io"))
    simulate(io, **{**kw, "t_final": 0.01})
    tio = timed(lambda: simulate(io, **{**kw, "t_final": iosys_t_final}), repeat=1)[0]
    out.update({"python_control_pd_t_final_s": iosys_t_final,
                "python_control_pd_run_s": tio,
                "python_control_pd_per_40s_run_s_extrapolated": tio * 40.0 / iosys_t_final,
                "ratio_python_control_pd_over_user_numba_pd":
                    tio * t_final / iosys_t_final / out["user_numba_pd_one_run_s"]})
    return out


_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
from quadload.scenarios import builtin_scenario, run_scenario
from quadload.simulate import simulate
sc = builtin_scenario(3)
n = {n}
c = sc.controllers["designed"]
kw = dict(plant=sc.plant, wind=sc.wind, mass_schedule=sc.mass_schedule, t_final={t_final},
          dt=sc.dt, log_every=100, window=sc.window)
t0 = time.perf_counter()
simulate(c, engine={engine!r}, **{{**kw, "t_final": 0.01}})
cold = time.perf_counter() - t0
t0 = time.perf_counter()
r = simulate([c] * n, seeds=list(range(n)), engine={engine!r}, **kw)
wall = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({{"n": n, "engine": {engine!r}, "wall_s": wall, "first_call_s": cold,
                  "sim_s_per_wall_s": n * {t_final} / wall, "peak_rss_MiB": rss,
                  "finished": int((r.status == 1).sum())}}))
"""


def batch_throughput(sizes, t_final=40.0, env=None, engines=("scalar", "lanes")):
    """Scenario 3 with wind, each size and engine in a fresh subprocess (its kernels already
    compiled on disk): wall time, simulated seconds per wall second, peak RSS."""
    rows = []
    root = os.path.dirname(HERE)
    for engine in engines:
        for n in sizes:
            code = _CHILD.format(root=root, n=n, t_final=t_final, engine=engine)
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               env=env or os.environ.copy(), check=True)
            rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    return rows


_SCALAR_CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
from quadload.controllers import make_controller
from quadload.params import WindParams
from quadload.simulate import simulate
from quadload.trajectory import MassSchedule
sched = MassSchedule(times=(0.0, 10.0, 20.0), masses=(1.5, 1.0, 0.5))
c = make_controller("designed")
out = {{}}
for wind in (None, WindParams(w20=10.0)):
    for n in {sizes!r}:
        kw = dict(t_final={t_final}, dt=1e-3, wind=wind, mass_schedule=sched,
                  seeds=list(range(n)))
        simulate([c] * n, **dict(kw, t_final=0.01))
        best = float("inf")
        for _ in range({repeat}):
            t0 = time.perf_counter()
            r = simulate([c] * n, **kw)
            best = min(best, time.perf_counter() - t0)
        assert (r.status == 1).all()
        out[("wind" if wind else "calm") + f"_batch{{n}}_ms_per_run"] = 1e3 * best / n
print(json.dumps(out))
"""


def scalar_path(t_final=40.0, sizes=(1, 16), repeat=5, rounds=3, baseline=None):
    """Per-run time of the scalar kernel (and of ``baseline``'s, alternating processes)."""
    roots = {"new": os.path.dirname(HERE)}
    if baseline:
        roots["baseline"] = os.path.abspath(baseline)
    best = {}
    for _ in range(rounds):
        for tag, root in roots.items():
            code = _SCALAR_CHILD.format(root=root, sizes=list(sizes), t_final=t_final,
                                        repeat=repeat)
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               env=env, check=True)
            for k, v in json.loads(p.stdout.strip().splitlines()[-1]).items():
                best.setdefault(tag, {})[k] = min(v, best.get(tag, {}).get(k, float("inf")))
    out = {"t_final_s": t_final, "repeat_per_process": repeat, "rounds": rounds, **best}
    if baseline:
        out["ratio_baseline_over_new"] = {k: best["baseline"][k] / best["new"][k]
                                          for k in best["new"]}
    return out


_COMPILE_CHILD = (
    "import sys,time; sys.path.insert(0, %r); t=time.process_time();"
    "from quadload.simulate import simulate; from quadload.controllers import make_controller;"
    "simulate(make_controller('designed'), t_final=0.01);"
    "simulate([make_controller('designed')] * 2, t_final=0.01); print(time.process_time() - t)")


def compile_cpu_s(root):
    """CPU seconds of importing the simulator and compiling the default kernels (one run, then
    a batch of 2) in a fresh process with an empty numba cache."""
    with tempfile.TemporaryDirectory() as d:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env["NUMBA_CACHE_DIR"] = d
        p = subprocess.run([sys.executable, "-c", _COMPILE_CHILD % root], capture_output=True,
                           text=True, env=env, check=True)
    return float(p.stdout.strip().splitlines()[-1])


def cold_start(baseline=None):
    """First call in a fresh process: empty numba cache vs warm cache; compile CPU time."""
    root = os.path.dirname(HERE)
    code = ("import sys,time; sys.path.insert(0, %r); t0=time.perf_counter();"
            "from quadload.simulate import simulate; from quadload.controllers import "
            "make_controller; t1=time.perf_counter(); simulate(make_controller('designed'),"
            " t_final=0.01); t2=time.perf_counter(); print(t1-t0, t2-t1)" % root)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        for label in ("empty_cache", "warm_cache"):
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               env=env, check=True)
            imp, first = map(float, p.stdout.split())
            out[label] = {"import_s": imp, "first_call_s": first}
    code2 = "import sys,time; sys.path.insert(0, %r); t0=time.perf_counter(); import quadload;" \
            " print(time.perf_counter()-t0)" % root
    p = subprocess.run([sys.executable, "-c", code2], capture_output=True, text=True, check=True)
    out["import_quadload_s"] = float(p.stdout)
    out["compile_default_cpu_s"] = compile_cpu_s(root)
    if baseline:
        out["baseline_compile_default_cpu_s"] = compile_cpu_s(os.path.abspath(baseline))
    return out


def report_timing(quick=False):
    """``quadload report`` (default, or --quick) in a subprocess: total and per-stage times."""
    import re

    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "quadload.cli", "report", "--out", os.path.join(d, "r.pdf")]
        if quick:
            cmd.append("--quick")
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, check=True,
                           cwd=os.path.dirname(HERE))
        total = time.perf_counter() - t0
    stages = {m.group(1): float(m.group(2)) for m in
              re.finditer(r"\] (\w+) done in ([0-9.]+) s", p.stderr)}
    return {"total_s": total, "stages_s": stages, "quick": quick}


def _vecmath_loops(fastmath):
    """Compiled loops ``acc[i] += f(x[i])`` repeated ``reps`` times, for each function."""
    import numba

    from quadload import vecmath as vm

    jit = numba.njit(fastmath=fastmath)
    loops = {}
    for name, ours, theirs in (("sin", vm.sin, np.sin), ("cos", vm.cos, np.cos),
                               ("asin", vm.asin, np.arcsin)):
        def make(f):
            @jit
            def loop(x, acc, reps):
                for _ in range(reps):
                    for i in range(x.size):
                        acc[i] += f(x[i])
            return loop
        loops[name] = (make(ours), make(theirs))

    def make_sincos(f):
        @jit
        def loop(x, acc, reps):
            for _ in range(reps):
                for i in range(x.size):
                    s, c = f(x[i])
                    acc[i] += s + c
        return loop

    def np_sincos(x):
        return np.sin(x), np.cos(x)

    loops["sincos"] = (make_sincos(vm.sincos), make_sincos(numba.njit(np_sincos)))

    def make2(f):
        @jit
        def loop(y, x, acc, reps):
            for _ in range(reps):
                for i in range(x.size):
                    acc[i] += f(y[i], x[i])
        return loop

    loops["atan2"] = (make2(vm.atan2), make2(np.arctan2))
    return loops


def vecmath_throughput(sizes=(8, 1_000_000), work=4_000_000):
    """ns per element: vecmath (fastmath and strict loops), a compiled loop calling numpy's
    function (fastmath), numpy's ufunc. About ``work`` elements per timing, best of 5."""
    rng = np.random.default_rng(1)
    fast, strict = _vecmath_loops(True), _vecmath_loops(False)
    ufunc = {"sin": np.sin, "cos": np.cos, "asin": np.arcsin, "atan2": np.arctan2,
             "sincos": lambda x: (np.sin(x), np.cos(x))}
    out = {}
    for n in sizes:
        inputs = {"sin": (rng.uniform(-1e3, 1e3, n),), "asin": (rng.uniform(-1, 1, n),),
                  "atan2": (rng.standard_normal(n), rng.standard_normal(n))}
        inputs["cos"] = inputs["sincos"] = inputs["sin"]
        reps = max(1, work // n)
        row = {}
        for name, args in inputs.items():
            acc = np.zeros(n)
            per = {}
            for tag, f in (("vecmath_fastmath", fast[name][0]), ("vecmath", strict[name][0]),
                           ("numba_loop_numpy_fn", fast[name][1])):
                f(*args, acc, 1)  # compile outside the timing
                t = timed(lambda f=f, a=args, acc=acc, r=reps: f(*a, acc, r), repeat=5)[0]
                per[tag] = t / (reps * n) * 1e9
            t = timed(lambda u=ufunc[name], a=args, r=reps: [u(*a) for _ in range(r)],
                      repeat=5)[0]
            per["numpy_ufunc"] = t / (reps * n) * 1e9
            per["speedup_vs_numpy_ufunc"] = per["numpy_ufunc"] / per["vecmath_fastmath"]
            row[name] = per
        out[f"n={n}"] = row
    return {"ns_per_element": out}


def _fma_peak(seconds=0.5):
    """GFLOP/s of one core on a loop of independent FMAs (LLVM vectorises it with the host's
    widest vectors): the peak the lane kernel is compared with."""
    import numba

    @numba.njit(fastmath=True)
    def loop(acc, b, c, n):
        for _ in range(n):
            for j in range(acc.shape[0]):
                acc[j] = acc[j] * b + c
        return acc

    acc = np.ones(64)
    loop(acc, 0.999, 1e-3, 10)
    n = 1000
    while True:
        t0 = time.perf_counter()
        loop(acc, 0.999, 1e-3, n)
        dt = time.perf_counter() - t0
        if dt > seconds:
            return 2.0 * acc.shape[0] * n / dt / 1e9
        n *= 4


def _packed_flops_of(kernel):
    """Floating-point operations per lane in the vectorised loop of a compiled block kernel,
    counted from its assembly (packed add/sub/mul/div/sqrt/min/max 1, FMA 2, times the vector
    width over 4 or 8 doubles, per lane of the vector)."""
    import re

    if not kernel.signatures:
        import numba

        vec = numba.types.float64[::1]
        kernel.compile((numba.types.float64,) + (vec,) * 9)
    asm = kernel.inspect_asm(kernel.signatures[0])
    flops = 0
    for m in re.finditer(r"\bv(fn?m(?:add|sub)\w*|add|sub|mul|div|sqrt|min|max)pd\s+[^\n]*"
                         r"([xyz])mm", asm):
        flops += 2 if "m" in m.group(1) and ("add" in m.group(1) or "sub" in m.group(1)) and \
            m.group(1).startswith(("fm", "fnm")) else 1
    return flops


_LANE_COMPILE_CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
t0, c0 = time.perf_counter(), time.process_time()
from quadload.scenarios import builtin_scenario
from quadload.simulate import simulate
sc = builtin_scenario(3)
simulate(sc.controllers["designed"], seeds=list(range(8)), engine="lanes", plant=sc.plant,
         wind=sc.wind, mass_schedule=sc.mass_schedule, dt=sc.dt, t_final=0.01)
print(json.dumps(dict(wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0)))
"""


def lane_compile(root=None):
    """Import and first lane run of the designed controller in fresh processes sharing an
    empty numba cache: the first compiles the lane kernel, the second loads it from disk."""
    root = root or os.path.dirname(HERE)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env["NUMBA_CACHE_DIR"] = d
        for tag in ("cold", "cached"):
            p = subprocess.run([sys.executable, "-c", _LANE_COMPILE_CHILD.format(root=root)],
                               capture_output=True, text=True, env=env, check=True)
            out[tag] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


def _block_kernel_ms(c, kw, steps=40000):
    """Per lane-run time of one block of 8 on one thread inside the block kernel (no noise
    drawing, no Python): the arguments of a real call, replayed for ``steps`` steps."""
    import numba

    from quadload.engine import lanes
    from quadload.engine.args import Outputs, RunArrays
    from quadload.simulate import N_METRICS

    seen = {}
    real = lanes._advance_blocks

    def spy(adv, L, group):
        seen["adv"], seen["L"], seen["group"] = adv, L, group
        return real(adv, L, group)

    lanes._advance_blocks = spy
    try:
        simulate([c] * 8, seeds=list(range(8)), engine="lanes", **{**kw, "t_final": 0.01})
    finally:
        lanes._advance_blocks = real
    L, group, adv = seen["L"], seen["group"], seen["adv"]
    run = group.run
    S, WX = run.S, run.WX
    width = group.log_shape[1]
    log_every = group.rules.log_every

    def soa(x):
        return np.ascontiguousarray(np.transpose(x[None], (0, 2, 1)))

    noise = np.random.default_rng(0).standard_normal((1, L, steps, WX.shape[1]))

    def go(k):
        logs = np.full((1, L, k // log_every + 1, width), np.nan)
        blocks = RunArrays(soa(S).reshape(1, -1), soa(WX), soa(run.P).reshape(1, -1),
                           soa(run.traj).reshape(1, -1), soa(run.plant_p).reshape(1, -1),
                           soa(run.sched_t), soa(run.sched_m))
        out = Outputs(logs, np.zeros((1, L), dtype=np.int64), np.full((1, L), np.nan),
                      np.zeros((1, S.shape[1], L)), np.zeros((1, N_METRICS, L)))
        adv(blocks, group.wind, np.ascontiguousarray(noise[:, :, :k]), 0, k,
            group.rules._replace(n_total=k), out)

    n0 = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        go(10)
        return timed(lambda: go(steps))[0] / L * 1e3
    finally:
        numba.set_num_threads(n0)


def _noise_ms_per_run(wind, dt, steps=40001, runs=16, chunk=4000):
    """Time of drawing one run's step noise on one thread (numpy's default_rng, as every
    engine does, in the simulator's chunks of 4000 steps). Wall time, not process time: after
    a BLAS call OpenBLAS's worker threads spin for a while, and process time would count
    them."""
    from quadload.wind import WindStream, discretise

    dw = discretise(wind, dt)
    streams = [WindStream(dw, s) for s in range(runs)]
    buf = np.empty((chunk, dw.n_states))
    t0 = time.perf_counter()
    for st in streams:
        for k in range(0, steps, chunk):
            st.noise_into(buf[:min(chunk, steps - k)])
    return (time.perf_counter() - t0) / runs * 1e3


def lanes_section(quick=False):
    """The lane engine on Scenario 3 with wind: compile time (cold and from the
    disk cache), one block of 8 on one thread, a batch on both threads, the 1024-run study,
    against the scalar path; where a lane-run's time goes (block right-hand side, the rest of
    the step loop, the noise draws); GFLOP/s of the block right-hand side against the FMA peak
    of one core."""
    import numba

    from quadload.engine import closed_loop as sim
    from quadload.engine import lanes
    from quadload.engine._lanify import lane_block
    from quadload.scenarios import builtin_scenario

    sc = builtin_scenario(3)
    c = sc.controllers["designed"]
    kw = dict(plant=sc.plant, wind=sc.wind, mass_schedule=sc.mass_schedule, dt=sc.dt,
              log_every=100, window=sc.window)
    tf = 10.0 if quick else 40.0
    import llvmlite.binding as llvm

    out = {"vector_width": "512-bit forced" if lanes.ZMM_ACTIVE else "LLVM's choice",
           "zmm_requested": lanes.WIDE_VECTORS, "cpu": llvm.get_host_cpu_name(),
           "avx512f": bool(llvm.get_host_cpu_features().get("avx512f", False))}
    out["compile"] = lane_compile()
    simulate(c, seeds=list(range(8)), engine="lanes", **{**kw, "t_final": 0.01})
    simulate(c, seeds=list(range(8)), **{**kw, "t_final": 0.01})
    n_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for eng in ("scalar", "lanes"):
            t0 = time.perf_counter()
            simulate(c, seeds=list(range(8)), engine=eng, **{**kw, "t_final": tf})
            out[f"one_block_1_thread_{eng}_ms_per_run"] = (time.perf_counter() - t0) / 8 * 1e3
    finally:
        numba.set_num_threads(n_threads)
    steps = int(round(tf / sc.dt))
    split = out["split_ms_per_lane_run"] = {}
    split["block_kernel"] = _block_kernel_ms(c, kw, steps=steps)
    split["noise_draw"] = _noise_ms_per_run(sc.wind, sc.dt, steps + 1)
    nb = 32 if quick else 128
    for eng in ("scalar", "lanes"):
        t0 = time.perf_counter()
        simulate([c] * nb, seeds=list(range(nb)), engine=eng, **{**kw, "t_final": tf})
        wall = time.perf_counter() - t0
        out[f"batch_{nb}_{n_threads}_threads_{eng}_s"] = wall
        out[f"batch_{eng}_ms_per_run_per_core"] = wall / nb * n_threads * 1e3
        out[f"batch_{eng}_runs_per_s"] = nb / wall
    if not quick:
        for eng in ("lanes", "scalar"):
            t0 = time.perf_counter()
            r = simulate([c] * 1024, seeds=list(range(1024)), engine=eng, **kw)
            out[f"study_1024_{eng}_s"] = time.perf_counter() - t0
            out[f"study_1024_{eng}_finished"] = int((r.status == 1).sum())
    # the block right-hand side alone: GFLOP/s against the core's FMA peak (compiled here in
    # memory, since a kernel loaded from the disk cache keeps no assembly to count)
    key = next(k for k in lanes._KERNELS if k[0] is c.kernel)
    L = key[1]
    rb = lane_block(sim._rhs, lanes._RHS_LANE_ARRAYS, ["m_l"], lanes=L, uniform=dict(key[2]),
                    bindings={sim._rhs.py_func: {"LAW": c.kernel}}, cache=False)
    flops = _packed_flops_of(rb)
    out["rhs_block_flops_per_lane_eval"] = flops

    @numba.njit
    def calls(rb, n, a, b, c_, d, e, f, g, h, i):
        for k in range(n):
            rb(k * 1e-3, a, b, c_, d, e, f, g, h, i)

    from quadload.dynamics import pack_plant

    P = np.tile(c.pack(sc.plant)[:, None], (1, L)).ravel()
    tr = np.tile(sc.reference.pack()[:, None], (1, L)).ravel()
    pl = np.tile(pack_plant(sc.plant, 1)[:, None], (1, L)).ravel()
    args = (np.zeros(27 * L), np.full(L, 1.5), np.zeros(8 * L), P, tr, pl, np.zeros(12 * L),
            np.zeros(27 * L), np.zeros(c.outputs.size * L))
    calls(rb, 10, *args)
    n = 40000
    t0 = time.perf_counter()
    calls(rb, n, *args)
    dt = time.perf_counter() - t0
    out["rhs_block_ns_per_lane_eval"] = dt / (n * L) * 1e9
    out["rhs_block_ms_per_40s_run"] = dt / (n * L) * 160000 * 1e3
    # where a lane-run's time goes: the right-hand side (4 evaluations a step), the rest of
    # the block kernel's step loop (wind filters, RK4 sums, metrics, logs, masks) and the
    # noise draws (made beside the kernel, on the same cores)
    split["right_hand_side"] = dt / (n * L) * 4 * steps * 1e3
    split["rest_of_step_loop"] = split["block_kernel"] - split["right_hand_side"]
    out["rhs_block_gflops"] = flops * n * L / dt / 1e9
    out["fma_peak_gflops_one_core"] = _fma_peak()
    return out


def plant_levels(t_final=40.0, repeat=5) -> dict:
    """Per-run CPU time [ms] of Scenario 3 (designed, wind) on each plant level, and on
    ``rotors`` sampled at 50 Hz with delay and noise (best of ``repeat``, after a warm-up run
    that compiles or loads the kernels)."""
    from dataclasses import replace

    from quadload.controllers import make_controller
    from quadload.plant.sampling import ControlParams, SensorParams
    from quadload.scenarios import builtin_scenario
    from quadload.simulate import simulate

    sc = builtin_scenario(3)
    cases = {"paper": (sc.plant, None, None),
             "rigid": (replace(sc.plant, level="rigid"), None, None),
             "rotors": (replace(sc.plant, level="rotors"), None, None),
             "paper_50hz_delay_noise": (sc.plant, ControlParams(rate_hz=50.0, delay_s=0.005),
                                        SensorParams(position_std=0.01, attitude_std=0.002))}
    out = {}
    for name, (plant, control, sensors) in cases.items():
        def one(plant=plant, control=control, sensors=sensors):
            t0 = time.process_time()
            r = simulate(make_controller("designed"), plant=plant, wind=sc.wind,
                         reference=sc.reference, t_final=t_final, seeds=1,
                         mass_schedule=sc.mass_schedule, control=control, sensors=sensors)
            return time.process_time() - t0, float(r.t_end[0])

        one()
        best, t_end = min(one() for _ in range(repeat))
        out[f"{name}_ms_per_run"] = best * 1e3
        out[f"{name}_t_end_s"] = t_end  # 40.0 unless the run diverged
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter horizons and smaller batches")
    ap.add_argument("--skip-iosys", action="store_true", help="skip input_output_response")
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--sections", nargs="+",
                    default=["open_loop", "closed_loop", "scalar", "user", "batch",
                             "cold_start", "report", "vecmath", "lanes", "levels"])
    ap.add_argument("--baseline", default=None,
                    help="source folder of an older version to time beside this one (scalar, "
                         "cold_start)")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    a = ap.parse_args(argv)
    tf = 10.0 if a.quick else 40.0
    res = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}
    if "open_loop" in a.sections:
        res["open_loop"] = open_loop(t_final=tf, batch=64 if a.quick else 256)
        print(json.dumps({"open_loop": res["open_loop"]}, indent=1), flush=True)
    if "closed_loop" in a.sections:
        res["closed_loop"] = closed_loop_single(t_final=tf, iosys=not a.skip_iosys)
        print(json.dumps({"closed_loop": res["closed_loop"]}, indent=1), flush=True)
    if "scalar" in a.sections:
        res["scalar"] = scalar_path(t_final=tf, baseline=a.baseline,
                                    rounds=1 if a.quick else 3)
        print(json.dumps({"scalar": res["scalar"]}, indent=1), flush=True)
    if "user" in a.sections:
        res["user"] = user_controllers(t_final=tf)
        print(json.dumps({"user": res["user"]}, indent=1), flush=True)
    if "batch" in a.sections:
        sizes = a.sizes or ([1, 16, 64] if a.quick else [1, 16, 256, 1024])
        res["batch"] = batch_throughput(sizes, t_final=tf)
        print(json.dumps({"batch": res["batch"]}, indent=1), flush=True)
    if "cold_start" in a.sections:
        res["cold_start"] = cold_start(baseline=a.baseline)
        print(json.dumps({"cold_start": res["cold_start"]}, indent=1), flush=True)
    if "report" in a.sections:
        res["report"] = report_timing(quick=a.quick)
        print(json.dumps({"report": res["report"]}, indent=1), flush=True)
    if "vecmath" in a.sections:
        res["vecmath"] = vecmath_throughput(work=1_000_000 if a.quick else 4_000_000)
        print(json.dumps({"vecmath": res["vecmath"]}, indent=1), flush=True)
    if "lanes" in a.sections:
        res["lanes"] = lanes_section(quick=a.quick)
        print(json.dumps({"lanes": res["lanes"]}, indent=1), flush=True)
    if "levels" in a.sections:
        res["levels"] = plant_levels(t_final=tf)
        print(json.dumps({"levels": res["levels"]}, indent=1), flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return res


if __name__ == "__main__":
    main()
