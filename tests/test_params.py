"""Parameter validation: every invalid value raises ValueError naming its field."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadload.params import Gains, PlantParams, WindParams

nonpositive = st.one_of(st.floats(max_value=0.0, allow_nan=False), st.just(math.nan),
                        st.just(math.inf), st.just(-math.inf))
negative = st.one_of(st.floats(max_value=-1e-300, allow_nan=False), st.just(math.nan))


def test_defaults_are_the_papers_tables():
    p = PlantParams()
    assert (p.m_q, p.l, p.g, p.inertia) == (1.8, 1.5, 9.81, (0.03, 0.03, 0.03))
    g = Gains()
    assert g.c1 == (1, 1, 2) and g.k1 == (1, 1, 2) and g.c2 == (2, 2, 1) and g.k2 == (2, 2, 1)
    assert g.k3 == (20, 20, 20) and g.k4 == (7, 7, 7) and (g.gamma1, g.gamma2) == (0.3, 0.5)
    w = WindParams()
    assert w.w20 == 10 and w.drag_xi == (0.4, 0.4, 0.4) and w.drag_eta == (0.1, 0.2, 0.1)
    assert w.drag_sigma == (0.0025, 0.0025)


@settings(max_examples=40, deadline=None)
@given(field=st.sampled_from(["m_q", "m_l", "l", "g"]), value=nonpositive)
def test_plant_rejects_nonpositive(field, value):
    with pytest.raises(ValueError, match=field) as exc:
        PlantParams(**{field: value})
    assert "valid range" in str(exc.value) or "not finite" in str(exc.value)


@settings(max_examples=30, deadline=None)
@given(i=st.integers(0, 2), value=nonpositive)
def test_inertia_entries_rejected(i, value):
    inertia = [0.03, 0.03, 0.03]
    inertia[i] = value
    with pytest.raises(ValueError, match=rf"inertia\[{i}\]"):
        PlantParams(inertia=inertia)


@settings(max_examples=40, deadline=None)
@given(field=st.sampled_from(["c1", "k1", "c2", "k2", "k3", "k4"]), i=st.integers(0, 2),
       value=nonpositive)
def test_gains_rejected(field, i, value):
    v = list(getattr(Gains(), field))
    v[i] = value
    with pytest.raises(ValueError, match=rf"{field}\[{i}\]"):
        Gains(**{field: v})


@pytest.mark.parametrize("field,value", [("c1", (1, 2)), ("k4", (1, 2, 3, 4)),
                                         ("gamma1", 0.0), ("gamma2", -0.1), ("gamma1", "a")])
def test_gain_shapes_and_scalars(field, value):
    with pytest.raises(ValueError, match=field):
        Gains(**{field: value})


@settings(max_examples=30, deadline=None)
@given(field=st.sampled_from(["w20", "mean_wind"]), value=negative)
def test_wind_rejects_negative(field, value):
    with pytest.raises(ValueError, match=field):
        WindParams(**{field: value})


@pytest.mark.parametrize("field,value", [("altitude", 0.0), ("altitude", -3.0), ("span", 0.0),
                                         ("airspeed", 0.0), ("airspeed", math.nan),
                                         ("form", "dryden"), ("scales", "iso"),
                                         ("drag_form", "square"), ("drag_xi", (0.4, 0.4))])
def test_wind_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        WindParams(**{field: value})


def test_gain_vector_round_trip():
    g = Gains()
    assert Gains.from_vector(g.as_vector()) == g
    assert np.array_equal(Gains.from_vector(g.as_vector()).as_vector(), g.as_vector())
