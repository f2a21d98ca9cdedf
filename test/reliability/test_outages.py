"""Sensor outages: the fusion node keeps publishing through them and recovers when the sensor returns.

One generated sequence with three outages cut out of its bag, one after another: the IMU silent
for 1 s, the wheel encoder for 10 s, the GPR for 30 s. The whole graph runs on it (replayed at
3x) and the test watches /odometry and the fusion node's /diagnostics.
"""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RATE = 3.0
TIMER_S = 0.25  # FusionConfig.keyframe_timer_interval_s: the longest keyframe interval the timer allows
#: topic -> (start, end) seconds after the bag's first message in which the topic is cut out
OUTAGES = {"/imu/data": (20.0, 21.0), "/wheel/odometry": (25.0, 35.0), "/gpr/trace": (40.0, 70.0)}
DURATION_S = 85.0


def cut_bag(src: Path, dst: Path, outages: dict[str, tuple[float, float]]) -> dict[str, int]:
    """Copy bag `src` to `dst` without the messages of each topic inside its outage; returns the count cut."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    from bag_convert.typestore import gpr_typestore

    store = gpr_typestore()
    cut = dict.fromkeys(outages, 0)
    with AnyReader([src]) as reader, Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections}
        for conn, t_ns, data in reader.messages():
            window = outages.get(conn.topic)
            t_s = (t_ns - reader.start_time) * 1e-9
            if window is not None and window[0] <= t_s < window[1]:
                cut[conn.topic] += 1
                continue
            writer.write(out[conn.id], t_ns, data)
    return cut


class GraphWatch:
    """What the test process sees of the graph: /odometry and the fusion node's /diagnostics."""

    def __init__(self, probe, t0_ns: int) -> None:  # noqa: ANN001 - the conftest probe
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry

        from gpr_common.ros.convert import stamp_to_ns
        from gpr_common.ros.qos import RELIABLE_QOS

        self.t0_ns = t0_ns
        self.odometry: list[tuple[float, float, float, float]] = []  # (t [s after t0], var vx, var x + y, var yaw)
        self.fusion: list[tuple[float, dict[str, str]]] = []  # (t [s after t0], diagnostics values)

        def on_odometry(msg: Odometry) -> None:
            pose_cov = np.array(msg.pose.covariance).reshape(6, 6)
            self.odometry.append(((stamp_to_ns(msg.header.stamp) - t0_ns) * 1e-9, msg.twist.covariance[0],
                                  pose_cov[0, 0] + pose_cov[1, 1], pose_cov[5, 5]))

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.name.endswith("/gpr_fusion"):
                    self.fusion.append(((stamp_to_ns(msg.header.stamp) - t0_ns) * 1e-9,
                                        {kv.key: kv.value for kv in status.values}))

        probe.node.create_subscription(Odometry, "/odometry", on_odometry, RELIABLE_QOS)
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE_QOS)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """Stamps [s after t0], variances of forward speed, of horizontal position, of yaw: (K,) each."""
        return tuple(np.array(self.odometry).T)

    def counter(self, name: str, t_s: float) -> int:
        """The fusion node's counter `name` in its last /diagnostics stamped at or before `t_s`."""
        values = [int(v.get(name, 0)) for t, v in self.fusion if t <= t_s]
        return values[-1] if values else 0


def test_odometry_continues_through_imu_wheel_and_gpr_outages_with_growing_covariance_and_recovers(
    tmp_path, probe, launch_and_replay, trials
):
    """One run, three outages; each is recorded as survived only when all its checks hold."""
    seq = simulate_to(tmp_path / "data", SimConfig(site="nsh_h", seed=902, duration_s=DURATION_S))
    full, bag = tmp_path / "full", tmp_path / "cut"
    convert_sequence(seq, full, progress=False)
    cut = cut_bag(full, bag, OUTAGES)
    assert 199 <= cut["/imu/data"] <= 201 and cut["/wheel/odometry"] > 0 and cut["/gpr/trace"] > 0, cut
    from rosbags.highlevel import AnyReader

    with AnyReader([full]) as reader:
        t0_ns = reader.start_time
    watch = GraphWatch(probe, t0_ns)
    launcher, replay = launch_and_replay(bag, RATE, ("--fail-fast",))
    try:
        assert probe.spin_until(lambda: replay.poll() is not None, timeout_s=240), "the replay did not finish"
        # the last /diagnostics comes with the node's clock: wait until one covers the end of the bag
        probe.spin_until(lambda: watch.fusion and watch.fusion[-1][0] >= DURATION_S - 1.5, timeout_s=15)
    finally:
        if replay.poll() is None:
            replay.send_signal(signal.SIGINT)
        replay_out, replay_err = replay.communicate(timeout=30)
    assert replay.returncode == 0, replay_err
    assert launcher.proc.poll() is None, launcher.output()
    t, var_vx, var_xy, var_yaw = watch.arrays()
    gaps = np.diff(t)
    resets = watch.counter("resets", DURATION_S + 10)

    def inside(a: float, b: float) -> np.ndarray:
        return (t >= a) & (t < b)

    def max_gap(a: float, b: float) -> float:
        sel = (t[1:] >= a) & (t[:-1] < b)
        return float(gaps[sel].max()) if sel.any() else float("inf")

    def growth_per_s(v: np.ndarray, a: float, b: float) -> float:
        """How fast variance `v` grew from `a` to `b` [1/s], between the last estimates before each."""
        i, j = np.flatnonzero(t < a)[-1], np.flatnonzero(t < b)[-1]
        return float((v[j] - v[i]) / (t[j] - t[i]))

    # IMU silent 1 s: timer keyframes carry the estimate across (a keyframe at most a timer interval,
    # one timer check and some lateness of a loaded node apart); yaw and forward-speed uncertainty
    # grow faster than before; keyframes come from the IMU count again after it.
    a, b = OUTAGES["/imu/data"]
    imu = {
        "publishing": max_gap(a - 1, b + 1) <= TIMER_S + 0.1,
        "covariance grows": growth_per_s(var_yaw, a, b) > 2 * growth_per_s(var_yaw, a - 2, a)
        and growth_per_s(var_vx, a, b) > 0,
        "recovers": bool(np.all(np.diff(t[inside(b + 2, b + 4)]) < 0.15)),
    }
    # Wheel encoder silent 10 s: forward speed rests on the IMU alone, its variance grows; back after.
    a, b = OUTAGES["/wheel/odometry"]
    before, late_in, after = (np.median(var_vx[inside(*w)]) for w in ((a - 3, a), (b - 2, b), (b + 2, b + 5)))
    wheel = {
        "publishing": max_gap(a, b) <= TIMER_S + 0.1,
        "covariance grows": late_in > 10 * before,
        "recovers": after < 2 * before,
    }
    # GPR silent 30 s (no trace, so no pair, gate decision or velocity): no GPR factor meanwhile,
    # fused again after; /odometry continues on IMU + wheel. (Its covariance is the wheel
    # encoder's here: the forward-speed variance is the same with and without GPR factors.)
    a, b = OUTAGES["/gpr/trace"]
    used = [watch.counter("gpr_used", x) for x in (a + 5, b, DURATION_S)]
    gpr = {
        "publishing": max_gap(a, b) <= TIMER_S + 0.1,
        "no GPR factor while silent": used[0] > 0 and used[1] == used[0],
        "fused again": used[2] > used[1],
    }
    last = watch.fusion[-1][1] if watch.fusion else {}
    print(f"resets {resets} (last: {last.get('last reset')}), keyframes {last.get('keyframes')}, by the timer "
          f"{last.get('keyframes_timer')}, over IMU gaps {last.get('keyframes_imu_gap')}, "
          f"imu_late {last.get('imu_late')}")
    print("longest /odometry gaps [s]: " + ", ".join(f"{k} {max_gap(*w):.3f}" for k, w in OUTAGES.items()))
    print(f"outages: imu {imu}, wheel {wheel} (variance of forward speed {before:.3g}, {late_in:.3g}, {after:.3g}), "
          f"gpr {gpr} (gpr_used {used})")
    for topic, checks in (("/imu/data", imu), ("/wheel/odometry", wheel), ("/gpr/trace", gpr)):
        a, b = OUTAGES[topic]
        trials.record("sensor outages", "gpr_fusion", f"{topic} silent {b - a:g} s: " + ", ".join(checks),
                      tried=1, survived=int(all(checks.values())))
    assert resets == 0, watch.fusion[-1]
    assert all(imu.values()) and all(wheel.values()) and all(gpr.values()), (imu, wheel, gpr)
