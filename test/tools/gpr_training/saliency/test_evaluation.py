"""Table I and the classifier scores against hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gpr_training.errors import TrainingInputError
from gpr_training.saliency.evaluation import (
    classifier_scores,
    format_classifier_scores,
    format_table_one,
    table_one,
)

EST = np.array([0.10, 0.20, 0.30, 0.40, 0.50, 0.0])
TRUE = np.array([0.10, 0.23, 0.26, 0.40, 0.47, np.nan])
SITE = np.array(["a", "a", "a", "b", "b", "b"])
MASK = np.isfinite(TRUE)


def test_table_one_gives_the_rmse_of_all_and_of_each_gates_kept_pairs_per_site_and_overall():
    keep = {"hvs": np.array([True, True, False, True, False, False]), "hv": np.array([False] * 6)}
    t = table_one(EST, TRUE, SITE, keep, mask=MASK)
    assert t.columns == ("all", "hvs", "hv") and t.groups == ("a", "b", "overall")
    assert t.cells["a"]["all"].rmse_m == pytest.approx(math.sqrt((0.03**2 + 0.04**2) / 3))
    assert t.cells["a"]["hvs"].rmse_m == pytest.approx(math.sqrt(0.03**2 / 2))
    assert t.cells["a"]["hvs"].kept_fraction == pytest.approx(2 / 3)
    assert t.cells["b"]["all"].n_pairs == 2 and t.cells["b"]["hvs"].rmse_m == pytest.approx(0.0)
    assert t.cells["overall"]["all"].rmse_m == pytest.approx(math.sqrt((0.03**2 + 0.04**2 + 0.03**2) / 5))
    assert t.cells["overall"]["hvs"].kept_fraction == pytest.approx(3 / 5)
    assert math.isnan(t.cells["overall"]["hv"].rmse_m) and t.cells["overall"]["hv"].kept_fraction == 0.0
    text = format_table_one(t)
    assert "HVS" in text and "overall" in text and "(0.60)" in text
    assert t.as_rows()[2]["rmse_hvs_cm"] == pytest.approx(100 * math.sqrt(0.03**2 / 3))


def test_table_one_refuses_unlabelled_pairs_inside_the_mask_and_a_gate_named_all():
    with pytest.raises(TrainingInputError, match="non-finite"):
        table_one(EST, TRUE, SITE, {})
    with pytest.raises(TrainingInputError, match="'all'"):
        table_one(EST, TRUE, SITE, {"all": MASK}, mask=MASK)
    with pytest.raises(TrainingInputError, match=r"expected shape \(6,\)"):
        table_one(EST, TRUE, SITE, {"hvs": MASK[:3]}, mask=MASK)


def test_precision_and_recall_count_salient_as_positive_per_site():
    labels = np.array([True, True, False, False, True, True])
    pred = np.array([True, False, True, False, True, True])
    out = classifier_scores(labels, pred, SITE, mask=MASK)
    a, b, total = out["a"], out["b"], out["overall"]
    assert (a.tp, a.fp, a.fn, a.tn) == (1, 1, 1, 0)
    assert (b.tp, b.fp, b.fn, b.tn) == (1, 0, 0, 1)
    assert total.precision == pytest.approx(2 / 3) and total.recall == pytest.approx(2 / 3)
    assert total.accuracy == pytest.approx(3 / 5)
    assert "0.67 / 0.67" in format_classifier_scores({"hvs": out})


def test_a_gate_that_keeps_nothing_has_no_precision():
    out = classifier_scores(np.array([True, False]), np.array([False, False]), np.array(["a", "a"]))
    assert math.isnan(out["a"].precision) and out["a"].recall == 0.0
