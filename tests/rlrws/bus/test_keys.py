from __future__ import annotations

import pytest

from rlrws.bus import keys


def test_keys_of_the_architecture_table() -> None:
    prefix = "rlrws/run1"
    built = [
        keys.TRUTH_SIGNAL,
        keys.TRUTH_VEHICLES,
        keys.V2X_AIR,
        keys.OBU_V2X,
        keys.OBU_GNSS,
        keys.can("vehicle"),
        keys.WARNER_WARNING,
        keys.node_status("warner"),
        keys.CLOCK_GRANT,
        keys.clock_grant("warner"),
        keys.clock_ack("warner"),
    ]
    assert [keys.full_key(prefix, k) for k in built] == [
        "rlrws/run1/truth/signal",
        "rlrws/run1/truth/vehicles",
        "rlrws/run1/v2x/air",
        "rlrws/run1/obu/v2x",
        "rlrws/run1/obu/gnss",
        "rlrws/run1/can/vehicle",
        "rlrws/run1/warner/warning",
        "rlrws/run1/node/warner/status",
        "rlrws/run1/@clock/grant",
        "rlrws/run1/@clock/grant/warner",
        "rlrws/run1/@clock/ack/warner",
    ]
    assert keys.suffix_of(prefix, "rlrws/run1/can/vehicle") == "can/vehicle"
    assert [keys.is_control(k) for k in built].count(True) == 4


@pytest.mark.parametrize("bad", ["", "a/b", "*", "x" * 65, "café"])
def test_bad_chunks_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="must be 1-64 characters"):
        keys.can(bad)


def test_foreign_key_is_refused() -> None:
    with pytest.raises(ValueError, match="not under"):
        keys.suffix_of("rlrws/a", "rlrws/ab/x")


def test_the_lockstep_keys_are_out_of_reach_of_wildcards() -> None:
    """A `**` subscriber (the recorder) gets data and heartbeats, not grants and acks."""
    import zenoh

    everything = zenoh.KeyExpr(keys.full_key("rlrws/run1", "**"))
    clock = zenoh.KeyExpr(keys.full_key("rlrws/run1", keys.CLOCK_ALL))
    for suffix in (keys.CLOCK_GRANT, keys.clock_grant("warner"), keys.clock_ack("warner")):
        key = zenoh.KeyExpr(keys.full_key("rlrws/run1", suffix))
        assert not everything.intersects(key)
        assert clock.includes(key)
    for suffix in (keys.TRUTH_SIGNAL, keys.node_status("warner"), keys.can("vehicle")):
        assert everything.includes(zenoh.KeyExpr(keys.full_key("rlrws/run1", suffix)))


def test_the_can_handshake_key_is_out_of_reach_of_wildcards() -> None:
    """A `**` subscriber or a `can/*` one never sees the plugin's handshake key."""
    import zenoh

    ready = zenoh.KeyExpr(keys.full_key("rlrws/run1", keys.can_ready("vehicle")))
    assert str(ready) == "rlrws/run1/can/vehicle/@ready"
    for pattern in ("**", "can/**", "can/vehicle/*"):
        assert not zenoh.KeyExpr(keys.full_key("rlrws/run1", pattern)).intersects(ready)
