"""HVS-Net: smoke, shape checks, output shape, gradients, the ablation switches, a tiny overfit."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch

from gpr_common.errors import ConfigError
from gpr_saliency.config import VARIANTS, HvsModelConfig
from gpr_saliency.errors import SaliencyInputError
from gpr_saliency.model import HvsNet, parameter_count, row_whitening


def windows(cfg: HvsModelConfig, batch: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    shape = (batch, cfg.rows, cfg.window_traces)
    return torch.randn(shape, generator=g), torch.randn(shape, generator=g)


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_builds_and_maps_a_batch_of_pairs_to_one_finite_logit_each(variant):
    model = HvsNet(HvsModelConfig(variant=variant)).eval()
    prev, curr = windows(model.cfg, 3)
    with torch.no_grad():
        out = model(prev, curr)
    assert out.shape == (3,) and out.dtype == torch.float32 and torch.isfinite(out).all()
    assert model.variant == variant and len(model.branches) == len(variant)


def test_the_docstring_parameter_counts_are_the_real_ones():
    for variant in VARIANTS:
        count = parameter_count(HvsNet(HvsModelConfig(variant=variant)))
        assert re.search(rf"\b{variant.upper()} {count:,}\b", HvsNet.__doc__), (variant, count)


def test_an_ablation_drops_exactly_one_branch_and_keeps_the_others_kernel_shapes():
    full = HvsNet(HvsModelConfig(variant="hvs"))
    kernels = {
        name: tuple(b.body[0].kernel_size) for name, b in zip(full.branch_names, full.branches, strict=True)
    }
    assert kernels == {"h": (1, 5), "v": (5, 1), "s": (5, 5)}
    for variant in ("hv", "hs", "vs"):
        model = HvsNet(HvsModelConfig(variant=variant))
        got = {
            name: tuple(b.body[0].kernel_size)
            for name, b in zip(model.branch_names, model.branches, strict=True)
        }
        assert got == {k: kernels[k] for k in variant}
        assert model.fusion[0].in_channels == 2 * full.cfg.branch_channels[-1]
    assert full.fusion[0].in_channels == 3 * full.cfg.branch_channels[-1]


@pytest.mark.parametrize(
    ("prev_shape", "curr_shape", "message"),
    [
        ((2, 200, 64), (2, 200, 64), "must have shape (B, 201, 64)"),
        ((2, 201, 63), (2, 201, 63), "must have shape (B, 201, 64)"),
        ((201, 64), (201, 64), "must have shape (B, 201, 64)"),
        ((2, 201, 64), (3, 201, 64), "prev has 2 windows, curr 3"),
    ],
)
def test_a_wrong_input_shape_raises_naming_the_expected_shape(prev_shape, curr_shape, message):
    model = HvsNet()
    with pytest.raises(SaliencyInputError, match=re.escape(message)):
        model(torch.zeros(prev_shape), torch.zeros(curr_shape))


def test_integer_windows_are_refused():
    with pytest.raises(SaliencyInputError, match="float tensor"):
        HvsNet()(torch.zeros(1, 201, 64, dtype=torch.int64), torch.zeros(1, 201, 64))


def test_a_bad_architecture_is_refused_when_configured():
    with pytest.raises(ConfigError, match="kernel"):
        HvsModelConfig(kernel=4)
    with pytest.raises(ConfigError, match="too small"):
        HvsModelConfig(rows=16, depth_pool=4, branch_channels=(8, 8, 8))
    with pytest.raises(ConfigError, match="variant"):
        HvsModelConfig(variant="hh")


def test_the_output_does_not_depend_on_the_amplitude_scale_of_either_window_without_row_whitening(small_cfg):
    model = HvsNet(small_cfg.replace(whiten_rows=False)).eval()
    prev, curr = windows(small_cfg, 4)
    with torch.no_grad():
        a = model(prev, curr)
        b = model(1000.0 * prev, 0.01 * curr)
    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def test_with_row_whitening_the_output_does_not_depend_on_a_gain_per_row_shared_by_both_windows(small_cfg):
    # the SEC gain is such a gain; both windows get the same row weights so that they stay comparable
    model = HvsNet(small_cfg).eval()
    prev, curr = windows(small_cfg, 4)
    gain = torch.linspace(0.5, 2.0, small_cfg.rows)[:, None] * 300.0
    with torch.no_grad():
        a = model(prev, curr)
        b = model(gain * prev, gain * curr)
    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def test_row_whitening_weights_each_row_by_one_over_its_noise_level_with_a_floor():
    g = torch.Generator().manual_seed(0)
    sigma = torch.tensor([1.0, 2.0, 4.0, 8.0, 0.01])
    prev, curr = (torch.randn(1, 5, 2000, generator=g) * sigma[:, None] for _ in range(2))
    w = row_whitening(prev, curr)[0, :, 0]
    ratio = w[:4] * sigma[:4]
    torch.testing.assert_close(ratio / ratio.mean(), torch.ones(4), rtol=0.08, atol=0.0)
    assert float(w[4]) == pytest.approx(float(w.max())) and float(w[4] / w[1]) < 2.0 / 0.2 * 1.1


def test_the_input_pooling_averages_blocks_of_rows_and_traces(small_cfg):
    cfg = small_cfg.replace(depth_pool=2, trace_pool=2)
    model = HvsNet(cfg)
    x = torch.zeros(1, cfg.rows, cfg.window_traces)
    x[0, 0:2, 0:2] = torch.tensor([[1.0, 3.0], [5.0, 7.0]])
    rms = float(x.square().mean().sqrt())
    pooled = model.inputs(x, 2 * x)
    assert pooled.shape == (1, 2, cfg.rows // 2, cfg.window_traces // 2)
    torch.testing.assert_close(pooled[0, :, 0, 0], torch.tensor([4.0 / rms, 4.0 / rms]))
    assert float(pooled[0, 0].abs().sum()) == pytest.approx(4.0 / rms)


def test_gradients_reach_every_parameter_of_every_branch(small_cfg):
    model = HvsNet(small_cfg).train()
    prev, curr = windows(small_cfg, 4)
    model(prev, curr).square().sum().backward()
    missing = [name for name, p in model.named_parameters() if p.grad is None or not torch.any(p.grad != 0)]
    assert missing == []


def test_a_small_model_learns_to_tell_structured_pairs_from_noise_in_a_few_steps(
    small_cfg, make_pairs_windows
):
    torch.manual_seed(0)
    labels = np.arange(32) % 2 == 0
    prev, curr = make_pairs_windows(32, small_cfg.rows, small_cfg.window_traces, structured=labels, seed=1)
    x_prev, x_curr, y = (
        torch.from_numpy(prev),
        torch.from_numpy(curr),
        torch.from_numpy(labels.astype(np.float32)),
    )
    model = HvsNet(small_cfg).train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(40):
        loss = torch.nn.functional.binary_cross_entropy_with_logits(model(x_prev, x_curr), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        predicted = (model(x_prev, x_curr) > 0).numpy()
    assert loss.item() < 0.1
    assert (predicted == labels).all()
    test_prev, test_curr = make_pairs_windows(
        32, small_cfg.rows, small_cfg.window_traces, structured=labels, seed=2
    )
    with torch.no_grad():
        unseen = (model(torch.from_numpy(test_prev), torch.from_numpy(test_curr)) > 0).numpy()
    assert (unseen == labels).mean() >= 0.9
