"""`gpr-loc evaluate`: the paper's Tables I and II on the public test split or on given sequences.

    gpr-loc evaluate                                   # the benchmark's test split (generated if missing)
    gpr-loc evaluate --split val                       # its validation split: where choices are made
    gpr-loc evaluate FOLDER [FOLDER ...]               # CMU-GPR folders (generated or real), or folders of them
    gpr-loc evaluate FOLDER --online [--online-rate 2]  # and the same sequence through the node graph

Writes OUT/results.json (every number), OUT/report.md (Table I, Table II, the ordering, per
sequence), OUT/plots/*.png and OUT/trajectories/<sequence>/*.tum (ground truth, and each mode's
final and published trajectory aligned to it, for evo_ape or any other tool), and prints Table II.
With ``--online`` each evaluated sequence (or those matching ``--online-select``) is replayed
through the launched graph in each of ``--online-modes`` and its /odometry ATE is set beside the
offline one (``online`` in results.json).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from gpr_eval.config import GATE_VARIANTS, MODES
from gpr_eval.errors import ResultsError
from gpr_sim.benchmark import HELD_OUT_SPLITS

DEFAULT_DATA_DIR = Path("data/benchmark")
DEFAULT_OUT = Path("results/evaluation")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gpr_eval.config import EvalConfig

    d = EvalConfig()
    parser.description = (
        "Run the offline pipeline (preprocess, HVS-Net, GPR-OdomNet, fusion in the modes IMU+WE, continuous and "
        "intermittent) over the public test split or the given CMU-GPR sequence folders; write results.json, "
        "report.md (the paper's Table I and II layout) and plots."
    )
    parser.add_argument("sequences", nargs="*", type=Path, metavar="SEQUENCE_DIR",
                        help="CMU-GPR sequence folders or folders holding them (default: the benchmark's test split)")
    parser.add_argument("--split", choices=HELD_OUT_SPLITS, default="test",
                        help="the benchmark split evaluated when no folders are given: val, on which every choice "
                        "is made, or test, which is only reported (default test)")
    parser.add_argument("--per-site", type=int, default=None, metavar="N",
                        help="only the first N sequences of each site of the split (default: all; 3 gives the "
                        "validation or test split of the releases before it grew to 6 x 180 s per site)")
    parser.add_argument("--benchmark", type=Path, default=None, metavar="FILE",
                        help="benchmark definition whose split is evaluated (default: gpr_sim's)")
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA_DIR, metavar="DIR",
                        help="where the benchmark's sequences are, generated when missing "
                        f"(default {DEFAULT_DATA_DIR})")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                        help=f"output folder (default {DEFAULT_OUT})")
    parser.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES), help="fusion modes (default all)")
    parser.add_argument("--params", type=Path, default=None, metavar="FILE",
                        help="the graph's parameters YAML (node configs; default: the nodes' defaults)")
    parser.add_argument("--odom-weights", type=Path, default=None, metavar="FILE",
                        help="GPR-OdomNet weights (default: the shipped ones)")
    parser.add_argument("--saliency-weights-dir", type=Path, default=None, metavar="DIR",
                        help="folder of HVS-Net VARIANT.pt files (default: the shipped ones)")
    parser.add_argument("--gate", choices=GATE_VARIANTS, default=d.gate_variant,
                        help=f"gate of intermittent fusion (default {d.gate_variant})")
    parser.add_argument("--gpr-latency", type=float, default=d.gpr_latency_s, metavar="S",
                        help="modelled inference + transport latency of a GPR observation "
                        f"(default {d.gpr_latency_s:g} s)")
    parser.add_argument("--sweep", choices=("wheel",), default=None,
                        help="also run the sweep 'when GPR pays off': the modes' Weighted-ATE as the wheel's error "
                        "grows (radius error 0 to 6 %%, slip episodes 0 to 4 per minute; the benchmark split only; "
                        "about 4 fusion runs per sequence and setting)")
    parser.add_argument("--no-references", action="store_true",
                        help="do not run the ceilings: continuous fusion with exact GPR distances (oracle_gpr) and "
                        "IMU+WE with the wheel reading the true speed (imu_we_exact_wheel; generated sequences only)")
    parser.add_argument("--no-model-based-reader", action="store_true",
                        help="do not run the model-based reader (its Table I rows; the costliest stage of an "
                        "evaluation)")
    parser.add_argument("--final-trajectory", choices=("batch", "fixed_lag"), default=d.final_trajectory,
                        help="the trajectory Table II scores: the batch Levenberg-Marquardt solve of every factor of "
                        "the run, or the fixed-lag smoother's stitched history (default batch)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="sequences evaluated in parallel (default: 2, or 1 on a 1-core machine)")
    parser.add_argument("--online", action="store_true",
                        help="also replay the sequences through the launched node graph and compare the ATEs")
    parser.add_argument("--online-modes", nargs="+", choices=MODES, default=list(MODES),
                        help="modes of the online check (default all)")
    parser.add_argument("--online-rate", type=float, default=1.0, help="replay speed of the online check (default 1)")
    parser.add_argument("--online-select", nargs="+", default=None, metavar="TEXT",
                        help="online check only the sequences whose name contains one of these")
    parser.add_argument("--readme", type=Path, default=None, metavar="FILE",
                        help="also write the results into FILE's generated results block (the project README: "
                        "README.md) and copy one trajectory plot to docs/img/ beside it")
    parser.add_argument("--no-plots", action="store_true", help="write no plots")
    parser.set_defaults(readme_command="gpr-loc evaluate --readme README.md")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def split_entries(args: argparse.Namespace) -> list:
    """The benchmark split's sequences, the first `--per-site` of each site when given."""
    from gpr_sim.benchmark import load_benchmark

    entries = load_benchmark(args.benchmark).select(split=args.split)
    if args.per_site is None:
        return entries
    taken: dict[str, int] = {}
    out = []
    for entry in entries:
        taken[entry.site] = taken.get(entry.site, 0) + 1
        if taken[entry.site] <= args.per_site:
            out.append(entry)
    return out


def _benchmark_folders(args: argparse.Namespace) -> list[Path]:
    from gpr_sim.benchmark import ensure_folders

    return ensure_folders(split_entries(args), args.data_dir, say=lambda line: print(line, file=sys.stderr))


def _sweep(args: argparse.Namespace, folders: list[Path], config, paths) -> list[dict]:  # noqa: ANN001
    """The wheel sweep over the benchmark split's sequences (`gpr_eval.sweep`)."""
    from gpr_eval.sweep import sweep_job, sweep_table
    from gpr_training.jobs import run_jobs

    cfgs = [entry.config() for entry in split_entries(args)]
    rows = run_jobs(sweep_job, [(f, c, config, paths) for f, c in zip(folders, cfgs, strict=True)],
                    names=[f.name for f in folders], jobs=args.jobs, progress=not args.no_progress,
                    desc="wheel sweep")
    return sweep_table(rows)


def main(args: argparse.Namespace) -> int:
    from gpr_common.errors import ConfigError
    from gpr_eval import report
    from gpr_eval.batch import evaluate_folders, run_seconds
    from gpr_eval.config import EvalConfig
    from gpr_eval.pipeline import ModelPaths, PipelineConfig
    from gpr_eval.trajectories import write_sequence
    from gpr_sim.truth import truth_path
    from gpr_training.odom.dataset import find_sequence_folders

    if args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs}: must be at least 1")
    if args.sweep and args.sequences:
        raise ConfigError("--sweep: runs on a benchmark split (it regenerates each sequence's wheel), not on folders")
    if args.online_rate <= 0:
        raise ConfigError(f"--online-rate {args.online_rate}: must be positive")
    if args.per_site is not None and args.per_site < 1:
        raise ConfigError(f"--per-site {args.per_site}: must be at least 1")
    ev = EvalConfig(gate_variant=args.gate, gpr_latency_s=args.gpr_latency,
                    model_based_reader=not args.no_model_based_reader, final_trajectory=args.final_trajectory,
                    references=not args.no_references)
    config = PipelineConfig.from_params_file(args.params, ev) if args.params else PipelineConfig(eval=ev)
    paths = ModelPaths(odom=args.odom_weights, saliency_dir=args.saliency_weights_dir)
    if args.sequences:
        folders = find_sequence_folders(args.sequences)
        source = "folders: " + ", ".join(str(p) for p in args.sequences)
    else:
        folders = _benchmark_folders(args)
        split = {"val": "validation", "test": "test"}[args.split]
        source = f"the public {split} split of " + (str(args.benchmark) if args.benchmark else "gpr_sim's benchmark")
    have_odom, have_gates = paths.available()
    if not have_odom or args.gate not in have_gates:
        missing = [] if have_odom else [str(paths.odom_path())]
        missing += [] if args.gate in have_gates else [str(paths.gate_path(args.gate))]
        print(f"note: no weights at {', '.join(missing)}: the modes that need them are skipped", file=sys.stderr)
    plot_dir = None if args.no_plots else args.out / "plots"
    modes = tuple(m for m in MODES if m in args.modes)
    t0 = time.perf_counter()
    results = evaluate_folders(folders, config, paths, modes=config.modes(modes), jobs=args.jobs, plot_dir=plot_dir,
                               progress=not args.no_progress)
    wall_s = time.perf_counter() - t0
    data_s, cpu_s, stages = run_seconds(results)
    timing = {"wall_s": round(wall_s, 3), "data_s": round(data_s, 3), "jobs": args.jobs,
              "real_time_factor": round(data_s / wall_s, 2) if wall_s > 0 else None,
              "cpu_s": round(cpu_s, 3), "real_time_factor_per_core": round(data_s / cpu_s, 2) if cpu_s > 0 else None,
              "stage_wall_s": {k: round(v, 3) for k, v in stages.items()}}
    data = {"source": source, "sequences": [r.name for r in results],
            "synthetic": all(truth_path(Path(r.folder)).is_file() for r in results)}
    cfg_doc = {"gpr_eval": config.eval.to_mapping(), "gpr_fusion": config.fusion.to_mapping(),
               "gpr_odom": config.odom.to_mapping(), "gpr_saliency": config.saliency.to_mapping(),
               "gpr_preproc_overrides": dict(config.preproc_overrides)}
    doc = report.build_results(results, config=cfg_doc, data=data, timing=timing)
    if args.sweep:
        doc["sweep"] = _sweep(args, folders, config, paths)
    if plot_dir is not None:
        from gpr_eval.plots import plot_reading, plot_weighted_ate

        plot_weighted_ate(doc["weighted_ate_m"], plot_dir)
        if doc.get("sweep"):
            from gpr_eval.plots import plot_sweep

            plot_sweep(doc["sweep"], plot_dir)
        plot_reading(results, plot_dir, gate_variant=config.eval.gate_variant)
        doc["plots"] = sorted(str(p.relative_to(args.out)) for p in plot_dir.glob("*.png"))
    for r in results:
        write_sequence(args.out, r)
    json_path, md_path = report.write_results(doc, args.out)  # the offline numbers are safe before the graph runs
    failed = 0
    if args.online:
        doc["online"] = _online(args, results, config, paths)
        failed = sum(1 for o in doc["online"] if o.get("error"))
        report.write_results(doc, args.out)
    if args.readme is not None:
        print(f"updated the results in {write_readme(args.readme, doc, args.out, command=args.readme_command)}")
    ours = ("synthetic " + ("validation" if args.split == "val" else "test") + " split") if not args.sequences else (
        "the given sequences")
    print(f"\nTable II: Weighted-ATE [m] (ours: {ours}; paper: real CMU-GPR)\n")
    print(report.table_two_markdown(doc))
    print()
    for paragraph in report.ordering_paragraphs(doc):
        print(paragraph.replace("**", ""))
    if doc.get("online"):
        print("\nonline vs offline ATE (published trajectory):")
        for o in doc["online"]:
            if o.get("error"):
                print(f"  {o['sequence']} {o['mode']:<12} failed: {o['error']}")
                continue
            diff = o["relative_difference"]
            print(f"  {o['sequence']} {o['mode']:<12} online {report._f(o['ate_m_online'])} m, offline "
                  f"{report._f(o['ate_m_offline'])} m ({'n/a' if diff is None else f'{100 * diff:+.1f} %'})")
    print(f"\n{len(results)} sequences, {data_s:.0f} s of data in {wall_s:.1f} s ({timing['real_time_factor']}x real "
          f"time, {args.jobs} worker(s); {cpu_s:.1f} CPU s in the workers: {timing['real_time_factor_per_core']}x "
          "per core)")
    print(f"results: {json_path}\nreport:  {md_path}" + (f"\nplots:   {plot_dir}" if plot_dir else ""))
    if failed:
        print(f"gpr-loc evaluate: {failed} online run(s) failed (see results.json: online[].error)", file=sys.stderr)
    return 1 if failed else 0


README_BEGIN = "<!-- results:begin (generated by `make demo`; do not edit) -->"
README_END = "<!-- results:end -->"
README_IMAGE = Path("docs/img/trajectory.png")


def write_readme(readme: Path, doc: dict, out_dir: Path, *, command: str) -> Path:
    """Replace the README's results block with `gpr_eval.report.readme_markdown` of `doc`; the
    trajectory plot of the online-checked sequence (else the first) goes to docs/img/trajectory.png."""
    import shutil

    from gpr_eval import report
    from gpr_loc.docs import replace_block

    if not readme.is_file():
        raise ResultsError(f"{readme}: no such README")
    chosen = [o["sequence"] for o in doc.get("online", [])] + list(doc["data"]["sequences"])
    plot = out_dir / "plots" / f"trajectory_{chosen[0]}.png" if chosen else None
    image = None
    if plot is not None and plot.is_file():
        target = readme.parent / README_IMAGE
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(plot, target)
        image = README_IMAGE.as_posix()
    body = report.readme_markdown(doc, command=command, image=image)
    try:
        text = replace_block(readme.read_text(), README_BEGIN, README_END, f"{README_BEGIN}\n\n{body}\n{README_END}")
    except ValueError:
        raise ResultsError(f"{readme}: no results block (the lines {README_BEGIN!r} ... {README_END!r})") from None
    readme.write_text(text)
    return readme


def _online(args: argparse.Namespace, results, config, paths) -> list[dict]:  # noqa: ANN001
    from gpr_eval.online_check import online_check

    chosen = [r for r in results if args.online_select is None or any(s in r.name for s in args.online_select)]
    modes = tuple(m for m in MODES if m in args.online_modes and m in args.modes)
    entries: list[dict] = []
    for r in chosen:
        entries += online_check(r, config, paths, work_dir=args.out / "online", modes=modes, rate=args.online_rate,
                                log=lambda line: print(line, file=sys.stderr))
    return entries
