"""Header-stamp checks at a node's input: unset, far future, and the order of one stream."""

from __future__ import annotations

from gpr_common.stamps import BACKWARDS, DUPLICATE, FUTURE, JUMP_BACK, UNSET, StampOrder, stamp_problem

NOW = 1_700_000_000 * 10**9


def test_a_zero_stamp_is_unset_and_a_stamp_past_the_limit_is_future():
    assert stamp_problem(0, NOW, max_future_ns=10**9) == UNSET
    assert stamp_problem(NOW + 10**9, NOW, max_future_ns=10**9) is None
    assert stamp_problem(NOW + 10**9 + 1, NOW, max_future_ns=10**9) == FUTURE
    assert stamp_problem(NOW - 3600 * 10**9, NOW, max_future_ns=10**9) is None


def test_the_future_check_is_off_before_the_clock_runs_or_with_a_zero_limit():
    assert stamp_problem(NOW, 0, max_future_ns=10**9) is None  # sim time before the first /clock
    assert stamp_problem(NOW + 10**18, NOW, max_future_ns=0) is None


def test_the_order_of_a_stream_tells_duplicates_small_steps_back_and_jumps_back_apart():
    order = StampOrder(jump_back_ns=10**9)
    assert order.check(NOW) is None
    order.accept(NOW)
    assert order.check(NOW + 1) is None
    assert order.check(NOW) == DUPLICATE
    assert order.check(NOW - 10**9) == BACKWARDS
    assert order.check(NOW - 10**9 - 1) == JUMP_BACK
    assert order.last_ns == NOW  # checking accepts nothing
    order.clear()
    assert order.check(NOW - 10**12) is None
