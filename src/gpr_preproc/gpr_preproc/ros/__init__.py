"""ROS 2 adapter of gpr_preproc."""
