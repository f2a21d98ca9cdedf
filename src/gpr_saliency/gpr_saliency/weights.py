"""HVS-Net weights on disk: ``VARIANT.pt`` (a plain state dict) and ``VARIANT.json`` (its manifest).

The same layout as GPR-OdomNet's weights (`gpr_odom.weights`, whose file helpers this reuses):
the manifest records the model config, the label rule and where the labels came from, the
training config, the data, the metrics, the decision threshold chosen on validation pairs, the
git commit and the sha256 of the ``.pt`` file. Loading checks the manifest, the checksum, then
reads the tensors with ``torch.load(..., weights_only=True)`` and checks they fit the model
config. Every failure is one `SaliencyWeightsError` line that names the file.
"""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from gpr_common.errors import ConfigError
from gpr_odom.weights import git_commit, manifest_path, sha256_file
from gpr_saliency.config import VARIANTS, HvsModelConfig
from gpr_saliency.errors import SaliencyWeightsError
from gpr_saliency.model import HvsNet

FORMAT = "gpr_saliency.weights/1"
REQUIRED_KEYS = ("format", "model_config", "weights_file", "weights_sha256", "decision_threshold")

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
    this adds format, model, variant, model config, file name, sha256, commit, torch version, time.
    """
    threshold = manifest.get("decision_threshold")
    if not isinstance(threshold, float) or not 0.0 <= threshold <= 1.0:
        raise SaliencyWeightsError(f"{path}: decision_threshold must be a float in [0, 1], got {threshold!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    torch.save(state, path)
    doc = dict(manifest)
    doc.update(
        format=FORMAT,
        model="HvsNet",
        variant=model.variant,
        model_config=model.cfg.to_mapping(),
        weights_file=path.name,
        weights_sha256=sha256_file(path),
        git_commit=doc.get("git_commit") or git_commit(),
        torch_version=torch.__version__,
        created_utc=datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat(),
    )
    out = manifest_path(path)
    out.write_text(json.dumps(doc, indent=2, sort_keys=True, default=_json_default) + "\n")
    return out


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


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
    """The manifest of the weights file ``path``, checked for the required keys."""
    mpath = manifest_path(path)
    if not mpath.is_file():
        raise SaliencyWeightsError(
            f"{mpath}: manifest not found (every weights file needs its .json beside it)"
        )
    try:
        doc = json.loads(mpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SaliencyWeightsError(f"{mpath}: manifest is not valid JSON ({_first_line(exc)})") from None
    if not isinstance(doc, dict):
        raise SaliencyWeightsError(f"{mpath}: manifest must be a JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in doc]
    if missing:
        raise SaliencyWeightsError(f"{mpath}: manifest lacks {', '.join(missing)}")
    if doc["format"] != FORMAT:
        raise SaliencyWeightsError(f"{mpath}: manifest format {doc['format']!r}, expected {FORMAT!r}")
    t = doc["decision_threshold"]
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or not 0.0 <= t <= 1.0:
        raise SaliencyWeightsError(f"{mpath}: decision_threshold must be a number in [0, 1], got {t!r}")
    return doc


def load_weights(
    path: Path | str | None = None, *, variant: str = "hvs", device: str = "cpu"
) -> LoadedWeights:
    """Load and check a weights file (default: the shipped one of ``variant``).

    SaliencyWeightsError names what is wrong, also when the file holds another variant than asked.
    """
    path = Path(path) if path else shipped_weights_path(variant)
    if not path.is_file():
        raise SaliencyWeightsError(f"{path}: weights file not found")
    doc = read_manifest(path)
    mpath = manifest_path(path)
    if doc["weights_file"] != path.name:
        raise SaliencyWeightsError(f"{mpath}: manifest describes {doc['weights_file']!r}, not {path.name!r}")
    digest = sha256_file(path)
    if digest != doc["weights_sha256"]:
        raise SaliencyWeightsError(
            f"{path}: sha256 {digest[:12]}... does not match the manifest's "
            f"{str(doc['weights_sha256'])[:12]}... "
            "(corrupt or replaced file)"
        )
    try:
        cfg = HvsModelConfig.from_mapping(doc["model_config"], source=str(mpath))
    except (ConfigError, AttributeError, TypeError) as exc:
        raise SaliencyWeightsError(f"{mpath}: bad model_config ({_first_line(exc)})") from None
    if cfg.variant != variant:
        raise SaliencyWeightsError(
            f"{path}: holds HVS-Net variant {cfg.variant!r}, but {variant!r} was asked for"
        )
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # any unpickling failure means a corrupt file
        raise SaliencyWeightsError(f"{path}: not a loadable weights file ({_first_line(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise SaliencyWeightsError(f"{path}: expected a state dict of tensors")
    model = HvsNet(cfg)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise SaliencyWeightsError(
            f"{path}: tensors do not fit the manifest's model config ({_mismatch(exc)})"
        ) from None
    model.to(device).eval()
    return LoadedWeights(path=path, model=model, manifest=doc)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _mismatch(exc: RuntimeError) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines()[1:] if ln.strip()]
    text = "; ".join(lines) if lines else _first_line(exc)
    return text if len(text) <= 300 else text[:297] + "..."
