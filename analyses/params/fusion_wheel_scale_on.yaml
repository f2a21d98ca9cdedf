# Validation experiment (README, "What any reader of a pair could gain"): the wheel's speed scale
# calibrated against the GPR speeds; off by default, as it makes some sequences worse.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_wheel_scale_on.yaml
gpr_fusion:
  ros__parameters:
    wheel_scale_state: true
