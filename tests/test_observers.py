"""The observer kernels (quadload/observers.py) against closed forms, driven outside the loop."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quadload.observers import mass_law_rate, ndo_estimate, ndo_rate


@pytest.mark.parametrize("k,d,f", [(20.0, 0.7, 0.0), (5.0, -1.3, 2.0), (35.0, 0.2, -9.81)])
def test_ndo_estimate_of_a_constant_disturbance_converges_at_rate_k(k, d, f):
    # v_dot = f + d (the model knows f, not d), v(0) = 0.4; the observer starts at d_hat = 0
    # (z(0) = -k v(0)): Eq. (15)/(16) give d_hat_dot = k (d - d_hat), so
    # d_hat(t) = d (1 - exp(-k t)) exactly, whatever f and v do
    v0 = 0.4

    def rhs(t, y):
        v, z = y
        return [f + d, ndo_rate(z, k, v, f)]

    t = np.linspace(0.0, 6.0 / k, 61)
    sol = solve_ivp(rhs, (0.0, t[-1]), [v0, -k * v0], t_eval=t, rtol=1e-11, atol=1e-12)
    dh = ndo_estimate(sol.y[1], k, sol.y[0])
    np.testing.assert_allclose(dh, d * (1.0 - np.exp(-k * t)), atol=1e-8 * (1 + abs(d)))


def test_ndo_tracks_a_ramp_with_lag_d_dot_over_k():
    # d = c t: d_hat lags by c/k in steady state (first-order filter of the disturbance)
    k, c = 10.0, 0.5

    def rhs(t, y):
        v, z = y
        return [c * t, ndo_rate(z, k, v, 0.0)]

    sol = solve_ivp(rhs, (0.0, 3.0), [0.0, 0.0], t_eval=[3.0], rtol=1e-11, atol=1e-12)
    dh = ndo_estimate(sol.y[1, -1], k, sol.y[0, -1])
    assert dh == pytest.approx(c * 3.0 - c / k * (1 - math.exp(-k * 3.0)), rel=1e-8)


def test_mass_law_terms_have_the_printed_signs_and_scale():
    # Eq. (13): gamma1 e.w - gamma2 m_hat |w|^2, each term alone
    assert mass_law_rate(0.5, 2.0, 3.0, 1.5, 0.0) == pytest.approx(3.0)
    assert mass_law_rate(0.5, 0.0, 4.0, 1.5, 0.25) == pytest.approx(-0.5)
    assert mass_law_rate(0.5, -2.0, 4.0, 1.5, 0.25) == pytest.approx(-3.5)
