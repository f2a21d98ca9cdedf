"""ROS adapters of gpr_eval (rclpy): the benchmark's probe node."""
