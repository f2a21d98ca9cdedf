# Validation experiment (README, "Fusion: what was decided on validation"): the start-up gyro-bias
# prior with the old 5 mrad/s instead of the 0.5 mrad/s floor.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_gyro_prior_loose.yaml
gpr_fusion:
  ros__parameters:
    init_gyro_bias_sigma_radps: 0.005
