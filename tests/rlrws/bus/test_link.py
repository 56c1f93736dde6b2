from __future__ import annotations

import pytest
from pydantic import ValidationError

from rlrws.bus.link import GilbertElliott, LinkEmulator, LinkSettings

Deliveries = list[list[tuple[bytes, float]]]


def _run(settings: LinkSettings, n: int = 5000, stream: str = "s") -> Deliveries:
    emulator = LinkEmulator(settings, stream)
    return [emulator.apply(b"\x00" * 8, k * 0.1) for k in range(n)]


def test_default_link_delays_exactly_150_ms() -> None:
    deliveries = LinkEmulator(LinkSettings()).apply(b"abc", 12.3)
    assert deliveries == [(b"abc", 12.3 + 0.150)]


def test_a_plain_link_draws_nothing_and_delays_as_the_full_one() -> None:
    """Constant delay, no loss, duplicate, reorder or corruption: the deliveries are those
    of every draw compared with zero, and the link's generator is left untouched."""
    plain = LinkSettings(latency_s=0.1, seed=3)
    emulator = LinkEmulator(plain, "s")
    state = emulator._rng.getstate()
    deliveries = [emulator.apply(b"\x01" * 8, k * 0.1) for k in range(100)]
    assert emulator._rng.getstate() == state
    assert deliveries == [[(b"\x01" * 8, k * 0.1 + 0.1)] for k in range(100)]
    assert emulator.counters["offered"] == 100


def test_same_seed_same_stream_is_reproducible_and_streams_differ() -> None:
    settings = LinkSettings(distribution="normal", jitter_s=0.02, loss_p=0.2, seed=7)
    assert _run(settings) == _run(settings)
    assert _run(settings) != _run(settings, stream="other")
    assert _run(settings) != _run(settings.model_copy(update={"seed": 8}))


@pytest.mark.parametrize("distribution", ["normal", "uniform", "exponential"])
def test_jitter_distributions_centre_on_latency(distribution: str) -> None:
    settings = LinkSettings(distribution=distribution, jitter_s=0.01)
    delays = [d[0][1] - k * 0.1 for k, d in enumerate(_run(settings))]
    assert min(delays) >= 0.0
    mean = sum(delays) / len(delays)
    expected = 0.160 if distribution == "exponential" else 0.150
    assert mean == pytest.approx(expected, abs=0.001)
    if distribution == "uniform":
        assert min(delays) >= 0.140 and max(delays) <= 0.160
    if distribution == "exponential":
        assert min(delays) >= 0.150


def test_independent_loss_rate() -> None:
    lost = sum(1 for d in _run(LinkSettings(loss_p=0.3), 20000) if not d)
    assert lost / 20000 == pytest.approx(0.3, abs=0.015)


def test_burst_loss_comes_in_runs() -> None:
    burst = GilbertElliott(p_good_to_bad=0.02, p_bad_to_good=0.2, loss_in_bad=1.0)
    outcome = [not d for d in _run(LinkSettings(burst=burst), 20000)]
    rate = sum(outcome) / len(outcome)
    assert rate == pytest.approx(0.02 / (0.02 + 0.2), abs=0.02)
    runs, length = [], 0
    for lost in outcome:
        if lost:
            length += 1
        elif length:
            runs.append(length)
            length = 0
    assert sum(runs) / len(runs) == pytest.approx(1 / 0.2, rel=0.15)


def test_duplicates_reorder_and_corruption() -> None:
    settings = LinkSettings(duplicate_p=0.5, reorder_p=0.5, reorder_delay_s=0.3, corrupt_p=0.5)
    emulator = LinkEmulator(settings)
    runs = [emulator.apply(b"\x00" * 8, k * 0.1) for k in range(4000)]
    copies = [len(d) for d in runs]
    assert set(copies) == {1, 2}
    assert sum(c == 2 for c in copies) / len(copies) == pytest.approx(0.5, abs=0.03)
    delays = {round(at - k * 0.1, 9) for k, d in enumerate(runs) for _, at in d}
    assert delays == {0.15, 0.45}
    corrupted = [p for d in runs for p, _ in d if p != b"\x00" * 8]
    assert all(sum(bin(b).count("1") for b in p) == 1 for p in corrupted)
    assert emulator.counters["corrupted"] == len(corrupted)
    assert emulator.counters["duplicated"] == sum(c - 1 for c in copies)


def test_settings_are_validated() -> None:
    with pytest.raises(ValidationError, match="jitter_s > 0 needs"):
        LinkSettings(jitter_s=0.01)
    with pytest.raises(ValidationError, match="reorder_delay_s"):
        LinkSettings(reorder_p=0.1)
    with pytest.raises(ValidationError):
        LinkSettings(loss_p=1.5)
    with pytest.raises(ValidationError):
        LinkSettings(latency_s=float("nan"))
    with pytest.raises(ValidationError, match="extra"):
        LinkSettings(latency_ms=150)  # type: ignore[call-arg]
