# The gpr-loc public benchmark: the synthetic CMU-GPR sequences that every training and
# evaluation run reads. A sequence is fully defined by (site, seed, duration_s) and is
# generated with the default sensor figures of gpr_sim.config.SimConfig:
#
#     gpr-loc simulate --benchmark all --out data/benchmark
#
# Rules, checked whenever the file is loaded (gpr_sim.benchmark.load_benchmark):
#   - per site, the train sequences add up to at least 900 s (15 min);
#   - per site, at least 6 validation and 6 test sequences, each at least 150 s long (the
#     trajectory design keeps the cart moving so that 150 s always cover more than 60 m; a
#     test checks it);
#   - a (site, seed) pair appears only once, so no two splits share a subsurface.
# The protocol: models train on `train`; every choice of recipe, architecture, threshold, prior
# or label rule is made on `val`; `test` is only reported (`gpr-loc evaluate --split val|test`).
# The training split is many short sequences (72 x 80 s per site) rather than a few long ones:
# every seed is a new subsurface, and an odometry network needs many to generalise to unseen ones
# (with 12 or 36 per site GPR-OdomNet reads validation no better; README, "Reading the radar").
# An entry is one seed, {seed: N, duration_s: S}, or a range, {seeds: [FIRST, LAST], duration_s: S}.
# The whole benchmark (23760 s of data) generates in a few minutes on one core.
version: 1
sites:
  gates_g:
    train:
      - {seeds: [101, 172], duration_s: 80}
    val:
      - {seed: 801, duration_s: 180}
      - {seed: 802, duration_s: 180}
      - {seed: 803, duration_s: 180}
      - {seed: 804, duration_s: 180}
      - {seed: 805, duration_s: 180}
      - {seed: 806, duration_s: 180}
    test:
      - {seed: 901, duration_s: 180}
      - {seed: 902, duration_s: 180}
      - {seed: 903, duration_s: 180}
      - {seed: 904, duration_s: 180}
      - {seed: 905, duration_s: 180}
      - {seed: 906, duration_s: 180}
  nsh_b:
    train:
      - {seeds: [101, 172], duration_s: 80}
    val:
      - {seed: 801, duration_s: 180}
      - {seed: 802, duration_s: 180}
      - {seed: 803, duration_s: 180}
      - {seed: 804, duration_s: 180}
      - {seed: 805, duration_s: 180}
      - {seed: 806, duration_s: 180}
    test:
      - {seed: 901, duration_s: 180}
      - {seed: 902, duration_s: 180}
      - {seed: 903, duration_s: 180}
      - {seed: 904, duration_s: 180}
      - {seed: 905, duration_s: 180}
      - {seed: 906, duration_s: 180}
  nsh_h:
    train:
      - {seeds: [101, 172], duration_s: 80}
    val:
      - {seed: 801, duration_s: 180}
      - {seed: 802, duration_s: 180}
      - {seed: 803, duration_s: 180}
      - {seed: 804, duration_s: 180}
      - {seed: 805, duration_s: 180}
      - {seed: 806, duration_s: 180}
    test:
      - {seed: 901, duration_s: 180}
      - {seed: 902, duration_s: 180}
      - {seed: 903, duration_s: 180}
      - {seed: 904, duration_s: 180}
      - {seed: 905, duration_s: 180}
      - {seed: 906, duration_s: 180}
