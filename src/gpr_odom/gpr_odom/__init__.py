"""gpr_odom: GPR-OdomNet displacement regression and the GPR velocity observation."""
