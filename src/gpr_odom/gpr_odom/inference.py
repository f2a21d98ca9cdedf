"""`OdomEstimator`: windows in, distance and variance out. Used by the node and the offline pipeline.

Pure (numpy + torch, no ROS). The estimate is the network's unsigned distance between the two
window stamps, clipped at 0 (and stretched by the manifest's ``reading_stretch`` for the site where it
has one, `gpr_odom.velocity.ReadingStretch`), with the variance of the manifest's variance model for the
site (`gpr_odom.velocity.VarianceModel`); the direction comes from `gpr_odom.velocity`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from gpr_common.arrays import as_windows
from gpr_odom.errors import OdomInputError, WeightsError
from gpr_odom.model import GprOdomNet
from gpr_odom.velocity import ReadingStretch, VarianceModel
from gpr_odom.weights import load_weights


@dataclass(frozen=True)
class OdomEstimate:
    """Unsigned distance between the window stamps [m] and its variance [m^2]."""

    dist_m: float
    variance_m2: float


class OdomEstimator:
    """GPR-OdomNet in eval mode (batch norms folded into the convs), for one site (or the unknown
    site), on the CPU by default."""

    def __init__(
        self,
        model: GprOdomNet,
        variance: VarianceModel,
        *,
        site: str | None = None,
        model_id: str = "odom:untracked",
        device: str = "cpu",
        stretch: ReadingStretch | None = None,
    ) -> None:
        self.model = model.to(device).fused()
        self.device = device
        self.site = site or ""
        self._site_index = model.site_index(site)
        self.variance = variance
        self.stretch = stretch
        self.model_id = model_id

    @classmethod
    def from_file(
        cls, path: Path | str | None = None, *, site: str | None = None, num_threads: int | None = None,
        device: str = "cpu",
    ) -> OdomEstimator:
        """Load checked weights (default: the shipped ones). ``num_threads`` sets torch's intra-op threads."""
        if num_threads is not None:
            torch.set_num_threads(int(num_threads))
        loaded = load_weights(path, device=device)
        table = loaded.manifest["variance_model"]
        key = site if site and site in table else ""
        if key not in table:
            what = repr(key) if key else "the unknown site"
            raise WeightsError(f"{loaded.path}: manifest's variance_model has no entry for {what}")
        stretches = loaded.manifest.get("reading_stretch") or {}
        try:
            variance = VarianceModel.from_list(table[key])
            stretch = ReadingStretch.from_list(stretches[key]) if key in stretches else None
        except OdomInputError as exc:
            raise WeightsError(f"{loaded.path}: manifest's entry for {key!r}: {exc}") from None
        try:
            return cls(loaded.model, variance, site=site, model_id=f"odom:{loaded.sha256[:8]}", device=device,
                       stretch=stretch)
        except OdomInputError as exc:
            raise WeightsError(f"{loaded.path}: {exc}") from None

    @property
    def rows(self) -> int:
        return self.model.cfg.rows

    @property
    def window_traces(self) -> int:
        return self.model.cfg.window_traces

    def _check(self, name: str, x: np.ndarray, ndim: int) -> np.ndarray:
        return as_windows(name, x, ndim=ndim, shape=(self.rows, self.window_traces), error=OdomInputError)

    def estimate(self, prev: np.ndarray, curr: np.ndarray) -> OdomEstimate:
        """One pair: prev, curr ``(R, W)`` -> distance and variance."""
        p = self._check("prev", prev, 2)
        c = self._check("curr", curr, 2)
        dist = self._forward(p[None], c[None])[0]
        return OdomEstimate(float(dist), float(self.variance.variance_m2(dist)))

    def estimate_batch(
        self, prev: np.ndarray, curr: np.ndarray, *, batch_size: int = 256
    ) -> tuple[np.ndarray, np.ndarray]:
        """Many pairs: prev, curr ``(N, R, W)`` -> distances (N,) [m] and variances (N,) [m^2]."""
        p = self._check("prev", prev, 3)
        c = self._check("curr", curr, 3)
        if p.shape[0] != c.shape[0]:
            raise OdomInputError(f"prev has {p.shape[0]} windows, curr {c.shape[0]}")
        starts = range(0, p.shape[0], batch_size)
        out = [self._forward(p[i : i + batch_size], c[i : i + batch_size]) for i in starts]
        dist = np.concatenate(out) if out else np.zeros(0)
        return dist, np.asarray(self.variance.variance_m2(dist), dtype=np.float64)

    def _forward(self, prev: np.ndarray, curr: np.ndarray) -> np.ndarray:
        site = torch.full((prev.shape[0],), self._site_index, dtype=torch.long, device=self.device)
        with torch.inference_mode():
            p = torch.from_numpy(prev).to(self.device)
            d = self.model(p, torch.from_numpy(curr).to(self.device), site)
        dist = np.maximum(d.cpu().numpy().astype(np.float64), 0.0)
        return dist if self.stretch is None else self.stretch.apply(dist)
