"""No data lost: at 5x replay every message reaches every subscriber, and the recorder keeps all /odometry.

The run is `gpr-loc bench`'s online measurement (the launched graph, the recorder, the replayer
and the bench probe): for each topic and receiving node, the node's "received" counter against
what its publisher sent (the replayer's count, or the publishing node's "published" counter);
then the /odometry messages in the recorded bag against what the fusion node says, at shutdown,
it published.
"""

from __future__ import annotations

import re

import pytest

from bag_convert.convert import convert_sequence
from gpr_sim import SimConfig, simulate_to

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RATE = 5.0
DURATION_S = 30.0


def test_at_5x_every_subscriber_receives_every_message_and_the_recorder_keeps_every_odometry(tmp_path, trials):
    from rosbags.highlevel import AnyReader

    from gpr_eval.bench import online_benchmark
    from gpr_graph.online import RECORD

    seq = simulate_to(tmp_path / "data", SimConfig(site="nsh_h", seed=905, duration_s=DURATION_S))
    bag = tmp_path / "bag"
    convert_sequence(seq, bag, progress=False)
    res = online_benchmark(bag, None, tmp_path / "online", rate=RATE, duration_s=DURATION_S)
    delivery = res["delivery"]
    assert set(delivery) >= {"/imu/data -> gpr_fusion", "/wheel/odometry -> gpr_fusion", "/gpr/trace -> gpr_preproc",
                             "/gpr/velocity -> gpr_fusion"}, delivery
    for link, d in sorted(delivery.items()):
        topic, node = link.split(" -> ")
        trials.record("no data lost", node, f"{topic} at {RATE:g}x: every message received ({d['received']} of "
                      f"{d['sent']})", tried=1, survived=int(d["dropped"] == 0))
    assert "/odometry" in RECORD
    with AnyReader([tmp_path / "online" / "recorded"]) as reader:
        recorded = sum(c.msgcount for c in reader.connections if c.topic == "/odometry")
    final = re.findall(r"final counters: .*?published /odometry (\d+)",
                       (tmp_path / "online" / "logs" / "gpr_fusion.log").read_text())
    assert final, "the fusion node logged no final counters"
    published = int(final[-1])
    trials.record("no data lost", "recorder", f"/odometry at {RATE:g}x: every message recorded ({recorded} of "
                  f"{published})", tried=1, survived=int(recorded == published))
    print(f"delivery at {RATE:g}x: {delivery}; /odometry published {published}, recorded {recorded}; latency p50 "
          f"{res['latency_p50_ms']} ms, p99 {res['latency_p99_ms']} ms")
    assert all(d["dropped"] == 0 for d in delivery.values()), delivery
    assert published > 200 and recorded == published
