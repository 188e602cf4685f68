"""RealtimePacer: real time when the machine keeps up, and a stall is given up, not caught up in a burst."""

import pytest

from jumper_sim.pacing import RealtimePacer

DT = 0.002


def test_keeps_real_time_when_steps_are_fast():
    pacer = RealtimePacer(real_time_factor=1.0, max_lag_s=2 * DT)
    pacer.restart(wall_s=100.0, sim_s=0.0)
    # a step took 0.5 ms of wall time: sleep the other 1.5 ms
    assert pacer.wait_s(wall_s=100.0005, sim_s=DT) == pytest.approx(0.0015)
    assert pacer.lag_resets == 0


def test_real_time_factor_scales_the_wall_time_per_sim_second():
    pacer = RealtimePacer(real_time_factor=0.5, max_lag_s=4 * DT)
    pacer.restart(wall_s=0.0, sim_s=0.0)
    assert pacer.wait_s(wall_s=0.001, sim_s=DT) == pytest.approx(0.003)  # 2 ms of sim time = 4 ms of wall time


def test_small_lag_is_caught_up():
    pacer = RealtimePacer(real_time_factor=1.0, max_lag_s=2 * DT)
    pacer.restart(wall_s=0.0, sim_s=0.0)
    # one step overran by 1 ms: no sleep now, and the next fast step sleeps only what is left of its slot
    assert pacer.wait_s(wall_s=0.003, sim_s=DT) == 0.0
    assert pacer.wait_s(wall_s=0.0035, sim_s=2 * DT) == pytest.approx(0.0005)
    assert pacer.lag_resets == 0


def test_a_stall_is_given_up_instead_of_a_burst():
    pacer = RealtimePacer(real_time_factor=1.0, max_lag_s=2 * DT)
    pacer.restart(wall_s=0.0, sim_s=0.0)
    # the machine stalled 30 ms during the first step
    assert pacer.wait_s(wall_s=0.030, sim_s=DT) == 0.0
    assert pacer.lag_resets == 1
    # the next steps are paced from there: a step that took 0.5 ms sleeps 1.5 ms (caught up, it would sleep 0)
    assert pacer.wait_s(wall_s=0.0305, sim_s=2 * DT) == pytest.approx(0.0015)
    # sim time runs at the wall clock's rate after the stall
    assert pacer.wait_s(wall_s=0.040, sim_s=7 * DT) == pytest.approx(0.030 + 6 * DT - 0.040)  # reference (30 ms, DT)


def test_sim_rate_over_a_stalling_run_stays_at_most_real_time():
    """Over a run with periodic stalls, no window of sim time runs faster than the wall clock (plus the lag)."""
    pacer = RealtimePacer(real_time_factor=1.0, max_lag_s=2 * DT)
    wall, sim = 0.0, 0.0
    pacer.restart(wall, sim)
    trace = []
    for step in range(2000):
        wall += 0.0003 + (0.025 if step % 97 == 50 else 0.0)  # compute, and a 25 ms stall now and then
        sim += DT
        wall += pacer.wait_s(wall, sim)
        trace.append((wall, sim))
    assert pacer.lag_resets == 2000 // 97 + (2000 % 97 > 50)
    for (w0, s0), (w1, s1) in zip(trace, trace[10:]):
        assert s1 - s0 <= (w1 - w0) + 2 * DT + 1e-12
    # and the real-time factor is what the stalls leave
    wall_end, sim_end = trace[-1]
    assert sim_end / wall_end == pytest.approx(sim_end / (sim_end + 0.025 * pacer.lag_resets), rel=0.01)


@pytest.mark.parametrize("rtf, lag", [(0.0, 0.004), (-1.0, 0.004), (1.0, -0.001)])
def test_bad_settings_are_refused(rtf, lag):
    with pytest.raises(ValueError, match="real_time_factor|max_lag_s"):
        RealtimePacer(real_time_factor=rtf, max_lag_s=lag)
