"""Checks of arrays handed to a core at its boundary, with errors that say what is wrong."""

from __future__ import annotations

import numpy as np


def as_windows(name: str, x: np.ndarray, *, ndim: int, shape: tuple[int, int], error: type[Exception]) -> np.ndarray:
    """``x`` as contiguous float32 of shape ``shape`` (ndim 2) or ``(N, *shape)`` (ndim 3).

    Raises ``error`` naming ``name`` for a non-numeric dtype, a wrong shape or non-finite values.
    """
    a = np.asarray(x)
    if a.dtype.kind not in "iuf":
        raise error(f"{name}: expected numbers, got dtype {a.dtype}")
    if a.ndim != ndim or tuple(a.shape[-2:]) != tuple(shape):
        lead = "(N, " if ndim == 3 else "("
        raise error(f"{name}: expected shape {lead}{shape[0]}, {shape[1]}), got {a.shape}")
    if not np.isfinite(a).all():
        raise error(f"{name}: holds non-finite values")
    return np.ascontiguousarray(a, dtype=np.float32)
