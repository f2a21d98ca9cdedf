"""When GPR pays off: the modes' Weighted-ATE as the wheel encoder gets worse (`gpr-loc evaluate --sweep wheel`).

Each generated sequence is prepared once (preprocessing, both networks); then, per setting of the wheel's
error (radius error, slip episodes per minute: `WHEEL_SETTINGS`), its wheel is generated again with those
settings (`gpr_sim.sequence.wheel_for`: the wheel has its own random stream, so the radar, IMU and total
station data stay the same) and the sweep's modes are fused. The radius error's sign is the sequence's own
draw; its magnitude is the setting's. Generated sequences only (the generator's config of each is needed).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bag_convert.wheel import forward_speed
from gpr_eval.pipeline import ModelPaths, PipelineConfig, evaluate_prepared, prepare_sequence

WHEEL_SETTINGS = ((0.0, 0.0), (0.015, 1.0), (0.03, 2.0), (0.045, 3.0), (0.06, 4.0))
"""(radius error, slip episodes per minute) from a perfect wheel to a bad one; the generator's default is a radius
error of 1-4 % and 1.5 slips per minute."""
SWEEP_MODES = ("imu_we", "continuous", "intermittent", "oracle_gpr")


def sweep_job(
    folder: Path, sim_cfg: Any, config: PipelineConfig, paths: ModelPaths,  # gpr_sim.SimConfig
    settings: Sequence[tuple[float, float]] = WHEEL_SETTINGS,
) -> list[dict[str, Any]]:
    """One sequence through every wheel setting: per setting ``radius_error``, ``slips_per_min``, ``site``,
    ``length_m`` and ``ate_m`` (mode -> m, the final trajectory)."""
    from gpr_sim.sequence import wheel_for

    prepared = prepare_sequence(folder, config, paths)
    out = []
    for radius_error, slips in settings:
        wheel = wheel_for(sim_cfg.replace(wheel_scale_error_min=radius_error, wheel_scale_error_max=radius_error,
                                          wheel_slips_per_min=slips)).table
        v, var = forward_speed(wheel.t_ns, wheel.dist_m)
        streams = dataclasses.replace(prepared.streams, wheel_t_ns=wheel.t_ns, wheel_v_mps=v, wheel_var_m2ps2=var)
        result = evaluate_prepared(dataclasses.replace(prepared, streams=streams), config, modes=SWEEP_MODES)
        out.append({"radius_error": radius_error, "slips_per_min": slips, "site": prepared.site,
                    "length_m": prepared.length_m,
                    "ate_m": {m: result.modes[m].ate.ate_m if m in result.modes else None for m in SWEEP_MODES}})
    return out


def sweep_table(rows: Sequence[Sequence[Mapping[str, Any]]]) -> list[dict[str, Any]]:
    """The sweep over all sequences (one list of `sweep_job` rows per sequence): per setting ``radius_error``,
    ``slips_per_min`` and ``weighted_ate_m`` (per site and overall, mode -> m; eq. 7)."""
    from gpr_eval.ate import weighted_ate

    out = []
    for i in range(len(rows[0]) if rows else 0):
        at = [seq[i] for seq in rows]
        groups = sorted({r["site"] for r in at}) + ["overall"]
        table = {}
        for g in groups:
            sel = [r for r in at if g in ("overall", r["site"])]
            table[g] = {m: None if any(r["ate_m"][m] is None for r in sel) else
                        round(weighted_ate([r["ate_m"][m] for r in sel], [r["length_m"] for r in sel]), 4)
                        for m in SWEEP_MODES}
        out.append({"radius_error": at[0]["radius_error"], "slips_per_min": at[0]["slips_per_min"],
                    "weighted_ate_m": table})
    return out
