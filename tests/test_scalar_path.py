"""The scalar simulator path gives exactly the numbers it gave before issue 17's rework.

``tests/data/scalar_reference.json`` was written by ``tests/data/make_scalar_reference.py`` from
the code before the rework (commit in the file), so the expected values do not come from the
code under test. The rework changes only how the kernels pass data (inlining, indices instead
of array views), not one floating-point operation, so on the platform the reference was made on
(machine, numpy and numba versions in the file) the comparison is exact (``==`` on every bit,
NaN where NaN). Elsewhere libm and LLVM may round differently: there the exact test is skipped
(saying why) and only the 1e-12 relative comparison runs.
"""

import importlib.util
import json
import math
import platform
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent
REF = json.loads((HERE / "data" / "scalar_reference.json").read_text())


def _load_maker():
    spec = importlib.util.spec_from_file_location("make_scalar_reference",
                                                  HERE / "data" / "make_scalar_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MAKER = _load_maker()
CASES = MAKER.cases()
_CACHE = {}


def _same_platform():
    import numba

    return (REF["machine"], REF["numpy"], REF["numba"]) == (platform.machine(), np.__version__,
                                                             numba.__version__)


def _got(case):
    if case not in _CACHE:
        res, names = CASES[case]()
        _CACHE[case] = MAKER.pick(res, names)
    return _CACHE[case]


def _floats(hexes):
    return np.array([float.fromhex(h) for h in hexes])


def test_reference_covers_the_cases_and_records_its_origin():
    assert sorted(REF["cases"]) == sorted(CASES)
    assert REF["commit"] == "5dc3794"
    statuses = {r["status"] for c in REF["cases"].values() for r in c.values()}
    assert statuses == {1, 3}  # finished runs and runs that diverge (angle limit)
    # at least one full 40-s Scenario 3 run with wind that finishes
    full = REF["cases"]["scenario3_full"]
    assert float.fromhex(full["designed"]["t_end"]) == 40.0 and full["designed"]["status"] == 1


@pytest.mark.parametrize("case", sorted(CASES))
def test_bit_identical_to_the_reference(case):
    if not _same_platform():
        import numba

        pytest.skip(f"reference made on {REF['machine']} numpy {REF['numpy']} numba "
                    f"{REF['numba']}; this is {platform.machine()} numpy {np.__version__} numba "
                    f"{numba.__version__}: exact comparison skipped, 1e-12 relative checked "
                    "by test_within_1e12_of_the_reference")
    got = _got(case)
    ref = REF["cases"][case]
    assert sorted(got) == sorted(ref)
    for run, r in ref.items():
        g = got[run]
        assert (g["status"], g["t_end"], g["rows"]) == (r["status"], r["t_end"], r["rows"]), run
        # hex strings compare every bit (NaN as 'nan', -0.0 apart from 0.0)
        assert g["last_state"] == r["last_state"], f"{case} {run}: last_state"
        assert g["metrics"] == r["metrics"], f"{case} {run}: metrics"
        for row, a, b in zip(r["rows"], g["logs"], r["logs"]):
            assert a == b, f"{case} {run}: log row {row}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_within_1e12_of_the_reference(case):
    got = _got(case)
    ref = REF["cases"][case]
    for run, r in ref.items():
        g = got[run]
        assert g["status"] == r["status"], run
        assert math.isclose(float.fromhex(g["t_end"]), float.fromhex(r["t_end"]), rel_tol=1e-12)
        for key in ("last_state", "metrics"):
            np.testing.assert_allclose(_floats(g[key]), _floats(r[key]), rtol=1e-12, atol=1e-12,
                                       err_msg=f"{case} {run}: {key}")
        np.testing.assert_allclose(_floats(sum(g["logs"], [])), _floats(sum(r["logs"], [])),
                                   rtol=1e-12, atol=1e-12, err_msg=f"{case} {run}: logs")
