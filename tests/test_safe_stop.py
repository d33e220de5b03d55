"""agents/closed_loop/safe_stop.py: when the safe-stop triggers, and the speeds it plans."""

import numpy as np
import pytest

from agents.closed_loop.safe_stop import SafeStop


def test_either_threshold_stops_and_an_off_one_never_does():
    both = SafeStop(sigma_m=1.0, spread_m=2.0)
    assert not both.triggered(0.9, 1.9)
    assert both.triggered(1.1, 0.0) and both.triggered(0.0, 2.1)
    assert not both.triggered(None, None)  # no reading, no stop
    off = SafeStop()
    assert not off.triggered(1e9, 1e9)
    assert SafeStop(spread_m=2.0).triggered(None, 2.5) and not SafeStop(spread_m=2.0).triggered(1e9, None)


def test_the_stop_brakes_to_rest_at_its_deceleration():
    v = SafeStop(sigma_m=1.0, decel_m_s2=4.0).speeds(8.0, 22)
    t = np.arange(1, 23) * 2 / 15
    np.testing.assert_allclose(v, np.maximum(8.0 - 4.0 * t, 0.0))
    assert v[0] < 8.0 and v[-1] == 0.0 and np.all(np.diff(v) <= 0)


@pytest.mark.parametrize("kwargs, name", [({"sigma_m": -1.0}, "safe_stop_sigma_m"),
                                          ({"spread_m": float("nan")}, "safe_stop_spread_m"),
                                          ({"decel_m_s2": 0.0}, "deceleration")])
def test_bad_thresholds_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SafeStop(**kwargs)
