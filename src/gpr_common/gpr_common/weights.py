"""Model weights on disk: ``NAME.pt`` (a plain state dict) and ``NAME.json`` (its manifest).

Shared by gpr_odom and gpr_saliency. The manifest records what made the weights (configs, data,
metrics, git commit) and the sha256 of the ``.pt`` file. Loading checks the manifest, the
checksum, reads the tensors with ``torch.load(..., weights_only=True)`` and checks that they fit
the manifest's model config; every failure is one line of the caller's error class naming the
file. torch is imported only inside the functions that need it: gpr_fusion imports gpr_common
and must never pull in torch.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpr_common.config import Config
from gpr_common.errors import ConfigError, GprLocError


@dataclass(frozen=True)
class WeightsFormat:
    """One kind of weights file: its format tag, model name, required manifest keys, error class."""

    tag: str
    model_name: str
    required_keys: tuple[str, ...]
    error: type[GprLocError]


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


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def save_state(path: Path | str, model: Any, manifest: dict[str, Any], fmt: WeightsFormat) -> Path:
    """Write ``path`` (the model's state dict) and its manifest; returns the manifest's path.

    ``manifest`` holds the caller's entries; this adds format, model name and config (``model.cfg``),
    file name, sha256, commit, torch version and creation time.
    """
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({k: v.detach().cpu().clone() for k, v in model.state_dict().items()}, path)
    doc = dict(manifest)
    doc.update(
        format=fmt.tag,
        model=fmt.model_name,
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


def read_manifest(path: Path | str, fmt: WeightsFormat) -> dict[str, Any]:
    """The manifest of the weights file ``path``, checked for its format and required keys."""
    mpath = manifest_path(path)
    if not mpath.is_file():
        raise fmt.error(f"{mpath}: manifest not found (every weights file needs its .json beside it)")
    try:
        doc = json.loads(mpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise fmt.error(f"{mpath}: manifest is not valid JSON ({first_line(exc)})") from None
    if not isinstance(doc, dict):
        raise fmt.error(f"{mpath}: manifest must be a JSON object")
    if "format" in doc and doc["format"] != fmt.tag:  # before the keys: another model's file lacks ours
        raise fmt.error(f"{mpath}: manifest format {doc['format']!r}, expected {fmt.tag!r} "
                        f"(weights of another model, not {fmt.model_name})")
    missing = [k for k in fmt.required_keys if k not in doc]
    if missing:
        raise fmt.error(f"{mpath}: manifest lacks {', '.join(missing)}")
    return doc


def load_state(
    path: Path,
    fmt: WeightsFormat,
    *,
    config_cls: type[Config],
    build: Callable[[Any], Any],
    device: str = "cpu",
    check: Callable[[Path, dict[str, Any], Any], None] | None = None,
    absent: dict[str, Any] | None = None,
) -> tuple[Any, dict[str, Any]]:
    """Check and load a weights file: returns (model in eval mode, manifest).

    ``build(cfg)`` makes the model from the manifest's model config; ``check(path, manifest, cfg)``
    may refuse it (raising ``fmt.error``) before any tensor is read. ``absent``: the value of each
    model-config field that manifests written before the field existed lack (what those models were),
    used instead of the field's current default.
    """
    import torch

    if not path.is_file():
        raise fmt.error(f"{path}: weights file not found")
    doc = read_manifest(path, fmt)
    mpath = manifest_path(path)
    if doc["weights_file"] != path.name:
        raise fmt.error(f"{mpath}: manifest describes {doc['weights_file']!r}, not {path.name!r}")
    digest = sha256_file(path)
    if digest != doc["weights_sha256"]:
        raise fmt.error(f"{path}: sha256 {digest[:12]}... does not match the manifest's "
                        f"{str(doc['weights_sha256'])[:12]}... (corrupt or replaced file)")
    try:
        cfg = config_cls.from_mapping({**(absent or {}), **doc["model_config"]}, source=str(mpath))
    except (ConfigError, AttributeError, TypeError) as exc:
        raise fmt.error(f"{mpath}: bad model_config ({first_line(exc)})") from None
    if check is not None:
        check(path, doc, cfg)
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # any unpickling failure means a corrupt file
        raise fmt.error(f"{path}: not a loadable weights file ({first_line(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise fmt.error(f"{path}: expected a state dict of tensors")
    model = build(cfg)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise fmt.error(f"{path}: tensors do not fit the manifest's model config ({_mismatch(exc)})") from None
    model.to(device).eval()
    return model, doc


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (its type name when empty)."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _mismatch(exc: RuntimeError) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines()[1:] if ln.strip()]
    text = "; ".join(lines) if lines else first_line(exc)
    return text if len(text) <= 300 else text[:297] + "..."
