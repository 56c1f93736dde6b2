"""Designs: the grid is every combination; random and LHS are seeded and stay in range."""

from __future__ import annotations

from hil.campaign.design import plan_design
from hil.campaign.model import Design, Distribution, Range


def test_the_grid_is_every_combination_in_order() -> None:
    points = plan_design(Design(kind="grid"), {"a": [1, 2], "b": Range(start=0, stop=1, step=0.5)})
    assert points == [
        {"a": 1, "b": 0.0}, {"a": 1, "b": 0.5}, {"a": 1, "b": 1.0},
        {"a": 2, "b": 0.0}, {"a": 2, "b": 0.5}, {"a": 2, "b": 1.0},
    ]  # fmt: skip
    assert plan_design(Design(kind="grid"), {}) == [{}]


def test_random_and_lhs_are_seeded_and_in_range() -> None:
    factors = {
        "x": Distribution(distribution="uniform", low=0.1, high=0.5),
        "n": Distribution(distribution="normal", mean=10, std=2, integer=True),
        "k": ["a", "b", "c"],
    }
    for kind in ("random", "lhs"):
        first = plan_design(Design(kind=kind, count=30, seed=4), factors)
        assert first == plan_design(Design(kind=kind, count=30, seed=4), factors)
        assert first != plan_design(Design(kind=kind, count=30, seed=5), factors)
        assert all(0.1 <= p["x"] < 0.5 and isinstance(p["n"], int) for p in first)
        assert {p["k"] for p in first} == {"a", "b", "c"}


def test_a_latin_hypercube_uses_every_stratum_once() -> None:
    count = 10
    points = plan_design(
        Design(kind="lhs", count=count, seed=1),
        {"x": Distribution(distribution="uniform", low=0, high=1), "y": list(range(count))},
    )
    assert sorted(int(p["x"] * count) for p in points) == list(range(count))
    assert sorted(p["y"] for p in points) == list(range(count))
