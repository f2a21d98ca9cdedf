"""GPR-OdomNet: smoke, shape checks, output shape, gradients, a tiny overfit, and its building blocks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gpr_odom.config import ModelConfig
from gpr_odom.errors import OdomInputError
from gpr_odom.model import DipSpectrum, GprOdomNet, parameter_count


def windows(cfg: ModelConfig, batch: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """Random pairs ``(batch, R, W)`` whose windows overlap as a real pair's do: curr is prev moved on by k traces."""
    g = torch.Generator().manual_seed(seed)
    block = torch.randn((batch, cfg.rows, cfg.window_traces + cfg.step_traces), generator=g)
    return block[:, :, : cfg.window_traces], block[:, :, cfg.step_traces :]


def test_the_default_model_maps_a_batch_of_pairs_to_one_finite_distance_each():
    model = GprOdomNet().eval()
    prev, curr = windows(model.cfg, 3)
    with torch.no_grad():
        out = model(prev, curr, torch.tensor([0, 1, 3]))
    assert out.shape == (3,) and out.dtype == torch.float32 and torch.isfinite(out).all()


def test_the_docstring_parameter_counts_are_the_real_ones():
    assert parameter_count(GprOdomNet()) == 47_438
    assert parameter_count(GprOdomNet(ModelConfig(architecture="block"))) == 98_493
    assert "47,438" in GprOdomNet.__doc__ and "98,493" in GprOdomNet.__doc__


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
    model = GprOdomNet()
    with pytest.raises(OdomInputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        model(torch.zeros(prev_shape), torch.zeros(curr_shape))


def test_integer_windows_and_a_site_vector_of_the_wrong_length_are_refused():
    model = GprOdomNet()
    with pytest.raises(OdomInputError, match="float tensor"):
        model(torch.zeros(1, 201, 64, dtype=torch.int64), torch.zeros(1, 201, 64))
    with pytest.raises(OdomInputError, match=r"site must have shape \(2,\)"):
        model(torch.zeros(2, 201, 64), torch.zeros(2, 201, 64), torch.zeros(3, dtype=torch.long))


def test_the_output_does_not_depend_on_the_amplitude_scale_of_the_pair(small_cfg):
    model = GprOdomNet(small_cfg).eval()
    prev, curr = windows(small_cfg, 4)
    # the paper's architecture normalises each window, the block one the pair's traces together
    second = 0.01 if small_cfg.architecture == "paper" else 1000.0
    with torch.no_grad():
        a = model(prev, curr)
        b = model(1000.0 * prev, second * curr)
    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)


def test_each_site_scale_multiplies_the_output_of_its_own_pairs_only(small_cfg):
    model = GprOdomNet(small_cfg).eval()
    prev, curr = windows(small_cfg, 2)
    site = torch.tensor([0, 1])
    with torch.no_grad():
        before = model(prev, curr, site)
        model.site_log_scale[0] = torch.log(torch.tensor(1.5))
        after = model(prev, curr, site)
    torch.testing.assert_close(after, before * torch.tensor([1.5, 1.0]))


def test_gradients_reach_every_parameter(small_cfg):
    torch.manual_seed(0)  # an initialisation independent of the tests before
    model = GprOdomNet(small_cfg).train()
    prev, curr = windows(small_cfg, 4)
    site = torch.tensor([0, 1, 2, 3])
    model(prev, curr, site).square().sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name


def test_a_few_pairs_are_overfitted_to_millimetres_in_a_few_hundred_steps(small_cfg):
    torch.manual_seed(0)
    model = GprOdomNet(small_cfg.replace(mirror_average=False))  # the fit itself: the mirrors are not trained on
    prev, curr = windows(small_cfg, 6, seed=1)
    target = torch.tensor([0.05, 0.12, 0.2, 0.26, 0.33, 0.4])
    site = torch.zeros(6, dtype=torch.long)
    model.set_label_stats(float(target.mean()), float(target.std()))
    # at lr 1e-2 Adam circles the RMSE's minimum (the paper architecture: 7.6 mm after 400 steps on
    # this 2-core machine, 2.6 after 800); at 5e-3 both architectures are under 2 mm after 400
    opt = torch.optim.Adam(model.parameters(), lr=5e-3)
    first = None
    for _ in range(400):
        loss = torch.sqrt(torch.mean((model(prev, curr, site) - target) ** 2))
        first = float(loss.detach()) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        rmse = float(torch.sqrt(torch.mean((model(prev, curr, site) - target) ** 2)))
    assert first > 0.05 and rmse < 0.005, (first, rmse)


def test_an_unknown_site_name_is_refused_and_empty_means_the_blind_scale():
    model = GprOdomNet()
    assert model.site_index("nsh_b") == 1
    assert model.site_index("") == model.site_index(None) == 3
    with pytest.raises(OdomInputError, match="'mars' is not one the model knows"):
        model.site_index("mars")


def test_the_fused_copy_gives_the_same_distances_without_batch_norm_layers(small_cfg):
    model = GprOdomNet(small_cfg)
    model.train()
    prev, curr = windows(small_cfg, 8)
    model(prev, curr)  # moves the batch-norm statistics away from their initial values
    model.eval()
    fused = model.fused()
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    with torch.no_grad():
        torch.testing.assert_close(fused(prev, curr), model(prev, curr), rtol=1e-4, atol=1e-6)
    assert model.training is False and any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())


def test_in_eval_mode_a_pair_reads_the_mean_of_itself_and_its_mirror_image(small_cfg):
    model = GprOdomNet(small_cfg).eval()
    single = GprOdomNet(small_cfg.replace(mirror_average=False)).eval()
    single.load_state_dict(model.state_dict())
    prev, curr = windows(small_cfg, 4, seed=3)
    site = torch.tensor([0, 1, 2, 3])
    mirror = curr.flip(-1), prev.flip(-1)
    with torch.no_grad():
        expected = 0.5 * (single(prev, curr, site) + single(*mirror, site))
        torch.testing.assert_close(model(prev, curr, site), expected, rtol=1e-5, atol=1e-7)
        torch.testing.assert_close(model(*mirror, site), model(prev, curr, site), rtol=1e-5, atol=1e-7)
        assert not torch.allclose(single(*mirror, site), single(prev, curr, site))  # an untrained net is not symmetric
    model.train()
    torch.testing.assert_close(model(prev, curr, site), single.train()(prev, curr, site))


def test_flat_echoes_added_to_both_windows_do_not_change_the_output(small_cfg):
    torch.manual_seed(0)
    model = GprOdomNet(small_cfg).eval()
    prev, curr = windows(small_cfg, 4)
    flat = 50.0 * torch.randn(1, small_cfg.rows, 1)  # the same trace at every position: airwave, layers
    with torch.no_grad():
        base = model(prev, curr)
        moved = model(prev + flat, curr + flat)
    torch.testing.assert_close(moved, base, rtol=1e-4, atol=1e-5)


def test_each_sites_row_weights_scale_the_input_rows_of_its_own_pairs_only(small_cfg):
    model = GprOdomNet(small_cfg).eval()
    half = small_cfg.rows // 2
    with torch.no_grad():
        model.row_weight[0, half:] = 0.0  # site 0 ignores its deep rows; site 1 keeps them
    prev, curr = windows(small_cfg, 2)
    deep = torch.zeros_like(prev)
    deep[:, half:] = 5.0 * torch.randn(2, small_cfg.rows - half, small_cfg.window_traces)
    site = torch.tensor([0, 1])
    with torch.no_grad():
        before = model(prev, curr, site)
        after = model(prev + deep, curr - deep, site)
    torch.testing.assert_close(after[0], before[0])
    assert not torch.isclose(after[1], before[1])


def test_without_row_whitening_the_model_has_no_row_weights(small_cfg):
    model = GprOdomNet(type(small_cfg).from_mapping({**small_cfg.to_mapping(), "whiten_rows": False}))
    assert not hasattr(model, "row_weight") and "row_weight" not in model.state_dict()


def dip_spectra(blocks: np.ndarray) -> tuple[DipSpectrum, np.ndarray]:
    """The default dip spectrum and its outputs ``(B, features)`` for blocks ``(B, 201, 72)``."""
    dip = DipSpectrum(ModelConfig(dip_spectrum=True))
    with torch.no_grad():
        return dip, dip(torch.from_numpy(blocks).float()).numpy()


@pytest.mark.parametrize("delta_m", [0.015, 0.03, 0.05])
def test_the_dip_spectrum_reaches_the_steepest_dip_a_diffraction_has_at_that_speed(delta_m, point_reflectors):
    # a diffraction's limbs dip at most 2 delta / v ns per trace: 95 % of the echo power lies below that, and beyond
    # 0.7 of it (the limbs fade with the beam, so the last bins are weak)
    rng = np.random.default_rng(2)
    blocks = np.stack([point_reflectors(rng, delta_m) for _ in range(8)])
    dip, echo = dip_spectra(blocks)
    _, noise = dip_spectra(0.05 * rng.normal(size=blocks.shape))
    excess = np.clip(np.exp(echo) - np.exp(noise).mean(axis=0), 0.0, None)  # (B, features)
    upper = dip.dip_edges_ns_per_trace[:, 1].numpy()
    bins = np.unique(upper)
    per_bin = np.stack([excess[:, upper == u].sum(axis=1) for u in bins], axis=1)  # (B, dip bins), bands summed
    share = np.cumsum(per_bin, axis=1) / per_bin.sum(axis=1, keepdims=True)
    reach = np.median(bins[np.argmax(share >= 0.95, axis=1)])
    steepest = 2.0 * delta_m / 0.104
    assert 0.7 * steepest <= reach <= 1.05 * steepest + 0.05, (reach, steepest)


def test_the_dip_spectrum_is_the_same_for_the_block_passed_backwards_and_at_any_amplitude(point_reflectors):
    block = point_reflectors(np.random.default_rng(4), 0.03)
    _, out = dip_spectra(np.stack([block, block[:, ::-1], 300.0 * block]))
    np.testing.assert_allclose(out[1], out[0], rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(out[2], out[0], rtol=1e-4, atol=1e-4)


def test_the_dip_spectrum_of_diffractions_stands_out_of_the_noise_and_noise_alone_is_flat(point_reflectors):
    rng = np.random.default_rng(6)
    dip, noise = dip_spectra(rng.normal(size=(16, 201, 72)))
    _, echo = dip_spectra(np.stack([point_reflectors(rng, 0.03) for _ in range(16)]))
    lower = dip.dip_edges_ns_per_trace[:, 0].numpy()
    last_of_band = np.append(lower[1:] == 0, True)  # cut by the Nyquist wavenumber: a few cells only
    inner = (lower > 0) & ~last_of_band  # and past dip 0, where the mean trace went
    level = np.median(noise[:, inner])
    assert np.abs(noise[:, inner].mean(axis=0) - level).max() < 0.6
    below = inner & (dip.dip_edges_ns_per_trace[:, 1] <= 0.5).numpy()  # under 2 delta / v = 0.58 ns per trace
    assert np.median(echo[:, below]) > level + 2.0  # e^2: over 7 times the noise power
