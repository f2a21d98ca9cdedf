"""GPR-OdomNet weights on disk: ``NAME.pt`` (a plain state dict) and ``NAME.json`` (its manifest).

The manifest records what made the weights and what they need: the model config, the
preprocessing and label configs, the training config, the data (sequence names, seeds), the
metrics, the variance model, the git commit, and the sha256 of the ``.pt`` file. Loading
checks the manifest, the checksum, then reads the tensors with ``torch.load(...,
weights_only=True)`` and checks they fit the manifest's model config. Every failure is one
`WeightsError` line that names the file.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from gpr_common.errors import ConfigError
from gpr_odom.config import ModelConfig
from gpr_odom.errors import WeightsError
from gpr_odom.model import GprOdomNet

FORMAT = "gpr_odom.weights/1"
REQUIRED_KEYS = ("format", "model_config", "weights_file", "weights_sha256", "variance_model")


def shipped_weights_path() -> Path:
    """The weights the project ships (trained by `gpr-loc train odom`)."""
    return Path(__file__).resolve().parent / "weights" / "odomnet.pt"


def manifest_path(weights_path: Path | str) -> Path:
    """The manifest beside a weights file: the same name with ``.json``."""
    return Path(weights_path).with_suffix(".json")


def sha256_file(path: Path | str) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def git_commit(repo: Path | None = None) -> str:
    """The commit of the working tree the code runs from (``+dirty`` with local changes), or "unknown"."""
    where = repo if repo is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def save_weights(path: Path | str, model: GprOdomNet, manifest: dict[str, Any]) -> Path:
    """Write ``path`` (the state dict) and its manifest; returns the manifest's path.

    ``manifest`` holds the caller's entries (configs, data, metrics, ``variance_model``); this
    adds format, model config, file name, sha256, commit, torch version and creation time.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    torch.save(state, path)
    doc = dict(manifest)
    doc.update(
        format=FORMAT,
        model="GprOdomNet",
        model_config=model.cfg.to_mapping(),
        weights_file=path.name,
        weights_sha256=sha256_file(path),
        git_commit=doc.get("git_commit") or git_commit(),
        torch_version=torch.__version__,
        created_utc=datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat(),
    )
    doc.setdefault("variance_model", {"": [1e-4, 0.1]})
    out = manifest_path(path)
    out.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return out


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
    mpath = manifest_path(path)
    if not mpath.is_file():
        raise WeightsError(f"{mpath}: manifest not found (every weights file needs its .json beside it)")
    try:
        doc = json.loads(mpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WeightsError(f"{mpath}: manifest is not valid JSON ({_first_line(exc)})") from None
    if not isinstance(doc, dict):
        raise WeightsError(f"{mpath}: manifest must be a JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in doc]
    if missing:
        raise WeightsError(f"{mpath}: manifest lacks {', '.join(missing)}")
    if doc["format"] != FORMAT:
        raise WeightsError(f"{mpath}: manifest format {doc['format']!r}, expected {FORMAT!r}")
    return doc


def load_weights(path: Path | str | None = None, *, device: str = "cpu") -> LoadedWeights:
    """Load and check a weights file (default: the shipped one); WeightsError names what is wrong."""
    path = Path(path) if path else shipped_weights_path()
    if not path.is_file():
        raise WeightsError(f"{path}: weights file not found")
    doc = read_manifest(path)
    mpath = manifest_path(path)
    if doc["weights_file"] != path.name:
        raise WeightsError(f"{mpath}: manifest describes {doc['weights_file']!r}, not {path.name!r}")
    digest = sha256_file(path)
    if digest != doc["weights_sha256"]:
        raise WeightsError(
            f"{path}: sha256 {digest[:12]}... does not match the manifest's "
            f"{str(doc['weights_sha256'])[:12]}... "
            "(corrupt or replaced file)"
        )
    try:
        cfg = ModelConfig.from_mapping(doc["model_config"], source=str(mpath))
    except (ConfigError, AttributeError, TypeError) as exc:
        raise WeightsError(f"{mpath}: bad model_config ({_first_line(exc)})") from None
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # any unpickling failure means a corrupt file
        raise WeightsError(f"{path}: not a loadable weights file ({_first_line(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise WeightsError(f"{path}: expected a state dict of tensors")
    model = GprOdomNet(cfg)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise WeightsError(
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
