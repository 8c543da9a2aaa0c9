"""Built-in controllers give today's numbers (to 1e-12) after the controller-interface refactor.

The reference ``tests/data/builtin_reference.json`` was written by
``tests/data/make_builtin_reference.py`` run against main's code before the refactor (commit in
the file), so it is independent of the code under test.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from quadload.scenarios import builtin_scenario, run_scenario
from quadload.simulate import simulate

HERE = Path(__file__).parent
REF = json.loads((HERE / "data" / "builtin_reference.json").read_text())


def _load_maker():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_ref", HERE / "data" /
                                                  "make_builtin_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MAKER = _load_maker()


# The open-loop controller had 11 dummy states and reported zero tracking errors (the errors
# came from the controller); now it has no states and the simulator measures every run's errors
# from the reference and the state. Its physics (state, inputs, swing, effort) must not change.
_OPEN_LOOP_METRICS = ("n_window", "max_swing", "max_swing_all", "sum_sq_thrust", "max_thrust",
                      "sum_sq_torque", "max_torque")


def _compare(res, i, ref, label):
    from quadload.simulate import METRICS

    got = MAKER._pick(res, i)
    assert got["status"] == ref["status"], label
    open_loop = label == "open_loop"
    for ch in MAKER.CHANNELS + ("metrics",):
        a, b = np.asarray(got[ch]), np.asarray(ref[ch])
        if open_loop and ch == "xc":
            continue
        if open_loop and ch == "metrics":
            idx = np.concatenate([np.arange(METRICS[k].start, METRICS[k].stop)
                                  for k in _OPEN_LOOP_METRICS])
            a, b = a[idx], b[idx]
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f"{label}: {ch}")


@pytest.mark.parametrize("number", [1, 2, 3])
def test_scenarios_match_the_pre_refactor_reference(number):
    run = run_scenario(builtin_scenario(number), t_final=REF["t_final"])
    ref = REF["scenarios"][str(number)]
    assert sorted(run.names) == sorted(ref)
    for name in run.names:
        _compare(run.result, run.index(name), ref[name], f"scenario {number} {name}")


def test_variants_match_the_pre_refactor_reference():
    variants, common = MAKER._variants()
    assert sorted(variants) == sorted(REF["variants"])
    ctrls = [c for c, _ in variants.values()]
    # the variants without their own settings run as one batch: a run's numbers do not depend
    # on the batch it is in
    plain = [n for n, (_, kw) in variants.items() if not kw]
    res = simulate([variants[n][0] for n in plain], **common)
    for i, n in enumerate(plain):
        _compare(res, i, REF["variants"][n], n)
    for n, (c, kw) in variants.items():
        if kw:
            _compare(simulate(c, **{**common, **kw}), 0, REF["variants"][n], n)
    assert len(ctrls) == len(REF["variants"])
