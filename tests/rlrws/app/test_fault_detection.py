"""What the warner detects of each fault, and how fast it recovers (in-process chain: the
RSU's and OBU's logic with their faults, the links, the warner's shell; `fault_chain`).

The warner checks its inputs at every prediction (5 Hz) and, when they turn bad between two
warnings, issues a degraded warning at once (`WarnerShell.alarm`). A fault it can see in a
SPaT's content (its timestamp, its intersection, its signal groups, its timing) is therefore
`degraded` at the first prediction after the first faulty SPaT arrives: at most 0.2 s after
it reaches the warner, the link latency after the fault starts. A SPaT that stops arriving is
stale `spat_max_age_s` (0.5 s) after the last one, and shown at the next prediction: at most
0.7 s after the last good SPaT reached the warner. Both are within the 1 s required. The
first consistent SPaT after the fault clears it: the next warning (1 Hz), at most 1 s after
that SPaT reached the warner, is not degraded. A degraded warning is never coloured.
"""

from __future__ import annotations

from typing import Any

import pytest
from support.fault_chain import (
    CONTENT_S,
    END_S,
    LATENCY_S,
    SILENCE_S,
    SPAT_MAX_AGE_S,
    START_S,
    WARN_PERIOD_S,
    run_chain,
)

from rlrws.app.monitor import MonitorSettings
from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningStatus

DETECTED: list[tuple[str, dict[str, Any], tuple[str, ...], float]] = [
    ("spat-frozen", {}, ("timestamp",), CONTENT_S + SPAT_MAX_AGE_S),  # once 0.5 s old
    ("spat-stale-timestamp", {"age_s": 2.0}, ("timestamp",), CONTENT_S),
    # the RSU's clock also moves every end it sends: when it steps back, the ends jump
    ("rsu-clock-offset", {"offset_s": 2.0}, ("ahead", "end jump"), CONTENT_S),
    ("rsu-clock-offset", {"offset_s": -2.0}, ("timestamp", "end jump"), CONTENT_S),
    # held apart as another intersection: the ego's own has no fresh SPaT
    ("spat-intersection-id-wrong", {}, ("stale: spat",), SILENCE_S),
    ("spat-revision-mismatch", {}, ("lacks signal groups",), CONTENT_S),
    ("spat-timing-missing", {}, ("timing missing",), CONTENT_S),
    ("rsu-outage", {}, ("stale: spat",), SILENCE_S),
    ("rsu-restart", {}, ("stale: spat",), SILENCE_S),
    ("link-loss", {}, ("stale: spat",), SILENCE_S),
    # nothing arrives for 1 s: stale before the first late SPaT shows its lag beyond the bound
    ("link-latency", {"extra_s": 1.0}, ("stale: spat", "lag bound"), SILENCE_S),
    ("range-limit", {"range_m": 100.0}, ("stale: spat",), SILENCE_S),
]


HELD_S = {"rsu-clock-offset": MonitorSettings().stable_s}
"""Kinds whose end moves the SPaT's end times: the conflict monitor distrusts the SPaTs after
it for `stable_s` (rlrws.app.monitor)."""


@pytest.mark.parametrize(("kind", "params", "reasons", "within_s"), DETECTED)
def test_detected_within_its_bound_never_coloured_and_recovered(
    kind: str, params: dict[str, Any], reasons: tuple[str, ...], within_s: float
) -> None:
    held_s = HELD_S.get(kind, 0.0)
    warnings = run_chain(
        [{"kind": kind, "start_s": START_S, "duration_s": END_S - START_S, "params": params}]
    )
    degraded = [w for w in warnings if w.status is WarningStatus.DEGRADED and w.t_s > 5.0]
    assert degraded, "not detected"
    assert all(w.color == NO_COLOR for w in degraded)
    assert all(any(r in w.reason for r in reasons) for w in degraded), {w.reason for w in degraded}
    first, last = degraded[0].t_s, degraded[-1].t_s
    assert START_S < first <= START_S + within_s
    # degraded from the first detection to the end, and only there
    assert [w.t_s for w in degraded] == [w.t_s for w in warnings if first <= w.t_s <= last]
    assert END_S - WARN_PERIOD_S <= last < END_S + LATENCY_S + held_s + WARN_PERIOD_S
    # the first SPaT after the end reaches the warner LATENCY_S after it: the next warning
    # (at most 1 s later; after a jump, once the SPaTs were consistent for held_s) is the
    # core's again
    after = [w for w in warnings if w.t_s > last]
    assert after and after[0].status is WarningStatus.OK
    assert after[0].t_s <= END_S + LATENCY_S + held_s + WARN_PERIOD_S


def test_a_lag_within_the_bound_is_advised_on_once_it_is_the_usual_one() -> None:
    """SPaTs 0.75 s late (a deployment's lag, under the 1 s bound): stale while nothing
    arrives, degraded while the lag is new (older than the intersection's usual lag allows),
    then advice again with the timing made conservative and the warning saying so."""
    warnings = run_chain(
        [
            {
                "kind": "link-latency",
                "start_s": START_S,
                "duration_s": END_S - START_S,
                "params": {"extra_s": 0.6},
            }
        ]
    )
    during = [w for w in warnings if START_S < w.t_s <= END_S]
    degraded = [w for w in during if w.status is WarningStatus.DEGRADED]
    assert degraded and all(w.color == NO_COLOR for w in degraded)
    assert {"stale: spat", "usual"} <= {
        r for w in degraded for r in ("stale: spat", "usual") if r in w.reason
    }
    advised = [w for w in during if w.t_s > degraded[-1].t_s]
    assert advised and all(w.status is WarningStatus.OK for w in advised)
    assert all("0.75 s late on arrival" in w.reason for w in advised)
    assert degraded[-1].t_s <= START_S + 2 * WARN_PERIOD_S  # the usual lag: 10 of 20 SPaTs


def test_an_alarm_is_one_extra_warning_between_the_regular_ones() -> None:
    """The 1 Hz warnings go out as without the fault; the alarm adds one warning at the
    prediction that saw it, and none while the warning is degraded already."""
    clean = run_chain([])
    warnings = run_chain([{"kind": "rsu-outage", "start_s": START_S, "duration_s": 5.0}])
    regular = [w.t_s for w in warnings if round(w.t_s, 9) == round(w.t_s)]
    assert regular == [w.t_s for w in clean]
    extra = [w for w in warnings if w.t_s not in regular]
    assert [(w.t_s, w.status) for w in extra] == [(10.6, WarningStatus.DEGRADED)]
    assert "stale: spat" in extra[0].reason and extra[0].color == NO_COLOR


UNDETECTABLE: list[tuple[str, dict[str, Any]]] = [
    ("spat-likely-time-jump", {"jump_s": 5.0}),  # an estimate: it may move
    ("map-lane-offset", {"north_m": 3.0}),
    ("link-jitter", {"jitter_s": 0.1}),
    ("link-duplicate", {}),
    ("link-reorder", {"delay_s": 0.25}),
]


@pytest.mark.parametrize(("kind", "params"), UNDETECTABLE)
def test_plausible_faults_pass_unnoticed(kind: str, params: dict[str, Any]) -> None:
    """What looks like a real SPaT or MAP is taken: these faults show only in the warning's
    consequences (the rig's oracle and warning-quality scores,
    `tests/hil/faults/test_fault_runs.py`)."""
    warnings = run_chain(
        [{"kind": kind, "start_s": START_S, "duration_s": END_S - START_S, "params": params}]
    )
    assert [w.t_s for w in warnings if w.status is WarningStatus.DEGRADED and w.t_s > 5.0] == []


EDGES: list[tuple[str, dict[str, Any], str, tuple[float, ...]]] = [
    # the red's end sent 4 s early from START_S: it jumps there, and back at END_S
    ("spat-end-time-offset", {"offset_s": -4.0}, "spat end jump", (START_S, END_S)),
    # the red sent as permissive-Movement-Allowed: going back to red at END_S skips a yellow
    ("spat-state-wrong", {}, "spat skipped yellow", (END_S,)),
]


@pytest.mark.parametrize(("kind", "params", "reason", "edges"), EDGES)
def test_faults_that_hold_still_are_seen_where_they_move_the_timing(
    kind: str, params: dict[str, Any], reason: str, edges: tuple[float, ...]
) -> None:
    """A wrong but steady SPaT passes (its consequences show in the scores, as above); where
    it starts or ends, the timing jumps (the conflict monitor, rlrws.app.monitor), and the
    warning is degraded from the first prediction after, for `stable_s` after the last
    inconsistent SPaT."""
    held_s = MonitorSettings().stable_s
    warnings = run_chain(
        [{"kind": kind, "start_s": START_S, "duration_s": END_S - START_S, "params": params}]
    )
    degraded = [w for w in warnings if w.status is WarningStatus.DEGRADED and w.t_s > 5.0]
    for edge in edges:
        seen = [w.t_s for w in degraded if edge < w.t_s <= edge + CONTENT_S + 1e-9]
        assert seen, (edge, [w.t_s for w in degraded])
    for w in degraded:
        assert reason in w.reason and w.color == NO_COLOR
        assert any(e < w.t_s <= e + CONTENT_S + held_s + WARN_PERIOD_S for e in edges), w.t_s
    assert warnings[-1].status is WarningStatus.OK


def test_map_missing_from_the_start_degrades_until_the_first_map() -> None:
    warnings = run_chain([{"kind": "map-missing", "start_s": 0.0, "duration_s": 8.0}])
    for w in warnings:
        if 1.0 <= w.t_s <= 8.0:
            assert w.status is WarningStatus.DEGRADED and "map" in w.reason
        elif w.t_s >= 8.0 + LATENCY_S + WARN_PERIOD_S:
            assert w.status is WarningStatus.OK


def test_a_mid_run_map_outage_is_tolerated_for_map_max_age() -> None:
    """MAP geometry is static: a MAP that stops is stale only after `map_max_age_s` (10 s)."""
    warnings = run_chain([{"kind": "map-missing", "start_s": 5.0, "duration_s": 15.0}])
    stale = [w.t_s for w in warnings if w.status is WarningStatus.DEGRADED and w.t_s > 3.0]
    assert stale and 14.0 < stale[0] <= 16.0 and stale[-1] <= 20.0 + LATENCY_S + WARN_PERIOD_S


def test_a_gnss_link_outage_degrades_on_the_fix() -> None:
    warnings = run_chain(
        [{"kind": "link-loss", "target": "gnss", "start_s": START_S, "duration_s": END_S - START_S}]
    )
    degraded = [w for w in warnings if w.status is WarningStatus.DEGRADED and w.t_s > 5.0]
    assert degraded and all("gnss" in w.reason and w.color == NO_COLOR for w in degraded)
    assert START_S < degraded[0].t_s <= START_S + SILENCE_S
    assert degraded[-1].t_s < END_S + LATENCY_S + WARN_PERIOD_S
