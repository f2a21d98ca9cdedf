"""The keyframe trigger: N IMU samples or the timer, whichever comes first."""

import pytest

from gpr_fusion.trigger import IMU_COUNT, TIMER, KeyframeTrigger

MS = 1_000_000


def test_nothing_is_due_before_the_first_keyframe():
    trigger = KeyframeTrigger(imu_samples=3, interval_ns=100 * MS)
    for _ in range(10):
        trigger.count_imu()
    assert not trigger.due_on_count()
    assert not trigger.due_on_timer(10**12)
    assert trigger.reason(10**12) is None


def test_the_count_trigger_fires_on_the_nth_sample_and_restarts():
    trigger = KeyframeTrigger(imu_samples=3, interval_ns=100 * MS)
    trigger.restart(0)
    fired = []
    for i in range(1, 10):
        trigger.count_imu()
        if trigger.due_on_count():
            fired.append(i)
            trigger.restart(i * 5 * MS)
    assert fired == [3, 6, 9]


def test_the_samples_still_to_come_count_down_to_one_before_the_keyframe_and_are_unknown_before_the_first():
    trigger = KeyframeTrigger(imu_samples=3, interval_ns=100 * MS)
    assert trigger.samples_to_keyframe is None
    trigger.restart(0)
    left = [trigger.samples_to_keyframe]
    for _ in range(3):
        trigger.count_imu()
        left.append(trigger.samples_to_keyframe)
    assert left == [3, 2, 1, 0]
    trigger.restart(15 * MS)
    assert trigger.samples_to_keyframe == 3


def test_the_timer_fires_once_the_interval_has_elapsed_since_the_last_keyframe():
    trigger = KeyframeTrigger(imu_samples=20, interval_ns=100 * MS)
    trigger.restart(1_000 * MS)
    assert trigger.deadline_ns == 1_100 * MS
    assert not trigger.due_on_timer(1_099 * MS)
    assert trigger.due_on_timer(1_100 * MS)
    assert trigger.reason(1_100 * MS) == TIMER
    trigger.restart(1_100 * MS)
    assert not trigger.due_on_timer(1_150 * MS)


def test_the_count_wins_when_both_are_due():
    trigger = KeyframeTrigger(imu_samples=1, interval_ns=1 * MS)
    trigger.restart(0)
    trigger.count_imu()
    assert trigger.reason(10 * MS) == IMU_COUNT


def test_clear_forgets_the_last_keyframe():
    trigger = KeyframeTrigger(imu_samples=1, interval_ns=1 * MS)
    trigger.restart(0)
    trigger.clear()
    trigger.count_imu()
    assert trigger.reason(10 * MS) is None
    assert trigger.last_keyframe_ns is None


@pytest.mark.parametrize(("samples", "interval"), [(0, 1), (1, 0)])
def test_a_non_positive_setting_is_refused(samples, interval):
    with pytest.raises(ValueError):
        KeyframeTrigger(imu_samples=samples, interval_ns=interval)
