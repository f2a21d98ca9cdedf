"""HVS-Net weights on disk: ``VARIANT.pt`` (a plain state dict) and ``VARIANT.json`` (its manifest).

The same layout as GPR-OdomNet's weights (both built on `gpr_common.weights`):
the manifest records the model config, the label rule and where the labels came from, the
training config, the data, the metrics, the decision threshold chosen on validation pairs, the
git commit and the sha256 of the ``.pt`` file. Loading checks the manifest, the checksum, then
reads the tensors with ``torch.load(..., weights_only=True)`` and checks they fit the model
config. Every failure is one `SaliencyWeightsError` line that names the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpr_common import weights as common
from gpr_common.weights import manifest_path, sha256_file
from gpr_saliency.config import VARIANTS, HvsModelConfig
from gpr_saliency.errors import SaliencyWeightsError
from gpr_saliency.model import HvsNet

FORMAT = "gpr_saliency.weights/1"
REQUIRED_KEYS = ("format", "model_config", "weights_file", "weights_sha256", "decision_threshold")
WEIGHTS = common.WeightsFormat(FORMAT, "HvsNet", REQUIRED_KEYS, SaliencyWeightsError)

__all__ = [
    "FORMAT",
    "LoadedWeights",
    "load_weights",
    "manifest_path",
    "read_manifest",
    "save_weights",
    "sha256_file",
    "shipped_weights_path",
]


def shipped_weights_path(variant: str = "hvs") -> Path:
    """The weights the project ships for a variant (trained by `gpr-loc train saliency`)."""
    if variant not in VARIANTS:
        raise SaliencyWeightsError(f"unknown HVS-Net variant {variant!r} (known: {', '.join(VARIANTS)})")
    return Path(__file__).resolve().parent / "weights" / f"{variant}.pt"


def save_weights(path: Path | str, model: HvsNet, manifest: dict[str, Any]) -> Path:
    """Write ``path`` (the state dict) and its manifest; returns the manifest's path.

    ``manifest`` holds the caller's entries and must have ``decision_threshold`` (in [0, 1]);
    the format, model, variant, model config, file name, sha256, commit, torch version and time
    are added.
    """
    threshold = manifest.get("decision_threshold")
    if not isinstance(threshold, float) or not 0.0 <= threshold <= 1.0:
        raise SaliencyWeightsError(f"{path}: decision_threshold must be a float in [0, 1], got {threshold!r}")
    return common.save_state(path, model, {**manifest, "variant": model.variant}, WEIGHTS)


@dataclass(frozen=True, eq=False)
class LoadedWeights:
    """A checked weights file: the model (eval mode) and its manifest."""

    path: Path
    model: HvsNet
    manifest: dict[str, Any]

    @property
    def sha256(self) -> str:
        return str(self.manifest["weights_sha256"])

    @property
    def decision_threshold(self) -> float:
        return float(self.manifest["decision_threshold"])

    @property
    def model_id(self) -> str:
        """``variant:sha256-prefix``, the id every decision carries."""
        return f"{self.model.variant}:{self.sha256[:8]}"


def read_manifest(path: Path | str) -> dict[str, Any]:
    """The manifest of the weights file ``path``, checked for the required keys and the threshold."""
    doc = common.read_manifest(path, WEIGHTS)
    _check_threshold(path, doc)
    return doc


def _check_threshold(path: Path | str, doc: dict[str, Any]) -> None:
    t = doc["decision_threshold"]
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or not 0.0 <= t <= 1.0:
        raise SaliencyWeightsError(
            f"{manifest_path(path)}: decision_threshold must be a number in [0, 1], got {t!r}"
        )


def load_weights(
    path: Path | str | None = None, *, variant: str = "hvs", device: str = "cpu"
) -> LoadedWeights:
    """Load and check a weights file (default: the shipped one of ``variant``).

    SaliencyWeightsError names what is wrong, also when the file holds another variant than asked.
    """
    path = Path(path) if path else shipped_weights_path(variant)

    def check(path: Path, doc: dict[str, Any], cfg: HvsModelConfig) -> None:
        _check_threshold(path, doc)
        if cfg.variant != variant:
            raise SaliencyWeightsError(f"{path}: holds HVS-Net variant {cfg.variant!r}, but {variant!r} was asked for")

    # manifests from before row whitening describe models without it
    model, doc = common.load_state(path, WEIGHTS, config_cls=HvsModelConfig, build=HvsNet, device=device,
                                   check=check, absent={"whiten_rows": False})
    return LoadedWeights(path=path, model=model, manifest=doc)
