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


def test_gain_vector_is_table_3_in_the_documented_order():
    # the packed order (c1, k1, c2, k2, k3, k4, gamma1, gamma2) from the named layout, against
    # the paper's Table 3 written out by hand
    from quadload.params import GAINS_LAYOUT

    table3 = [1, 1, 2, 1, 1, 2, 2, 2, 1, 2, 2, 1, 20, 20, 20, 7, 7, 7, 0.3, 0.5]
    assert Gains().as_vector().tolist() == table3
    assert GAINS_LAYOUT.size == 20 and GAINS_LAYOUT["k3"] == slice(12, 15)
    v = np.arange(1.0, 21.0)
    g = Gains.from_vector(v)
    assert g.k2 == (10.0, 11.0, 12.0) and (g.gamma1, g.gamma2) == (19.0, 20.0)
    with pytest.raises(ValueError, match=r"needs \(20,\)"):
        Gains.from_vector(np.ones(19))
    # the fields outside the vector (the swing gains) come from ``base``, not the defaults
    b = Gains(swing_angle=(-1.0, -2.0))
    assert Gains.from_vector(v, base=b).swing_angle == (-1.0, -2.0)
    assert Gains.from_vector(v, base=b).k2 == (10.0, 11.0, 12.0)


def test_mean_wind_sits_on_the_along_wind_gust_component():
    from quadload.wind import WIND_OUTPUT_LAYOUT, discretise

    w = WindParams(w20=10.0, mean_wind=3.0)
    ym = discretise(w, 0.001).y_mean
    expect = np.zeros(6)
    expect[WIND_OUTPUT_LAYOUT["u"]] = w.mean_wind
    assert ym.tolist() == expect.tolist() and WIND_OUTPUT_LAYOUT.at.u == 0 and w.mean_wind > 0


def test_empty_layout_has_no_fields_and_its_start_as_offset():
    from quadload._layout import Layout

    lay = Layout([], start=3)
    assert lay.size == 0 and lay.stop == 3 and tuple(lay.at) == (3,)
    assert lay.pack().tolist() == [0.0, 0.0, 0.0]
