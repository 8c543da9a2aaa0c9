"""Users' controllers on the controller interface: a numba law, a python-control system, the
example, scenario files naming ``module:object``, and the one-line errors for bad ones."""

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadload.controllers import (
    N_PLANT_STATES,
    REF,
    STATE,
    Controller,
    ControllerError,
    IOSystemController,
    NumbaController,
    make_controller,
    output_offsets,
    register,
    to_iosys,
)
from quadload.controllers.open_loop import open_loop_law
from quadload.params import PlantParams, WindParams
from quadload.scenarios import load_scenario, run_scenario
from quadload.simulate import simulate
from quadload.trajectory import Helix, MassSchedule

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "custom_controller.py"
HOVER = Helix(radius=0.0, rate=0.0, z0=2.0, climb=0.0, psi=0.0)


def _example():
    # imported under its own name, so that the scenario file's "custom_controller:PD" finds
    # this module (one compiled kernel for the whole test file)
    if "custom_controller" in sys.modules:
        return sys.modules["custom_controller"]
    spec = importlib.util.spec_from_file_location("custom_controller", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["custom_controller"] = mod
    spec.loader.exec_module(mod)
    return mod


EX = _example()


def test_user_pd_law_gives_the_closed_form_error_dynamics():
    # vertical motion from rest, load straight down: sigma stays 0, so Eq. (5) reduces to
    # (m_Q + m_L) z'' = U_z - (m_Q + m_L) g and the PD makes e'' + kd e' + kp e = 0 exactly;
    # kp = kd = 4: critically damped, e(t) = e0 (1 + 2 t) exp(-2 t) with e0 = 2 m
    r = simulate(EX.PD, reference=HOVER, t_final=3.0, log_every=10, window=(0.0, 3.0))
    assert r.status[0] == 1
    t = r.t
    z = r.series("q")[0, :, 2]
    e = 2.0 - z
    np.testing.assert_allclose(e, 2.0 * (1 + 2 * t) * np.exp(-2 * t), atol=1e-9)
    assert np.abs(r.series("q")[0, :, 3:5]).max() == 0.0  # no swing excited
    # the simulator's error metrics are measured from the reference and the state
    assert r.metric("max_abs_error_all")[0, 2] == pytest.approx(2.0)


def test_user_kernel_of_a_builtin_matches_the_builtin_bit_for_bit_in_a_mixed_batch():
    hover = (0.0, 0.0, PlantParams().m_total * PlantParams().g)
    builtin = make_controller("open_loop", open_loop_thrust=hover, open_loop_torque=(0, 1e-4, 0))

    class Wrapped(Controller):  # a user's controller running a built-in's kernel unchanged
        states = builtin.states
        diagnostics = builtin.diagnostics
        label = "wrapped"

        def __init__(self):
            import numba

            @numba.njit
            def law(t, s, ref, P, ds, aux):
                open_loop_law(t, s, ref, P, ds, aux)

            self.kernel = law

        def pack(self, plant):
            return builtin.pack(plant)

    w = Wrapped()
    designed = make_controller("designed")
    kw = dict(wind=WindParams(w20=10.0), seeds=[3, 3, 3, 3, 3], t_final=2.0,
              window=(0.5, 2.0), mass_schedule=MassSchedule(times=(0.0, 1.0), masses=(1.5, 1.0)))
    r = simulate([builtin, w, EX.PD, make_controller("smc"), designed], **kw)
    assert list(r.labels) == ["open_loop", "wrapped", "pd", "smc", "ndo/convergence"]
    assert np.array_equal(r.logs[0], r.logs[1], equal_nan=True)
    assert np.array_equal(r.metrics[0], r.metrics[1])
    alone = simulate(designed, **{**kw, "seeds": 3})
    assert np.array_equal(alone.logs[0], r.logs[4], equal_nan=True)
    # the PD declares no diagnostics: its m_hat channel is NaN, its thrust is not
    assert np.all(np.isnan(r.series("m_hat")[2])) and np.all(np.isfinite(r.series("thrust")[2]))
    pd_alone = simulate(EX.PD, **{**kw, "seeds": 3})
    np.testing.assert_array_equal(pd_alone.series("q")[0], r.series("q")[2])


def test_example_runs_and_prints_its_summary(capsys):
    # what `python examples/custom_controller.py` runs (its main), in this process
    EX.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == ["designed", "pd"]
    assert all("finished" in ln for ln in lines)


def test_scenario_file_names_module_object_with_toml_parameters(tmp_path):
    sc = load_scenario(EXAMPLE.with_suffix(".toml"))
    assert list(sc.controllers) == ["designed", "pd"]
    pd = sc.controllers["pd"]
    assert pd.label == "pd" and pd.params.kp == [4.0, 4.0, 4.0]
    run = run_scenario(sc, t_final=1.0)
    assert run.summary(run.index("pd"))["status"] == "finished"
    # a parameter the controller does not have is named, with the valid ones
    text = EXAMPLE.with_suffix(".toml").read_text().replace("kp = [4.0, 4.0, 4.0]", "kq = 1.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('object = "custom_controller:PD"',
                                f'object = "custom_controller:PD"\n# {EXAMPLE.parent}'))
    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['kq'\].*kp"):
            load_scenario(bad)
    finally:
        sys.path.remove(str(EXAMPLE.parent))


def test_register_one_call_then_by_name():
    c = register("pd_example_test", EX.pd_law, params=EX.PDGains())
    assert make_controller("pd_example_test") is c
    d = make_controller("pd_example_test", kp=(1.0, 1.0, 1.0))
    assert d.params.kp == (1.0, 1.0, 1.0) and d.kernel is c.kernel
    with pytest.raises(ControllerError, match="built-in"):
        register("designed", EX.pd_law)


U = output_offsets()


def _five(t, s, ref, P, ds):
    pass


def _writes_past(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 1.0
    ds[N_PLANT_STATES] = 1.0  # declares no states


def _nonfinite(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 1.0
    aux[U.thrust + 2] = 1.0 / (s[STATE.x] - ref[REF.xi_d])  # 1/0 at t = 0


def _not_nopython(t, s, ref, P, ds, aux):
    d = {"a": object()}
    aux[0] = len(str(d))


def _misses_torque(t, s, ref, P, ds, aux):
    for i in range(3):
        aux[U.thrust + i] = 1.0


@pytest.mark.parametrize("law,match", [
    (_writes_past, r"writes ds\[16\], past its 16 declared slots"),
    (_nonfinite, "non-finite outputs at t = 0"),
    (_not_nopython, "not nopython-compilable"),
    (_misses_torque, r"does not write aux\[3\]"),
])
def test_bad_user_law_is_one_line_naming_it_before_the_batch(law, match):
    c = NumbaController(law, name="bad_one")
    with pytest.raises(ControllerError, match=match) as exc:
        simulate([make_controller("designed"), c], reference=HOVER, t_final=0.01)
    msg = str(exc.value)
    assert "\n" not in msg and "'bad_one'" in msg and "law(t, s, ref, P, ds, aux)" in msg \
        or "finite" in msg


def test_wrong_signature_and_sizes_named():
    with pytest.raises(ControllerError, match=r"'_five'.*wrong signature.*6 positional"):
        NumbaController(_five)
    with pytest.raises(ControllerError, match="width"):
        NumbaController(EX.pd_law, diagnostics={"x": 0})
    with pytest.raises(ControllerError, match=r"initial_state has 2 values.*declares 1 states"):
        simulate(NumbaController(EX.pd_law, states=("a",),
                                 initial_state=lambda *a: np.zeros(2)), t_final=0.01)


def test_cli_bad_controller_exits_2_with_one_line(tmp_path):
    mod = tmp_path / "badctl.py"
    mod.write_text("from quadload.controllers import NumbaController\n"
                   "def law(t, s, ref, P, ds, aux):\n"
                   "    for i in range(6):\n"
                   "        aux[i] = float('nan')\n"
                   "BAD = NumbaController(law, name='bad')\n")
    toml = tmp_path / "s.toml"
    toml.write_text('[scenario]\nnumber = 1\ncontrollers = ["designed", "badctl:BAD"]\n'
                    't_final = 0.5\nwindow = [0.0, 0.5]\n')
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "quadload.cli", "scenario", "--config", str(toml),
                        "--out", str(out), "--quiet"], capture_output=True, text=True, cwd=ROOT,
                       timeout=600, env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and "'badctl:BAD'" in err[0] and "non-finite" in err[0]
    assert not out.exists()


def _pd_iosys(gains=None):
    import control

    g = gains or EX.PDGains()
    plant = PlantParams()
    m = plant.m_q + plant.m_l

    def out(t, x, u, params):
        q, qd, ref = u[:8], u[8:16], u[16:]
        U = m * (ref[6:9] + np.asarray(g.kp) * (ref[0:3] - q[0:3])
                 + np.asarray(g.kd) * (ref[3:6] - qd[0:3]))
        U[2] += m * plant.g
        target = np.array([0.0, 0.0, ref[9]])
        tau = np.asarray(plant.inertia) * (np.asarray(g.kp_att) * (target - q[5:8])
                                           - np.asarray(g.kd_att) * qd[5:8])
        return np.concatenate([U, tau])

    return control.nlsys(None, out, inputs=28, outputs=6, name="pd_iosys")


def test_python_control_system_runs_and_matches_the_numba_law():
    pytest.importorskip("control")
    c = IOSystemController(_pd_iosys())
    kw = dict(wind=WindParams(w20=10.0), seeds=2, t_final=0.3, log_every=10)
    r = simulate([c, EX.PD], **kw)
    assert list(r.labels) == ["pd_iosys", "pd"]
    np.testing.assert_allclose(r.series("q")[0], r.series("q")[1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.series("thrust")[0], r.series("thrust")[1], rtol=1e-12)


def test_python_control_system_with_wrong_inputs_named():
    control = pytest.importorskip("control")
    sys_ = control.nlsys(None, lambda t, x, u, p: np.zeros(6), inputs=16, outputs=6,
                         name="short")
    with pytest.raises(ControllerError, match=r"'short'.*16 inputs and 6 outputs.*28 inputs"):
        IOSystemController(sys_)


def test_any_controller_as_iosys_closes_the_loop_with_the_textbook_poles():
    control = pytest.importorskip("control")
    from analysis.linear.loops import plant_iosys

    plant = PlantParams()
    K = to_iosys(EX.PD, plant, HOVER)
    Pl = plant_iosys(plant)
    loop = control.interconnect([Pl, K], inplist=["F_z"], outlist=["z"])
    x_eq = np.zeros(16)
    x_eq[2] = HOVER.z0
    lin = loop.linearize(x_eq, 0.0)
    poles = np.linalg.eigvals(lin.A)
    # z axis: e'' + kd e' + kp e = 0 with kp = kd = 4 -> a double pole at -2
    near = np.sort(np.abs(poles + 2.0))[:2]
    assert near.max() < 1e-4
    # and the paper's law through the same adapter equals its kernel evaluated directly
    d = make_controller("designed")
    Kd = to_iosys(d, plant, HOVER)
    xc = d.initial_state(np.zeros(8), np.zeros(8), plant, plant.m_l)
    u = np.zeros(16)
    s = np.concatenate([u, xc])
    ds, aux = np.zeros(s.size), np.zeros(d.outputs.size)
    ref = HOVER.evaluate(0.0)
    d.kernel(0.0, s, ref, d.pack(plant), ds, aux)
    np.testing.assert_array_equal(Kd.output(0.0, xc, u), aux[:6])
    assert math.isfinite(float(np.sum(Kd.dynamics(0.0, xc, u))))


_ORDER = r"""
import numpy as np
from quadload.controllers import NumbaController, make_controller, output_offsets
from quadload.params import PlantParams
from quadload.simulate import simulate
U = output_offsets()
def hover(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 0.0
    aux[U.thrust + 2] = 30.0
plant = PlantParams(inertia=(0.03, 0.04, 0.05))
simulate(NumbaController(hover, name="hover"), plant=plant, t_final=0.01)  # a user kernel first
c = make_controller("open_loop", open_loop_thrust=(0, 0, plant.m_total * plant.g),
                    open_loop_torque=(0.05, 0.0, 0.0))
r = simulate(c, plant=plant, t_final=3.0, log_every=10)  # then the disk-cached built-in
print(int(r.status[0]), float(r.t_end[0]))
"""


def test_builtin_loaded_from_cache_after_a_user_kernel_runs_its_own_law():
    # regression: the user copies of the batch kernels were named like the built-ins', and the
    # disk-cached built-in loaded afterwards ran the user's law (torque 0, no divergence)
    env = {**__import__("os").environ, "PYTHONPATH": str(ROOT)}
    warm = "from quadload.simulate import simulate\nfrom quadload.controllers import " \
           "make_controller\nsimulate(make_controller('open_loop'), t_final=0.01)\n"
    subprocess.run([sys.executable, "-c", warm], check=True, cwd=ROOT, env=env, timeout=600)
    p = subprocess.run([sys.executable, "-c", _ORDER], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    status, t_end = p.stdout.split()
    # phi = (tau / I_x) t^2 / 2 reaches pi/2 at t = sqrt(pi I_x / tau)
    assert int(status) == 3 and abs(float(t_end) - math.sqrt(math.pi * 0.03 / 0.05)) < 2e-3


def test_cli_loops_for_a_user_controller_matches_the_pd_closed_form(capsys, monkeypatch):
    # `quadload loops --controller module:object`: the PD of the example at hover. Independent
    # closed forms of its linearised loop (commanded thrust, load straight down):
    # z: (m_Q + m_L) e'' = -M (kp e + kd e')  -> s^2 + kd s + kp = (s + 2)^2;
    # attitude: s^2 + kd_att s + kp_att = (s + 20)^2 on each of phi, theta, psi;
    # x and y: quadrotor (force F) with a pendulum of length l hanging from it,
    # m_Q x'' = F + m_L g a, l a'' = -(x'' + g a), F = -M (kp x + kd x'), so
    # (m_Q s^2 + M kd s + M kp)(l s^2 + g) + m_L g s^2 = 0, twice (one per horizontal axis).
    import json

    from quadload.cli import main

    monkeypatch.chdir(EXAMPLE.parent)
    assert main(["loops", "--controller", "custom_controller:PD", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    p = PlantParams()
    g = EX.PDGains()
    M = p.m_q + p.m_l
    quart = np.polymul([p.m_q, M * g.kd[0], M * g.kp[0]], [p.l, 0.0, p.g])
    quart = np.polyadd(quart, [p.m_l * p.g, 0.0, 0.0])
    expect = np.concatenate([np.roots([1.0, g.kd[2], g.kp[2]]),
                             np.repeat(np.roots([1.0, g.kd_att[0], g.kp_att[0]]), 3),
                             np.tile(np.roots(quart), 2)])
    got = np.array([complex(re, im) for re, im in out["closed_loop_poles"]])
    assert got.size == expect.size == 16  # the PD has no states of its own
    # each expected pole matched by a distinct computed one (repeated roots split ~sqrt(eps))
    left = list(got)
    for e in sorted(expect, key=lambda z: (z.real, z.imag)):
        k = int(np.argmin([abs(z - e) for z in left]))
        assert abs(left.pop(k) - e) < 1e-3 * (1 + abs(e)), (e, got)
    assert out["stable"] is True and out["controller"] == "pd"
    # the same fields as for a built-in (tests/test_loops.py: test_cli_loops_json)
    assert set(out) >= {"open_loop_poles", "closed_loop_poles", "swing_mode", "margins", "stable"}
    assert set(out["swing_mode"]) >= {"open_loop_rad_s", "closed_loop_rad_s",
                                      "closed_loop_damping"}
    assert list(out["margins"]) == ["U_x", "U_y", "U_z", "tau_phi", "tau_theta", "tau_psi"]
    assert set(out["margins"]["U_x"]) >= {"gain_db", "phase_deg", "delay_s", "disk"}
    # z alone: L(s) = (kd s + kp) / s^2 broken at U_z, crossover w^2 = (kd^2 + sqrt(kd^4 +
    # 4 kp^2)) / 2, phase margin atan(kd w / kp), delay margin PM / w
    kp, kd = g.kp[2], g.kd[2]
    wc = math.sqrt((kd ** 2 + math.sqrt(kd ** 4 + 4 * kp ** 2)) / 2)
    pm = math.atan(kd * wc / kp)
    assert abs(out["margins"]["U_z"]["phase_deg"] - math.degrees(pm)) < 1e-3
    assert abs(out["margins"]["U_z"]["delay_s"] - pm / wc) < 1e-4
    # the swing mode it names is the quartic's lightly damped pair
    sw = out["swing_mode"]["closed_loop_pole"]
    lightly = min(np.roots(quart), key=lambda z: abs(z.real) / abs(z))
    assert abs(complex(sw[0], abs(sw[1])) - complex(lightly.real, abs(lightly.imag))) < 1e-6


def test_cli_loops_rejects_an_unknown_controller_in_one_line(capsys):
    from quadload.cli import main

    assert main(["loops", "--controller", "no_such_module_xyz:PD"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_module_xyz" in err[0]


def test_montecarlo_from_a_scenario_file_with_a_user_controller(capsys, tmp_path):
    # `quadload montecarlo --config FILE`: a 2-run, 1-s study of the example's PD. --vary gains
    # must leave a controller without gains unchanged (and say so): its runs then equal a
    # wind-only study bit for bit, while the paper's controller of the same file is perturbed.
    import json

    from quadload.cli import main

    toml = str(EXAMPLE.with_suffix(".toml"))
    base = ["montecarlo", "--config", toml, "--runs", "2", "--t-final", "1", "--window", "0",
            "1", "--json", "--quiet"]

    def study(ctrl, vary):
        assert main(base + ["--controller", ctrl, "--vary", vary]) == 0
        return json.loads(capsys.readouterr().out)

    pd_g, pd_w = study("pd", "wind,gains"), study("pd", "wind")
    assert pd_g["completed"] == 2 and pd_g["failures"] == 0
    assert pd_g["max_abs_error"] == pd_w["max_abs_error"]
    assert any("'pd' unchanged" in n for n in pd_g["notes"]) and "notes" not in pd_w
    assert "--config" in pd_g["worst"]["replay"]
    d_g, d_w = study("designed", "wind,gains"), study("designed", "wind")
    assert d_g["max_abs_error"] != d_w["max_abs_error"] and "notes" not in d_g
    # a controller the file does not name, and a missing file: one line, exit 2
    assert main(base + ["--controller", "smc"]) == 2
    assert main(["montecarlo", "--config", str(tmp_path / "nope.toml"), "--runs", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "smc" in err[0] and "nope.toml" in err[1]


def test_report_gains_apply_only_to_controllers_with_gains():
    from analysis.report import apply_config

    sc = load_scenario(EXAMPLE.with_suffix(".toml"))
    out = apply_config(sc, {"gains": {"c1": [2.0, 2.0, 2.0]}})
    assert out.controllers["pd"] is sc.controllers["pd"]
    assert out.controllers["designed"].gains.c1 == (2.0, 2.0, 2.0)
    assert any("not applied to pd" in a for a in out.assumptions)


def test_readme_example_scenario_runs_through_the_cli_with_claims(tmp_path, capsys):
    """`quadload scenario --config examples/custom_controller.toml` as the README writes it:
    the claim checks used to read `gains` of every controller and crashed on the PD."""
    import json

    from quadload.cli import main

    toml = ROOT / "examples" / "custom_controller.toml"
    rc = main(["scenario", "--config", str(toml), "--t-final", "12", "--window", "10", "12",
               "--json", "--quiet"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["controllers"]) == {"designed", "pd"}
    pd = out["controllers"]["pd"]
    assert pd["status"] == "finished" and pd["max_abs_error"]["z"] > 0


def _fd_jacobian(f, x, h=1e-6):
    """Central-difference Jacobian of f at x (a second method beside control's linearize)."""
    J = np.empty((x.size, x.size))
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h * max(1.0, abs(x[j]))
        J[:, j] = (f(x + e) - f(x - e)) / (2 * e[j])
    return J


def test_loops_along_the_helix_for_a_user_controller_match_the_compiled_loop_jacobian():
    # `quadload loops --at helix --controller custom_controller:PD`: the frozen-time
    # linearisation (python-control interconnection of plant and controller I/O systems) equals
    # a central-difference Jacobian of the simulator's own compiled right-hand side at the same
    # logged state (the PD has no states: the loop is the 16-state plant)
    from analysis.linear.loops import _state_at, loops_summary
    from quadload.simulate import rhs_for
    from quadload.trajectory import REF_SIZE

    plant = PlantParams()
    ref = Helix()
    out, (lin, _, _) = loops_summary(controller=EX.PD, at="helix", times=(6.0,),
                                     return_systems=True)
    assert out["points"][0]["frozen_time"] and out["controller"] == "pd"
    r = simulate(EX.PD, plant=plant, reference=ref, t_final=6.0, log_every=1)
    xs = _state_at(r, 6.0)
    rhs = rhs_for(EX.PD)
    from quadload.dynamics import pack_plant

    P = EX.PD.pack(plant)
    pp = pack_plant(plant, 1)  # commanded thrust, as loops_summary's default
    traj = ref.pack()

    def f(x):
        ds = np.zeros(x.size)
        aux = np.zeros(EX.PD.outputs.size)
        rhs(6.0, x, plant.m_l, np.zeros(8), P, traj, pp, np.empty(REF_SIZE), ds, aux)
        return ds

    J = _fd_jacobian(f, xs)
    np.testing.assert_allclose(lin.A, J, rtol=1e-5, atol=1e-5 * np.abs(J).max())
    # the swing pair it names is an eigenvalue of that Jacobian
    sw = complex(*out["points"][0]["swing_mode"]["closed_loop_pole"])
    assert np.min(np.abs(np.linalg.eigvals(J) - sw)) < 1e-4 * abs(sw)


def test_loops_for_a_python_control_controller_match_the_numba_pd():
    # the same PD as a control.NonlinearIOSystem goes through `loops` like any controller:
    # its hover poles and margins equal those of the numba PD (whose closed forms are checked
    # in test_cli_loops_for_a_user_controller_matches_the_pd_closed_form)
    pytest.importorskip("control")
    from analysis.linear.loops import loops_summary

    a = loops_summary(controller=IOSystemController(_pd_iosys()))
    b = loops_summary(controller=EX.PD)
    pa = [complex(*p) for p in a["closed_loop_poles"]]
    pb = [complex(*p) for p in b["closed_loop_poles"]]
    assert len(pa) == len(pb) == 16
    for z in pb:  # each pole matched by a distinct one (double roots split ~sqrt(eps))
        k = int(np.argmin([abs(w - z) for w in pa]))
        assert abs(pa.pop(k) - z) < 1e-5 * (1 + abs(z)), (z, pa)
    for ch in ("U_x", "U_z", "tau_phi"):
        for k in ("phase_deg", "delay_s"):
            assert abs(a["margins"][ch][k] - b["margins"][ch][k]) < 1e-6 * (
                1 + abs(b["margins"][ch][k]))


def test_montecarlo_of_a_user_controller_on_dask_equals_local_bit_for_bit():
    # a user's controller named in a scenario file: the Dask worker (a separate process)
    # imports its module from the file's folder and compiles it, with the same numbers; one
    # worker takes both chunks (test_montecarlo checks two workers on the built-ins)
    distributed = pytest.importorskip("distributed")
    from analysis.study.montecarlo import Study, run_study

    study = Study(config=str(EXAMPLE.with_suffix(".toml")), controller="pd", runs=4,
                  t_final=1.0, window=(0.0, 1.0), seed=3)
    local = run_study(study, chunk=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        remote = run_study(study, chunk=2, scheduler=cluster.scheduler_address)
    assert np.array_equal(remote["metrics"], local["metrics"])
    assert np.array_equal(remote["status"], local["status"]) and np.all(local["status"] == 1)


def test_declared_modes_of_a_user_controller_set_the_rk4_step_limit_it_names():
    # the PD's attitude loop is s^2 + kd_att s + kp_att = (s + 20)^2: declared, it sets the
    # step limit rk4_radius(pi) / 20; the simulated loop finishes at 0.9x and diverges at 1.1x
    from quadload.checks import rk4_radius, rk4_step_limit

    def pd_modes(plant, reference, p):
        out = []
        for i, ax in enumerate(("phi", "theta", "psi")):
            for lam in np.roots([1.0, p.kd_att[i], p.kp_att[i]]):
                out.append((f"pd attitude {ax}", lam))
        return out

    c = NumbaController(EX.pd_law, params=EX.PDGains(), name="pd_modes", modes=pd_modes)
    lim, which = rk4_step_limit(c, PlantParams())
    assert which.startswith("pd attitude")
    assert lim == pytest.approx(rk4_radius(math.pi) / 20.0, rel=1e-6)
    assert rk4_step_limit(EX.PD, PlantParams())[1].startswith("payload swing")  # none declared
    q0 = np.zeros(8)
    q0[5] = 0.1  # phi
    kw = dict(q0=q0, t_final=20.0, log_every=1, window=(0.0, 20.0))
    ok = simulate(c, dt=0.9 * lim, **kw)
    bad = simulate(c, dt=1.1 * lim, **kw)
    assert ok.status[0] == 1 and bad.status[0] != 1
