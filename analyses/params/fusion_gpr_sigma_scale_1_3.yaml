# Validation experiment (README, "Fusion: what was decided on validation", what is left): the GPR speed
# sigma scaled by 1.3, which brings the mean NEES of 1.61 to about 1.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_gpr_sigma_scale_1_3.yaml
gpr_fusion:
  ros__parameters:
    gpr_sigma_scale: 1.3
