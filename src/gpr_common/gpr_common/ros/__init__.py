"""The ROS 2 side of gpr_common: node base class, QoS profiles, conversions, the process runner."""
