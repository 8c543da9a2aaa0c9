"""Honest failures and input hygiene: one schema for every TOML file, refusals before
any work, diverged runs as results, signals, atomic files, Dask timeouts, CLI plumbing."""

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import analysis.design.tuning  # noqa: F401 - declares the "limits file" to the schema (_fields reads it)
from quadload import schema
from quadload.checks import rk4_radius, rk4_step_limit
from quadload.cli import Progress, build_parser, main
from quadload.controllers import make_controller
from quadload.io import atomic_path, remove_stale_temps
from quadload.params import PlantParams
from quadload.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def run_main(argv):
    """``main(argv)`` with stdout/stderr captured: (rc, out, err)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


# ----------------------------------------------------------------------------- TOML writer
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)  # JSON escapes are TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(data: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(a)} = {_toml_value(b)}" for a, b in v.items()]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- bad files
GOOD_SCENARIO = {"scenario": {"number": 1, "controllers": ["designed"], "t_final": 1.0,
                              "window": [0.0, 1.0]}}

_ASCII = st.characters(min_codepoint=32, max_codepoint=126)
_TEXT5 = st.text(_ASCII, max_size=5)
_TEXT3 = st.text(_ASCII, max_size=3)

# values of the wrong TOML type for each schema kind (never valid for that kind)
WRONG = {
    "number": st.one_of(st.booleans(), _TEXT5, st.lists(st.integers(), max_size=2),
                        st.just({"a": 1})),
    "integer": st.one_of(st.booleans(), st.floats(allow_nan=False, allow_infinity=False),
                         _TEXT5, st.just([1])),
    "string": st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(),
                        st.just(["x"])),
    "numbers": st.one_of(_TEXT5, st.floats(allow_nan=False), st.just({"a": 1}),
                         st.lists(st.one_of(st.booleans(), _TEXT3), min_size=1,
                                  max_size=3)),
    "strings": st.one_of(st.integers(), st.just(1.5), st.just({"a": 1}),
                         st.lists(st.integers(), min_size=1, max_size=2)),
    "table": st.one_of(st.integers(), _TEXT5, st.just([1, 2]), st.booleans()),
    "bool": st.one_of(st.integers(), _TEXT5),
}

# out-of-range values, one per field (the valid ranges of paper Tables 1-3 and the file docs)
OUT_OF_RANGE = [
    ("scenario file", "plant", "m_l", -1.0), ("scenario file", "plant", "l", 0.0),
    ("scenario file", "plant", "inertia", [0.03, -0.03, 0.03]),
    ("scenario file", "wind", "w20", -3.0), ("scenario file", "wind", "altitude", 1e4),
    ("scenario file", "wind", "form", "fourier"),
    ("scenario file", "scenario", "dt", 0.0), ("scenario file", "scenario", "seed", -1),
    ("scenario file", "scenario", "window", [-1.0, 1.0]),
    ("scenario file", "scenario", "log_every", 0),
    ("scenario file", "scenario", "controllers", []),
    ("scenario file", "scenario", "controllers", ["pid"]),
    ("scenario file", "scenario", "thrust_model", "rotor"),
    ("scenario file", "reference", "radius", -1.0),
    ("scenario file", "mass_schedule", "masses", [-1.5]),
    ("scenario file", "gains", "gamma1", 0.0), ("scenario file", "gains", "k3", [1.0, -1.0, 1.0]),
    ("gains file", "gains", "c1", [1.0, 1.0]), ("gains file", "gains", "gamma2", -0.5),
    ("limits file", "limits", "c1_max", -1.0), ("limits file", "limits", "separation", -2.0),
    ("report config", "plant", "m_q", -1.8), ("report config", "wind", "altitude", 400.0),
    ("report config", "gains", "k4", [7.0, 7.0, 0.0]),
]

KINDS = ("scenario file", "gains file", "limits file", "report config")
_COMMAND = {"scenario file": ["scenario", "1", "--quiet", "--config"],
            "gains file": ["theorem", "--gains"], "limits file": ["tune", "--limits"],
            "report config": ["report", "--quick", "--quiet", "--config"]}


def _fields(kind):
    """(table, field, spec) of every field of a file kind, from the schema itself: a field
    added to a dataclass is exercised here with no change to this test."""
    out = []
    for table, ref in schema.FILES[kind]["tables"].items():
        if isinstance(ref, tuple):
            continue  # [controller.NAME]: exercised through the table [controller.designed]
        for name, spec in schema.field_specs(schema._resolve(ref)).items():
            if spec.kind in WRONG:
                out.append((table, name, spec))
    if kind == "scenario file":
        from quadload.controllers import make_controller

        cc = type(make_controller("designed"))  # [controller.NAME]: the controller's own fields
        out += [("controller.designed", n, s) for n, s in schema.field_specs(cc).items()
                if s.kind in WRONG]
    return out


def _base(kind):
    return json.loads(json.dumps(GOOD_SCENARIO)) if kind == "scenario file" else {}


def _inject(data, table, field, value):
    if table.startswith("controller."):
        data.setdefault("controller", {}).setdefault(table.split(".", 1)[1], {})[field] = value
    else:
        data.setdefault(table, {})[field] = value
    return data


@st.composite
def bad_files(draw):
    """(kind, TOML text, the name the error must contain)."""
    mode = draw(st.sampled_from(["type", "range", "unknown", "nontable"]))
    if mode == "range":
        kind, table, field, value = draw(st.sampled_from(OUT_OF_RANGE))
        return kind, to_toml(_inject(_base(kind), table, field, value)), f"{table}.{field}"
    kind = draw(st.sampled_from(KINDS))
    if mode == "type":
        table, field, spec = draw(st.sampled_from(_fields(kind)))
        value = draw(WRONG[spec.kind])
        return kind, to_toml(_inject(_base(kind), table, field, value)), f"{table}.{field}"
    tables = [t for t, r in schema.FILES[kind]["tables"].items() if not isinstance(r, tuple)]
    table = draw(st.sampled_from(tables))
    if mode == "unknown":
        names = set(schema.field_specs(schema._resolve(schema.FILES[kind]["tables"][table])))
        key = draw(st.from_regex(r"[a-z][a-z_]{0,10}", fullmatch=True).filter(
            lambda k: k not in names))
        return kind, to_toml(_inject(_base(kind), table, key, 1.0)), f"{table}.{key}"
    data = _base(kind)
    data[table] = draw(WRONG["table"])  # a scalar where a table belongs
    return kind, to_toml(data), table


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=bad_files())
def test_bad_files_exit_2_with_one_line_naming_the_field(tmp_path, case):
    kind, text, name = case
    d = Path(tempfile.mkdtemp(dir=tmp_path))
    f = d / "input.toml"
    f.write_text(text)
    out_dir = d / "out"
    argv = _COMMAND[kind] + [str(f)]
    if kind == "scenario file":
        argv += ["--out", str(out_dir)]
    if kind == "report config":
        argv += ["--out", str(out_dir / "r.pdf")]
    rc, out, err = run_main(argv)
    assert rc == 2, (text, err)
    assert err.count("\n") == 1 and err.endswith("\n"), err  # exactly one line
    assert "Traceback" not in err and "np.float64" not in err
    assert name in err and str(f) in err, (name, err)
    assert out == ""
    assert sorted(p.name for p in d.iterdir()) == ["input.toml"]  # nothing written


def test_schema_flows_from_the_dataclasses():
    """A field of a dataclass is a field of its table; strict types; floats stay plain."""
    from quadload.params import Gains, WindParams

    specs = schema.field_specs(WindParams)
    assert specs["airspeed"].kind == "number" and specs["airspeed"].nullable
    assert specs["drag_xi"].kind == "numbers" and specs["form"].kind == "string"
    assert set(schema.field_specs(Gains)) == {"c1", "k1", "c2", "k2", "k3", "k4", "gamma1",
                                             "gamma2", "swing_angle", "swing_rate"}
    with pytest.raises(ValueError, match=r"seed=1.7 is a float"):
        schema.check_table(__import__("quadload.scenarios").scenarios.Scenario,
                           {"number": 1, "controllers": ["designed"], "seed": 1.7},
                           path="scenario.")
    with pytest.raises(ValueError) as e:
        Gains.from_dict({"k3": np.array([1.0, -1.0, 1.0])}, source="x.toml", path="gains.")
    assert "gains.k3[1]=-1.0 is out of range" in str(e.value) and "np." not in str(e.value)
    with pytest.raises(ValueError, match="not a number"):
        Gains(gamma1="0.3")
    with pytest.raises(ValueError, match="not a number"):
        Gains(gamma1=True)


# ----------------------------------------------------------------------------- RK4 limit
def test_rk4_radius_matches_the_stability_polynomial():
    # negative real axis: R(-x) = 1 again at the real root of x^3/24 - x^2/6 + x/2 - 1 = 0
    roots = np.roots([1 / 24, -1 / 6, 1 / 2, -1])
    x = min(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0)
    assert rk4_radius(math.pi) == pytest.approx(x, rel=1e-9)
    # imaginary axis: |R(iy)|^2 = 1 - y^6/72 + y^8/576, = 1 at y = sqrt(8)
    assert rk4_radius(math.pi / 2) == pytest.approx(math.sqrt(8), rel=1e-9)


def test_rk4_limit_separates_stable_and_unstable_steps_in_simulation():
    """The estimated limit of the command-filter-bound loop (adoa) is where the simulated loop
    stops being stable: 0.9 x limit finishes, 1.1 x limit diverges."""
    ctrl = make_controller("adoa")
    lim, mode = rk4_step_limit(ctrl, PlantParams())
    assert mode.startswith("command filter") and lim == pytest.approx(2.7853 / 40, rel=1e-3)
    ok = simulate(ctrl, t_final=20.0, dt=0.9 * lim, log_every=1, window=(0.0, 20.0))
    bad = simulate(ctrl, t_final=20.0, dt=1.1 * lim, log_every=1, window=(0.0, 20.0))
    assert ok.status[0] == 1 and bad.status[0] != 1


def _scenario_file(tmp_path, extra="", **sc):
    data = json.loads(json.dumps(GOOD_SCENARIO))
    data["scenario"].update(sc)
    p = tmp_path / "s.toml"
    p.write_text(to_toml(data) + extra)
    return p


@pytest.mark.parametrize("sc,extra,needles", [
    (dict(dt=0.5), "", ["scenario.dt=0.5", "RK4 stability limit", "mass law leakage"]),
    (dict(), "[plant]\nl = 1e-6\n", ["scenario.dt=0.001", "payload swing"]),
    (dict(), "[gains]\nk3 = [1e9, 1e9, 1e9]\n", ["scenario.dt", "disturbance observer k3"]),
    (dict(t_final=5.0, window=[10.0, 40.0]), "", ["scenario.window", "scenario.t_final=5.0"]),
    (dict(window=[0.5, 0.5]), "", ["scenario.window", "empty"]),
    (dict(log_every=1000000000), "", ["scenario.log_every=1000000000", "[1, 1000]"]),
    (dict(dt=1e-7, t_final=40.0, window=[10.0, 40.0]), "", ["needs about", "GiB",
                                                            "--log-every"]),
])
def test_scenario_refused_before_running(tmp_path, sc, extra, needles):
    p = _scenario_file(tmp_path, extra, **sc)
    rc, out, err = run_main(["scenario", "1", "--config", str(p), "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and out == ""
    for n in needles:
        assert n in err, (n, err)


@pytest.mark.parametrize("argv,needle", [
    (["scenario", "1", "--t-final", "5", "--quiet"], "--t-final=5.0"),
    (["scenario", "3", "--runs", "100000", "--quiet"], "--runs"),
    (["scenario", "1", "--seed", "-1"], "seed=-1"),
    (["montecarlo", "--runs", "4", "--t-final", "5", "--quiet"], "--t-final=5.0"),
    (["montecarlo", "--runs", "1000000000", "--quiet"], "--chunk"),
    (["montecarlo", "--runs", "1e9"], "runs='1e9'"),
    (["montecarlo", "--runs", "4", "--vary", ""], "--vary=''"),
    (["montecarlo", "--runs", "4", "--vary", " , "], "--vary"),
    (["montecarlo", "--runs", "4", "--out", "mc.txt"], "must end in .npz"),
    (["montecarlo", "--runs", "4", "--seed", "-1"], "seed=-1"),
    (["montecarlo", "--runs", "4", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "--workers"),
    (["wind", "--altitude", "1e9", "--w20", "10"], "altitude=1000000000.0 m is above 1000 ft"),
    (["wind", "--altitude", "5", "--w20", "10", "--samples", "1e10"], "samples='1e10'"),
    (["wind", "--altitude", "5", "--w20", "10", "--samples", "10000000000"], "--samples"),
    (["wind", "--altitude", "5", "--w20", "10", "--samples", "1000", "--dt", "100"],
     "--dt=100.0"),
    (["report", "--seed", "-1"], "seed=-1"),
    (["report", "--out", "x.txt"], "must end in .pdf"),
    (["report", "--runs", "10000000"], "--runs"),
])
def test_cli_refusals_are_one_line_before_any_work(tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_main(argv)
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert needle in err and out == ""
    assert list(tmp_path.iterdir()) == []  # nothing written, no folder made


def test_report_out_that_is_a_folder_is_refused_first(tmp_path):
    d = tmp_path / "folder.pdf"
    d.mkdir()
    rc, out, err = run_main(["report", "--quick", "--out", str(d)])
    assert rc == 2 and "is a folder" in err and err.count("\n") == 1
    assert list(d.iterdir()) == []


@pytest.mark.parametrize("content", [b"not a zip at all", "npz-without-study"])
def test_bad_npz_for_out_is_refused_before_work(tmp_path, content):
    p = tmp_path / "r.npz"
    if content == "npz-without-study":
        np.savez(p, x=np.zeros(2))
    else:
        p.write_bytes(content)
    before = p.read_bytes()
    rc, out, err = run_main(["montecarlo", "--runs", "4", "--out", str(p), "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and "allow_pickle" not in err
    assert "--out=" in err and "study" in err
    assert p.read_bytes() == before


def test_wind_dt_limit_keeps_the_discretisation_stationary():
    """At the --dt limit the exact discretisation still keeps the stationary covariance:
    Ad P Ad^T + Qd = P (the continuous Lyapunov solution), to 1e-12."""
    from scipy import linalg

    from quadload.cli import _WIND_DT_POLES
    from quadload.params import WindParams
    from quadload.wind import _combined_state_space, discretise

    wp = WindParams(altitude=5.0, w20=10.0)
    A, B, _ = _combined_state_space(wp, None)
    dt = _WIND_DT_POLES / np.max(np.abs(np.linalg.eigvals(A)))
    d = discretise(wp, dt)
    P = linalg.solve_continuous_lyapunov(A, -2 * np.pi * B @ B.T)
    err = np.abs(d.Ad @ P @ d.Ad.T + d.Ld @ d.Ld.T - P).max() / np.abs(P).max()
    assert err < 1e-12
    rc, out, err_ = run_main(["wind", "--altitude", "5", "--w20", "10", "--samples", "100",
                              "--dt", str(1.01 * dt)])
    assert rc == 2 and "--dt" in err_


def test_clamped_altitude_is_reported_as_used():
    rc, out, err = run_main(["wind", "--altitude", "1", "--w20", "10", "--json"])
    assert rc == 0 and json.loads(out)["altitude_used_m"] == pytest.approx(3.048)
    rc, out, err = run_main(["wind", "--altitude", "1", "--w20", "10"])
    assert "evaluated at 3.048 m" in out


# ----------------------------------------------------------------------------- diverged runs
def test_diverged_run_is_null_in_json_and_diverged_at_t_in_text(tmp_path):
    # a 120 m/s wind (the top of the valid w20 range) makes every controller diverge in 0.1 s
    p = _scenario_file(tmp_path, "[wind]\nw20 = 120.0\n", t_final=0.5, window=[0.0, 0.5])
    rc, out, err = run_main(["scenario", "1", "--config", str(p), "--json", "--quiet"])
    assert rc == 0  # the scenario ran: a diverged controller is a result ...
    c = json.loads(out)["controllers"]["designed"]
    assert c["status"] == "diverged" and 0 < c["diverged_at_s"] < 0.5
    assert set(c["max_abs_error"].values()) == {None}
    assert set(c["max_swing_rad"].values()) == {None} and c["effort"]["thrust_peak_N"] is None
    assert "note: designed diverged" in err  # ... and stderr says so
    rc, out, err = run_main(["scenario", "1", "--config", str(p), "--quiet"])
    line = next(ln for ln in out.splitlines() if ln.startswith("designed"))
    assert "diverged at t = " in line
    assert "(angle limit reached)" in line or "(non-finite state)" in line
    assert "0.0000" not in line


def test_montecarlo_worst_diverged_run_has_no_numbers():
    from analysis.study.montecarlo import Study, statistics

    study = Study(scenario=3, runs=2, t_final=2.0, window=(0.0, 2.0))
    acc = {"done": np.array([True, True]), "status": np.array([1, 3]),
           "metrics": np.zeros((2, 23)), "t_end": np.array([40.0, 1.5]),
           "seeds": np.array([1, 2]), "mass_scale": np.ones(2), "gain_scale": np.ones((2, 20))}
    w = statistics(study, acc)["worst"]
    assert w["index"] == 1 and w["status"] == "diverged" and "angle limit" in w["reason"]
    assert all(math.isnan(v) for v in w["max_abs_error"].values())
    assert w["replay"].count("--t-final 2 --window 0 2") == 2  # the replay is the same run


# ----------------------------------------------------------------------------- progress
def test_progress_prints_100_percent_once_and_eta_counts_this_session(monkeypatch, capsys):
    clock = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: clock[0])
    p = Progress("mc")
    p.tty = False
    p.resume(50, 100)  # half was done before this session
    clock[0] = 10.0
    assert p.eta(60, 100) == pytest.approx(40.0)  # 10 runs in 10 s, 40 left
    p(100, 100)
    p(100, 100)
    lines = capsys.readouterr().err.splitlines()
    assert sum("100%" in ln for ln in lines) == 1


# ----------------------------------------------------------------------------- files
def test_atomic_path_leaves_nothing_on_error_and_cleans_a_killed_runs_temp(tmp_path):
    target = tmp_path / "r.pdf"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            Path(tmp).write_text("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    # a temp of a process that no longer exists (SIGKILL) is removed by the next write
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".r.pdf.{dead.pid}.abcd1234.tmp.pdf"
    stale.write_text("half")
    live = tmp_path / f".r.pdf.{os.getpid()}.efgh5678.tmp.pdf"  # ours: alive, kept
    live.write_text("in use")
    with atomic_path(target) as tmp:
        Path(tmp).write_text("done")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["r.pdf", live.name])
    live.unlink()
    assert remove_stale_temps(target) == []


_WRITER = """
import sys, time
from quadload.cli import main
import quadload.cli as cli
from quadload.io import atomic_path

def cmd(args):
    with atomic_path(sys.argv[1]) as tmp:
        open(tmp, "w").write("half")
        print("ready", flush=True)
        time.sleep(60)
    return 0

orig = cli.build_parser
def parser():
    p = orig()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    sub.choices["wind"].set_defaults(func=cmd)
    return p
cli.build_parser = parser
sys.exit(main(["wind", "--altitude", "5", "--w20", "10"]))
"""


def _as_at_a_terminal():
    """A child started as from a shell prompt: SIGINT at its default disposition (a test
    runner started as a background job may hand its children SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig,rc,word", [(signal.SIGTERM, 143, "terminated"),
                                         (signal.SIGINT, 130, "interrupted")])
def test_signal_during_a_write_removes_the_temp_file(tmp_path, sig, rc, word):
    target = tmp_path / "r.pdf"
    p = subprocess.Popen([sys.executable, "-c", _WRITER, str(target)], env=ENV,
                         preexec_fn=_as_at_a_terminal,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "ready"
        assert len(list(tmp_path.iterdir())) == 1  # the temp file exists while writing
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == rc and err.strip() == f"quadload wind: {word}"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig,rc,word", [(signal.SIGINT, 130, "interrupted"),
                                         (signal.SIGTERM, 143, "terminated")])
def test_signal_to_a_real_report_run(tmp_path, sig, rc, word):
    out = tmp_path / "rep" / "r.pdf"
    p = subprocess.Popen([sys.executable, "-m", "quadload.cli", "report", "--quick", "--out",
                          str(out)], env=ENV, preexec_fn=_as_at_a_terminal,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = p.stderr.readline()  # the first stage has started: real work is under way
        assert line.startswith("[1/"), line
        p.send_signal(sig)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == rc, err
    assert err.strip().splitlines()[-1] == f"quadload report: {word}"
    assert "Traceback" not in err
    leftovers = [q for q in tmp_path.rglob("*") if q.is_file()]
    assert leftovers == []


def test_broken_pipe_exits_quietly():
    p = subprocess.Popen([sys.executable, "-m", "quadload.cli", "wind", "--altitude", "5",
                          "--w20", "10", "--json"], env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before anything is written
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert p.returncode == 141 and err == ""


# ----------------------------------------------------------------------------- dask
def test_dask_scheduler_without_workers_fails_within_the_timeout():
    distributed = pytest.importorskip("distributed")
    from analysis.study.montecarlo import Study, run_study

    with distributed.LocalCluster(n_workers=0, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        with pytest.raises(ValueError, match="no worker joined the scheduler within 2 s"):
            run_study(Study(scenario=3, runs=2, t_final=1.0, window=(0.0, 1.0)),
                      scheduler=cluster.scheduler_address, timeout=2.0)


def test_dask_unreachable_scheduler_fails_within_the_timeout():
    pytest.importorskip("distributed")
    from analysis.study.montecarlo import Study, run_study

    with pytest.raises(ValueError, match="cannot reach the scheduler within 2 s"):
        run_study(Study(scenario=3, runs=2, t_final=1.0, window=(0.0, 1.0)),
                  scheduler="tcp://127.0.0.1:9", timeout=2.0)


# ----------------------------------------------------------------------------- CLI plumbing
def test_every_sub_command_has_a_description():
    p = build_parser()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sp in sub.choices.items():
        assert sp.description and len(sp.description) > 10, name


def test_report_json_and_quiet(monkeypatch, tmp_path):
    import analysis.report as report

    def fake(out, quick, seed, runs, config, log, fmt="pdf"):
        log("[1/2] scenarios ...")
        log("[1/2] scenarios done in 1.5 s")
        log("[2/2] write done in 0.5 s")
        claims = [{"claim": "c", "holds": "holds", "evidence": "e"}]
        return Path(out), {"scenarios": {1: {"json": {"claims": claims, "runs": 3}}}}

    monkeypatch.setattr(report, "build_report", fake)
    out = tmp_path / "r.pdf"
    rc, so, se = run_main(["report", "--quick", "--json", "--quiet", "--out", str(out)])
    assert rc == 0 and se == ""
    js = json.loads(so)
    assert js["files"] == [str(out)] and js["verdicts"]["1"]["claims"][0]["holds"] == "holds"
    assert js["verdicts"]["1"]["seeds"] == 3
    assert js["timings_s"] == {"scenarios": 1.5, "write": 0.5}


def test_loops_plot_folder_is_checked_before_any_work(tmp_path, capsys):
    from quadload.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["loops", "--plot", str(blocker / "sub"), "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--plot" in err[0]


def test_limits_refuse_a_bool_from_python_too():
    from analysis.design.tuning import Limits

    with pytest.raises(ValueError, match=r"^gamma1=True is not a finite number"):
        Limits(gamma1=True)
