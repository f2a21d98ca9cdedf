# Validation experiment (README, "Fusion: what was decided on validation"): no slip detection, the wheel's
# readings all go into the graph (the graph before gpr_fusion.slips).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_slips_off.yaml
gpr_fusion:
  ros__parameters:
    wheel_slip_detection: false
