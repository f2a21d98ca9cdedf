"""Input health: OK -> WARN -> OK for drops and a slow input, OK -> ERROR -> OK for a silent input and a reset."""

from __future__ import annotations

import pytest

from gpr_common.health import ERROR, OK, WARN, InputHealth, Watch

S = 1_000_000_000  # ns per s
IMU, WHEEL = "/imu/data", "/wheel/odometry"


class Feed:
    """Counters as a node would hold them, sampled once a second by the health grader."""

    def __init__(self, health: InputHealth) -> None:
        self.health, self.t_ns, self.events = health, 100 * S, 0
        self.received = {IMU: 0, WHEEL: 0}
        self.dropped = {IMU: 0, WHEEL: 0}

    def second(self, imu_hz: float = 200.0, wheel_hz: float = 50.0, imu_drops: int = 0):  # noqa: ANN201
        self.t_ns += S
        self.received[IMU] += int(imu_hz)
        self.received[WHEEL] += int(wheel_hz)
        self.dropped[IMU] += imu_drops
        return self.health.update(self.t_ns, self.received, self.dropped, self.events)


@pytest.fixture
def feed() -> Feed:
    return Feed(InputHealth([Watch(IMU, 200.0, 1.0), Watch(WHEEL, 50.0, 1.0)], window_s=5.0))


def test_steady_inputs_are_ok_and_report_their_measured_rates(feed: Feed):
    for _ in range(7):
        report = feed.second()
    assert report.level == OK and report.message == "ok"
    assert dict(report.values)["rate /imu/data [Hz]"] == "200.0"
    assert dict(report.values)["expected rate /wheel/odometry [Hz]"] == "50"


def test_a_drop_warns_for_one_window_and_then_the_node_is_ok_again(feed: Feed):
    for _ in range(6):
        feed.second()
    report = feed.second(imu_drops=3)
    assert report.level == WARN and "/imu/data: 3 dropped in the last 5 s" in report.message
    levels = [feed.second().level for _ in range(6)]
    assert levels[:4] == [WARN] * 4 and levels[-1] == OK


def test_an_input_under_half_its_rate_warns_until_it_recovers(feed: Feed):
    for _ in range(6):
        feed.second()
    levels = [feed.second(wheel_hz=10).level for _ in range(6)]
    assert levels[-1] == WARN
    assert "/wheel/odometry at 10.0 Hz, expected 50 Hz" in feed.second(wheel_hz=10).message
    levels = [feed.second().level for _ in range(6)]
    assert levels[-1] == OK


def test_a_silent_imu_is_an_error_and_the_node_is_ok_once_it_comes_back(feed: Feed):
    for _ in range(6):
        feed.second()
    assert feed.second(imu_hz=0).level == OK  # one report period: not yet longer than the 1 s timeout
    report = feed.second(imu_hz=0)
    assert report.level == ERROR and "/imu/data silent for 2.0 s" in report.message
    report = feed.second()
    assert report.level in (OK, WARN) and "silent" not in report.message  # the rate over the window is low
    for _ in range(5):
        report = feed.second()
    assert report.level == OK


def test_an_input_never_received_is_an_error_after_its_timeout_from_the_start(feed: Feed):
    assert feed.second(imu_hz=0).level == feed.second(imu_hz=0).level == OK  # the start, then 1 s: the timeout
    report = feed.second(imu_hz=0)
    assert report.level == ERROR and "/imu/data silent for 2.0 s (nothing received yet)" in report.message


def test_a_reset_is_an_error_for_one_window(feed: Feed):
    for _ in range(6):
        feed.second()
    feed.events = 1
    report = feed.second()
    assert report.level == ERROR and report.message.startswith("reset 0.0 s ago")
    levels = [feed.second().level for _ in range(5)]
    assert levels[:4] == [ERROR] * 4 and levels[-1] == OK


def test_nothing_is_graded_before_the_clock_starts_and_a_clock_jump_back_starts_afresh(feed: Feed):
    assert feed.health.update(0, feed.received, feed.dropped).message == "waiting for the clock"
    for _ in range(6):
        feed.second()
    feed.t_ns = 10 * S  # the bag looped: sim time went back
    report = feed.second()
    assert report.level == OK and "silent" not in report.message


def test_a_window_must_be_positive():
    with pytest.raises(ValueError, match="window_s"):
        InputHealth([], window_s=0.0)


def test_a_drop_on_a_topic_that_is_not_watched_warns_too(feed: Feed):
    for _ in range(6):
        feed.second()
    feed.dropped["/odometry"] = 1  # an output the node refused to publish, say
    report = feed.second()
    assert report.level == WARN and "/odometry: 1 dropped in the last 5 s" in report.message
