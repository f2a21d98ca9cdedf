"""gpr_sim: the synthetic CMU-GPR generator (sequences in exactly the CMU-GPR format + truth).

    from gpr_sim import SimConfig, simulate_to
    folder = simulate_to("data", SimConfig(site="nsh_b", seed=3, duration_s=180.0))
"""

from gpr_sim.config import SimConfig
from gpr_sim.sequence import Simulation, sequence_name, simulate, simulate_to, write_simulation
from gpr_sim.truth import Truth, load_truth, truth_path

__all__ = [
    "SimConfig",
    "Simulation",
    "Truth",
    "load_truth",
    "sequence_name",
    "simulate",
    "simulate_to",
    "truth_path",
    "write_simulation",
]
