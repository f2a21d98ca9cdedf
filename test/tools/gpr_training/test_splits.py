"""The validation split both training runs share."""

from __future__ import annotations

from gpr_training.splits import validation_sequences


def test_the_validation_sequences_are_the_last_of_each_site_in_data_order_and_never_all_of_one():
    names = ["a1", "b1", "a2", "a3", "b2", "c1"]
    sites = ["a", "b", "a", "a", "b", "c"]
    assert validation_sequences(names, sites, 2) == ["a2", "a3", "b2"]
    assert validation_sequences(names, sites, 1) == ["a3", "b2"]
    assert validation_sequences(names, sites, 0) == []
    assert validation_sequences(["x1", "x2"], ["x", "x"], 5) == ["x2"]
