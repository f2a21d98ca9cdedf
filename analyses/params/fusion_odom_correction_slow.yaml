# Validation experiment (README, "Fusion: what was decided on validation"): the published pose closes on
# the estimate at half the shipped rates.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_odom_correction_slow.yaml
gpr_fusion:
  ros__parameters:
    odom_max_correction_mps: 0.05
    odom_max_correction_radps: 0.01
