"""`gpr-loc launch`: the whole node graph, one process per node, with one parameters file."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gpr_common.errors import ConfigError
from gpr_graph.graph import BY_NAME, GRAPH, default_params_file
from gpr_graph.launcher import Launcher, LaunchOptions, install_stop_handlers
from gpr_graph.params import launch_section, load_params_file, node_sections_yaml, render_params_yaml


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Start the gpr-loc node graph (" + ", ".join(s.name for s in GRAPH) + "), one process per "
        "node, and stop it cleanly on Ctrl-C / SIGTERM (SIGINT to every node, then SIGTERM, then SIGKILL)."
    )
    parser.add_argument("--params", type=Path, default=None, metavar="FILE",
                        help="ROS 2 parameters YAML, one section per node (default: the shipped gpr_loc.yaml); an "
                        "optional gpr_loc_launch section's remap table renames topics for every node")
    parser.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                        help="per-node log files go here (default: log/launch-<time>)")
    parser.add_argument("--nodes", nargs="+", choices=list(BY_NAME), default=None,
                        help="start only these nodes (default: all)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="nodes follow /clock (for bag replay)")
    parser.add_argument("--fail-fast", action="store_true",
                        help="stop the whole graph as soon as one node exits on its own (exit 1)")
    parser.add_argument("--respawn", action="store_true", help="restart a node that died, reporting each restart")
    parser.add_argument("--grace", type=float, default=5.0, metavar="S",
                        help="seconds between SIGINT and SIGTERM when stopping; a node still running then first gets "
                        "SIGUSR1 and writes its threads' stacks to its log (default 5)")
    parser.add_argument("--write-params", type=Path, default=None, metavar="FILE",
                        help="write the default parameters YAML (documented) to FILE and exit")


def main(args: argparse.Namespace) -> int:
    if args.write_params is not None:
        args.write_params.write_text(render_params_yaml())
        print(f"wrote {args.write_params}")
        return 0
    params = args.params or default_params_file()
    if not params.is_file():
        raise ConfigError(f"{params}: parameters file not found")
    load_params_file(params)  # fail before starting anything
    remap = launch_section(params)
    log_dir = args.log_dir or Path("log") / time.strftime("launch-%Y%m%d-%H%M%S")
    nodes = tuple(BY_NAME[n] for n in args.nodes) if args.nodes else GRAPH
    node_params = params.resolve()
    if remap:  # the nodes get the file without the launcher's section, which rcl would refuse
        log_dir.mkdir(parents=True, exist_ok=True)
        node_params = (log_dir / "node_params.yaml").resolve()
        node_params.write_text(node_sections_yaml(params))
    remaps = tuple(arg for a, b in remap.items() for arg in ("-r", f"{a}:={b}"))
    launcher = Launcher(LaunchOptions(params_file=node_params, log_dir=log_dir, nodes=nodes,
                                      use_sim_time=args.use_sim_time, fail_fast=args.fail_fast,
                                      respawn=args.respawn, grace_s=args.grace, extra_ros_args=remaps))
    install_stop_handlers(launcher)
    return launcher.run()
