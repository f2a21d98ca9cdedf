# Validation experiment (README, "Fusion: what was decided on validation"): the published pose is the
# smoother's newest estimate as is, jumps included (no REP-105 continuity).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_odom_jumps.yaml
gpr_fusion:
  ros__parameters:
    odom_max_correction_mps: 0.0
    odom_max_correction_radps: 0.0
