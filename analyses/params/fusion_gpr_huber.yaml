# Validation experiment (README, "Fusion: what was decided on validation"): a Huber kernel (k = 1.345
# sigmas) on the GPR factors.
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_gpr_huber.yaml
gpr_fusion:
  ros__parameters:
    gpr_robust_kernel: huber
