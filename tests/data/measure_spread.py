"""Measure how far the reference cases move under perturbations a CPU change can cause.

The stored references (``scalar_reference.json``, ``builtin_reference.json``) were made on one
CPU; another CPU (other libm, another numpy SIMD dispatch, other LLVM code) rounds differently,
and the closed loop amplifies a rounding difference over the horizon. This script measures
that amplification, so that ``tests/reference.py`` can compare at a tolerance derived from a
measurement (a safety factor times the largest deviation found), not guessed:

* ``ulp``: every run with gravity moved by one ulp (a relative 1.1e-16 change of a term of
  every right-hand-side evaluation, what a differently rounded libm or FMA contraction does at
  each step) and, separately, the initial position moved by one ulp of 1 m;
* ``emulated``: run in a process that sees another CPU (``EMULATED_ENV`` below: numba compiles
  for a generic x86-64 without AVX/FMA, numpy's AVX2/AVX-512 dispatch switched off, glibc's
  AVX/FMA code paths off, OpenBLAS's kernels for another core, a fresh numba cache), compared
  with the stored references.

Usage (writes ``tests/data/spread.json``: per mode, case, run and series the normalised
deviation, and prints the largest of each mode)::

    python tests/data/measure_spread.py
"""

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import reference as R  # noqa: E402  (tests/reference.py)

EMULATED_ENV = {
    "NUMBA_CPU_NAME": "generic",
    "NUMBA_CPU_FEATURES": "",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX512F,-AVX2,-FMA,-AVX",
    # OpenBLAS's kernels for an old SSE3 core (the filters' expm, eigh, Lyapunov solves)
    "OPENBLAS_CORETYPE": "Prescott",
}


def emulated_env(cache_dir):
    """The environment of a process that sees another CPU (numba cache in ``cache_dir``)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("NUMBA_", "NPY_", "OPENBLAS_CORETYPE"))}
    env.update(EMULATED_ENV, NUMBA_CACHE_DIR=str(cache_dir))
    return env


def _perturbed(kind):
    """Patch ``simulate`` where the cases call it so that every run is perturbed by ``kind``."""
    import quadload.simulate as sim_mod
    from quadload.params import PlantParams

    original = sim_mod.simulate

    def simulate(controllers, **kw):
        if kind == "g":
            p = kw.get("plant") or PlantParams()
            kw["plant"] = dataclasses.replace(p, g=float(np.nextafter(p.g, np.inf)))
        else:
            q0 = np.zeros(8) if kw.get("q0") is None else np.array(kw["q0"], float)
            q0[..., 0] = np.nextafter(q0[..., 0] + 1.0, np.inf) - 1.0  # 1 ulp of 1 m
            kw["q0"] = q0
        return original(controllers, **kw)

    for mod in _callers():
        mod.simulate = simulate
    return original


def _callers():
    import quadload.scenarios as sc_mod
    import quadload.simulate as sim_mod

    return (sim_mod, sc_mod, R.SCALAR, R.BUILTIN)


def _restore(original):
    for mod in _callers():
        mod.simulate = original


def measure_ulp():
    """Deviations of every case under each 1-ulp perturbation, against the unperturbed run."""
    base = R.compute_all()
    out = {}
    for kind in ("g", "x0"):
        orig = _perturbed(kind)
        try:
            got = R.compute_all()
        finally:
            _restore(orig)
        out[f"ulp_{kind}"] = R.deviations(got, base)
    return out


def measure_emulated():
    """Deviations of every case computed under :data:`EMULATED_ENV`, against the stored
    references."""
    with tempfile.TemporaryDirectory() as cache:
        code = ("import json, sys; sys.path.insert(0, %r); import reference as R; "
                "print(json.dumps(R.deviations(R.compute_all(), R.load_stored())))"
                % str(HERE.parent))
        p = subprocess.run([sys.executable, "-c", code], env=emulated_env(cache),
                           capture_output=True, text=True, check=True)
    return {"emulated": json.loads(p.stdout.strip().splitlines()[-1])}


def _nested(devs):
    out = {}
    for case, run, key, dev in devs:
        out.setdefault(case, {}).setdefault(run, {})[key] = dev
    return out


if __name__ == "__main__":
    import platform

    import llvmlite.binding as llvm

    measured = {**measure_ulp(), **measure_emulated()}
    for mode, devs in measured.items():
        print(mode, json.dumps(R.worst(devs)))
    record = {"host_cpu": llvm.get_host_cpu_name(), "machine": platform.machine(),
              "emulated_env": EMULATED_ENV,
              **{mode: _nested(devs) for mode, devs in measured.items()}}
    (HERE / "spread.json").write_text(json.dumps(record, indent=1, sort_keys=True))
