"""Windowed link faults on the emulator: each acts on the messages created in its window and
only there, on its own seeded stream, and a link without faults draws what it drew before."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError

from rlrws.bus.link import LinkEmulator, LinkSettings
from rlrws.messages.faults import FaultSpec

START_S, END_S = 10.0, 20.0
N = 300  # messages at 10 Hz: 0 .. 29.9 s
PAYLOAD = bytes(range(32))


def deliveries(*faults: dict[str, Any], **link: Any) -> list[list[tuple[bytes, float]]]:
    specs = tuple(
        FaultSpec(start_s=START_S, duration_s=END_S - START_S, seed=11, **f) for f in faults
    )
    emulator = LinkEmulator(LinkSettings(**{"latency_s": 0.15, **link}, faults=specs), "rsu/air")
    return [emulator.apply(PAYLOAD, k * 0.1) for k in range(N)]


CLEAN = deliveries()


def created(k: int) -> float:
    return k * 0.1


def split(faulty: list[list[tuple[bytes, float]]]) -> list[int]:
    """The indices whose deliveries differ from the clean link's; all must be in the window."""
    changed = [k for k in range(N) if faulty[k] != CLEAN[k]]
    assert changed, "the fault changed nothing"
    assert all(START_S <= created(k) < END_S for k in changed), changed
    return changed


def test_latency_step_delays_every_message_of_the_window() -> None:
    faulty = deliveries({"kind": "link-latency", "params": {"extra_s": 0.4}})
    changed = split(faulty)
    assert len(changed) == 100
    assert all(len(faulty[k]) == 1 and faulty[k][0][0] == PAYLOAD for k in changed)
    assert [faulty[k][0][1] - created(k) for k in changed] == pytest.approx([0.55] * 100)


def test_jitter_adds_delay_never_removes_any() -> None:
    faulty = deliveries({"kind": "link-jitter", "params": {"jitter_s": 0.1}})
    extra = [faulty[k][0][1] - created(k) - 0.15 for k in split(faulty)]
    assert min(extra) >= 0.0 and max(extra) <= 0.2
    assert sum(extra) / len(extra) == pytest.approx(0.1, abs=0.02)


def test_loss_burst_and_loss_drop_in_the_window_only() -> None:
    loss = deliveries({"kind": "link-loss"})
    assert [k for k in range(N) if loss[k] == []] == split(loss) == list(range(100, 200))
    burst = deliveries(
        {"kind": "link-burst-loss", "params": {"p_good_to_bad": 0.2, "p_bad_to_good": 0.2}}
    )
    gone = [k for k in split(burst) if burst[k] == []]
    assert 20 < len(gone) < 80
    assert any(b - a == 1 for a, b in zip(gone, gone[1:], strict=False))  # bursts


def test_duplicate_reorder_corrupt() -> None:
    dup = deliveries({"kind": "link-duplicate", "params": {"duplicate_p": 1.0, "delay_s": 0.05}})
    assert all(
        len(dup[k]) == 2 and dup[k][1][1] - dup[k][0][1] == pytest.approx(0.05) for k in split(dup)
    )
    late = deliveries({"kind": "link-reorder", "params": {"reorder_p": 0.5, "delay_s": 0.25}})
    held = split(late)
    assert 25 < len(held) < 75
    assert any(late[k][0][1] > late[k + 1][0][1] for k in held if k + 1 < N)  # overtaken
    bad = deliveries({"kind": "link-corrupt", "params": {"bits": 2}})
    for k in split(bad):
        flipped = sum(bin(a ^ b).count("1") for a, b in zip(bad[k][0][0], PAYLOAD, strict=True))
        assert flipped in (0, 2) and bad[k][0][1] == CLEAN[k][0][1]


def test_the_fault_stream_is_its_own() -> None:
    loss = {"kind": "link-loss", "params": {"loss_p": 0.5}}
    a = deliveries(loss, distribution="uniform", jitter_s=0.02)
    assert a == deliveries(loss, distribution="uniform", jitter_s=0.02)
    base = deliveries(distribution="uniform", jitter_s=0.02)
    # the link's own jitter draws are the same with the fault: a message it lets through
    # arrives exactly when it would have without it
    assert all(a[k] in ([], base[k]) for k in range(N))


def test_a_link_refuses_other_kinds_and_bad_parameters() -> None:
    with pytest.raises(ValidationError, match="unknown fault kind 'rsu-outage'"):
        LinkSettings(faults=(FaultSpec(kind="rsu-outage"),))
    with pytest.raises(ValidationError, match="params.extra: unknown key"):
        LinkSettings(faults=(FaultSpec(kind="link-latency", params={"extra": 1.0}),))
