"""gpr_saliency: HVS-Net, the three-branch saliency gate for B-scan pairs."""
