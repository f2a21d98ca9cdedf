# Validation experiment (docs/DESIGN.md, sections 2.11 and 4.9): each keyframe's /odometry is its solved estimate,
# published after the smoother's update, as before odom_publish_before_solve (the default publishes the IMU's
# prediction first and solves after).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_publish_after_solve.yaml
gpr_fusion:
  ros__parameters:
    odom_publish_before_solve: false
