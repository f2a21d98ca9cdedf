# Validation experiment (README, "A slip's onset, taken back out of the graph"): a slip's readings before the
# detector flags it stay in the graph (the graph before gpr_fusion.retraction).
#   gpr-loc evaluate --split val --no-model-based-reader --params analyses/params/fusion_slip_retract_off.yaml
gpr_fusion:
  ros__parameters:
    wheel_slip_retract: false
