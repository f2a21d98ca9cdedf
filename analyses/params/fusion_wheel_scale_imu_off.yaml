# Validation experiment (README, "The wheel's scale, calibrated against the IMU"): the wheel taken as read, its
# scale not calibrated against the IMU (the graph before gpr_fusion.speed_changes), and a slip's onset left in
# the graph as it was then (the graph before gpr_fusion.retraction).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_wheel_scale_imu_off.yaml
gpr_fusion:
  ros__parameters:
    wheel_scale_from_imu: false
    wheel_slip_retract: false
