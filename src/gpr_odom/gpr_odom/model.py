"""GPR-OdomNet: the distance travelled between the two windows of a B-scan pair.

The two windows of a pair overlap: the current one is the previous one shifted by k traces.
How much the picture changes over those k traces depends on how far the antenna moved per
trace relative to the size of the subsurface features (diffraction hyperbolas, whose width in
traces is their width in metres over the distance per trace). The network compares the two
windows' feature maps (dissimilarity path) and their high-level features (similarity path).

The preprocessing's SEC gain lifts the noise many times over with depth (docs/DESIGN.md, section 4.5),
down where the echoes have died out; scaled to unit RMS as it is, a window
would be mostly amplified noise. Each row is therefore weighted by 1 / its noise level first (per
site, measured on the training traces), so that the noise is equal at every depth and the shallow
diffractions, which carry the speed, dominate.

A trace-indexed B-scan fixes the ratio of speed to wave speed only, so each site gets a learned
scale (its wave speed as the training data saw it) and an extra "unknown site" scale is
trained by showing pairs without their site. A B-scan pair shows no direction either (backward
motion gives the mirrored picture), so the network regresses the unsigned distance; the sign
comes from elsewhere (`gpr_odom.velocity`).
"""

from __future__ import annotations

import copy
import math

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from gpr_common.nn import MaxPool2x2, mirror_pair
from gpr_odom.config import ModelConfig
from gpr_odom.errors import OdomInputError
from gpr_odom.focus import interp_matrix

_EPS = 1e-12


class DepthPool(nn.Module):
    """Mean over groups of p consecutive rows (the last R mod p rows are dropped).

    Shape:
        in ``(B, C, R, W)`` -> out ``(B, C, R // p, W)``.
    """

    def __init__(self, p: int) -> None:
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, r, w = x.shape
        h = r // self.p
        return x[:, :, : h * self.p].reshape(b, c, h, self.p, w).mean(dim=3)


def normalise(x: torch.Tensor) -> torch.Tensor:
    """Each window ``(B, R, W)`` scaled to unit RMS (an all-zero window stays zero)."""
    return x * torch.rsqrt(x.square().mean(dim=(-2, -1), keepdim=True) + _EPS)


def remove_mean_trace(x: torch.Tensor) -> torch.Tensor:
    """Each window ``(B, R, W)`` less its mean trace (the mean over its W traces, per row)."""
    return x - x.mean(dim=-1, keepdim=True)


def pair_block(prev: torch.Tensor, curr: torch.Tensor, k: int) -> torch.Tensor:
    """The pair's ``k + W`` traces: prev ``(B, R, W)``, then the last k traces of curr ``(B, R, W)``, curr rescaled
    to prev's amplitude over the ``W - k`` traces they share, less their mean trace (each window may come scaled on
    its own, and flat echoes carry no speed).

    Shape: -> ``(B, R, W + k)``."""
    w = prev.shape[2]
    shared_prev, shared_curr = remove_mean_trace(prev[:, :, k:]), remove_mean_trace(curr[:, :, : w - k])
    gain = torch.sqrt((shared_prev.square().mean(dim=(1, 2)) + _EPS) / (shared_curr.square().mean(dim=(1, 2)) + _EPS))
    return torch.cat([prev, gain[:, None, None] * curr[:, :, w - k :]], dim=2)


class FeatureExtractor(nn.Module):
    """Conv blocks shared by both windows: conv (5x5 first, then 3x3), batch norm, ReLU; the
    first three blocks halve both axes with a max pool.

    Shape:
        in ``(B, 1, H, W)`` -> out ``(B, C, H // 8, W // 8)`` with C the last of `channels`.
    """

    def __init__(self, channels: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 1
        for i, c_out in enumerate(channels):
            k = 5 if i == 0 else 3
            layers += [nn.Conv2d(c_in, c_out, k, padding=k // 2, bias=False), nn.BatchNorm2d(c_out)]
            layers.append(nn.ReLU())
            if i < 3:
                layers.append(MaxPool2x2())
            c_in = c_out
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class DifferenceAttention(nn.Module):
    """Attention on the dissimilarity map ``D = |f1 - f2|``: channel (squeeze-excite) times spatial.

    Shape:
        in ``(B, C, H, W)`` -> out ``(B, C, H, W)`` (D re-weighted, values >= 0).
    """

    def __init__(self, channels: int, *, reduction: int = 4) -> None:
        super().__init__()
        hidden = max(1, channels // reduction)
        self.channel = nn.Sequential(
            nn.Linear(channels, hidden), nn.ReLU(), nn.Linear(hidden, channels), nn.Sigmoid()
        )
        self.spatial = nn.Sequential(nn.Conv2d(channels, 1, 1), nn.Sigmoid())

    def forward(self, d: torch.Tensor) -> torch.Tensor:
        a_c = self.channel(d.mean(dim=(2, 3)))[:, :, None, None]
        return d * a_c * self.spatial(d)


class DipSpectrum(nn.Module):
    """The dip spectrum of a pair's block: how its power spreads over dip, per frequency band.

    The block (the ``k + W`` traces, rows ``t_min_ns`` to ``t_max_ns`` after the transmit) loses its mean
    trace, is tapered (Hann along both axes) and Fourier transformed in time (frequency f) and along the
    track (wavenumber k, cycles per trace; k and -k are summed: backward motion mirrors the block). A
    diffraction's limbs dip at most ``2 delta / v`` ns per trace whatever its depth, so its power lies at
    dips ``|k| / f`` below that: the spectrum's reach in dip scales with the speed, and it does not depend
    on where in the block a diffraction lies. The output is, per frequency band and dip bin, the log of the
    mean power per spectral cell over the block's noise level (the median cell at the highest wavenumbers,
    where no echo reaches: the top quarter of the wavenumbers): white noise alone gives the same value in every bin.

    Shape:
        block ``(B, R, N)`` (rows already weighted, N = k + W) -> ``(B, n_features)``: for each band the dip bins
        its wavenumbers reach (at most ``dip_bins + 1``), in the order of `dip_edges_ns_per_trace`.
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.r0 = max(0, int(round(cfg.time_zero_row + cfg.t_min_ns / cfg.sample_interval_ns)))
        self.r1 = min(cfg.rows, int(round(cfg.time_zero_row + cfg.t_max_ns / cfg.sample_interval_ns)) + 1)
        n_cols = cfg.window_traces + cfg.step_traces
        self.n_t = 1 << (self.r1 - self.r0 - 1).bit_length()
        self.n_x = 1 << (n_cols - 1).bit_length()
        f_ghz = torch.arange(self.n_t, dtype=torch.float64) / (self.n_t * cfg.sample_interval_ns)
        keep = (f_ghz >= cfg.dip_f_min_mhz / 1e3) & (f_ghz <= cfg.dip_f_max_mhz / 1e3)
        self.f0, self.f1 = int(keep.nonzero()[0]), int(keep.nonzero()[-1]) + 1
        n_k = self.n_x // 2 + 1
        self.noise_columns = max(1, n_k // 4)
        dip = (torch.arange(n_k, dtype=torch.float64) / self.n_x)[None, :] / f_ghz[self.f0 : self.f1, None]
        dip_bin = torch.clamp((dip / cfg.dip_max_ns_per_trace * cfg.dip_bins).long(), max=cfg.dip_bins)
        band = (torch.arange(self.f1 - self.f0) * cfg.dip_bands // (self.f1 - self.f0))[:, None].expand_as(dip_bin)
        column = (band * (cfg.dip_bins + 1) + dip_bin).flatten()
        width = cfg.dip_max_ns_per_trace / cfg.dip_bins
        lower = torch.arange(cfg.dip_bins + 1, dtype=torch.float64) * width
        edges = torch.stack([lower, torch.cat([lower[1:], torch.tensor([torch.inf])])], 1).repeat(cfg.dip_bands, 1)
        pool = torch.zeros(column.numel(), cfg.dip_bands * (cfg.dip_bins + 1), dtype=torch.float64)
        pool[torch.arange(column.numel()), column] = 1.0
        used = pool.sum(dim=0) > 0  # high bands have no cells at the steepest dips (beyond the Nyquist wavenumber)
        pool = pool[:, used] / pool[:, used].sum(dim=0, keepdim=True)
        self.register_buffer("pool", pool.float())  # (F * K, features): the mean over a bin's cells
        taper = torch.outer(torch.hann_window(self.r1 - self.r0, periodic=False, dtype=torch.float64),
                            torch.hann_window(n_cols, periodic=False, dtype=torch.float64))
        self.register_buffer("taper", taper.float())
        #: (features, 2) the dip range [ns/trace] of each output, lower and upper edge (inf for the last bin)
        self.dip_edges_ns_per_trace = edges[used]
        self.n_features = pool.shape[1]

    def forward(self, block: torch.Tensor) -> torch.Tensor:
        x = remove_mean_trace(block[:, self.r0 : self.r1]) * self.taper
        spec = torch.fft.fft(torch.fft.fft(x, n=self.n_t, dim=1)[:, self.f0 : self.f1], n=self.n_x, dim=2)
        power = spec.real.square() + spec.imag.square()  # (B, F, n_x)
        half = self.n_x // 2
        mirrored = power[:, :, 1:half] + torch.flip(power[:, :, half + 1 :], dims=[2])  # k and -k summed
        folded = torch.cat([power[:, :, :1], mirrored, power[:, :, half : half + 1]], dim=2)  # (B, F, n_x / 2 + 1)
        noise = folded[:, :, -self.noise_columns :].flatten(1).median(dim=1).values  # (B,)
        density = folded.flatten(1) @ self.pool
        return torch.log(density / (noise[:, None] + _EPS) + 1e-3)


class BlockReader(nn.Module):
    """The block architecture: the pair's ``k + W`` traces, less their mean trace, resampled to squared
    two-way time ``tau = t^2`` (a fixed interpolation matrix), where a diffraction at any depth is the
    parabola ``tau0 + (2 delta / v)^2 (j - j0)^2``: a translation-invariant shape whose curvature is the
    speed. Conv blocks (5x5 then 3x3, batch norm, ReLU; each but the last halves both axes), then the
    mean and the max over the map, then the regression head.

    Shape:
        prev, curr ``(B, R, W)`` (rows already weighted) -> ``(B, 1)`` standardised distance, or ``(B, 2)`` with
        its standardised log variance (``cfg.variance_head``).
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.k = cfg.step_traces
        t_row = (torch.arange(cfg.rows, dtype=torch.float64) - cfg.time_zero_row) * cfg.sample_interval_ns
        tau = torch.linspace(cfg.t_min_ns**2, cfg.t_max_ns**2, cfg.tau_rows, dtype=torch.float64)
        m = interp_matrix(t_row.numpy(), tau.sqrt().numpy())
        self.register_buffer("resample", torch.from_numpy(m).float())  # (T, R)
        layers: list[nn.Module] = []
        c_in = 1
        for i, c_out in enumerate(cfg.channels):
            k = 5 if i == 0 else 3
            layers += [nn.Conv2d(c_in, c_out, k, padding=k // 2, bias=False), nn.BatchNorm2d(c_out), nn.ReLU()]
            if i < len(cfg.channels) - 1:
                layers.append(MaxPool2x2())
            c_in = c_out
        self.body = nn.Sequential(*layers)
        c = cfg.channels[-1]
        n_cols = cfg.window_traces + cfg.step_traces
        for _ in range(len(cfg.channels) - 1):
            n_cols //= 2
        self.head = nn.Sequential(nn.Linear(2 * c * n_cols, cfg.fc_hidden), nn.ReLU(), nn.Dropout(cfg.dropout),
                                  nn.Linear(cfg.fc_hidden, 2 if cfg.variance_head else 1))

    def forward(self, prev: torch.Tensor, curr: torch.Tensor) -> torch.Tensor:
        block = torch.cat([prev, curr[:, :, prev.shape[2] - self.k :]], dim=2)  # (B, R, W + k)
        x = normalise(remove_mean_trace(block))
        f = self.body(torch.matmul(self.resample, x)[:, None])  # (B, C, T', N')
        # pooled over squared time only: the head sees where along the block a diffraction lies (the label is
        # the distance over the central k traces, and the speed may change across the block)
        return self.head(torch.cat([f.mean(dim=2), f.amax(dim=2)], dim=1).flatten(1))


class GprOdomNet(nn.Module):
    """The distance travelled between the window stamps of a pair, by one of two architectures
    (``cfg.architecture``): ``paper`` (the shipped reader), the paper's shared extractor ->
    dissimilarity path (|f1 - f2| with attention) and similarity path (cosine similarity of the two
    windows' high-level features) -> pooled, concatenated -> fully connected regression; ``block``,
    `BlockReader` over the pair's traces in squared time.

    Shape:
        prev, curr: ``(B, R, W)`` float32 windows, rows depth, columns traces (oldest first),
        R = ``cfg.rows``, W = ``cfg.window_traces``; any amplitude scale (with ``cfg.whiten_rows`` each
        row is first multiplied by its site's ``row_weight`` (sites + 1, R), 1 / the noise level at that
        depth as the training traces showed it; then each window loses its mean trace if
        ``cfg.remove_mean_trace`` and is normalised to unit RMS: `prepare`).
        site: ``(B,)`` int64 in ``[0, len(cfg.sites)]``; ``len(cfg.sites)`` (or ``None``) is the
        unknown site.
        output: ``(B,)`` float32 distance in metres (unsigned; may dip below 0 for a standing cart).

    Block internals for the defaults (R 201, W 64, k 8, 128 squared-time rows, channels 8-16-32-64):
    the block (B, 1, 128, 72) -> features (B, 64, 16, 9) -> mean and max over squared time (B, 64 x 2 x 9);
    head 1152 -> 64 -> 1. Parameters: 98,493 learned, ~9.8 M multiply-adds per pair.

    With ``cfg.dip_spectrum`` (paper only, not shipped) the head also gets `DipSpectrum` of the pair's block.

    Paper internals for the defaults (R 201, W 64, depth_pool 4, channels 8-16-32-64): pooled windows
    (B, 1, 50, 64) -> features (B, 64, 6, 8); dissimilarity pooled over traces into 4 depth
    bins (B, 256); similarity: cosine per channel over the 6 x 8 map (B, 64); head 320 -> 64 -> 1.
    Parameters: 47,438 learned (see `parameter_count`), ~6.7 M multiply-adds per reading (two per pair in eval
    mode with ``cfg.mirror_average``).
    """

    def __init__(self, cfg: ModelConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else ModelConfig()
        self.site_log_scale = nn.Parameter(torch.zeros(len(self.cfg.sites) + 1))
        if self.cfg.whiten_rows:
            # (sites + 1, R) weight per site and input row: 1 / the noise level there (set from training data)
            self.register_buffer("row_weight", torch.ones(len(self.cfg.sites) + 1, self.cfg.rows))
        # Label statistics (set from the training labels): the head regresses standardised distance.
        self.register_buffer("label_mean_m", torch.tensor(0.2))
        self.register_buffer("label_std_m", torch.tensor(0.1))
        if self.cfg.architecture == "block":
            self.block = BlockReader(self.cfg)
            return
        c = self.cfg.channels[-1]
        self.pool = DepthPool(self.cfg.depth_pool)
        self.extractor = FeatureExtractor(self.cfg.channels)
        self.attention = DifferenceAttention(c)
        self.depth_bins = nn.AdaptiveAvgPool1d(self.cfg.depth_bins)
        n_dip = 0
        if self.cfg.dip_spectrum:
            self.dip = DipSpectrum(self.cfg)
            n_dip = self.dip.n_features
        self.head = nn.Sequential(
            nn.Linear(c * self.cfg.depth_bins + c + n_dip, self.cfg.fc_hidden),
            nn.ReLU(),
            nn.Dropout(self.cfg.dropout),
            nn.Linear(self.cfg.fc_hidden, self.n_outputs),
        )

    @property
    def unknown_site(self) -> int:
        """The site index of the blind scale."""
        return len(self.cfg.sites)

    def site_index(self, site: str | None) -> int:
        """Index of a site name; None or "" is the unknown site; OdomInputError for another name."""
        if not site:
            return self.unknown_site
        if site not in self.cfg.sites:
            known = ", ".join(self.cfg.sites)
            raise OdomInputError(f"site {site!r} is not one the model knows ({known}, or empty)")
        return self.cfg.sites.index(site)

    def check_input(self, prev: torch.Tensor, curr: torch.Tensor, site: torch.Tensor | None) -> None:
        """OdomInputError unless prev and curr are (B, R, W) float tensors of the model's R and W."""
        want = (self.cfg.rows, self.cfg.window_traces)
        for name, x in (("prev", prev), ("curr", curr)):
            if not isinstance(x, torch.Tensor) or not x.is_floating_point():
                raise OdomInputError(f"GprOdomNet: {name} must be a float tensor, got {type(x).__name__}")
            if x.ndim != 3 or tuple(x.shape[1:]) != want:
                raise OdomInputError(
                    f"GprOdomNet: {name} must have shape (B, {want[0]}, {want[1]}), got {tuple(x.shape)}"
                )
        if prev.shape[0] != curr.shape[0]:
            raise OdomInputError(f"GprOdomNet: prev has {prev.shape[0]} windows, curr {curr.shape[0]}")
        if site is not None and (site.ndim != 1 or site.shape[0] != prev.shape[0]):
            raise OdomInputError(
                f"GprOdomNet: site must have shape ({prev.shape[0]},), got {tuple(site.shape)}"
            )

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """High-level feature map of windows ``(B, R, W)`` -> ``(B, C, H', W')``."""
        return self.extractor(self.pool(self.prepare(x)[:, None]))

    def prepare(self, x: torch.Tensor) -> torch.Tensor:
        """Windows ``(B, R, W)`` less their mean trace if ``cfg.remove_mean_trace``, then scaled to
        unit RMS -> ``(B, R, W)``."""
        return normalise(remove_mean_trace(x) if self.cfg.remove_mean_trace else x)

    @property
    def n_outputs(self) -> int:
        """Outputs of the regression head: the distance, and its log variance with ``cfg.variance_head``."""
        return 2 if self.cfg.variance_head else 1

    def forward(
        self, prev: torch.Tensor, curr: torch.Tensor, site: torch.Tensor | None = None
    ) -> torch.Tensor:
        return self.forward_with_log_var(prev, curr, site)[0]

    def forward_with_log_var(
        self, prev: torch.Tensor, curr: torch.Tensor, site: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The distance ``(B,)`` [m] and, with ``cfg.variance_head``, the log of its variance ``(B,)`` [log m^2]
        (None without). In eval mode with ``cfg.mirror_average``, the mean of the pair's reading and its mirror
        image's (``curr`` and ``prev`` reversed along the track, in that order), and the mean of their variances."""
        self.check_input(prev, curr, site)
        if self.training or not self.cfg.mirror_average:
            return self._read(prev, curr, site)
        b = prev.shape[0]
        both = None if site is None else torch.cat([site, site])
        m_prev, m_curr = mirror_pair(prev, curr)
        dist, log_var = self._read(torch.cat([prev, m_prev]), torch.cat([curr, m_curr]), both)
        dist = 0.5 * (dist[:b] + dist[b:])
        if log_var is not None:
            log_var = torch.logaddexp(log_var[:b], log_var[b:]) - math.log(2.0)
        return dist, log_var

    def _read(
        self, prev: torch.Tensor, curr: torch.Tensor, site: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """One reading of each pair (checked input): `forward_with_log_var` without the mirror."""
        b = prev.shape[0]
        if site is None:
            site = torch.full((b,), self.unknown_site, dtype=torch.long, device=prev.device)
        if self.cfg.whiten_rows:
            w = self.row_weight[site][:, :, None]
            prev, curr = prev * w, curr * w
        log_scale = self.site_log_scale[site]
        if self.cfg.architecture == "block":
            y = self.block(prev, curr)
        else:
            f = self.features(torch.cat([prev, curr], dim=0))
            f1, f2 = f[:b], f[b:]
            d = self.attention((f1 - f2).abs())
            dissimilar = self.depth_bins(d.mean(dim=3)).flatten(1)  # (B, C * bins)
            similar = nn.functional.cosine_similarity(f1.flatten(2), f2.flatten(2), dim=2, eps=1e-6)  # (B, C)
            parts = [dissimilar, similar]
            if self.cfg.dip_spectrum:
                parts.append(self.dip(pair_block(prev, curr, self.cfg.step_traces)))
            y = self.head(torch.cat(parts, dim=1))
        dist = (self.label_mean_m + self.label_std_m * y[:, 0]) * torch.exp(log_scale)
        if not self.cfg.variance_head:
            return dist, None
        return dist, y[:, 1] + 2.0 * (torch.log(self.label_std_m) + log_scale)

    def fused(self) -> GprOdomNet:
        """An eval-mode copy with each conv + batch norm folded into one conv (same outputs, faster)."""
        out = copy.deepcopy(self).eval()
        owner = out.block if self.cfg.architecture == "block" else out.extractor
        folded: list[nn.Module] = []
        for layer in owner.body:
            if isinstance(layer, nn.BatchNorm2d) and folded and isinstance(folded[-1], nn.Conv2d):
                folded[-1] = fuse_conv_bn_eval(folded[-1], layer)
            else:
                folded.append(layer)
        owner.body = nn.Sequential(*folded)
        return out

    def set_label_stats(self, mean_m: float, std_m: float) -> None:
        """Set the distance the head's output 0 and 1 stand for (mean and spread of the labels)."""
        self.label_mean_m.fill_(float(mean_m))
        self.label_std_m.fill_(max(float(std_m), 1e-4))


def parameter_count(model: nn.Module) -> int:
    """Number of learned parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
