"""Freshness: missing or old SPaT/MAP/GNSS are stale; limits come from the settings."""

from __future__ import annotations

from rlrws.app.freshness import Freshness, Input, StalenessSettings


def all_seen(at_s: float) -> Freshness:
    f = Freshness(StalenessSettings())
    for name in Input:
        f.seen(name, at_s)
    return f


def test_nothing_received_is_all_stale() -> None:
    f = Freshness(StalenessSettings())
    assert f.stale(0.0) == (Input.SPAT, Input.MAP, Input.GNSS)
    assert f.ages(0.0)["spat"] is None


def test_spat_and_gnss_older_than_half_a_second_are_stale() -> None:
    f = all_seen(10.0)
    assert f.stale(10.5) == ()
    assert f.stale(10.6) == (Input.SPAT, Input.GNSS)
    assert f.ages(11.0)["spat"] == 1.0


def test_limits_are_configurable() -> None:
    f = Freshness(StalenessSettings(spat_max_age_s=3.0, gnss_max_age_s=3.0))
    for name in Input:
        f.seen(name, 0.0)
    assert f.stale(2.5) == ()
    assert not f.fresh(Input.RADAR, 2.5)
