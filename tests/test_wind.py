"""Dryden wind: the standards' formulas, the spectra, the filters and generated samples."""

import json
import math
import os

import numpy as np
import pytest

from analysis.linear.spectra import (
    filter_mismatch,
    filter_psd,
    psd_check,
    sample_variance_band,
    transfer_functions,
    wind_summary,
)
from quadload.params import WindParams
from quadload.wind import generate, spectra, turbulence_intensities, turbulence_scales, wind_force

# sigma_u / sigma_w and L_u [m] at h [m], computed by hand from the MIL-F-8785C low-altitude
# formulas (h converted to feet, L back to metres)
HAND = {3.048: (1.9629781673305167, 23.05480061160221),
        6.096: (1.9291390252763285, 43.76586719776538),
        10.0: (1.888629702262482, 67.365951224315),
        50.0: (1.5934355749377633, 202.28958863483254),
        150.0: (1.2417235863797509, 287.18784233443364)}


@pytest.mark.parametrize("h", sorted(HAND))
def test_intensities_and_scales_against_hand_values(h):
    ratio, lu = HAND[h]
    su, sv, sw = turbulence_intensities(h, 7.0)
    assert sw == pytest.approx(0.7, rel=1e-12)
    assert su == pytest.approx(0.7 * ratio, rel=1e-9) and sv == su
    Lu, Lv, Lw = turbulence_scales(h, "mil-f-8785c")
    assert (Lu, Lv, Lw) == pytest.approx((lu, lu, h), rel=1e-9)
    Lu, Lv, Lw = turbulence_scales(h, "mil-hdbk-1797")
    assert (Lu, Lv, Lw) == pytest.approx((lu, lu / 2, h / 2), rel=1e-9)


def test_metres_fed_to_the_feet_formula_would_be_caught():
    h = 50.0
    wrong = 1.0 / (0.177 + 0.000823 * h) ** 0.4  # metres in the feet formula
    su = turbulence_intensities(h, 1.0)[0] / 0.1
    assert abs(su - wrong) / su > 0.1
    assert su == pytest.approx(HAND[50.0][0], rel=1e-9)


def test_low_altitude_rule():
    assert turbulence_intensities(1.0, 10)[0] == pytest.approx(
        turbulence_intensities(3.048, 10)[0], rel=1e-12)  # clamp at 10 ft
    assert turbulence_intensities(1.0, 10, "extrapolate")[0] > turbulence_intensities(3.048, 10)[0]
    with pytest.raises(ValueError, match="altitude"):
        turbulence_intensities(1.0, 10, "error")


def _hand_8785c(omega, wp):
    """MIL-F-8785C spectra with 8785C lengths, halved to two-sided, written out by hand."""
    V = wp.airspeed_used
    su, sv, sw = turbulence_intensities(wp.altitude, wp.w20)
    Lu, Lv, Lw = turbulence_scales(wp.altitude, "mil-f-8785c")
    b = wp.span
    x = lambda L: (L * omega / V) ** 2  # noqa: E731
    phi_u = su**2 * Lu / (math.pi * V) / (1 + x(Lu))
    phi_v = sv**2 * Lv / (2 * math.pi * V) * (1 + 3 * x(Lv)) / (1 + x(Lv)) ** 2
    phi_w = sw**2 * Lw / (2 * math.pi * V) * (1 + 3 * x(Lw)) / (1 + x(Lw)) ** 2
    phi_p = 0.5 * sw**2 * 0.8 / (V * Lw) * (math.pi * Lw / (4 * b)) ** (1 / 3) / (
        1 + (4 * b * omega / (math.pi * V)) ** 2)
    return phi_u, phi_v, phi_w, phi_p


@pytest.mark.parametrize("h", [4.0, 20.0, 120.0])
def test_both_conventions_describe_the_same_turbulence(h):
    om = np.logspace(-3, 3, 300)
    w1797 = WindParams(altitude=h, scales="mil-hdbk-1797")
    w8785 = WindParams(altitude=h, scales="mil-f-8785c")
    s1, s2 = spectra(om, w1797), spectra(om, w8785)
    hand = _hand_8785c(om, w8785)
    for k, ref in zip("uvwp", hand):
        np.testing.assert_allclose(s2[k], ref, rtol=1e-12)
        np.testing.assert_allclose(s1[k], ref, rtol=1e-12)
    assert s1["convention"] == "two-sided"


@pytest.mark.parametrize("wp", [WindParams(), WindParams(altitude=30.0, w20=5.0, airspeed=3.0),
                                WindParams(scales="mil-f-8785c", span=0.3)])
def test_exact_filters_match_spectra(wp):
    om = np.logspace(-3, 3, 240)
    g2 = filter_psd(wp, om, "exact")
    phi = spectra(om, wp)
    for k in "uvwpqr":
        np.testing.assert_allclose(g2[k], phi[k], rtol=1e-9)
    G = transfer_functions(wp, "exact")
    assert G["v"].den[0][0].size == 3 and G["q"].den[0][0].size == 4  # second order v, q adds 1


def test_spectra_integrate_to_sigma_squared():
    wp = WindParams()
    om = np.linspace(-3000, 3000, 3_000_001)
    s = spectra(om, wp)
    su, _, sw = turbulence_intensities(wp.altitude, wp.w20)
    assert np.trapezoid(s["u"], om) == pytest.approx(su**2, rel=2e-3)
    assert np.trapezoid(s["v"], om) == pytest.approx(su**2, rel=2e-3)
    assert np.trapezoid(s["w"], om) == pytest.approx(sw**2, rel=2e-3)


def test_paper_form_mismatch_equals_closed_form():
    # |G_paper|^2 / Phi = (1 + y)^2 / (1 + 10 y / 3 + y^2), y = 4 (L w / V)^2: symmetric in
    # y -> 1/y, extremum 3/4 at y = 1 (w = V / (2 L)); variance ratio sqrt(3)/2.
    wp = WindParams()
    mm = filter_mismatch(wp, "paper", omega=np.logspace(-3, 3, 20001))
    for k in "vw":
        assert mm[k]["worst_db"] == pytest.approx(10 * math.log10(0.75), abs=1e-6)
        assert mm[k]["variance_ratio"] == pytest.approx(math.sqrt(3) / 2, rel=1e-9)
    L_v = turbulence_scales(wp.altitude)[1]
    assert mm["v"]["worst_omega_rad_s"] == pytest.approx(wp.airspeed_used / (2 * L_v), rel=2e-3)
    assert mm["u"]["max_db"] < 1e-9 and mm["u"]["variance_ratio"] == pytest.approx(1, rel=1e-12)


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
@pytest.mark.parametrize("form", ["exact", "paper"])
def test_generated_variance_within_band_at_any_step(dt, form):
    wp = WindParams(form=form)
    n, batch = (2**17, 8) if dt == 1e-3 else (2**16, 8)
    x = generate(wp, n, dt, seed=11, batch=batch)
    band = sample_variance_band(wp, dt, n, batch=batch, z=4.0)
    for i, k in enumerate("uvwpqr"):
        v = x[:, :, i].var(axis=1).mean()
        lo, hi = band[k]["band"]
        assert lo <= v <= hi, (k, v, band[k])
    # the intensity does not depend on the step: same target variance at both steps
    assert sample_variance_band(wp, dt, 1000)["w"]["variance"] == pytest.approx(
        (0.866025 if form == "paper" else 1.0) * 1.0, rel=1e-5)


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_welch_psd_inside_confidence_band(dt):
    res = psd_check(WindParams(), dt, n=2**17, batch=8, seed=3, level=0.99)
    for k, r in res.items():
        assert r["fraction_inside"] >= 0.90, (k, r)


def test_seeds_reproduce_and_separate():
    wp = WindParams()
    a = generate(wp, 4000, 1e-2, seed=42)
    b = generate(wp, 4000, 1e-2, seed=42)
    assert np.array_equal(a, b)
    n = 2**16
    x = generate(wp, n, 1e-2, seed=[1, 2], batch=2)
    band = sample_variance_band(wp, 1e-2, n)
    for i, k in enumerate("uvwpqr"):
        r = np.corrcoef(x[0, :, i], x[1, :, i])[0, 1]
        sd_r = band[k]["sd_of_sample_variance"] / (math.sqrt(2) * band[k]["variance"])
        assert abs(r) < 4 * sd_r, (k, r, sd_r)


def test_drag_map_signed_and_literal():
    wp = WindParams()
    gust = np.array([[2.0, -1.0, 0.5, 0.3, -0.2, 0.1]])
    f = wind_force(gust, wp)[0]
    assert f[0] == pytest.approx(0.4 * 4) and f[1] == pytest.approx(-0.4 * 1)
    assert f[3] == pytest.approx(-0.0025 * math.sqrt(1 + 0.25))
    assert f[6] == pytest.approx(-0.2 * 0.04)
    fl = wind_force(gust, wp.replace(drag_form="literal"))[0]
    assert fl[1] == pytest.approx(0.4) and fl[6] == pytest.approx(0.2 * 0.04)
    # direction rotates the along-wind axis: u along +y
    f90 = wind_force(np.array([[2.0, 0, 0, 0, 0, 0]]), wp.replace(direction=math.pi / 2))[0]
    assert abs(f90[0]) < 1e-12 and f90[1] == pytest.approx(1.6)


def test_mean_wind_added():
    x = generate(WindParams(mean_wind=3.0), 20000, 1e-2, seed=0)
    x0 = generate(WindParams(), 20000, 1e-2, seed=0)
    np.testing.assert_allclose(x[:, 0] - x0[:, 0], 3.0)


@pytest.mark.parametrize("call,name", [
    (lambda: turbulence_intensities(0.0, 10), "altitude"),
    (lambda: turbulence_intensities(-5.0, 10), "altitude"),
    (lambda: turbulence_intensities(5.0, -1), "w20"),
    (lambda: turbulence_intensities(float("nan"), 10), "altitude"),
    (lambda: turbulence_intensities(5.0, float("nan")), "w20"),
    (lambda: WindParams(airspeed=-1.0), "airspeed"),
    (lambda: WindParams(airspeed=0.0), "airspeed"),
    (lambda: WindParams(w20=0.0).airspeed_used, "airspeed"),
    (lambda: generate(WindParams(), 10, 0.0), "dt"),
    (lambda: spectra([float("nan")], WindParams()), "omega"),
])
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_wind_summary_json_shape():
    out = wind_summary(WindParams(altitude=5.0, w20=10.0), samples=1000, dt=1e-2, seed=1)
    assert set(out["sigma"]) == {"u", "v", "w"} and set(out["scale"]) == {"u", "v", "w"}
    assert out["psd_convention"] == "two-sided"
    assert set(out["psd"]) == {"omega", "u", "v", "w", "p", "q", "r"}
    assert out["filter_mismatch"]["v"]["variance_ratio"] == pytest.approx(math.sqrt(3) / 2)
    assert set(out["samples"]["std"]) == set("uvwpqr") and out["samples"]["n"] == 1000


def test_cli_wind_samples_and_plot(tmp_path, capsys):
    import json

    from quadload.cli import main

    png = tmp_path / "w.png"
    assert main(["wind", "--altitude", "5", "--w20", "10", "--samples", "2000", "--dt", "0.01",
                 "--seed", "3", "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"]["n"] == 2000 and out["samples"]["seed"] == 3
    assert png.stat().st_size > 10000
    assert main(["wind", "--altitude", "5", "--w20", "10", "--samples", "10"]) == 2


def _printed_rate_variances(wp):
    """sigma_q^2, sigma_r^2 of Eq. (8) as printed, G_r = (1/V)/(T_r s + 1) G_v, written by hand.

    First-order v, w (form "paper"): int K^2/V^2 / ((1 + T_r^2 w^2)(1 + T_v^2 w^2)) dw over the
    real line is K^2 pi / (V^2 (T_r + T_v)). Second-order v, w (form "exact"): the two-sided
    integral of Phi_v(w) / (V^2 (1 + T_r^2 w^2)) with Phi_v the Dryden spectrum (1797 lengths).
    """
    from scipy.integrate import quad

    V, r = wp.airspeed_used, wp.span
    _, sv, sw = turbulence_intensities(wp.altitude, wp.w20)
    _, Lv, Lw = turbulence_scales(wp.altitude)
    Tq, Tr = 4 * r / (math.pi * V), 3 * r / (math.pi * V)
    out = []
    for s, L, T in ((sw, Lw, Tq), (sv, Lv, Tr)):
        if wp.form == "paper":
            K2 = s**2 * L / (math.pi * V)
            out.append(K2 * math.pi / (V**2 * (T + 2 * L / (math.sqrt(3) * V))))
        else:
            def f(w, s=s, L=L, T=T):
                x = (L * w / V) ** 2
                return s**2 * L / (math.pi * V) * (1 + 12 * x) / (1 + 4 * x) ** 2 / (
                    V**2 * (1 + (T * w) ** 2))
            out.append(2 * quad(f, 0, np.inf, limit=200)[0])
    return out


@pytest.mark.parametrize("form", ["paper", "exact"])
def test_printed_rate_stage_sigma_r_matches_the_printed_filter_variance(form):
    wp = WindParams(form=form, rate_form="printed")
    var_q, var_r = _printed_rate_variances(wp)
    dt, n, batch = 1e-2, 2**15, 8
    x = generate(wp, n, dt, seed=3, batch=batch)
    band = sample_variance_band(wp, dt, n, batch=batch, z=4.0)  # only its width is used
    for i, k, want in ((4, "q", var_q), (5, "r", var_r)):
        v = x[:, :, i].var(axis=1).mean()
        sd = band[k]["sd_of_sample_variance"]
        assert abs(v - want) < 4 * sd, (k, v, want, sd)
        assert band[k]["variance"] == pytest.approx(want, rel=1e-6)  # the discretised filter
    # and it is the smaller reading: the standards' stage carries (omega/V)^2 instead
    std = WindParams(form=form)
    assert sample_variance_band(std, dt, 10)["r"]["variance"] > 5 * var_r
    # u, v, w, p do not depend on the rate stage
    a, b = generate(wp, 500, dt, seed=1), generate(std, 500, dt, seed=1)
    np.testing.assert_array_equal(a[:, :4], b[:, :4])
    with pytest.raises(ValueError, match="rate_form"):
        WindParams(rate_form="with_s")


def _smoothed_model(wp, tau):
    """Augmented (A, B, C) built here, independently of the library's roll-off code: the plain
    Dryden filters followed by 1/(tau s + 1) on each output."""
    from quadload.wind import _combined_state_space

    A, B, C = _combined_state_space(wp.replace(rolloff_tau=0.0))
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 6))], [C / tau, -np.eye(6) / tau]])
    return Aa, np.vstack([B, np.zeros((6, B.shape[1]))]), np.hstack([np.zeros((6, n)),
                                                                      np.eye(6)])


def test_smoothed_wind_stationary_std_matches_lyapunov():
    """rolloff_tau > 0: the sampled std of each smoothed output (2000 independent
    realisations, sampled after 2 s of the exact discrete filter) matches the analytic
    stationary std sqrt(C P C^T), P from the continuous Lyapunov equation of the augmented
    filter, within 4 sigma of the sample-std estimator (relative 1/sqrt(2N))."""
    from scipy import linalg

    from quadload.wind import generate

    tau = 0.045
    wp = WindParams(rolloff_tau=tau)
    A, B, C = _smoothed_model(wp, tau)
    P = linalg.solve_continuous_lyapunov(A, -2 * np.pi * B @ B.T)
    std = np.sqrt(np.diag(C @ P @ C.T))
    N = 2000
    y = generate(wp, 2000, 1e-3, seed=7, batch=N)[:, -1, :]
    s = y.std(axis=0, ddof=1)
    assert np.all(np.abs(s / std - 1) < 4 / np.sqrt(2 * N)), (s, std)
    # and the roll-off really smooths: smaller std than the plain filters
    raw = generate(WindParams(), 2000, 1e-3, seed=7, batch=N)[:, -1, :].std(axis=0)
    assert np.all(std < raw)


def test_smoothed_wind_psd_is_dryden_times_rolloff():
    """PSD of a smoothed output |C (jw - A)^-1 B|^2 equals the analytic Dryden spectrum of
    Eq. (7) (quadload.wind.spectra) times 1/(1 + (w tau)^2)."""
    from quadload.wind import _combined_state_space, spectra

    tau = 0.045
    wp = WindParams(rolloff_tau=tau)
    A, B, C = _combined_state_space(wp)
    w = np.array([0.3, 3.0, 20.0, 80.0])
    ref = spectra(w, WindParams())
    for j, k in enumerate(("u", "v", "w", "p", "q", "r")):
        jb = {"u": 0, "v": 1, "w": 2, "p": 3, "q": 2, "r": 1}[k]
        H = np.array([C[j] @ np.linalg.solve(1j * wi * np.eye(A.shape[0]) - A, B[:, jb])
                      for wi in w])
        np.testing.assert_allclose(np.abs(H) ** 2, ref[k] / (1 + (w * tau) ** 2), rtol=1e-9)


def test_noise_drawn_over_threads_is_each_seeds_own_sequence():
    # the simulator draws each run's step noise over threads (numpy releases the GIL) and in
    # chunks: every run must still get numpy's sequence for its seed, as one serial draw
    from quadload.wind import WindStream, discretise, draw_noise

    dw = discretise(WindParams(w20=6.0), 1e-3)
    seeds = [3, 1, 4, 1, 5, 9, 2]
    ref = []
    for s in seeds:
        rng = np.random.default_rng(s)
        rng.standard_normal(dw.n_states)  # the initial state's draw comes first
        ref.append(rng.standard_normal((250, dw.n_states)))
    streams = [WindStream(dw, s) for s in seeds]
    out = np.empty((len(seeds), 250, dw.n_states))
    for a, b in ((0, 100), (100, 101), (101, 250)):  # uneven chunks, 4 threads
        chunk = np.empty((len(seeds), b - a, dw.n_states))
        draw_noise([(st, chunk[j]) for j, st in enumerate(streams)], threads=4)
        out[:, a:b] = chunk
    assert np.array_equal(out, np.stack(ref))


def test_noise_factor_is_the_unique_symmetric_root_whatever_the_eigenvector_signs():
    # the same seed must give the same wind on every CPU: the factor may not depend on the
    # eigensolver's choice of eigenvector signs (OpenBLAS's kernels differ in it)
    from quadload.wind import _sqrtm_psd

    rng = np.random.default_rng(5)
    V, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    lam = np.array([0.0, 1e-9, 0.3, 0.3, 2.0, 5.0])  # singular, with a repeated eigenvalue
    Q = (V * lam) @ V.T
    S = _sqrtm_psd(Q)
    np.testing.assert_allclose(S, S.T, atol=0)
    np.testing.assert_allclose(S @ S.T, Q, atol=1e-13)
    flipped = V * np.array([1, -1, 1, -1, -1, 1])
    rotated = flipped.copy()
    c, s = np.cos(0.7), np.sin(0.7)
    rotated[:, 2:4] = flipped[:, 2:4] @ np.array([[c, -s], [s, c]])  # another eigenbasis
    for W in (flipped, rotated):
        np.testing.assert_allclose((W * np.sqrt(lam)) @ W.T, S, atol=1e-13)


def test_discrete_wind_is_the_same_under_another_blas_kernel():
    import subprocess
    import sys

    code = ("import numpy as np, json; from quadload.wind import discretise; "
            "from quadload.params import WindParams; d = discretise(WindParams(w20=10.0), 1e-3); "
            "print(json.dumps([d.Ld.tolist(), d.L0.tolist()]))")
    out = []
    for core in ("Haswell", "SkylakeX", "Prescott"):
        env = {**os.environ, "OPENBLAS_CORETYPE": core}
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, check=True)
        out.append(np.array(json.loads(p.stdout)[0]))
    # the kernels round differently, and the square root is not Lipschitz at the covariance's
    # (near-)zero eigenvalues: ||sqrt(A) - sqrt(B)|| <= sqrt(||A - B||) (operator monotone), so
    # a rounding of n eps ||Q|| moves the root by up to sqrt(n eps) ||S||; an eigenvector sign
    # (what the factor used to depend on) would move it by ||S||
    S = out[0]
    bound = math.sqrt(S.shape[0] * np.finfo(float).eps) * np.linalg.norm(S, 2)
    for other in out[1:]:
        assert np.linalg.norm(other - S, 2) <= bound, (np.linalg.norm(other - S, 2), bound)
