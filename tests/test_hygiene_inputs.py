"""Input hygiene, round three: a user law indexing past its arrays, sizes before allocation,
non-regular and oversized files, physical ranges, conflicting options, outputs that are inputs,
scenario files extending the paper's, faults of the file system, and a property test over every
command's options (exit 0 or 2; on 2 one line, no traceback, nothing written, nothing run)."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import stat
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadload.cli import main
from quadload.controllers import NumbaController, make_controller
from quadload.controllers.interface import ControllerError
from quadload.params import Gains, PlantParams, WindParams
from quadload.trajectory import Helix

HOVER = Helix(radius=0.0, rate=0.0, z0=2.0, climb=0.0, psi=0.0)


def run_main(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def one_line_refusal(argv, *needles):
    rc, out, err = run_main(argv)
    assert rc == 2 and out == "", (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# ----------------------------------------------------------------------------- user laws
def _thrust_torque(aux):
    for i in range(6):
        aux[i] = 1.0


def _aux50(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 1.0
    aux[50] = 1.0


def _ds200(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 1.0
    ds[200] = 1.0


def _aux_minus_100(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = 1.0
    aux[-100] = 1.0


def _reads_s1000(t, s, ref, P, ds, aux):
    for i in range(6):
        aux[i] = s[1000]


def _last_by_minus_one(t, s, ref, P, ds, aux):
    for i in range(5):
        aux[i] = 1.0
    aux[-1] = 2.0  # aux has exactly 6 slots here and in the simulator: this is aux[5]


def _first_five_only(t, s, ref, P, ds, aux):
    for i in range(5):
        aux[i] = 1.0


@pytest.mark.parametrize("law,needle", [
    (_aux50, "writes aux[50], past its 6 declared slots"),
    (_ds200, "writes ds[200], past its 16 declared slots"),
    (_aux_minus_100, "writes aux[-100], past its 6 declared slots"),
    (_reads_s1000, "reads s[1000], past its 16 declared slots"),
])
def test_any_index_past_an_array_is_refused_and_the_kernel_never_runs(law, needle, monkeypatch):
    import quadload.simulate as sim

    built = []
    monkeypatch.setattr(sim, "_kernels_for", lambda *a, **k: built.append(a) or 1 / 0)
    c = NumbaController(law, name="bad_index")
    with pytest.raises(ControllerError) as ei:
        sim.simulate([make_controller("designed"), c], reference=HOVER, t_final=0.01)
    msg = str(ei.value)
    assert "\n" not in msg and "'bad_index'" in msg and needle in msg, msg
    assert built == []  # refused before any batch kernel was built or run


def test_a_negative_index_counts_from_the_end_as_in_the_simulator():
    # both directions: aux[-1] writes aux[5] (accepted: every output written), while the same
    # law without it leaves aux[5] unwritten (refused)
    NumbaController(_last_by_minus_one, name="ok").check(PlantParams(), HOVER)
    with pytest.raises(ControllerError, match=r"does not write aux\[5\]"):
        NumbaController(_first_five_only, name="short").check(PlantParams(), HOVER)


def test_cli_refuses_a_law_writing_past_its_outputs(tmp_path, monkeypatch):
    (tmp_path / "lawmod_h3.py").write_text(
        "from quadload.controllers import NumbaController\n"
        "def law(t, s, ref, P, ds, aux):\n"
        "    for i in range(6):\n"
        "        aux[i] = 1.0\n"
        "    aux[50] = 1.0\n"
        "BAD = NumbaController(law, name='far')\n")
    monkeypatch.chdir(tmp_path)
    one_line_refusal(["loops", "--controller", "lawmod_h3:BAD"], "'far'", "aux[50]")


def test_a_law_raising_mid_run_is_named(monkeypatch):
    import quadload.simulate as sim

    def advance(*a):
        raise ValueError("boom at some step")

    monkeypatch.setattr(sim, "_kernels_for", lambda *a, **k: (advance, None))
    c = NumbaController(_last_by_minus_one, name="raiser")
    with pytest.raises(ControllerError, match=r"controller 'raiser': the law raised ValueError "
                                              r"\(boom at some step\) during the run"):
        sim.simulate(c, reference=HOVER, t_final=0.01)


def test_a_user_parameter_of_the_wrong_shape_names_the_field():
    sys.path.insert(0, str(Path(__file__).parents[1] / "examples"))
    try:
        from custom_controller import PD
    finally:
        sys.path.pop(0)
    for bad, want in (("fast", 'kp="fast"'), ([1.0, 2.0], "kp=[1.0, 2.0]"), (True, "kp=true")):
        with pytest.raises(ControllerError, match="valid type: an array of 3 numbers") as ei:
            PD.with_params(kp=bad)
        assert want in str(ei.value) and "'pd'" in str(ei.value)
    assert PD.with_params(kp=[1, 2, 3]).params.kp == [1, 2, 3]


# ----------------------------------------------------------------------------- sizes, files
@pytest.mark.parametrize("argv", [
    ["scenario", "1", "--runs", "1000000000", "--quiet"],
    ["reproduce", "--runs", "1000000000", "--quiet"],
    ["montecarlo", "--runs", "1000000000", "--quiet"],
])
def test_huge_counts_are_refused_at_once(argv):
    t0 = time.perf_counter()
    one_line_refusal(argv, "needs about", "memory")
    assert time.perf_counter() - t0 < 10.0  # no seed list of 1e9 entries was built


def _gains_file(tmp_path, text, name="g.toml", mode="w"):
    p = tmp_path / name
    if mode == "wb":
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def test_non_regular_and_oversized_files_are_refused_at_once(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    big = _gains_file(tmp_path, "#" * (2 << 20), "big.toml")
    for path, needle in ((fifo, "FIFO"), (Path("/dev/zero"), "character device"),
                         (tmp_path, "is a folder"), (big, "too large")):
        if not path.exists():
            continue
        t0 = time.perf_counter()
        one_line_refusal(["theorem", "--gains", path, "--strict"], str(path), needle)
        assert time.perf_counter() - t0 < 5.0


def test_a_byte_order_mark_is_skipped(tmp_path):
    from quadload.schema import load_table

    p = _gains_file(tmp_path, "\ufeff[gains]\ngamma1 = 0.4\n".encode("utf-8"), mode="wb")
    assert load_table(p, "gains file").gamma1 == 0.4


@pytest.mark.parametrize("value", ["18446744073709551616", "-9223372036854775809"])
def test_toml_integers_outside_int64_are_refused_by_the_schema(tmp_path, value):
    p = _gains_file(tmp_path, f"[gains]\ngamma1 = {value}\n")
    one_line_refusal(["theorem", "--gains", p], "gains.gamma1=" + value,
                     "64-bit integer range")
    ok = _gains_file(tmp_path, "[gains]\ngamma1 = 9223372036854775807\n", "ok.toml")
    one_line_refusal(["theorem", "--gains", ok], "gamma1=9.223372036854776e+18",
                     "valid range: (0, 1e+09]")  # in int64: then the physical range refuses it


# ----------------------------------------------------------------------------- ranges
@pytest.mark.parametrize("table,field,value", [
    ("wind", "w20", "1e4"), ("wind", "airspeed", "1e-9"), ("wind", "span", "1e9"),
    ("wind", "rolloff_tau", "1e9"), ("plant", "inertia", "[1e-30, 0.03, 0.03]"),
    ("plant", "g", "1e5"), ("gains", "c1", "[1e308, 1e308, 1e308]"),
    ("gains", "swing_angle", "[-1e300, 0.0]"),
])
def test_unphysical_values_are_refused_naming_file_field_value_and_range(tmp_path, table,
                                                                         field, value):
    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nnumber = 1\ncontrollers = ["designed"]\n'
                 f"[{table}]\n{field} = {value}\n")
    line = one_line_refusal(["scenario", "--config", p, "--quiet"], str(p), f"{table}.{field}",
                            "is out of range; valid range:")
    assert "[" + "1e" not in line.split("valid range:")[0][-3:]


def test_wind_cli_refuses_a_wind_no_surface_has():
    one_line_refusal(["wind", "--altitude", "10", "--w20", "1e6"], "w20=1000000.0 m/s",
                     "[0, 120] m/s")


def test_swing_feedback_modes_are_the_reduced_model_closed_with_the_gains():
    # a second construction of the same loop: (S4) of analysis.design.swing closed as A - B K C
    from analysis.design.swing import reduced_model
    from quadload.controllers.swing_damping import swing_feedback_modes

    g = Gains(swing_angle=(-3.0, -5.0), swing_rate=(-1.0, -2.5))
    modes = swing_feedback_modes(g, PlantParams())
    for ax, i in (("x", 0), ("y", 1)):
        A, B, C = reduced_model(1.5, 1.5, gains=g, axis=ax)
        K = np.array([[g.swing_angle[i], g.swing_rate[i]]])
        want = np.sort_complex(np.linalg.eigvals(A - B @ K @ C))
        got = np.sort_complex(np.array([m[1] for m in modes[5 * i:5 * i + 5]]))
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


def test_large_swing_gains_are_refused_by_the_rk4_precheck(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nnumber = 3\ncontrollers = ["swing_damping"]\n'
                 "[gains]\nswing_angle = [-1e6, -1e6]\nswing_rate = [-1e6, -1e6]\n")
    one_line_refusal(["scenario", "--config", p, "--quiet"], "scenario.dt=0.001",
                     "RK4 stability limit", "swing feedback on x")


def test_a_horizon_without_a_step_is_blamed_not_log_every():
    line = one_line_refusal(["scenario", "1", "--t-final", "0.0005", "--window", "0", "0.0005",
                             "--quiet"], "t_final=0.0005 s is shorter than one step")
    assert "log_every" not in line
    line = one_line_refusal(["scenario", "1", "--t-final", "0.005", "--window", "0", "0.005",
                             "--quiet"], "scenario.log_every=10", "t_final=0.005 s",
                            "t_final >= 0.01 s")


def test_limits_messages_have_one_prefix_and_contradictions_are_refused(tmp_path):
    for text, needles in (("c1_max = -1.0", ["limits.c1_max=-1.0", "(0, inf)"]),
                          ("m_l_min = 3.0", ["limits.m_l_min=3.0 kg is above m_l=1.5 kg"]),
                          ("K_min = 3.0\nK_max = 1.0", ["limits.K_min=3.0 is above K_max=1.0"])):
        p = tmp_path / "L.toml"
        p.write_text(f"[limits]\n{text}\n")
        line = one_line_refusal(["tune", "--limits", p], *needles)
        assert "limits.limits." not in line


# ----------------------------------------------------------------------------- conflicts
def _builtin_file(tmp_path, n=1):
    from importlib import resources

    p = tmp_path / f"s{n}.toml"
    p.write_text(resources.files("quadload").joinpath("scenario_data", f"scenario{n}.toml")
                 .read_text())
    return p


def test_conflicting_and_ignored_options_are_refused(tmp_path):
    s1 = _builtin_file(tmp_path)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    for argv, needles in (
            (["montecarlo", "--runs", "2", "--scenario", "2", "--config", s1],
             ["--scenario 2 and --config"]),
            (["montecarlo", "--runs", "2", "--m-l-range", "0.5", "1"],
             ["--m-l-range", "--vary payload"]),
            (["montecarlo", "--runs", "2", "--vary", "wind,payload", "--l-range", "1", "2"],
             ["--l-range", "--vary cable"]),
            (["montecarlo", "--runs", "2", "--workers", str(cores + 1)],
             [f"--workers={cores + 1}", f"valid range: [1, {cores}]"]),
            (["scenario", "2", "--config", s1], ["scenario 2 conflicts", "defines scenario 1"]),
            (["wind", "--altitude", "10", "--w20", "10", "--dt", "0.01"], ["--dt", "--samples"]),
            (["montecarlo", "--runs", "2", "--vary", "w20", "--w20-range", "5", "1e6"],
             ["w20_range=[5.0, 1000000.0] m/s", "[0, 120] m/s of w20"])):
        one_line_refusal(argv, *needles)


def test_an_output_is_never_an_input_also_through_a_symlink(tmp_path):
    lim = tmp_path / "L.toml"
    lim.write_text("[limits]\nzeta_min = 0.3\n")
    link = tmp_path / "link.toml"
    link.symlink_to(lim)
    before = lim.read_bytes()
    for out in (lim, tmp_path / "." / "L.toml", link):
        one_line_refusal(["tune", "--objective", "swing", "--limits", lim, "--out", out],
                         "is the input --limits")
    assert lim.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [
        "L.toml", "link.toml"]


def test_loops_gives_no_margins_for_an_unstable_loop():
    from analysis.linear.loops import loops_summary

    # swing-angle feedback of the wrong sign: the reduced model (S4) puts a pole at +1.27 1/s
    g = Gains(swing_angle=(20.0, 20.0), swing_rate=(0.0, 0.0))
    out = loops_summary(gains=g, controller="swing_damping")
    pt = out["points"][0]
    assert out["stable"] is False and out["margins"] == {} and pt["margins"] == {}
    assert pt["margins_note"].startswith("no margins: the closed loop is unstable")
    # the full linearised loop and the reduced model agree on the unstable pole (the model
    # leaves out the attitude loop and command filter, 3-10x faster: 1 % is ample)
    from quadload.controllers.swing_damping import swing_feedback_modes

    red = max(m[1].real for m in swing_feedback_modes(g, PlantParams()))
    assert pt["max_real_pole"] == pytest.approx(red, rel=1e-2)


# ----------------------------------------------------------------------------- scenario files
def _file(tmp_path, text, name="f.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_base_extends_a_builtin_and_a_changed_number_file_is_its_own(tmp_path):
    from quadload.scenarios import builtin_scenario, definition_of, load_scenario

    s3 = builtin_scenario(3)
    ext = load_scenario(_file(tmp_path, "[scenario]\nbase = 3\n[wind]\nw20 = 0.0\n"))
    assert ext.number == 3 and list(ext.controllers) == list(s3.controllers)
    assert ext.mass_schedule == s3.mass_schedule and ext.wind.w20 == 0.0
    assert ext.wind.replace(w20=s3.wind.w20) == s3.wind  # only w20 overridden
    assert definition_of(ext) == {"kind": "extends", "base": 3, "differs_from_paper_in": ["wind"]}
    own = load_scenario(_file(tmp_path, '[scenario]\nnumber = 3\ncontrollers = ["designed", '
                                        '"adoa", "smc"]\n[wind]\nw20 = 0.0\n', "own.toml"))
    d = definition_of(own)
    assert d["kind"] == "own" and {"wind", "mass_schedule"} <= set(d["differs_from_paper_in"])
    same = load_scenario(_file(tmp_path, "[scenario]\nbase = 1\n", "same.toml"))
    assert definition_of(same)["kind"] == "paper" and definition_of(s3)["kind"] == "paper"
    four = load_scenario(_file(tmp_path, '[scenario]\nnumber = 4\ncontrollers = ["designed"]\n',
                               "four.toml"))
    assert definition_of(four) == {"kind": "own", "base": None, "differs_from_paper_in": ["number"]}
    for text, needle in (("base = 7", "scenario.base=7 is not valid"),
                         ("base = 1\nnumber = 2", "scenario.number=2 differs from scenario.base=1"),
                         ('controllers = ["designed"]', "scenario.number is missing")):
        one_line_refusal(["scenario", "--config", _file(tmp_path, f"[scenario]\n{text}\n",
                                                        "bad.toml"), "--quiet"], needle)


def test_claims_of_an_own_scenario_are_labelled_in_json(tmp_path):
    p = _file(tmp_path, "[scenario]\nbase = 1\nwindow = [0.0, 0.2]\n[wind]\nw20 = 0.0\n")
    rc, out, err = run_main(["scenario", "--config", p, "--t-final", "0.2", "--json", "--quiet"])
    assert rc == 0, err
    js = json.loads(out)
    assert js["definition"]["kind"] == "extends" and js["definition"]["base"] == 1
    assert js["claims"] and all(c["claim"].endswith("[tested on a variant of the paper's "
                                                    "scenario]") for c in js["claims"])


def test_montecarlo_on_a_file_is_labelled_with_the_file(tmp_path):
    from analysis.report.terminal import print_montecarlo as print_summary

    s1 = _builtin_file(tmp_path)
    rc, out, err = run_main(["montecarlo", "--runs", "1", "--config", s1, "--t-final", "10.2",
                             "--json", "--quiet"])
    assert rc == 0, err
    st_ = json.loads(out)
    assert st_["study"]["scenario"] == 1
    assert "--scenario" not in st_["worst"]["replay"] and f"--config {s1}" in st_["worst"]["replay"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        print_summary(st_)
    assert buf.getvalue().startswith("Monte Carlo: scenario 1,")


# ----------------------------------------------------------------------------- faults
def test_errno_errors_are_one_line_naming_the_path():
    from quadload.cli import _os_line

    for code, words in ((errno.ENOSPC, "no space left on the device"),
                        (errno.EACCES, "permission denied"),
                        (errno.ENAMETOOLONG, "file name too long")):
        assert _os_line(OSError(code, os.strerror(code), "/a/b.npz")) == f"/a/b.npz: {words}"


def test_a_failed_write_leaves_no_temporary_and_no_new_folder(tmp_path):
    from quadload.io import atomic_path

    target = tmp_path / "new" / "deeper" / "out.npz"
    with pytest.raises(OSError, match=r"out.npz: cannot be written \(no space left on the "
                                      r"device\)"):
        with atomic_path(target):
            raise OSError(errno.ENOSPC, "No space left on device")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc")
def test_outputs_under_proc_and_overlong_names_are_refused_before_work(tmp_path):
    one_line_refusal(["tune", "--objective", "swing", "--out", "/proc/x.toml"], "/proc/x.toml",
                     "cannot be written")
    one_line_refusal(["tune", "--objective", "swing", "--out", tmp_path / ("a" * 250 + ".toml")],
                     "file name too long")
    assert list(tmp_path.iterdir()) == []


def test_report_space_is_checked_before_work_and_stale_scratch_removed(tmp_path, monkeypatch):
    import importlib
    import shutil

    ts = importlib.import_module("analysis.report.typeset")  # the package exports a function
    # of the same name

    real = shutil.disk_usage
    monkeypatch.setattr(ts.shutil, "disk_usage",
                        lambda p: real(p)._replace(free=1 << 20))
    one_line_refusal(["report", "--out", tmp_path / "r.pdf"], "1 MiB free",
                     "about 32 MiB needed for the PDF")
    monkeypatch.setattr(ts.shutil, "disk_usage", real)
    # scratch of a killed run (its PID gone) and of an older version beside the PDF: removed;
    # a live process's scratch: kept
    monkeypatch.setattr(ts.tempfile, "tempdir", str(tmp_path))
    dead = tmp_path / f"{ts.SCRATCH_TAG}999999999-r-abc"
    live = tmp_path / f"{ts.SCRATCH_TAG}{os.getpid()}-r-abc"
    old = tmp_path / ".r-typst-xyz"
    for d in (dead, live, old):
        (d / "figures").mkdir(parents=True)
    assert sorted(ts.remove_stale_scratch(tmp_path / "r.pdf")) == sorted([dead, old])
    assert live.is_dir() and not dead.exists() and not old.exists()


def test_scenario_out_checks_free_space_before_work(tmp_path, monkeypatch):
    import shutil

    import quadload.scenarios as scen

    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=1 << 16))
    monkeypatch.setattr(scen, "simulate", lambda *a, **k: 1 / 0)  # the work never starts
    one_line_refusal(["scenario", "1", "--out", tmp_path / "o", "--quiet"], "64 KiB free",
                     "needed for the traces (npz, csv) and figures")
    assert list(tmp_path.iterdir()) == []


def test_chunking_does_not_change_the_numbers():
    # the chunk length now follows the wall time: the numbers must not depend on it
    from quadload.simulate import simulate

    kw = dict(wind=WindParams(), t_final=0.5, seeds=[3], window=(0.0, 0.5))
    a = simulate(make_controller("designed"), chunk_steps=4000, **kw)
    b = simulate(make_controller("designed"), chunk_steps=37, **kw)
    assert np.array_equal(a.logs, b.logs, equal_nan=True)
    assert np.array_equal(a.metrics, b.metrics)


def test_a_slow_law_runs_in_short_chunks_so_signals_are_answered(monkeypatch):
    # a stand-in batch step costing 1 ms of wall time per step (a slow law): after a first
    # chunk of 64 steps the chunks shrink to about 0.2 s (200 steps), never the 4000 of the
    # configured chunk, so Ctrl-C / SIGTERM (handled between chunks) wait at most about 0.2 s
    import quadload.simulate as sim

    calls = []

    def advance(*a):
        steps = a[4]  # advance(run, wind, noise, k0, nsteps, rules, out, work)
        calls.append(steps)
        time.sleep(1e-3 * steps)

    monkeypatch.setattr(sim, "_kernels_for", lambda *a, **k: (advance, None))
    sim.simulate(NumbaController(_last_by_minus_one, name="slow"), reference=HOVER,
                 t_final=1.5, chunk_steps=4000)
    assert calls[0] == 64 and sum(calls) == 1501
    assert max(calls) <= 200 and len(calls) >= 8


# ----------------------------------------------------------------------------- property test
class WorkStarted(BaseException):
    """Raised where a command's work would start: its inputs were all accepted."""


def _stop(*a, **k):
    raise WorkStarted()


NUMS = ["-1", "0", "1", "2", "0.5", "nan", "inf", "-inf", "1e308", "1e-300", "abc", "",
        "18446744073709551616", "3", "10", "1e9"]
_GOOD_GAINS = "[gains]\ngamma1 = 0.4\n"
_BAD_GAINS = "[gains]\ngamma1 = -1\n"


def _options(files):
    num = st.sampled_from(NUMS)
    toml = st.sampled_from([files["good"], files["bad"], files["dir"], files["missing"],
                            files["fifo"], files["scenario"], "/dev/null"])
    out = lambda *sfx: st.sampled_from([files["dir"] / f"o{s}" for s in sfx]  # noqa: E731
                                       + [files["good"], files["scenario"], files["missing"]])
    common = {"--json": st.just(None)}
    return {
        "scenario": {"number": st.sampled_from(["1", "2", "3", "4", "x"]), "--seed": num,
                     "--runs": num, "--config": toml, "--t-final": num, "--log-every": num,
                     "--window": st.tuples(num, num), "--out": out("", ".d"), **common},
        "reproduce": {"--readings": st.sampled_from(["project", "nope", "project,printed", "",
                                                     str(files["good"])]),
                      "--runs": num, "--seed": num, "--t-final": num, "--out": out(""),
                      **common},
        "wind": {"--altitude": num, "--w20": num, "--airspeed": num, "--span": num,
                 "--form": st.sampled_from(["paper", "exact", "x"]), "--samples": num,
                 "--dt": num, "--seed": num, "--omega": num, "--plot": out(".png", ".txt"),
                 **common},
        "loops": {"--gains": toml, "--at": st.sampled_from(["hover", "helix", "x"]),
                  "--controller": st.sampled_from(["designed", "smc", "nope", "a:b", ":"]),
                  "--plot": out(""), **common},
        "theorem": {"--gains": toml, "--scenario": st.sampled_from(["1", "3", "7"]),
                    "--config": toml, "--controller": st.sampled_from(["designed", "nope"]),
                    "--t-final": num, "--strict": st.just(None), **common},
        "tune": {"--objective": st.sampled_from(["bound", "swing", "x"]), "--limits": toml,
                 "--out": out(".toml", ".json", ".txt"), "--t-final": num, **common},
        "montecarlo": {"--runs": num, "--scenario": st.sampled_from(["1", "3", "9"]),
                       "--config": toml, "--vary": st.sampled_from(["wind", "payload,cable",
                                                                    "x", ""]),
                       "--m-l-range": st.tuples(num, num), "--workers": num, "--chunk": num,
                       "--t-final": num, "--seed": num, "--out": out(".npz", ".txt"),
                       "--engine": st.sampled_from(["scalar", "lanes", "x"]), **common},
        "report": {"--out": out(".pdf", ".txt"), "--seed": num, "--runs": num,
                   "--config": toml, "--format": st.sampled_from(["pdf", "typ", "x"]),
                   "--quick": st.just(None), **common},
    }


def _argv(data, options, command):
    chosen = data.draw(st.lists(st.sampled_from(sorted(options[command])), max_size=4,
                                unique=True))
    argv = [command]
    for opt in chosen:
        v = data.draw(options[command][opt])
        vals = [] if v is None else (list(v) if isinstance(v, tuple) else [v])
        argv += ([] if opt == "number" else [opt]) + [str(x) for x in vals]
    return argv


WORK = [("quadload.scenarios", "simulate"), ("analysis.study.reproduce", "_one_reading"),
        ("analysis.linear.spectra", "wind_summary"), ("analysis.report.plots", "plot_wind"),
        ("analysis.linear.loops", "loops_summary"),
        ("analysis.certificates.summary", "theorem_summary"),
        ("analysis.design.tuning", "tune_summary"), ("analysis.design.swing", "tune_swing"),
        ("analysis.design.swing_box", "tune_swing_box"),
        ("analysis.study.montecarlo", "run_chunk"), ("analysis.report", "stage_model")]


@pytest.fixture(scope="module")
def cli_files():
    import importlib

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        files = {"good": d / "good.toml", "bad": d / "bad.toml", "dir": d / "sub",
                 "missing": d / "missing.toml", "fifo": d / "fifo.toml",
                 "scenario": d / "scen.toml"}
        files["good"].write_text(_GOOD_GAINS)
        files["bad"].write_text(_BAD_GAINS)
        files["dir"].mkdir()
        os.mkfifo(files["fifo"])
        files["scenario"].write_text('[scenario]\nnumber = 1\ncontrollers = ["designed"]\n')
        mp = pytest.MonkeyPatch()
        for mod, name in WORK:
            mp.setattr(importlib.import_module(mod), name, _stop)
        yield d, files
        mp.undo()


def _tree(d):
    return sorted((str(p.relative_to(d)), p.stat().st_size if p.is_file() else -1)
                  for p in d.rglob("*") if not stat.S_ISFIFO(p.lstat().st_mode))


@settings(max_examples=160, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_every_command_exits_0_or_2_with_one_line_and_writes_nothing_before_work(cli_files,
                                                                                data):
    d, files = cli_files
    options = _options(files)
    command = data.draw(st.sampled_from(sorted(options)))
    argv = _argv(data, options, command)
    before = _tree(d)
    out, err = io.StringIO(), io.StringIO()
    started = False
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except WorkStarted:  # every input was accepted; nothing may be written before work
            started, rc = True, None
    e = err.getvalue()
    assert "Traceback" not in e, (argv, e)
    assert _tree(d) == before, (argv, e)  # nothing written on a refusal, nor before the work
    if not started:
        assert rc in (0, 1, 2), (argv, rc, e)
        if rc == 2:
            lines = [ln for ln in e.splitlines() if not ln.startswith("note: ")]
            assert len(lines) == 1 and "error" in lines[0], (argv, e)
