"""Lane kernels cached on disk (quadload._gencache): a second process loads instead of
compiling, gets the same numbers bit for bit, and never loads a kernel compiled for other
values of the globals it reads.

The end-to-end test runs a user's PD controller, written as a module file the way a user would
bring one, in fresh processes that share a temporary numba cache folder: processes A and C
compile side by side (C changes only a module constant the law reads; the law's source is
unchanged, which is exactly what numba's own cache cannot see), then B and D (the same modules)
must each load its own kernel from the cache, bit for bit. Process C is also the test that a
user's numba controller runs in lanes (no fallback warning) and agrees with the scalar path.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from quadload import _gencache

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

USER_MODULE = """
import numpy as np
from quadload.controllers import output_offsets

U = output_offsets()
KP = {kp}


def pd_law(t, s, ref, P, ds, aux):
    ex = ref[0] - s[0]
    ey = ref[1] - s[1]
    ez = ref[2] - s[2]
    aux[U.thrust] = KP * ex - 3.0 * s[8]
    aux[U.thrust + 1] = KP * ey - 3.0 * s[9]
    aux[U.thrust + 2] = KP * ez - 3.0 * s[10] + 2.5 * 9.81
    aux[U.torque] = 0.0
    aux[U.torque + 1] = 0.0
    aux[U.torque + 2] = 0.0
"""

CHILD = """
import json, sys, warnings
sys.path.insert(0, {user_dir!r})
warnings.simplefilter("error")  # a fallback to the scalar path would be a warning
import numpy as np
from quadload.engine import closed_loop as sim, lanes
from quadload.engine._lanify import lane_block
from quadload.controllers import NumbaController
from quadload.params import PlantParams, WindParams
from quadload.simulate import simulate
import user_pd
c = NumbaController(user_pd.pd_law, name="user_pd")
# the law's block right-hand side, generated (not compiled): its digest names the kernels
generic = lane_block(sim._rhs, lanes._RHS_LANE_ARRAYS, ["m_l"], lanes=8,
                     bindings={{sim._rhs.py_func: {{"LAW": c.kernel}}}}).lane_key
out = dict(generic=generic)
if {run}:
    kw = dict(plant=PlantParams(), wind=WindParams(w20=6.0), seeds=[0, 1, 2], t_final=0.5)
    r = simulate(c, engine="lanes", **kw)
    adv = next(iter(lanes._KERNELS.values()))
    st = adv.stats
    out.update(hits=sum(st.cache_hits.values()), misses=sum(st.cache_misses.values()),
               key=adv.rhs_block.lane_key, last=r.last_state.tobytes().hex(),
               logs=np.nan_to_num(r.logs, nan=-7.0).tobytes().hex())
    if {scalar}:  # the same runs on the scalar path (the law compiled from its own source)
        s = simulate(c, **kw)
        out.update(status=[r.status.tolist(), s.status.tolist()],
                   pairs=[[np.nan_to_num(r.logs).tolist(), np.nan_to_num(s.logs).tolist()],
                          [r.last_state.tolist(), s.last_state.tolist()]])
print(json.dumps(out))
"""


def _start(tmp_path, kp, run=True, scalar=False):
    """A fresh process running the user's module with gain ``kp`` (its own folder, the same
    module name and law source), on the shared numba cache of ``tmp_path``."""
    user = tmp_path / f"user_kp{kp:g}"
    user.mkdir(exist_ok=True)
    (user / "user_pd.py").write_text(USER_MODULE.format(kp=kp))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    env["PYTHONPATH"] = ROOT
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    code = CHILD.format(user_dir=str(user), run=run, scalar=scalar)
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _result(proc):
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


def test_second_process_loads_lane_kernel_and_a_changed_constant_is_a_new_kernel(tmp_path):
    # A (KP = 4) and C (KP = 6: only a module constant the law reads differs, which numba's
    # own cache cannot see) compile side by side on an empty cache (two processes, the two
    # cores); then B (KP = 4) and D (KP = 6) must each load its own kernel. Had the two
    # kernels one name, one would overwrite the other and B or D would load the wrong one.
    pa, pc = _start(tmp_path, 4.0), _start(tmp_path, 6.0, scalar=True)
    a, c = _result(pa), _result(pc)
    for x in (a, c):
        assert x["misses"] >= 1 and x["hits"] == 0  # compiled (and written to the cache)
    assert None not in (a["generic"], c["generic"], a["key"], c["key"])
    assert c["generic"] != a["generic"] and c["key"] != a["key"]
    files = sorted(p.name for p in (tmp_path / "cache" / "generated").iterdir())
    assert f"paper_rhs__block_{a['key']}.py" in files and f"paper_rhs__block_{c['key']}.py" in files
    pb, pd = _start(tmp_path, 4.0), _start(tmp_path, 6.0)
    b, d = _result(pb), _result(pd)
    for x, ref in ((b, a), (d, c)):
        assert x["hits"] >= 1 and x["misses"] == 0  # loaded, nothing compiled
        assert x["key"] == ref["key"] and x["generic"] == ref["generic"]
        assert x["last"] == ref["last"] and x["logs"] == ref["logs"]  # bit for bit
    assert c["last"] != a["last"]
    # and C's kernel runs the new gain: its runs are the scalar path's with KP = 6 (to
    # rounding: the lanes use polynomial sin/cos)
    assert c["status"][0] == c["status"][1] == [1, 1, 1]
    for lane, scal in c["pairs"]:
        lane, scal = np.asarray(lane), np.asarray(scal)
        scale = np.max(np.abs(scal).reshape(-1, scal.shape[-1]), axis=0)
        err = np.max(np.abs(lane - scal).reshape(-1, scal.shape[-1]), axis=0)
        assert np.all(err <= 1e-12 * np.maximum(scale, 1e-9)), err


def test_generated_source_and_digest_do_not_depend_on_the_hash_seed():
    # set and dict orders vary with PYTHONHASHSEED; the cache key must not
    code = textwrap.dedent("""
        from quadload.engine import closed_loop as sim, lanes
        from quadload.engine._lanify import lane_block
        from quadload.controllers import make_controller
        law = make_controller("designed").kernel
        b = lane_block(sim._rhs, lanes._RHS_LANE_ARRAYS, ["m_l"], lanes=8,
                       bindings={sim._rhs.py_func: {"LAW": law}})
        print(b.lane_key)
    """)
    keys = set()
    for seed in ("1", "2", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": ROOT}
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, timeout=300, check=True)
        keys.add(p.stdout.strip())
    assert len(keys) == 1 and "None" not in keys


SRC = "def f(x):\n    return x * K + A[0]\n"


@pytest.mark.parametrize("other", [
    {"K": 3.0, "A": np.array([1.0])},  # a scalar constant
    {"K": 2.0, "A": np.array([1.5])},  # an array's content
    {"K": 2, "A": np.array([1.0])},  # a type (int, not float)
])
def test_digest_follows_the_values_the_code_reads(other):
    base = {"K": 2.0, "A": np.array([1.0])}
    assert _gencache.digest(SRC, base, ()) == _gencache.digest(SRC, dict(base), ())
    assert _gencache.digest(SRC, other, ()) != _gencache.digest(SRC, base, ())


def test_digest_ignores_unread_globals_and_refuses_unknown_objects():
    base = {"K": 2.0, "A": np.array([1.0])}
    assert _gencache.digest(SRC, {**base, "UNUSED": object()}, ()) == _gencache.digest(
        SRC, base, ())
    assert _gencache.digest(SRC, base, ("fastmath",)) != _gencache.digest(SRC, base, ())

    class Gains:  # a user's object: its state is not something the digest can fix
        k = 2.0

    assert _gencache.digest(SRC, {"K": Gains(), "A": np.array([1.0])}, ()) is None
    assert _gencache.digest(SRC.replace("x * K", "x * K * 1"), base, ()) != _gencache.digest(
        SRC, base, ())


def test_define_writes_once_and_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    f = _gencache.define(SRC.replace("def f", "def g_1"), {"K": 2.0, "A": np.array([1.0])},
                         "g_1")
    assert f(3.0) == 7.0
    path = tmp_path / "generated" / "g_1.py"
    stamp = path.stat().st_mtime_ns
    _gencache.define(SRC.replace("def f", "def g_1"), {"K": 2.0, "A": np.array([1.0])}, "g_1")
    assert path.stat().st_mtime_ns == stamp  # unchanged content: not rewritten
    assert not [p for p in path.parent.iterdir() if p.suffix == ".tmp"]


def test_digest_changes_with_the_package_sources(monkeypatch):
    # objects of this package are trusted by name; that is sound only because the package's
    # sources are part of every digest (also when NUMBA_CACHE_DIR is set by the user)
    base = {"K": 2.0, "A": np.array([1.0])}
    d0 = _gencache.digest(SRC, base, ())
    monkeypatch.setattr(_gencache, "_source_digest", lambda: "an edited package")
    assert _gencache.digest(SRC, base, ()) != d0


def test_kernels_made_at_run_time_are_not_trusted_by_name():
    # a function made by exec (no module) or a copy rebound under a counter's name (the
    # simulator's user kernels) would share its name with other ones across processes
    import numba

    from quadload.controllers import make_controller
    from quadload.engine import closed_loop as sim
    from quadload.engine.binding import rebind

    g = {}
    exec("def law(x):\n    return x\n", g)
    assert _gencache._value_key(g["law"]) is None
    assert _gencache._value_key(numba.njit(g["law"])) is None
    rebound = rebind(sim._rhs, LAW=make_controller("designed").kernel)
    assert rebound.__module__ == "quadload.plant.paper"
    assert _gencache._value_key(rebound) is None
    # module-level kernels of the package are: by module and name
    assert _gencache._value_key(sim.drag_force) == "quadload.wind:drag_force"
