"""GPR-OdomNet weights on disk: ``NAME.pt`` (a plain state dict) and ``NAME.json`` (its manifest).

The manifest records what made the weights and what they need: the model config, the
preprocessing and label configs, the training config, the data (sequence names, seeds), the
metrics, the variance model, the git commit, and the sha256 of the ``.pt`` file. Loading and its
checks are `gpr_common.weights`'; every failure is one `WeightsError` line that names the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpr_common import weights as common
from gpr_common.weights import git_commit, manifest_path, sha256_file
from gpr_odom.config import ModelConfig
from gpr_odom.errors import WeightsError
from gpr_odom.model import GprOdomNet

FORMAT = "gpr_odom.weights/1"
REQUIRED_KEYS = ("format", "model_config", "weights_file", "weights_sha256", "variance_model")
WEIGHTS = common.WeightsFormat(FORMAT, "GprOdomNet", REQUIRED_KEYS, WeightsError)

__all__ = ["FORMAT", "LoadedWeights", "git_commit", "load_weights", "manifest_path", "read_manifest",
           "save_weights", "sha256_file", "shipped_weights_path"]


def shipped_weights_path() -> Path:
    """The weights the project ships (trained by `gpr-loc train odom`)."""
    return Path(__file__).resolve().parent / "weights" / "odomnet.pt"


def save_weights(path: Path | str, model: GprOdomNet, manifest: dict[str, Any]) -> Path:
    """Write ``path`` (the state dict) and its manifest; returns the manifest's path.

    ``manifest`` holds the caller's entries (configs, data, metrics, ``variance_model``); the
    format, model config, file name, sha256, commit, torch version and creation time are added.
    """
    doc = dict(manifest)
    doc.setdefault("variance_model", {"": [1e-4, 0.1]})
    return common.save_state(path, model, doc, WEIGHTS)


@dataclass(frozen=True, eq=False)
class LoadedWeights:
    """A checked weights file: the model (eval mode) and its manifest."""

    path: Path
    model: GprOdomNet
    manifest: dict[str, Any]

    @property
    def sha256(self) -> str:
        return str(self.manifest["weights_sha256"])


def read_manifest(path: Path | str) -> dict[str, Any]:
    """The manifest of the weights file ``path``, checked for the required keys."""
    return common.read_manifest(path, WEIGHTS)


def load_weights(path: Path | str | None = None, *, device: str = "cpu") -> LoadedWeights:
    """Load and check a weights file (default: the shipped one); WeightsError names what is wrong."""
    path = Path(path) if path else shipped_weights_path()
    # manifests from before row whitening and the mirror average describe models without them (a model's site
    # scales and variance model are calibrated on the readings it was trained to give)
    model, doc = common.load_state(path, WEIGHTS, config_cls=ModelConfig, build=GprOdomNet, device=device,
                                   absent={"whiten_rows": False, "architecture": "paper", "mirror_average": False})
    return LoadedWeights(path=path, model=model, manifest=doc)
