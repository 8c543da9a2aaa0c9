"""Today's simulator against the stored references, at a tolerance measured across CPUs.

The references (``data/scalar_reference.json``, ``data/builtin_reference.json``) were written
from older commits by ``data/make_*_reference.py`` (so not from the code under test) on one CPU.
Another CPU rounds libm calls, numpy's SIMD loops and LLVM's code differently, and the closed
loop amplifies those ulps over the horizon, the more where a run is unstable; so a stored
number is compared at a tolerance, and the tolerance of each case, run and series comes from
measurements, ``data/spread.json``, written by ``python tests/data/measure_spread.py``
(normalised deviations as defined in ``tests/reference.py``):

* ``ulp_g``, ``ulp_x0``: the deviation when gravity is moved by one ulp (a 1.1e-16 relative
  change of a term of every right-hand-side evaluation, as a differently rounded libm call or
  FMA contraction does at every step) or the initial position by one ulp of 1 m, against the
  unperturbed run: the growth of a 1-ulp perturbation over the horizon;
* ``emulated``: the deviation of a process that compiles for a generic x86-64 without
  AVX/FMA, with numpy's AVX2/AVX-512 loops and glibc's AVX/FMA paths switched off, against
  the stored reference (``test_reference_holds_under_an_emulated_other_cpu`` reruns it);
* tolerance = ``SAFETY`` x the largest of the three, and at least ``MIN_TOLERANCE``.

The tolerance must stay small enough to catch a real bug: a 1e-6 relative change of one gain,
or of the cable length, must exceed it many times over (``test_the_tolerance_catches_...``).
Bit-for-bit checks are between two computations on this machine (here: two runs, and another
chunk size; the lane, thread and batch checks are in ``test_lanes.py``, ``test_simulate.py``),
never against the stored numbers.
"""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import reference as R

HERE = Path(__file__).resolve().parent

SPREAD = json.loads((HERE / "data" / "spread.json").read_text())
MODES = ("ulp_g", "ulp_x0", "emulated")
#: Measured (``spread.json``, which names the host CPU): a stable closed loop moves by at most
#: ~1e-11 under any of the three perturbations, over 40 s with wind included; the unstable run of
#: ``scalar/diverges`` by 1.4e-9 under the emulated CPU. A real bug moves much more: a 1e-6
#: relative change of k1_x moves Scenario 3's designed run by 2e-7, of the cable length by 2e-6.
SAFETY = 100.0
#: The least tolerance: other CPUs round other operations (another machine's libm gave 3.7e-10
#: absolute after 40 s); 1e-8 is 1000x the stable runs' measured spread and still 20x below the
#: deviation of the 1e-6 gain change.
MIN_TOLERANCE = 1e-8


def tolerance(case, run, key):
    """``SAFETY`` x the largest measured deviation of this series, at least ``MIN_TOLERANCE``."""
    measured = max(SPREAD[m][case][run][key] for m in MODES)
    return max(SAFETY * measured, MIN_TOLERANCE)


_STORED = R.load_stored()
_GOT = {}


def _got(case):
    if case not in _GOT:
        _GOT[case] = R.compute(case)
    return _GOT[case]


def _failures(devs):
    return [f"{c} {r} {k}: {d:.3g} > {tolerance(c, r, k):.3g}" for c, r, k, d in devs
            if not d <= tolerance(c, r, k)]


def test_references_record_their_origin_and_cover_the_cases():
    sref = json.loads((HERE / "data" / "scalar_reference.json").read_text())
    bref = json.loads((HERE / "data" / "builtin_reference.json").read_text())
    assert sref["commit"] == "5dc3794" and bref["commit"].startswith("3fcb5ba")
    assert sorted(sref["cases"]) == sorted(R.SCALAR.cases())
    statuses = {r["status"] for c in sref["cases"].values() for r in c.values()}
    assert statuses == {1, 3}  # finished runs and runs that diverge (angle limit)
    full = sref["cases"]["scenario3_full"]["designed"]
    assert float.fromhex(full["t_end"]) == 40.0 and full["status"] == 1
    assert sorted(R.case_names()) == sorted(_STORED)


@pytest.mark.parametrize("case", R.case_names())
def test_matches_the_stored_reference_within_the_measured_tolerance(case):
    # every run and every series of the case is compared; all mismatches are listed at once
    devs = R.deviations({case: _got(case)}, {case: _STORED[case]})
    assert len(devs) >= 2 * len(_STORED[case])
    bad = _failures(devs)
    assert not bad, "\n".join(bad)


def test_the_measured_spread_covers_every_series_and_is_small_where_runs_are_stable():
    for m in MODES:
        assert sorted(SPREAD[m]) == sorted(_STORED), m
        for case, runs in _STORED.items():
            for run, series in runs.items():
                assert set(SPREAD[m][case][run]) == set(series) - {"status"}, (m, case, run)
    # the stable closed loops: the 40-s Scenario 3 with wind moves by < 1e-8 under any of them
    full = [SPREAD[m]["scalar/scenario3_full"][r][k] for m in MODES
            for r, ks in SPREAD[m]["scalar/scenario3_full"].items() for k in ks]
    assert max(full) < 1e-8, max(full)


def _scenario3_with(**designed):
    from quadload.controllers import make_controller
    from quadload.scenarios import builtin_scenario

    sc = builtin_scenario(3)
    return replace(sc, controllers={**sc.controllers, "designed": make_controller("designed",
                                                                               **designed)})


def _scenario3_devs(sc):
    from quadload.scenarios import run_scenario

    t_final = json.loads((HERE / "data" / "builtin_reference.json").read_text())["t_final"]
    run = run_scenario(sc, t_final=t_final)
    got = {n: R._from_builtin_pick(n, R.BUILTIN._pick(run.result, run.index(n)))
           for n in run.names}
    case = "builtin/scenario3"
    return {k: d / tolerance(c, r, k)
            for c, r, k, d in R.deviations({case: got}, {case: _STORED[case]}) if r == "designed"}


def test_the_tolerance_catches_a_1e6_change_of_one_gain_or_one_constant():
    from quadload.params import Gains

    g = Gains()
    k1 = (g.k1[0] * (1 + 1e-6),) + tuple(g.k1[1:])
    gain = max(_scenario3_devs(_scenario3_with(gains=replace(g, k1=k1))).values())
    sc = _scenario3_with()
    const = max(_scenario3_devs(replace(sc, plant=replace(sc.plant, l=sc.plant.l * (1 + 1e-6))))
                .values())
    # in units of each series' own tolerance
    assert gain > 10, gain
    assert const > 10, const


def test_same_machine_bit_for_bit_two_runs_and_another_chunk_size():
    from quadload.scenarios import builtin_scenario
    from quadload.simulate import simulate

    sc = builtin_scenario(3)
    kw = dict(plant=sc.plant, wind=sc.wind, mass_schedule=sc.mass_schedule, t_final=6.0,
              seeds=[4, 5])
    c = sc.controllers["designed"]
    a, b = simulate(c, **kw), simulate(c, **kw)
    d = simulate(c, chunk_steps=777, **kw)
    for r in (b, d):
        assert np.array_equal(a.logs, r.logs, equal_nan=True)
        assert np.array_equal(a.metrics, r.metrics, equal_nan=True)
        assert np.array_equal(a.last_state, r.last_state)


def test_reference_holds_under_an_emulated_other_cpu(tmp_path):
    # numba compiles for a generic x86-64 without AVX/FMA, numpy's AVX2/AVX-512 loops and
    # glibc's AVX/FMA paths are off, and the kernels are compiled afresh (own cache folder)
    sys.path.insert(0, str(HERE / "data"))
    try:
        from measure_spread import emulated_env
    finally:
        sys.path.pop(0)
    code = ("import json, sys; sys.path.insert(0, %r); import reference as R; "
            "got = R.compute_all(); import numba; "
            "from numpy.lib.introspect import opt_func_info as f; "
            "add = f(func_name='add', signature='float64')['add']['ddd']['current']; "
            "print(json.dumps({'devs': R.deviations(got, R.load_stored()), "
            "'cpu': numba.config.CPU_NAME, 'numpy_add': add}))"
            % str(HERE))
    env = emulated_env(tmp_path / "numba-cache")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    # the emulation took effect: numba's target and numpy's loops are the baseline ones
    assert out["cpu"] == "generic" and out["numpy_add"].startswith("baseline"), out["numpy_add"]
    devs = [tuple(d) for d in out["devs"]]
    bad = _failures(devs)
    assert not bad, "\n".join(bad)
