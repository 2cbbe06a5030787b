"""The scalar fast path of Ramps (``interp_scalar``) against numpy.interp, bit for bit.

Reference: :func:`numpy.interp` itself (numpy's ``arr_interp``), which the fast path
transcribes; every case compares the two with ``==`` (NaN: both NaN).
"""

import math

import numpy as np
import pytest

from his.manoeuvre import BrakeSteerDriver, FishhookDriver, Ramps
from his.manoeuvre.profiles import interp_scalar


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


CASES = [
    ([0.0], [1.5]),                                    # one breakpoint (an empty Ramps)
    ([0.0, 1.0], [0.0, 2.0]),
    ([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, 5.0, 6.0]),      # repeated breakpoint
    ([0.0, 0.3, 0.35, 1.7, 1.7, 1.7, 2.9, 10.0], [0.0, 0.0, -3.9, -3.9, 2.0, 2.0, 7.0, 7.0]),
    ([0.0, 0.5, 0.5 + 1e-15, 3.0], [1.0, 1.0, -1.0, 4.0]),   # nearly vertical step
    ([0.0, 1.0, 2.0], [0.0, np.inf, 0.0]),            # non-finite slopes
    ([0.0, 1.0, 2.0], [1.0, 1.0, np.nan]),
]
SPECIAL = [-1.0, 0.0, 0.3, 0.5, 1.0, 1.7, 2.0, 2.9, 3.0, 10.0, 11.0, np.nan, np.inf, -np.inf,
           -0.0, 5e-324, 1e300]


@pytest.mark.parametrize('xp, fp', CASES)
def test_interp_scalar_equals_numpy_on_edges_and_random_points(xp, fp):
    rng = np.random.default_rng(14)
    xs = SPECIAL + list(xp) + list(rng.uniform(xp[0] - 1.0, xp[-1] + 1.0, 500))
    xs += [float(np.nextafter(v, np.inf)) for v in xp] + [float(np.nextafter(v, -np.inf))
                                                           for v in xp]
    for x in xs:
        ref = float(np.interp(x, np.array(xp), np.array(fp)))
        assert _same(interp_scalar(float(x), xp, fp), ref), (x, xp, fp)


def test_ramps_scalar_and_array_calls_agree():
    ramps = [Ramps([(1.0, 2.0, 4.0), (2.0, -1.0, 3.0)]), Ramps([]),
             Ramps([(0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 0.0, 2.0)])]
    drivers = [BrakeSteerDriver(), FishhookDriver(1.0)]
    t = np.concatenate([np.arange(-0.01, 6.5, 0.0005), [np.nan, np.inf]])
    for r in ramps:
        ref = np.interp(t, r.times, r.values)
        fast = np.array([r(float(ti)) for ti in t])
        np.testing.assert_array_equal(fast, ref)
        assert isinstance(r(1), float) and r(np.float64(1.3)) == r(1.3)
        assert r(np.array(1.3)) == r(1.3)          # 0-d array: the numpy path
    for d in drivers:
        for ti in t[::7]:
            got = d(float(ti))
            ref = (float(np.interp(ti, d.steer.times, d.steer.values)),
                   float(np.interp(ti, d.ax.times, d.ax.values)) if hasattr(d, 'ax') else 0.0)
            assert all(_same(a, b) for a, b in zip(got, ref, strict=True))
