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


def test_a_stop_held_at_rest_for_max_hold_s_lets_go_until_the_doubt_clears():
    stop = SafeStop(sigma_m=1.0, max_hold_s=3.0)
    stop.reset()
    assert stop.update(2.0, None, speed_m_s=8.0, dt_s=0.5)  # braking at speed: no time at rest counted
    held = [stop.update(2.0, None, speed_m_s=0.0, dt_s=0.5) for _ in range(8)]
    assert held == [True] * 5 + [False] * 3  # 3 s at rest, then the plan is driven although sigma stays high
    assert not stop.update(2.0, None, speed_m_s=5.0, dt_s=0.5)
    assert not stop.update(0.5, None, speed_m_s=5.0, dt_s=0.5)  # the doubt clears once...
    assert stop.update(2.0, None, speed_m_s=5.0, dt_s=0.5)      # ...and the next one stops again
    forever = SafeStop(sigma_m=1.0)  # max_hold_s 0: no limit
    assert all(forever.update(2.0, None, speed_m_s=0.0, dt_s=0.5) for _ in range(100))
    stop.released = True
    stop.reset()  # a new episode holds no released stop
    assert stop.update(2.0, None, 0.0, 0.5)


@pytest.mark.parametrize("kwargs, name", [({"sigma_m": -1.0}, "safe_stop_sigma_m"),
                                          ({"max_hold_s": -3.0}, "safe_stop_max_hold_s"),
                                          ({"spread_m": float("nan")}, "safe_stop_spread_m"),
                                          ({"decel_m_s2": 0.0}, "deceleration")])
def test_bad_thresholds_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SafeStop(**kwargs)
