"""gpr-loc's offline training layer: the labelled pair datasets, the training runs of GPR-OdomNet and HVS-Net,
the computed saliency labels, the odometry and classifier metrics, and `jobs.run_jobs`, the worker-process
runner the evaluation shares.

Nothing a node runs lives here: the runtime packages (`gpr_odom`, `gpr_saliency`) load the weights this layer
writes and never import it.
"""
