"""Set-up shared by the training tests: one torch thread."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _single_torch_thread(one_torch_thread):
    """Every test of this folder on one torch thread (see `one_torch_thread`)."""
