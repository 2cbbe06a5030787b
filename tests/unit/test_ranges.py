"""his.ranges: absurd input is rejected before the arithmetic (issue 13, item 8).

The reference failure: a finite but huge state (1e154, 1e300) gave energy = inf in every
ModeEnergy. Here every such state is rejected by check_state, and every state inside the
ranges gives a finite MEM result (so the ranges are tight enough), while the largest
physical states the thesis scenarios produce are accepted (so they are loose enough).
"""

import math

import numpy as np
import pytest

from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle
from his.ranges import (
    check_mode_energy,
    check_ratio_estimate,
    check_state,
    state_bounds,
)

ABSURD = (1e300, -1e300, 1e154, -1e154, math.nan, math.inf, -math.inf)


@pytest.fixture(scope='module')
def mem():
    return MotionModeEnergy(build_model(load_vehicle('suv_table3_2')))


@pytest.mark.parametrize('value', ABSURD)
@pytest.mark.parametrize('slot', range(14 + 4 + 4))
def test_every_channel_rejects_absurd_values(value, slot):
    X, zg, zgd = np.zeros(14), np.zeros(4), np.zeros(4)
    (X if slot < 14 else zg if slot < 18 else zgd)[slot % 14 if slot < 14 else (slot - 14) % 4] \
        = value
    reason = check_state(X, zg, zgd)
    assert reason == ('non_finite' if not math.isfinite(value) else 'out_of_range')


def test_mixed_bad_values_are_rejected():
    X = np.zeros(14)
    X[0], X[5], X[9] = 1e154, math.nan, -math.inf
    assert check_state(X, np.zeros(4), np.zeros(4)) == 'non_finite'


def test_the_range_corners_give_finite_energies(mem):
    """At every corner of the state box the MEM stays finite: no overflow inside the
    ranges (the energies are at most ~1e8 J here, far from float64 overflow)."""
    lo, hi = state_bounds()
    rng = np.random.default_rng(5)
    for _ in range(200):
        X = np.where(rng.random(14) < 0.5, lo, hi)
        zg = rng.choice([-10.0, 10.0], size=4)
        assert check_state(X, zg, np.zeros(4)) is None
        s = mem.compute_one(X, zg)
        assert np.isfinite(s.energy).all() and np.isfinite(s.ratio).all()
        assert math.isfinite(s.total)


def test_physical_states_are_accepted():
    # a 0.1 m bump at 20 m/s (thesis Ch 3 scenarios): heave ~0.1 m, rates ~2 m/s, 0.1 rad
    X = np.array([0.1, 0.05, -0.08, 0.12, 0.1, -0.1, 0.09,
                  2.0, 1.0, -1.5, 3.0, -3.0, 2.5, -2.0])
    assert check_state(X, np.full(4, 0.1), np.full(4, 5.0)) is None


def test_mode_energy_and_ratio_estimate_ranges():
    r, e = np.full(7, 1 / 7), np.full(7, 5.0)
    assert check_mode_energy(r, e, 20.0) is None
    assert check_mode_energy(r, np.full(7, 1e300), 20.0) == 'out_of_range'
    assert check_mode_energy(np.full(7, 1.5), e, 20.0) == 'out_of_range'
    assert check_mode_energy(r, e, math.nan) == 'non_finite'
    assert check_mode_energy(r[:6], e, 20.0) == 'wrong_size'
    assert check_ratio_estimate(0.2, 0.3, 0.5, 10.0) is None
    assert check_ratio_estimate(0.2, 0.3, 0.5, 1e300) == 'out_of_range'
    assert check_ratio_estimate(0.2, math.nan, 0.5, 1.0) == 'non_finite'
