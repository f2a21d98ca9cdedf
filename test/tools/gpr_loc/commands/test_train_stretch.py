"""`gpr-loc train stretch` end to end: the shipped weights and gate on short generated held-out sequences."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from gpr_odom.inference import OdomEstimator
from gpr_odom.velocity import ReadingStretch
from gpr_odom.weights import read_manifest, shipped_weights_path
from gpr_training.odom.dataset import load_pairs


def _stretch(args):
    return subprocess.run([sys.executable, "-m", "gpr_loc.cli", "train", "stretch", *args],
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_the_stretch_is_written_beside_unchanged_weights_read_by_the_estimator_and_a_rerun_gives_it_again(tmp_path):
    from gpr_sim import SimConfig, simulate_to

    data = tmp_path / "data"
    names = [simulate_to(data, SimConfig(site=site, seed=7, duration_s=30.0)).name for site in ("nsh_b", "nsh_h")]
    weights = tmp_path / "w" / "odomnet.pt"
    weights.parent.mkdir()
    shutil.copy(shipped_weights_path(), weights)
    doc = read_manifest(shipped_weights_path())
    doc.pop("reading_stretch", None)  # the network's own readings, as `gpr-loc train odom` writes them
    doc["data"] = {**doc["data"], "validation_sequences": names}
    weights.with_suffix(".json").write_text(json.dumps(doc))

    out = tmp_path / "s" / "odomnet.pt"
    run = _stretch(["--odom-weights", str(weights), "--data-dir", str(data), "--min-pairs", "20", "--out", str(out)])
    assert run.returncode == 0, run.stderr
    assert "nsh_h    slope" in run.stdout and "2 held-out training sequences and 0 more" in run.stdout
    assert "nsh_b    not stretched:" in run.stdout  # the gate keeps few of its pairs in 30 s
    stretched = read_manifest(out)
    assert stretched["weights_sha256"] == doc["weights_sha256"]
    assert set(stretched["reading_stretch"]) == {"nsh_h"} and stretched["reading_stretch_fit"]["sequences"] == 2
    assert stretched["reading_stretch_fit"]["held_out_sequences"] == 2
    assert stretched["variance_model"]["gates_g"] == doc["variance_model"]["gates_g"]  # no pairs of its own here

    sp = load_pairs([data / names[1]])[0]  # nsh_h's pairs
    prev, curr = (sp.windows[idx[::10]].astype(np.float32) for idx in (sp.prev_idx, sp.curr_idx))
    plain = OdomEstimator.from_file(weights, site="nsh_h").estimate_batch(prev, curr)[0]
    assert (plain > 0.05).mean() > 0.5  # moving pairs, not stretched into the clip
    np.testing.assert_allclose(OdomEstimator.from_file(out, site="nsh_h").estimate_batch(prev, curr)[0],
                               ReadingStretch.from_list(stretched["reading_stretch"]["nsh_h"]).apply(plain),
                               rtol=1e-6, atol=1e-9)

    again = _stretch(["--odom-weights", str(out), "--data-dir", str(data), "--min-pairs", "20"])  # in place
    assert again.returncode == 0, again.stderr
    assert read_manifest(out)["reading_stretch"] == stretched["reading_stretch"]  # fitted on the network's readings
    assert read_manifest(out)["variance_model"] == stretched["variance_model"]

    # Each site is fitted on its own pairs: nsh_h's sequence alone, given as an extra sequence instead of the
    # held-out ones, gives its stretch again; a held-out sequence named again as an extra one counts once.
    alone = tmp_path / "alone" / "odomnet.pt"
    run = _stretch(["--odom-weights", str(out), "--no-held-out", "--extra-sequences", str(data / names[1]),
                    "--min-pairs", "20", "--out", str(alone)])
    assert run.returncode == 0, run.stderr
    assert "0 held-out training sequences and 1 more" in run.stdout
    fit = read_manifest(alone)
    assert fit["reading_stretch"] == stretched["reading_stretch"]
    assert fit["variance_model"]["nsh_h"] == stretched["variance_model"]["nsh_h"]
    assert fit["reading_stretch_fit"]["extra_sequences"] == [names[1]]
    twice = _stretch(["--odom-weights", str(out), "--data-dir", str(data), "--extra-sequences", str(data),
                      "--min-pairs", "20", "--out", str(alone)])
    assert twice.returncode == 0, twice.stderr
    assert "2 held-out training sequences and 0 more" in twice.stdout
    assert read_manifest(alone)["variance_model"] == stretched["variance_model"]

    undone = _stretch(["--odom-weights", str(out), "--data-dir", str(data), "--min-pairs", "100000"])
    assert undone.returncode == 0, undone.stderr
    back = read_manifest(out)
    assert back["reading_stretch"] == {} and back["variance_model"]["nsh_b"] == stretched["variance_model"]["nsh_b"]
    assert back["variance_model"]["nsh_h"] != stretched["variance_model"]["nsh_h"]  # the unstretched readings' again
    np.testing.assert_allclose(OdomEstimator.from_file(out, site="nsh_h").estimate_batch(prev, curr)[0], plain)


def test_weights_whose_held_out_sequences_are_missing_are_refused_naming_the_first(tmp_path):
    run = _stretch(["--data-dir", str(tmp_path)])
    assert run.returncode != 0 and "Traceback" not in run.stderr
    assert "held-out training sequences are not in" in run.stderr and "gpr-loc simulate --benchmark train" in run.stderr


def test_extra_sequences_the_network_trained_on_are_refused_and_so_is_fitting_on_nothing(tmp_path):
    trained = read_manifest(shipped_weights_path())["data"]["sequences"][0]
    (tmp_path / trained).mkdir()
    run = _stretch(["--no-held-out", "--extra-sequences", str(tmp_path), "--out", str(tmp_path / "w.pt")])
    assert run.returncode != 0 and "Traceback" not in run.stderr
    assert trained in run.stderr and "trained on this sequence" in run.stderr
    assert not (tmp_path / "w.json").exists()

    run = _stretch(["--no-held-out", "--out", str(tmp_path / "w.pt")])
    assert run.returncode != 0 and "Traceback" not in run.stderr and "name --extra-sequences" in run.stderr
