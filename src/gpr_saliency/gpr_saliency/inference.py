"""`SaliencyGate`: windows in, score + decision + threshold + model id out.

Pure (numpy + torch, no ROS); the node and the offline pipeline both use it. The score is
HVS-Net's probability of "salient", ``sigmoid(logit)``; a pair is salient when the score is
at or above the threshold (the manifest's, chosen on validation pairs, unless overridden).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from gpr_common.arrays import as_windows
from gpr_saliency.errors import SaliencyInputError
from gpr_saliency.model import HvsNet
from gpr_saliency.weights import load_weights


@dataclass(frozen=True)
class GateDecision:
    """HVS-Net's decision on one pair."""

    score: float
    salient: bool
    threshold: float
    model_id: str


class SaliencyGate:
    """HVS-Net (any variant) in eval mode with its decision threshold, on the CPU by default."""

    def __init__(
        self, model: HvsNet, *, threshold: float, model_id: str = "hvs:untracked", device: str = "cpu"
    ) -> None:
        if not 0.0 <= threshold <= 1.0:
            raise SaliencyInputError(f"SaliencyGate: threshold must be in [0, 1], got {threshold}")
        self.model = model.to(device).eval()
        self.device = device
        self.threshold = float(threshold)
        self.model_id = model_id

    @classmethod
    def from_file(
        cls,
        path: Path | str | None = None,
        *,
        variant: str = "hvs",
        threshold: float | None = None,
        num_threads: int | None = None,
        device: str = "cpu",
    ) -> SaliencyGate:
        """Load checked weights (default: the shipped ones of ``variant``).

        ``threshold`` None (or negative, the node's "-1") takes the manifest's decision threshold;
        ``num_threads`` sets torch's intra-op threads.
        """
        if num_threads is not None:
            torch.set_num_threads(int(num_threads))
        loaded = load_weights(path, variant=variant, device=device)
        t = loaded.decision_threshold if threshold is None or threshold < 0 else float(threshold)
        return cls(loaded.model, threshold=t, model_id=loaded.model_id, device=device)

    @property
    def variant(self) -> str:
        return self.model.variant

    @property
    def rows(self) -> int:
        return self.model.cfg.rows

    @property
    def window_traces(self) -> int:
        return self.model.cfg.window_traces

    def check(self, name: str, x: np.ndarray, ndim: int) -> np.ndarray:
        """``x`` as contiguous float32 of shape ``(R, W)`` (ndim 2) or ``(N, R, W)`` (ndim 3), or
        SaliencyInputError naming the problem."""
        return as_windows(name, x, ndim=ndim, shape=(self.rows, self.window_traces), error=SaliencyInputError)

    def decide(self, prev: np.ndarray, curr: np.ndarray) -> GateDecision:
        """One pair: prev, curr ``(R, W)`` -> the decision."""
        p = self.check("prev", prev, 2)
        c = self.check("curr", curr, 2)
        score = float(self._forward(p[None], c[None])[0])
        return GateDecision(
            score=score, salient=score >= self.threshold, threshold=self.threshold, model_id=self.model_id
        )

    def scores(self, prev: np.ndarray, curr: np.ndarray, *, batch_size: int = 256) -> np.ndarray:
        """Many pairs: prev, curr ``(N, R, W)`` -> scores (N,) in [0, 1]."""
        p = self.check("prev", prev, 3)
        c = self.check("curr", curr, 3)
        if p.shape[0] != c.shape[0]:
            raise SaliencyInputError(f"prev has {p.shape[0]} windows, curr {c.shape[0]}")
        out = [
            self._forward(p[i : i + batch_size], c[i : i + batch_size])
            for i in range(0, p.shape[0], batch_size)
        ]
        return np.concatenate(out) if out else np.zeros(0)

    def decide_batch(
        self, prev: np.ndarray, curr: np.ndarray, *, batch_size: int = 256
    ) -> tuple[np.ndarray, np.ndarray]:
        """Many pairs: scores (N,) and decisions (N,) bool."""
        s = self.scores(prev, curr, batch_size=batch_size)
        return s, s >= self.threshold

    def _forward(self, prev: np.ndarray, curr: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            logit = self.model(torch.from_numpy(prev).to(self.device), torch.from_numpy(curr).to(self.device))
        return torch.sigmoid(logit.float()).cpu().numpy().astype(np.float64)
