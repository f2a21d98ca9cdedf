"""QoS profiles used across the graph.

Sensor inputs are best-effort with a history deep enough for 200 Hz bursts (REP-2003 sensor-data
style); everything the graph produces is reliable.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Subscriptions to sensor streams (/gpr/trace, /imu/data, /wheel/odometry): 10 s of IMU at 200 Hz, so a
#: 1 s burst at 10x the rate waits in the queue instead of being lost (docs/DESIGN.md, section 4.9).
SENSOR_QOS = QoSProfile(depth=2000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)

#: Outputs of the graph (/odometry, /diagnostics): reliable, volatile (what a default subscriber asks for).
RELIABLE_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)

#: Links between the graph's own nodes (/gpr/bscan_pair, /gpr/saliency, /gpr/velocity), on both ends:
#: transient-local, so what a node publishes before its peer has been discovered (0.1-3 s) still arrives.
LINK_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
