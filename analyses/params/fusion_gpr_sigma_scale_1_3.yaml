# Validation experiment (README, "Fusion: what was decided on validation", what is left): the GPR speed
# sigma scaled by 1.3 (mean NEES 0.96 / 0.48 for continuous / intermittent, against 1.61 / 0.81 shipped).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_gpr_sigma_scale_1_3.yaml
gpr_fusion:
  ros__parameters:
    gpr_sigma_scale: 1.3
