"""The lane engine (quadload.lanes) against the scalar path, and its reproducibility.

The scalar path (``engine="scalar"``) is the reference: it integrates each run on its own, with
numpy's libm maths. The lane engine runs blocks of runs as structure of arrays, with its right-
hand side generated from the same source (quadload._lanify) and polynomial maths
(quadload.vecmath, within a few ulp of libm), so the two agree to rounding, which the stable
closed loop keeps small: 1e-12 relative to each channel's size. Bit for bit, a run's lane
numbers must not depend on the batch around it, its lane, the block size or the thread count.

Compiling a lane kernel takes 10-30 s per (law, mode codes, block width) on this machine; the
default set compiles the designed controller and the SMC baseline at L = 8, the open loop at
L = 4 and 8 and a user PD law. Set ``QUADLOAD_LANES_ALL=1`` to also run every other built-in of
Scenarios 1-3 and L = 16 (about 3 more minutes).
"""

import os
import re
import warnings

import numba
import numpy as np
import pytest

from quadload.controllers import NumbaController, make_controller, output_offsets
from quadload.engine import lanes
from quadload.engine._lanify import NotLanifiable, lane_block
from quadload.params import PlantParams, WindParams
from quadload.simulate import METRICS, simulate
from quadload.trajectory import MassSchedule

PLANT = PlantParams()
WIND = WindParams(w20=6.0)
SCHED = MassSchedule(times=(0.0, 0.4, 0.8), masses=(1.5, 1.0, 0.5))
ALL = os.environ.get("QUADLOAD_LANES_ALL", "") not in ("", "0")
#: a built-in falling back to the scalar path would make every comparison here trivially true
pytestmark = pytest.mark.filterwarnings("error:controller .* runs on the scalar path")


def _close(a, b, rtol=1e-12):
    """|a - b| <= rtol * (size of the channel): per column of the last axis, NaN where both
    are NaN."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    fa = np.where(np.isnan(a), 0.0, a)
    fb = np.where(np.isnan(b), 0.0, b)
    scale = np.max(np.abs(fb).reshape(-1, fb.shape[-1]), axis=0)
    err = np.max(np.abs(fa - fb).reshape(-1, fb.shape[-1]), axis=0)
    assert np.all(err <= rtol * np.maximum(scale, 1e-300)), (err / np.maximum(scale, 1e-300))


def _agree(r_lane, r_scalar):
    assert np.array_equal(r_lane.status, r_scalar.status)
    assert np.array_equal(r_lane.t_end, r_scalar.t_end)  # the same step, exactly
    _close(r_lane.logs, r_scalar.logs)
    _close(r_lane.last_state, r_scalar.last_state)
    for sl in METRICS.values():
        _close(r_lane.metrics[:, sl], r_scalar.metrics[:, sl])


def _same_bits(a, b):
    for f in ("status", "t_end", "last_state", "metrics", "logs"):
        x, y = getattr(a, f), getattr(b, f)
        assert np.array_equal(x, y, equal_nan=True), f


def _scenario3(**kw):
    kw.setdefault("t_final", 1.2)
    return dict(plant=PLANT, wind=WIND, mass_schedule=SCHED, window=(0.2, 1.2), **kw)


@pytest.fixture(scope="module")
def designed_batch():
    """11 runs of the designed controller, Scenario 3 with wind: one full block of 8 and one
    padded with 5 copies."""
    seeds = list(range(11))
    c = make_controller("designed")
    lane = simulate(c, seeds=seeds, engine="lanes", **_scenario3())
    scal = simulate(c, seeds=seeds, **_scenario3())
    return seeds, lane, scal


def test_lanes_agree_with_scalar_path_scenario3_wind_mass_schedule(designed_batch):
    _, lane, scal = designed_batch
    assert np.all(lane.status == 1)
    # the mass schedule and the wind act (the law sees the switches, the gusts vary by seed)
    m_l = lane.series("m_l")[0, :, 0]
    assert set(np.round(m_l, 12)) == {1.5, 1.0, 0.5}
    assert np.std(lane.series("gust")[:, -1, 0]) > 0.1
    _agree(lane, scal)


def test_run_does_not_depend_on_batch_lane_threads_or_chunks(designed_batch):
    seeds, lane, _ = designed_batch
    c = make_controller("designed")
    # run 9 alone: lane 0 of a block padded with 7 copies (it sat in lane 1 of block 2)
    alone = simulate(c, seeds=[seeds[9]], engine="lanes", **_scenario3())
    for f in ("status", "t_end", "last_state", "metrics", "logs"):
        assert np.array_equal(getattr(alone, f)[0], getattr(lane, f)[9], equal_nan=True), f
    # the same batch reversed (every run in another lane and block), on one thread, in
    # chunks of 97 steps (13 chunks, each one's noise drawn while the kernel runs the last)
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        rev = simulate(c, seeds=seeds[::-1], engine="lanes", chunk_steps=97, **_scenario3())
    finally:
        numba.set_num_threads(n0)
    for f in ("status", "t_end", "last_state", "metrics", "logs"):
        assert np.array_equal(getattr(rev, f)[::-1], getattr(lane, f), equal_nan=True), f


def test_one_full_40s_block_agrees_with_scalar_path():
    c = make_controller("designed")
    kw = dict(plant=PLANT, wind=WIND, seeds=list(range(8)), t_final=40.0,
              mass_schedule=MassSchedule(times=(0.0, 10.0, 20.0), masses=(1.5, 1.0, 0.5)))
    lane = simulate(c, engine="lanes", **kw)
    scal = simulate(c, **kw)
    assert np.all(scal.status == 1)
    _agree(lane, scal)


def _falling(torque):
    return make_controller("open_loop", open_loop_thrust=(0, 0, PLANT.m_total * PLANT.g),
                           open_loop_torque=(torque, 0.0, 0.0))


_BLOCK_CHILD = """
import json, sys
sys.path.insert(0, {tests!r})
import numpy as np
from test_lanes import _falling, PLANT, WIND
from quadload.simulate import simulate
c = [_falling(0.001 * k) for k in range(6)]
r = simulate(c, engine="lanes", lanes={L}, plant=PLANT, wind=WIND, seeds=list(range(6)),
             t_final=1.0)
print(json.dumps({{f: [getattr(r, f).dtype.str, list(getattr(r, f).shape),
                      getattr(r, f).tobytes().hex()]
                  for f in ("status", "t_end", "last_state", "metrics", "logs")}}))
"""


@pytest.mark.parametrize("L", [4] + ([16] if ALL else []))
def test_block_size_does_not_change_a_run(L):
    # open loop with wind: a cheap kernel; hover thrust and a small torque, so that the runs
    # tilt and swing under the gusts. The block of L is compiled and run in a second process
    # (on the other core, sharing the disk cache) while this one runs the block of 8.
    import json
    import subprocess
    import sys
    from types import SimpleNamespace

    here = os.path.dirname(os.path.abspath(__file__))
    env = {**os.environ, "PYTHONPATH": os.path.dirname(here)}
    proc = subprocess.Popen([sys.executable, "-c", _BLOCK_CHILD.format(tests=here, L=L)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    c = [_falling(0.001 * k) for k in range(6)]
    kw = dict(plant=PLANT, wind=WIND, seeds=list(range(6)), t_final=1.0)
    r8 = simulate(c, engine="lanes", lanes=8, **kw)
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]
    rL = SimpleNamespace(**{f: np.frombuffer(bytes.fromhex(h), dtype=dt).reshape(shape)
                            for f, (dt, shape, h) in json.loads(out.strip().splitlines()[-1])
                            .items()})
    _same_bits(rL, r8)
    _agree(r8, simulate(c, **kw))


def test_diverging_lane_freezes_like_the_scalar_run():
    # torques 0.05 and 0.2 N m tip the vehicle over (angle limit) at different steps; 0 hovers
    c = [_falling(0.05), _falling(0.0), _falling(0.2)]
    kw = dict(plant=PLANT, seeds=[0, 1, 2], t_final=3.0, log_every=10)
    lane = simulate(c, engine="lanes", **kw)
    scal = simulate(c, **kw)
    assert list(scal.status) == [3, 1, 3]
    t_expect = np.sqrt(np.pi * PLANT.inertia[0] / np.array([0.05, 0.2]))  # phi = tau t^2/2I
    assert np.all(np.abs(scal.t_end[[0, 2]] - t_expect) < 2e-3)
    _agree(lane, scal)
    rows = lane.valid_rows(0)
    q = lane.series("q")[0]
    assert np.all(np.isfinite(q[:rows])) and np.all(np.isnan(q[rows:]))
    assert abs(lane.last_state[0, 5]) < np.pi / 2  # the last finite state, kept


# the paper's law (designed) runs in lanes in every default test above; the others share its
# source and differ in the branches their mode codes fold (about 30 s of compiling each)
BUILTINS = (["smc", "ado", "none", "without_convergence", "adoa", "swing_damping"]
            if ALL else [])


@pytest.mark.parametrize("name", BUILTINS)
def test_every_builtin_agrees_with_scalar_path(name):
    c = make_controller(name)
    kw = _scenario3(t_final=0.6, seeds=[3, 4])
    _agree(simulate(c, engine="lanes", **kw), simulate(c, **kw))


def test_bad_engine_and_lanes_are_named():
    c = make_controller("designed")
    with pytest.raises(ValueError, match="engine='simd'.*valid values"):
        simulate(c, t_final=0.01, engine="simd")
    for bad in (0, 2.5, -1, True):
        with pytest.raises(ValueError, match="lanes=.*valid range"):
            simulate(c, t_final=0.01, engine="lanes", lanes=bad)


# --- user controllers: in lanes when the transform maps them, else the scalar path, said once

U = output_offsets()


def _pd_law(t, s, ref, P, ds, aux):
    ex = ref[0] - s[0]
    ey = ref[1] - s[1]
    ez = ref[2] - s[2]
    aux[U.thrust] = 4.0 * ex - 3.0 * s[8]
    aux[U.thrust + 1] = 4.0 * ey - 3.0 * s[9]
    aux[U.thrust + 2] = 4.0 * ez - 3.0 * s[10] + 2.5 * 9.81
    aux[U.torque] = 0.0
    aux[U.torque + 1] = 0.0
    aux[U.torque + 2] = 0.0


def _sliced_law(t, s, ref, P, ds, aux):
    e = ref[0:3] - s[0:3]
    aux[U.thrust] = e[0]
    aux[U.thrust + 1] = e[1]
    aux[U.thrust + 2] = e[2] + 2.5 * 9.81
    aux[U.torque] = 0.0
    aux[U.torque + 1] = 0.0
    aux[U.torque + 2] = 0.0


# a user's numba controller in lanes against the scalar path: tests/test_lane_cache.py (its
# process C compiles the user's lane kernel in a fresh process)


def test_unmappable_user_controller_falls_back_with_one_warning():
    c = NumbaController(_sliced_law, name="sliced")
    kw = dict(plant=PLANT, seeds=[0, 1], t_final=0.2)
    with pytest.warns(RuntimeWarning, match="'sliced' runs on the scalar path.*sliced"):
        lane = simulate(c, engine="lanes", **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once per controller, not per call
        simulate(c, engine="lanes", **kw)
    _same_bits(lane, simulate(c, **kw))  # it is the scalar path


def test_transform_refuses_what_it_cannot_map():
    with pytest.raises(NotLanifiable, match="sliced"):
        lane_block(_sliced_law, ["s", "ref", "P", "ds", "aux"])


def test_python_control_controller_takes_scalar_path():
    ct = pytest.importorskip("control")

    def upd(t, x, u, params):
        return np.zeros(0)

    def out(t, x, u, params):
        return np.array([0.0, 0.0, PLANT.m_total * PLANT.g, 0.0, 0.0, 0.0])

    sys = ct.NonlinearIOSystem(upd, out, inputs=28, outputs=6, states=0, name="hover_ios")
    with pytest.warns(RuntimeWarning, match="python-control"):
        r = simulate(sys, plant=PLANT, t_final=0.05, engine="lanes")
    assert r.status[0] == 1


def _packed(asm, regs):
    return len(re.findall(r"\bv?(?:add|sub|mul|div|fmadd\w*|sqrt)pd\s+[^\n]*[" + regs + "]mm",
                          asm))


def test_lane_kernel_is_vectorised():
    """The block right-hand side of the designed controller has packed 256-bit (ymm) or
    512-bit (zmm) arithmetic (more than 200 instructions): LLVM vectorised its lane loop."""
    law = make_controller("designed").kernel
    simulate(make_controller("designed"), plant=PLANT, t_final=0.01, engine="lanes")
    key = next(key for key in lanes._KERNELS if key[0] is law and key[1] == 8)
    # the engine's kernel may come from the disk cache, which keeps no assembly: the same
    # right-hand side (the same generated source: same law, mode codes, width) compiled in
    # memory, with the types the block kernel calls it with
    rb = lanes.block_rhs(make_controller("designed"), plant=PLANT, cache=False)
    assert rb.lane_source.replace(rb.__name__, "f") == lanes._KERNELS[key].rhs_block.lane_source \
        .replace(lanes._KERNELS[key].rhs_block.__name__, "f")
    vec = numba.types.float64[::1]
    with lanes._quiet_llvm_remarks(lanes.ZMM_ACTIVE):
        rb.compile((numba.types.float64,) + (vec,) * 9)
    asm = rb.inspect_asm(rb.signatures[0])
    from conftest import target_has

    # 256/512-bit registers where numba's target CPU has AVX, 128-bit (SSE2) on a baseline one
    regs = "yz" if target_has("+avx") else "x"
    assert _packed(asm, regs) > 200, _packed(asm, regs)


#: an AVX-512 CPU for numba to compile for (not to run on): Skylake-SP's features
AVX512_FEATURES = ("+64bit,+adx,+aes,+avx,+avx2,+avx512bw,+avx512cd,+avx512dq,+avx512f,"
                   "+avx512vl,+bmi,+bmi2,+cmov,+cx16,+cx8,+f16c,+fma,+fsgsbase,+fxsr,+lzcnt,"
                   "+mmx,+movbe,+pclmul,+popcnt,+prfchw,+rdrnd,+rdseed,+sahf,+sse,+sse2,+sse3,"
                   "+sse4.1,+sse4.2,+ssse3,+xsave")

_ZMM_CHILD = """
import json, numba
from quadload import _gencache
from quadload.engine import lanes
from quadload.controllers import make_controller
out = dict(active=lanes.ZMM_ACTIVE, avx512f=lanes.target_has_avx512f(),
           llvm_options=list(_gencache._LLVM_OPTIONS))
if {compile_it}:
    # the open loop's block right-hand side (plant, reference, wind forces): the cheapest to
    # compile (about 5 s; the designed controller's takes 11)
    rb = lanes.block_rhs(make_controller("open_loop"), cache=False)
    vec = numba.types.float64[::1]
    with lanes._quiet_llvm_remarks(lanes.ZMM_ACTIVE):
        rb.compile((numba.types.float64,) + (vec,) * 9)
    out["asm"] = rb.inspect_asm(rb.signatures[0])
print(json.dumps(out))
"""


def _zmm_child(tmp_path, env_extra, compile_it):
    import json
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "QUADLOAD_LANES_ZMM")}
    env.update(env_extra, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p = subprocess.run([sys.executable, "-c", _ZMM_CHILD.format(compile_it=compile_it)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    # LLVM's "loop not vectorized" remarks (hundreds with -force-vector-width) are dropped
    assert "loop not vectorized" not in p.stderr and "remark:" not in p.stderr, p.stderr[:500]
    return json.loads(p.stdout.strip().splitlines()[-1])


SKYLAKE_SP = {"NUMBA_CPU_NAME": "skylake-avx512", "NUMBA_CPU_FEATURES": AVX512_FEATURES}


@pytest.mark.parametrize("switch", ["1", "0"])
def test_wide_vector_switch_gives_zmm_code_for_an_avx512_cpu(tmp_path, switch):
    # compiled (never run) for Skylake-SP through numba's CPU name and feature string: with
    # QUADLOAD_LANES_ZMM=1 the lane loop is vectorised 8 doubles wide (zmm) and no 256-bit
    # packed arithmetic is left; without it (the control) LLVM keeps 256-bit vectors there
    out = _zmm_child(tmp_path, {**SKYLAKE_SP, "QUADLOAD_LANES_ZMM": switch}, True)
    assert out["avx512f"]
    zmm, ymm = _packed(out["asm"], "z"), _packed(out["asm"], "y")
    if switch == "1":
        assert out["active"] and out["llvm_options"] == ["-force-vector-width=8"]
        assert zmm > 100 and ymm == 0, (zmm, ymm)
    else:
        assert not out["active"] and out["llvm_options"] == []
        assert ymm > 100 and zmm == 0, (zmm, ymm)


def test_wide_vector_switch_is_ignored_without_avx512(tmp_path):
    out = _zmm_child(tmp_path, {"NUMBA_CPU_NAME": "haswell",
                                "NUMBA_CPU_FEATURES": AVX512_FEATURES.replace(
                                    "+avx512", "-avx512"),
                                "QUADLOAD_LANES_ZMM": "1"}, False)
    assert not out["avx512f"] and not out["active"]
    assert out["llvm_options"] == []  # no LLVM option was set either


def test_montecarlo_engine_lanes_agrees_with_scalar():
    from analysis.study.montecarlo import Study, run_chunk

    kw = dict(scenario=3, controller="designed", runs=3, vary=("wind", "mass"), t_final=0.6,
              window=(0.1, 0.6))
    lane = run_chunk(Study(engine="lanes", **kw), [0, 1, 2])
    scal = run_chunk(Study(**kw), [0, 1, 2])
    assert np.array_equal(lane["status"], scal["status"])
    _close(lane["metrics"], scal["metrics"])
    assert Study(**kw).key() == Study(engine="scalar", **kw).key()  # old keys unchanged
    with pytest.raises(ValueError, match="engine='gpu'.*valid values"):
        Study(engine="gpu", **kw)


def test_mixed_batch_is_grouped_into_blocks_of_one_controller():
    # designed and open-loop runs interleaved in one call: each controller's runs go into its
    # own blocks (designed: 3 runs, one padded block; open loop: 2), and every run's numbers
    # are those it gets in a batch of its own controller alone, bit for bit
    d = make_controller("designed")
    o = [_falling(0.0), _falling(0.002)]
    ctrls = [d, o[0], d, o[1], d]
    seeds = [5, 6, 7, 8, 9]
    kw = _scenario3(t_final=0.6)
    mixed = simulate(ctrls, seeds=seeds, engine="lanes", **kw)
    alone_d = simulate([d] * 3, seeds=[5, 7, 9], engine="lanes", **kw)
    alone_o = simulate(o, seeds=[6, 8], engine="lanes", **kw)
    for f in ("status", "t_end", "metrics"):
        got = getattr(mixed, f)
        assert np.array_equal(got[[0, 2, 4]], getattr(alone_d, f), equal_nan=True), f
        assert np.array_equal(got[[1, 3]], getattr(alone_o, f), equal_nan=True), f
    for name in ("q", "qd", "gust", "thrust"):
        assert np.array_equal(mixed.series(name)[[0, 2, 4]], alone_d.series(name),
                              equal_nan=True), name
        assert np.array_equal(mixed.series(name)[[1, 3]], alone_o.series(name),
                              equal_nan=True), name
    _agree(mixed, simulate(ctrls, seeds=seeds, **kw))


def test_calm_runs_longer_than_a_chunk_run_to_the_end():
    # without wind there is no noise to draw ahead; every chunk must still run (97-step
    # chunks: 7 of them for 0.6 s), to the same numbers as one chunk and as the scalar path
    c = make_controller("designed")
    kw = dict(plant=PLANT, mass_schedule=SCHED, seeds=[0, 1], t_final=0.6, window=(0.1, 0.6))
    short = simulate(c, engine="lanes", chunk_steps=97, **kw)
    assert np.all(short.status == 1) and np.all(short.t_end == 0.6)
    _same_bits(short, simulate(c, engine="lanes", **kw))
    scal = simulate(c, chunk_steps=97, **kw)
    assert np.array_equal(short.t_end, scal.t_end)
    _close(short.last_state, scal.last_state)
    # (not the disturbance estimates: without wind they are rounding noise around 0, 1e-14)
    for name in ("q", "qd", "m_hat", "thrust", "torque", "reference"):
        _close(short.series(name), scal.series(name))
    for sl in METRICS.values():
        _close(short.metrics[:, sl], scal.metrics[:, sl])


def test_fallback_after_a_group_ran_restarts_every_run_from_its_seed(monkeypatch):
    # designed and "none" share the paper's law with other mode codes: two lane groups. When
    # the second one's kernel fails after the first group has drawn its noise, the scalar path
    # takes all runs from their seeds' first draws again: the numbers of a scalar run
    ctrls = [make_controller("designed"), make_controller("none"), make_controller("designed")]
    kw = dict(seeds=[3, 4, 5], **_scenario3(t_final=0.3))
    real = lanes.lane_kernels
    calls = []

    def second_fails(*a, **k):
        calls.append(a)
        if len(calls) == 2:
            raise numba.core.errors.NumbaError("a probe: this group's kernel does not compile")
        return real(*a, **k)

    monkeypatch.setattr(lanes, "lane_kernels", second_fails)
    with pytest.warns(RuntimeWarning, match="runs on the scalar path.*a probe"):
        got = simulate(ctrls, engine="lanes", **kw)
    assert len(calls) == 2
    _same_bits(got, simulate(ctrls, **kw))


@pytest.mark.parametrize("active", [True, False])
def test_llvm_remarks_are_dropped_while_compiling_and_other_output_kept(capfd, active):
    # LLVM writes its remarks from C++ straight to file descriptor 2
    with lanes._quiet_llvm_remarks(active):
        os.write(2, b"remark: <unknown>:0:0: loop not vectorized: the optimizer was unable\n")
        os.write(2, b"a real warning\n")
    err = capfd.readouterr().err
    assert "a real warning" in err
    assert ("loop not vectorized" in err) is (not active)
