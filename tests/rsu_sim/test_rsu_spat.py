"""SpatBuilder: truth end times survive SPaT encoding and come back on the receiver's clock."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from rlrws.common.types import Phase
from rlrws.j2735 import Spat, decode_frame, encode_frame
from rlrws.j2735.timefields import TIME_MARK_UNKNOWN_2016
from rlrws.j2735.timing import SpatTimeSource, movement_timing, spat_reference
from rlrws.messages.base import MessageError
from rlrws.messages.truth import SignalTruth
from rsu_sim.spat import SpatBuilder

T0 = datetime(2026, 12, 31, 23, 59, 50, tzinfo=UTC)  # the hour and the year roll over at t=10


def utc_at(t_s: float) -> datetime:
    return T0 + timedelta(seconds=t_s)


def to_clock_s(utc: datetime) -> float:
    return (utc - T0).total_seconds()


HEADER = {"t_s": 0.0, "utc": T0.isoformat(), "tls_id": "C", "phase_index": 0, "ego_signal_group": 2}
"""The fields of a signal truth besides its groups, at t = 0."""


def signal_truth(t_s: float) -> SignalTruth:
    return SignalTruth.from_dict(
        {
            "t_s": t_s,
            "utc": utc_at(t_s).isoformat(),
            "tls_id": "C",
            "phase_index": 0,
            "ego_signal_group": 2,
            "signal_groups": {
                "2": {
                    "state": "R",
                    "min_end_s": 12.0,
                    "max_end_s": 14.0,
                    "likely_end_s": 13.0,
                    "next": [
                        {"state": "G", "start_s": 13.0, "end_s": 43.0},
                        {"state": "Y", "start_s": 43.0, "end_s": 47.0},
                        {"state": "R", "start_s": 47.0, "end_s": 90.0},
                    ],
                },
                "4": {"state": "G", "min_end_s": 9.0, "max_end_s": 9.0, "likely_end_s": 9.0},
            },
        }
    )


def test_spat_round_trip_across_the_new_year_hour() -> None:
    builder = SpatBuilder(intersection_id=1821, utc_at=utc_at)
    msg = decode_frame(encode_frame(builder.build(signal_truth(8.0), now_s=8.0)))
    assert isinstance(msg, Spat)
    reference = spat_reference(msg, 1821, receiver_utc=utc_at(8.0))
    assert reference is not None and reference.source is SpatTimeSource.MOY
    timing = movement_timing(msg, 1821, 2, reference.utc, to_clock_s=to_clock_s, stamp_s=8.0)
    assert timing is not None
    phases = [ev.phase for ev in timing.events]
    assert phases == [Phase.RED, Phase.GREEN, Phase.YELLOW]  # max_events = 3
    first = timing.events[0]
    assert (first.min_end_s, first.likely_end_s, first.max_end_s) == pytest.approx(
        (12.0, 13.0, 14.0)
    )
    assert timing.events[1].likely_end_s == pytest.approx(43.0)
    assert timing.phase_at(20.0) is Phase.GREEN


def test_revision_counts_modulo_128() -> None:
    builder = SpatBuilder(intersection_id=1, utc_at=utc_at)
    revisions = [
        builder.build(signal_truth(0.0), 0.0).intersections[0].revision for _ in range(130)
    ]
    assert revisions[:2] == [0, 1] and revisions[127] == 127 and revisions[128] == 0


def test_far_end_times_are_unknown_not_wrapped() -> None:
    truth = SignalTruth.from_dict(
        {
            **HEADER,
            "signal_groups": {
                "2": {
                    "state": "R",
                    "min_end_s": 4000.0,
                    "max_end_s": 4000.0,
                    "likely_end_s": 4000.0,
                }
            },
        }
    )
    msg = decode_frame(encode_frame(SpatBuilder(1, utc_at).build(truth, now_s=0.0)))
    assert isinstance(msg, Spat)
    timing = movement_timing(msg, 1, 2, utc_at(0.0), to_clock_s=to_clock_s, stamp_s=0.0)
    assert timing is not None and timing.events[0].end_s() is None


def test_an_unchanged_truth_is_stamped_once() -> None:
    """A group's truth is the same for a whole phase: its TimeMarks are worked out for the
    first SPaT only; each later one asks the clock for its send time alone."""
    asked: list[float] = []

    def counting_utc_at(t_s: float) -> datetime:
        asked.append(t_s)
        return utc_at(t_s)

    builder = SpatBuilder(1, counting_utc_at)
    truth = signal_truth(0.0)
    first = builder.build(truth, now_s=1.0)
    asked.clear()
    second = builder.build(truth, now_s=1.1)
    assert asked == [1.1]
    assert second.intersections[0].states == first.intersections[0].states


def test_an_unchanged_truth_loses_end_times_that_leave_the_window() -> None:
    """The same truth, sent again once an end time is more than 30 min away (here: long
    past), carries it as unknown, as a SPaT built afresh does."""
    truth = signal_truth(0.0)
    builder = SpatBuilder(1, utc_at)
    early = builder.build(truth, now_s=8.0).intersections[0].states
    late = builder.build(truth, now_s=1830.0).intersections[0].states
    fresh = SpatBuilder(1, utc_at).build(truth, now_s=1830.0).intersections[0].states
    assert late == fresh != early
    assert late[1].events[0].min_end == TIME_MARK_UNKNOWN_2016


def test_unknown_state_carries_no_timing() -> None:
    truth = SignalTruth.from_dict(
        {
            **HEADER,
            "signal_groups": {
                "2": {"state": "?", "min_end_s": 1.0, "max_end_s": 1.0, "likely_end_s": 1.0}
            },
        }
    )
    spat = SpatBuilder(1, utc_at).build(truth, now_s=0.0)
    ev = spat.intersections[0].states[0].events[0]
    assert ev.min_end is None and ev.phase.value == "unavailable"


@pytest.mark.parametrize(
    ("group", "needle"),
    [
        ({"state": "B", "min_end_s": 1, "max_end_s": 1, "likely_end_s": 1}, "state"),
        ({"state": "R", "min_end_s": 3, "max_end_s": 1, "likely_end_s": 2}, "out of order"),
        ({"state": "R", "min_end_s": 1, "max_end_s": float("nan"), "likely_end_s": 1}, "max_end"),
        ({"state": "R"}, "min_end_s"),
    ],
)
def test_bad_truth_names_the_problem(group: dict[str, object], needle: str) -> None:
    with pytest.raises(MessageError, match=needle):
        SignalTruth.from_dict({"t_s": 0.0, "signal_groups": {"2": group}})
