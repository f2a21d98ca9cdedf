"""A polled subscription is left to the node until its group is armed; armed, the executor runs it."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros


def test_an_unarmed_group_is_never_run_its_messages_wait_to_be_taken_and_armed_the_executor_runs_it(probe):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Int32

    from gpr_common.ros.polling import PolledGroup, take_waiting

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    group = PolledGroup()
    called: list[int] = []
    sub = probe.node.create_subscription(Int32, "/polling_test", lambda m: called.append(m.data), qos,
                                         callback_group=group)
    pub = probe.node.create_publisher(Int32, "/polling_test", qos)
    assert probe.spin_until(lambda: pub.get_subscription_count() == 1, 5.0)

    for i in range(3):
        pub.publish(Int32(data=i))
    time.sleep(0.2)
    probe.spin_for(0.3)
    assert called == []  # not armed: the executor neither woke for them nor ran the callback
    assert [m.data for m in take_waiting(sub, [])] == [0, 1, 2]
    assert take_waiting(sub, []) == []

    group.armed = True
    pub.publish(Int32(data=3))
    assert probe.spin_until(lambda: called == [3], 5.0)
    group.armed = False
    pub.publish(Int32(data=4))
    probe.spin_for(0.3)
    assert called == [3]
    assert [m.data for m in take_waiting(sub, [])] == [4]
