"""The manifest of a training run, written beside the weights: what the network was trained on, with which
configurations, and how the run went. Both training commands build it here."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from gpr_common.config import Config


def training_manifest(
    *, label_config: Config, train_config: Config, seeds: Mapping[str, list[int]] | None,
    sequences: Iterable[str], validation_sequences: Iterable[str], metrics: Mapping[str, Any],
    history: list, **extra: Any,
) -> dict[str, Any]:
    """The manifest's common part after the network's own keys ``extra``.

    ``seeds``: the benchmark seeds per site it was generated from (None: folders given by hand); ``sequences``: the
    names trained on; ``validation_sequences``: the names held out whole (unseen: HVS-Net's held-out labels rely on
    GPR-OdomNet's being so).
    """
    return {
        **extra,
        "label_config": label_config.to_mapping(),
        "train_config": train_config.to_mapping(),
        "data": {
            "source": "benchmark train split" if seeds is not None else "folders",
            "seeds": dict(seeds) if seeds is not None else None,
            "sequences": list(sequences),
            "validation_sequences": list(validation_sequences),
        },
        "metrics": dict(metrics),
        "history": history,
    }
