"""The global stage's ridge-following sampling search (optnano.tune.sharpen), on problems whose
optimum is known exactly, and the PID's search coordinates."""

from __future__ import annotations

import numpy as np
import pytest

from optnano.tune.sharpen import covariance_search, feature_grid
from optnano.tune.structures import PID


def _ridge(shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A knife-edge ridge: the score rises along y1 = 2 y0 (off the axes, a tenth of the first
    step wide) and falls off a cliff beyond y0 = 0.3; the optimum is (0.3, 0.6), score 0.3."""
    y0, y1 = shapes[:, 0], shapes[:, 1]
    sc = y0 - 10.0 * np.abs(y1 - 2.0 * y0)
    sc = np.where(y0 <= 0.3, sc, -np.inf)
    return np.zeros(len(shapes)), np.zeros(len(shapes)), sc


def test_covariance_search_climbs_a_knife_edge_ridge_to_its_end():
    xs, _, _, sc = covariance_search(_ridge, np.array([0.0, 0.0]), lambda y: (y.copy(), y),
                                     _ridge)
    assert sc[-1] == pytest.approx(0.3, abs=3e-3)  # the start (0, 0) scores 0
    assert xs[-1] == pytest.approx([0.3, 0.6], abs=3e-3)
    assert np.all(np.diff(sc) > 0)  # each kept shape improved on the one before


def test_covariance_search_keeps_nothing_when_no_gain_is_feasible():
    def none(shapes):
        return np.zeros(len(shapes)), np.zeros(len(shapes)), np.full(len(shapes), -np.inf)

    xs, t, wc, sc = covariance_search(none, np.zeros(2), lambda y: (y.copy(), y), none)
    assert xs.shape == (0, 2) and sc.size == 0


def test_pid_search_coordinates_round_trip_and_refuse_shapes_outside_the_family():
    st = PID()
    # (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)): a pair on a 320 Hz mode, and two real zeros
    wz, zeta, wd = np.array([2013.0, 50.0]), np.array([0.0068, 3.0]), np.array([1.9e5, 900.0])
    x = st.from_shape_coordinates(np.column_stack([np.log(wz), 0.1 * np.arcsinh(zeta / 0.1),
                                                   np.log(wd)]))
    for row, w0, z0 in zip(x, wz, zeta):
        num = np.roots([row[0] + row[2] * row[3], row[0] * row[3] + row[1], row[1] * row[3]])
        assert np.abs(num[0]) == pytest.approx(w0 if z0 < 1 else np.abs(num[0]), rel=1e-9)
        assert row[0] + row[2] * row[3] == pytest.approx(1.0)  # unit gain
    y = st.shape_coordinates(x)
    assert np.exp(y[:, 0]) == pytest.approx(wz, rel=1e-12)
    assert np.exp(y[:, 2]) == pytest.approx(wd, rel=1e-12)
    # kp > 0 needs 2 zeta wz > wz^2 / wd: a pair this light at this wd has kp < 0
    out = st.from_shape_coordinates(np.array([[np.log(2013.0), 0.001, np.log(1e4)]]))
    assert np.all(np.isnan(out))


def test_feature_grid_resolves_each_feature_to_an_eighth_of_its_damping():
    base = np.geomspace(10.0, 1e5, 200)
    w = feature_grid(base, [(2000.0, 0.005), (2010.0, 0.006), (30000.0, 0.2)])
    near = w[(w > 2000.0 * (1 - 0.03)) & (w < 2010.0 * (1 + 0.03))]
    assert np.max(np.diff(np.log(near))) <= 0.005 / 8 * 1.01  # one cluster, the lighter's spacing
    assert w[0] == base[0] and w[-1] == base[-1] and np.all(np.diff(w) > 0)


def test_pid_complex_pairs_in_closed_form_are_the_controllers_own():
    from optnano.tune.structures.base import ControllerStructure
    st = PID()
    y = np.array([[np.log(2000.0), 0.05, np.log(1e5)], [np.log(500.0), 0.09, np.log(1e4)],
                  [np.log(50.0), 0.1 * np.arcsinh(30.0), np.log(2e4)]])  # the last: real zeros
    x = st.from_shape_coordinates(y)
    fast, slow = st.complex_pairs(x), ControllerStructure.complex_pairs(st, x)
    assert fast.shape == slow.shape == (2, 2)
    assert fast == pytest.approx(slow, rel=1e-9)
