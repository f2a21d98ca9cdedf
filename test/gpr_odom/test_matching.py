"""Pairs and decisions joined by pair index in a bounded buffer, in either order."""

from __future__ import annotations

from gpr_odom.matching import PairMatcher


def test_a_pair_and_its_decision_match_in_either_order():
    m = PairMatcher(8)
    assert m.add("pair", 0, "p0").matched == []
    assert m.add("decision", 0, True).matched == [("p0", True)]
    assert m.add("decision", 1, False).matched == []
    assert m.add("pair", 1, "p1").matched == [("p1", False)]
    assert m.waiting("pair") == m.waiting("decision") == 0


def test_entries_whose_partner_is_too_late_become_stale_and_are_counted():
    m = PairMatcher(4)
    m.add("pair", 0, "p0")
    m.add("decision", 1, True)
    events = m.add("pair", 5, "p5")  # 0 < 5 - 4: index 0 is stale
    assert events.stale == {"pair": 1, "decision": 0}
    events = m.add("pair", 6, "p6")  # 1 < 6 - 4
    assert events.stale == {"pair": 0, "decision": 1}
    late = m.add("decision", 0, True)
    assert late.refused == "stale" and late.matched == []


def test_a_side_never_holds_more_than_the_capacity():
    m = PairMatcher(3)
    stale = sum(m.add("pair", i, i).stale["pair"] for i in range(3)) + m.add("pair", 3, 3).stale["pair"]
    assert m.waiting("pair") == 3 and stale == 1
    assert m.add("decision", 1, True).matched == [(1, True)]


def test_a_repeated_index_is_refused_as_a_duplicate():
    m = PairMatcher(8)
    m.add("pair", 2, "a")
    assert m.add("pair", 2, "b").refused == "duplicate"
    m.add("decision", 2, True)
    assert m.add("decision", 2, True).refused == "duplicate"


def test_an_index_far_below_the_newest_is_a_restarted_stream_and_clears_the_buffer():
    m = PairMatcher(4)
    for i in range(100, 103):
        m.add("pair", i, i)
    events = m.add("pair", 0, "new")
    assert events.restarted and m.waiting("pair") == 1
    assert m.add("decision", 0, True).matched == [("new", True)]
