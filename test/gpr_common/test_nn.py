"""The networks' shared layers: the fast 2x2 max pool is torch's, with and without gradients."""

from __future__ import annotations

import pytest
import torch

from gpr_common.nn import MaxPool2x2


@pytest.mark.parametrize("shape", [(2, 3, 8, 6), (1, 4, 13, 9), (2, 3, 9, 7)])
def test_the_fast_max_pool_equals_torchs_with_and_without_gradients(shape):
    x = torch.randn(shape)
    with torch.no_grad():
        torch.testing.assert_close(MaxPool2x2()(x), torch.nn.functional.max_pool2d(x, 2))
    torch.testing.assert_close(MaxPool2x2()(x.requires_grad_()), torch.nn.functional.max_pool2d(x, 2))


def test_the_mirror_of_a_pair_is_the_pair_cut_from_its_block_reversed_along_the_track():
    from gpr_common.nn import mirror_pair

    block = torch.arange(2 * 3 * 12, dtype=torch.float32).reshape(2, 3, 12)  # (B, R, k + W) with k 4, W 8
    prev, curr = block[..., :8], block[..., 4:]
    backwards = block.flip(-1)
    m_prev, m_curr = mirror_pair(prev, curr)
    torch.testing.assert_close(m_prev, backwards[..., :8])
    torch.testing.assert_close(m_curr, backwards[..., 4:])
