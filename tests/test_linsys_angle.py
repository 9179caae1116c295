"""optnano.linsys.angle.wrap_pi: the same floats as numpy's ``pi - mod(pi - x, 2 pi)`` (the
form it replaces in the tuner's levels and the verifier), for every float, not only near the
usual range."""

from __future__ import annotations

import numpy as np
from hypothesis import given, strategies as hs

from optnano.linsys.angle import wrap_pi


def _reference(x: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.pi - np.mod(np.pi - x, 2 * np.pi)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all((a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))))


@given(hs.lists(hs.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_wrap_pi_is_numpys_form_to_the_bit(values: list[float]) -> None:
    x = np.array(values, dtype=float)
    with np.errstate(invalid="ignore"):
        assert _same_bits(wrap_pi(x), _reference(x))


def test_wrap_pi_at_the_branch_points_and_the_range_ends() -> None:
    two_pi = 2 * np.pi
    ends = [0.0, -0.0, np.pi, -np.pi, two_pi, -two_pi, 2 * two_pi, -2 * two_pi, 3 * np.pi]
    x = np.array(ends + [np.nextafter(v, s) for v in ends for s in (-np.inf, np.inf)]
                 + [np.pi - v for v in (two_pi, 2 * two_pi, -two_pi)])
    got = wrap_pi(x)
    assert _same_bits(got, _reference(x))
    assert np.all((got >= -np.pi) & (got <= np.pi))  # -pi only by rounding, as numpy gives it
    rng = np.random.default_rng(7)
    phase_steps = rng.uniform(-np.pi, np.pi, 100_000) - rng.uniform(-np.pi, np.pi, 100_000)
    assert _same_bits(wrap_pi(phase_steps), _reference(phase_steps))
