"""The plant model against an independent symbolic derivation and physical invariants."""

import numpy as np
import pytest
import sympy as sp

from quadload.dynamics import forward_dynamics, mass_matrix, mechanical_energy, payload_position
from quadload.params import PlantParams


@pytest.fixture(scope="module")
def lagrange():
    """Euler-Lagrange equations of Eq. (1)-(3) for xi and sigma, derived here with sympy."""
    t = sp.symbols("t")
    mq, ml, l, g = sp.symbols("m_q m_l l g", positive=True)
    names = ["x", "y", "z", "alpha", "beta"]
    q = [sp.Function(n)(t) for n in names]
    x, y, z, a, b = q
    xl = x + l * sp.sin(b)
    yl = y + l * sp.cos(b) * sp.sin(a)
    zl = z - l * sp.cos(b) * sp.cos(a)
    kin = (mq * (x.diff(t) ** 2 + y.diff(t) ** 2 + z.diff(t) ** 2) / 2
           + ml * (xl.diff(t) ** 2 + yl.diff(t) ** 2 + zl.diff(t) ** 2) / 2)
    L = kin - mq * g * z - ml * g * zl
    qs = sp.symbols("x y z alpha beta")
    qds = sp.symbols("xd yd zd ad bd")
    qdds = sp.symbols("xdd ydd zdd add bdd")
    subs = {}
    for f, s1, s2 in zip(q, qds, qdds):
        subs[f.diff(t, 2)] = s2
        subs[f.diff(t)] = s1
    for f, s0 in zip(q, qs):
        subs[f] = s0
    eqs = [sp.diff(L.diff(qi.diff(t)), t) - L.diff(qi) for qi in q]
    eqs = [sp.expand(e.subs(subs)) for e in eqs]
    M = sp.Matrix([[sp.diff(e, s2) for s2 in qdds] for e in eqs])
    rest = sp.Matrix([e.subs({s2: 0 for s2 in qdds}) for e in eqs])
    args = (qs, qds, mq, ml, l, g)
    return sp.lambdify(args, M, "numpy"), sp.lambdify(args, rest, "numpy")


def _random_case(rng):
    plant = PlantParams(m_q=rng.uniform(0.5, 3), m_l=rng.uniform(0.1, 3), l=rng.uniform(0.3, 3),
                        g=rng.uniform(5, 12), inertia=rng.uniform(0.01, 0.1, 3))
    q = np.concatenate([rng.normal(0, 2, 3), rng.uniform(-1.3, 1.3, 2), rng.uniform(-1.3, 1.3, 3)])
    qd = rng.normal(0, 2, 8)
    u = rng.normal(0, 20, 3)
    tau = rng.normal(0, 1, 3)
    fw = rng.normal(0, 1, 8)
    return plant, q, qd, u, tau, fw


def test_mass_matrix_and_dynamics_match_symbolic_euler_lagrange(lagrange, rng):
    Mf, restf = lagrange
    worst_m = worst_a = 0.0
    for _ in range(120):
        plant, q, qd, u, tau, fw = _random_case(rng)
        args = (q[:5], qd[:5], plant.m_q, plant.m_l, plant.l, plant.g)
        M_sym = np.array(Mf(*args), dtype=float)
        rest = np.array(restf(*args), dtype=float).reshape(5)
        F = np.concatenate([u + fw[:3], fw[3:5]])
        qdd_sym = np.linalg.solve(M_sym, F - rest)
        M = mass_matrix(q, plant)
        qdd = forward_dynamics(q, qd, u, tau, fw, plant)
        worst_m = max(worst_m, np.max(np.abs(M[:5, :5] - M_sym)) / np.max(np.abs(M_sym)))
        worst_a = max(worst_a, np.max(np.abs(qdd[:5] - qdd_sym)) / np.max(np.abs(qdd_sym)))
        # attitude rows: Euler's equations I w' + w x I w = tau (Eq. 6 with w = eta_dot)
        I = np.diag(plant.inertia)
        w = qd[5:]
        expect = np.linalg.solve(I, tau + fw[5:] - np.cross(w, I @ w))
        np.testing.assert_allclose(qdd[5:], expect, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(M[5:, 5:], I, rtol=0, atol=0)
        assert np.all(M[:5, 5:] == 0)
    assert worst_m < 1e-12
    assert worst_a < 1e-10


def test_batch_equals_single_calls(rng):
    plant = PlantParams()
    N = 64
    q = rng.uniform(-1, 1, (N, 8))
    qd = rng.normal(0, 1, (N, 8))
    u = rng.normal(0, 30, (N, 3))
    tau = rng.normal(0, 1, (N, 3))
    fw = rng.normal(0, 1, (N, 8))
    batch = forward_dynamics(q, qd, u, tau, fw, plant)
    single = np.stack([forward_dynamics(q[i], qd[i], u[i], tau[i], fw[i], plant)
                       for i in range(N)])
    assert np.array_equal(batch, single)
    nested = forward_dynamics(q.reshape(4, 16, 8), qd.reshape(4, 16, 8), u.reshape(4, 16, 3),
                              tau.reshape(4, 16, 3), fw.reshape(4, 16, 8), plant)
    assert np.array_equal(nested.reshape(N, 8), batch)
    E = mechanical_energy(q, qd, plant)
    assert np.array_equal(E, np.array([mechanical_energy(q[i], qd[i], plant) for i in range(N)]))


def _hover_jacobian(plant, eps=1e-6):
    """Central-difference Jacobian of the swing rows at hover, thrust = (m_Q + m_L) g e3."""
    u = np.array([0, 0, plant.m_total * plant.g])
    z = np.zeros(8)

    def f(x):  # x = [alpha, beta, alpha_dot, beta_dot]
        q = z.copy()
        qd = z.copy()
        q[3:5] = x[:2]
        qd[3:5] = x[2:]
        return np.concatenate([x[2:], forward_dynamics(q, qd, u, np.zeros(3), z, plant)[3:5]])

    J = np.zeros((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        J[:, j] = (f(e) - f(-e)) / (2 * eps)
    return J


def test_hover_swing_eigenvalues_closed_form():
    for plant in (PlantParams(), PlantParams(m_q=0.7, m_l=0.2, l=0.8, g=9.0)):
        lam = np.linalg.eigvals(_hover_jacobian(plant))
        wn = np.sqrt(plant.g * plant.m_total / (plant.m_q * plant.l))
        assert np.allclose(np.sort(lam.imag), [-wn, -wn, wn, wn], atol=1e-6)
        assert np.allclose(lam.real, 0, atol=1e-6)
    assert abs(PlantParams().swing_frequency() - 3.4627) < 1e-4  # ERRATA's figure


def test_hover_is_an_equilibrium():
    p = PlantParams()
    z = np.zeros(8)
    qdd = forward_dynamics(z, z, [0, 0, p.m_total * p.g], np.zeros(3), z, p)
    assert np.allclose(qdd, 0, atol=1e-14)


def test_payload_position_eq1():
    p = PlantParams()
    q = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0, 0, 0])
    assert np.allclose(payload_position(q, p), [1, 2, 3 - p.l])
    q[4] = np.pi / 2
    assert np.allclose(payload_position(q, p), [1 + p.l, 2, 3])


def test_bad_shapes_are_named():
    p = PlantParams()
    with pytest.raises(ValueError, match="thrust"):
        forward_dynamics(np.zeros(8), np.zeros(8), np.zeros(2), np.zeros(3), np.zeros(8), p)


def test_payload_position_is_the_rotated_hanging_cable(rng):
    # an independent construction: the cable hangs along -e3, turned by beta about y (towards
    # +x) and then by alpha about x (Eq. 1: xi_L = xi_Q + l [s_b, c_b s_a, -c_b c_a])
    from scipy.spatial.transform import Rotation

    p = PlantParams(l=1.3)
    q = rng.uniform(-1.2, 1.2, (50, 8))
    got = payload_position(q, p)
    for qi, gi in zip(q, got):
        d = Rotation.from_euler("XY", [qi[3], -qi[4]]).apply([0.0, 0.0, -p.l])
        np.testing.assert_allclose(gi, qi[:3] + d, atol=1e-14)
        assert np.linalg.norm(gi - qi[:3]) == pytest.approx(p.l, rel=1e-14)


def test_payload_accel_is_the_second_derivative_of_the_cable_direction(rng):
    # symbolic d^2/dt^2 of [s_b, c_b s_a, -c_b c_a] (sympy), against the kernel at random states
    from quadload.dynamics import payload_accel

    t = sp.symbols("t")
    a, b = sp.Function("a")(t), sp.Function("b")(t)
    n = sp.Matrix([sp.sin(b), sp.cos(b) * sp.sin(a), -sp.cos(b) * sp.cos(a)])
    dd = n.diff(t, 2)
    syms = sp.symbols("a b ad bd add bdd")
    subs = {a.diff(t, 2): syms[4], b.diff(t, 2): syms[5], a.diff(t): syms[2],
            b.diff(t): syms[3]}
    f = sp.lambdify(syms, dd.subs(subs).subs({a: syms[0], b: syms[1]}), "numpy")
    for x in rng.uniform(-2, 2, (30, 6)):
        al, be, ad, bd, add, bdd = x
        got = payload_accel(np.sin(al), np.cos(al), np.sin(be), np.cos(be), ad, bd, add, bdd)
        np.testing.assert_allclose(got, np.ravel(f(*x)), rtol=1e-12, atol=1e-12)
