# Validation experiment (README, "Fusion: what was decided on validation"): neither the slip detector nor the
# wheel's scale calibrated against the IMU, the graph that the README's older variant tables and oracle grids
# were measured with; add a variant's own lines to reproduce one of them.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_before_wheel_fixes.yaml
gpr_fusion:
  ros__parameters:
    wheel_slip_detection: false
    wheel_scale_from_imu: false
