"""The figures' curve logic without matplotlib: exact zeros kept apart from the log (never a
wall at a floor), coincidence of curves as a reader sees it, the legend's words for it."""

from __future__ import annotations

import numpy as np
import pytest

from irb140_fast.study.curves import (
    COINCIDE_FRACTION,
    ZERO_GAP,
    coincide,
    coincidence_note,
    coincidences,
    column,
    joint_list,
    log_curve,
    styles,
    zero_band,
)


def test_exact_zeros_are_marked_not_floored() -> None:
    e = np.array([[0.0, 1e-3], [-1e-20, 0.0], [2e-12, -5.0]])
    c = log_curve(e)
    np.testing.assert_array_equal(c.zero, e == 0.0)
    assert np.all(np.isnan(c.log[e == 0.0]))
    # below 1e-16 is data, not a floor: -20 stays -20
    np.testing.assert_allclose(c.log[e != 0.0], [-3.0, -20.0, np.log10(2e-12), np.log10(5.0)])


def test_scale_is_applied_before_the_log() -> None:
    c = log_curve(np.array([0.0, 2e-6]), scale=1e3)  # m → mm
    assert c.zero.tolist() == [True, False]
    assert c.log[1] == pytest.approx(np.log10(2e-3))


def test_the_zero_band_sits_below_the_data_and_only_when_needed() -> None:
    without = log_curve(np.array([1e-3, 1e-9]))
    assert zero_band([without]) is None  # no zeros: the axis starts at the data
    with_zero = log_curve(np.array([0.0, 3e-14, 1e-2]))
    band = zero_band([without, with_zero])
    lowest = np.log10(3e-14)
    assert band == np.floor(lowest) - ZERO_GAP and band < lowest
    drawn = with_zero.drawn(band)
    assert drawn[0] == band and np.all(drawn[1:] > band)
    assert zero_band([log_curve(np.zeros(4))]) == -ZERO_GAP  # all zero: a band, no data


def test_zero_band_per_panel_of_a_joint_array() -> None:
    e = np.array([[0.0, 1e-5], [1e-8, 1e-4]])
    c = log_curve(e)
    assert zero_band([column(c, 0)]) == np.floor(-8.0) - ZERO_GAP
    assert zero_band([column(c, 1)]) is None


def test_coincidence_is_within_a_fraction_of_the_panel_span() -> None:
    t = np.linspace(0.0, 1.0, 101)
    a = np.sin(t)
    span = a.max() - a.min()
    near = a + 0.5 * COINCIDE_FRACTION * span
    far = a + 2.0 * COINCIDE_FRACTION * span
    same = coincidences([t, t, t], [[a], [near], [far]])
    assert same == [[None], [0], [None]]


def test_coincidence_across_different_samplings_and_gaps() -> None:
    t1, t2 = np.linspace(0.0, 2.0, 201), np.linspace(0.0, 2.0, 51)
    assert coincide(t1, t1 ** 2, t2, t2 ** 2, tolerance=1e-3)
    assert not coincide(t1, t1 ** 2, np.linspace(0.0, 1.0, 51), t2 ** 2, tolerance=1.0)
    gap = t1 ** 2
    gap[3] = np.nan
    assert not coincide(t1, gap, t1, t1 ** 2, tolerance=1.0)  # drawn here, not there


def test_partial_coincidence_is_named_per_joint() -> None:
    t = np.linspace(0.0, 1.0, 11)
    base = [t * (j + 1) for j in range(6)]
    other = [b.copy() for b in base]
    other[1] = -other[1] - 5.0  # differs on joint 2 only
    same = coincidences([t, t], [base, other])
    assert same[0] == [None] * 6
    assert same[1] == [0, None, 0, 0, 0, 0]
    note = coincidence_note(same[1], ["flat", "PD"])
    assert note == " (= flat on joints 1, 3–6)"
    assert coincidence_note([0] * 6, ["flat"]) == " (= flat)"
    assert coincidence_note([None] * 6, ["flat"]) == ""
    assert joint_list([5, 1, 2, 3]) == "1–3, 5"
    named = coincidence_note([None, 0], ["flat"], ["position", "orientation"])
    assert named == " (= flat on the orientation)"


def test_styles_keep_coinciding_curves_visible() -> None:
    same = [[None, None], [0, None], [None, None], [0, 1]]
    st = styles(same)
    assert st[0]["ls"] == "-" and st[0]["lw"] > st[2]["lw"]  # others lie on it: wider
    assert st[1]["ls"] != "-" and st[3]["ls"] != "-" and st[1]["ls"] != st[3]["ls"]
    assert st[1]["zorder"] > st[0]["zorder"] and st[3]["zorder"] > st[1]["zorder"]
    assert st[2] == {"ls": "-", "lw": 1.0, "zorder": 2}
