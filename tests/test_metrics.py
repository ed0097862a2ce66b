"""atn_viz.sim.metrics: the largest |x| of a series over its finite values."""

from __future__ import annotations

import numpy as np

from atn_viz.sim.metrics import _max_abs


def test_max_abs_is_the_largest_finite_magnitude():
    """The fast path (every value finite) and the masked one give what the finite values
    alone give: NaN or ±inf anywhere (first, last, only) are left out, never returned;
    no finite value is None (fails if a non-finite value leaks into the maximum)."""
    rng = np.random.default_rng(4)
    x = rng.standard_normal(1000) * 1e3
    assert _max_abs(x) == float(np.max(np.abs(x)))
    for bad in (np.nan, np.inf, -np.inf):
        for where in (0, 500, 999):
            y = x.copy()
            y[where] = bad
            keep = np.ones(x.size, bool)
            keep[where] = False
            assert _max_abs(y) == float(np.max(np.abs(x[keep]))), (bad, where)
    assert _max_abs(np.array([np.nan, np.inf])) is None
    assert _max_abs(np.array([])) is None
    assert _max_abs(np.array([-2.5])) == 2.5
