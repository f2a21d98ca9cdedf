"""The bookkeeping of a training run, shared by GPR-OdomNet's and HVS-Net's trainers.

Each epoch's figures go to the history, a JSON-lines log and the progress bar; the best epoch's
weights (lowest validation score) are kept and restored at the end; the run stops early after
`patience` epochs without improvement, or when the time budget is spent.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm


class EpochRun:
    """Use as ``with EpochRun(model, ...) as run:``; call `end_epoch` once per epoch, stop when it says so."""

    def __init__(
        self,
        model: torch.nn.Module,
        *,
        epochs: int,
        patience: int,
        time_budget_s: float,
        log_path: Path | None = None,
        on_epoch: Callable[[dict[str, float]], None] | None = None,
        progress: bool = True,
        desc: str = "train",
    ) -> None:
        self.model, self.patience, self.time_budget_s, self.on_epoch = model, patience, time_budget_s, on_epoch
        self.history: list[dict[str, float]] = []
        self.best_score, self.best_epoch = math.inf, -1
        self._best_state: dict[str, torch.Tensor] | None = None
        self.stop_reason = "epochs"
        self.t_start = time.monotonic()
        if log_path is not None:
            Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log_path, "w") if log_path is not None else None  # noqa: SIM115 - closed in __exit__
        self._bar = tqdm(total=epochs, desc=desc, unit="epoch", disable=not progress)

    @property
    def elapsed_s(self) -> float:
        return time.monotonic() - self.t_start

    def over_budget(self) -> bool:
        return self.elapsed_s > self.time_budget_s

    def end_epoch(self, row: dict[str, float], score: float, postfix: Callable[[], dict[str, str]]) -> bool:
        """Record one epoch (``score``: lower is better); True when the run should stop."""
        self.history.append(row)
        if self._log is not None:
            self._log.write(json.dumps(row) + "\n")
            self._log.flush()
        if self.on_epoch is not None:
            self.on_epoch(row)
        epoch = len(self.history)
        if score < self.best_score:
            self.best_score, self.best_epoch = score, epoch
            self._best_state = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
        self._bar.set_postfix(**postfix())
        self._bar.update(1)
        if epoch - self.best_epoch >= self.patience:
            self.stop_reason = "early stopping"
            return True
        if self.over_budget():
            self.stop_reason = "time budget"
            return True
        return False

    def __enter__(self) -> EpochRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.close()
        if self._log is not None:
            self._log.close()
        if self._best_state is not None:
            self.model.load_state_dict(self._best_state)
        self.model.eval()

    def summary(self) -> dict[str, Any]:
        """best_epoch, epochs_run, stop_reason and train_time_s, for the manifest's metrics."""
        return {"best_epoch": self.best_epoch, "epochs_run": len(self.history), "stop_reason": self.stop_reason,
                "train_time_s": round(self.elapsed_s, 1)}
