# Validation experiment (README, "Fusion: what was decided on validation"): the wheel's speed scale
# calibrated against the GPR speeds, as before this default was turned off.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_wheel_scale_on.yaml
gpr_fusion:
  ros__parameters:
    wheel_scale_state: true
