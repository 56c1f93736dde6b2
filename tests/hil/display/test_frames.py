"""The frames the pages get: the warning's own cue, or none where a display must show none;
never a green for a flagged warning or a hold at a red."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.display_recordings import warning
from support.warner_inputs import T0, spat_frame

from hil.display.frames import FrameBuilder, driver_cue, is_hold, kind_of
from rlrws.bus import keys
from rlrws.common.display import warning_cue
from rlrws.messages.heartbeat import Heartbeat


@pytest.mark.parametrize("value", [-20.0, 0.0, 9.9, 10.0, 35.0, 60.0, 60.1, 100.0])
def test_an_advice_is_painted_with_the_warnings_own_cue(value: float) -> None:
    cue = warning_cue(value)
    assert driver_cue(warning(1.0, value)) == {"color": cue.color, "diameter": cue.diameter}


@pytest.mark.parametrize("status", ["no_spat", "degraded", "passed", "invalid_input"])
def test_a_warning_without_advice_paints_no_circle(status: str) -> None:
    # even a (broken) warner's colour on it is not shown: these give no advice
    flagged = warning(1.0, 30.0, status=status)
    assert driver_cue(flagged) == {"color": "none", "diameter": 0.0}
    assert kind_of(flagged) == status


def test_a_fallback_keeps_its_safe_colour_but_is_never_green() -> None:
    assert driver_cue(warning(1.0, 30.0, status="fallback"))["color"] == "yellow"
    assert driver_cue(warning(1.0, -5.0, status="fallback"))["color"] == "none"


def test_a_hold_is_shown_in_words_and_never_green() -> None:
    held = warning(1.0, 10.0, reason="ok; hold", advised_accel_mps2=0.0)
    assert is_hold(held.reason) and kind_of(held) == "hold"
    assert driver_cue(held)["color"] == "yellow"  # the gate's raised value: the message's
    green_hold = warning(1.0, -20.0, reason="hold")
    assert driver_cue(green_hold)["color"] == "none"
    frame = FrameBuilder().frames(keys.WARNER_WARNING, "rlrws-warner", held.to_json_bytes(), 1.0)
    assert frame[0]["kind"] == "hold" and frame[0]["headline"].startswith("HOLD")
    assert "brake on" in frame[0]["action"]
    assert not is_hold("ok") and not is_hold("would enter on red: ...")


def test_shadow_warnings_are_not_the_driving_ones() -> None:
    builder = FrameBuilder()
    payload = warning(1.0, 30.0).to_json_bytes()
    (shadow,) = builder.frames(keys.shadow_warning("baseline"), "shadow-baseline", payload, 1.0)
    driving, link = builder.frames(keys.WARNER_WARNING, "rlrws-warner", payload, 1.0)
    assert not shadow["driving"] and driving["driving"]
    assert link["type"] == "link" and link["spat_age_s"] == 0.05


def test_a_malformed_message_gives_no_frame_and_is_counted() -> None:
    builder = FrameBuilder()
    assert builder.frames(keys.WARNER_WARNING, "rlrws-warner", b'{"t_s": "x"}', 1.0) == []
    assert builder.frames(keys.OBU_V2X, "obu-sim", b"\x00\x01", 1.0) == []
    assert builder.rejected == 2


def test_a_fault_counter_that_grows_is_an_active_fault_until_it_stops() -> None:
    builder = FrameBuilder()

    def beat(withheld: int) -> None:
        hb = Heartbeat(name="rsu-sim", state="ok", counters={"spat.withheld": withheld})
        builder.frames(keys.node_status("rsu-sim"), "rsu-sim", hb.to_json_bytes(), 1.0)

    def faults() -> list[str]:
        payload = warning(1.0, 30.0).to_json_bytes()
        return builder.frames(keys.WARNER_WARNING, "rlrws-warner", payload, 1.0)[1]["faults"]

    beat(0)
    assert faults() == []
    beat(3)
    assert faults() == ["rsu-sim: spat.withheld"]
    beat(3)
    assert faults() == []


def test_a_spat_gives_the_phase_and_countdown_of_the_egos_group() -> None:
    """Decoded by `rlrws.j2735` with the warner's timing rules: the red's end 9 s ahead."""
    builder = FrameBuilder(signal_group=2, utc_epoch=T0)
    (frame,) = builder.frames(keys.OBU_V2X, "obu-sim", spat_frame(1.0, 10.0), 1.0)
    assert frame["phase"] == "R" and frame["countdown_s"] == pytest.approx(9.0)
    other = FrameBuilder(signal_group=4, utc_epoch=T0)
    (frame,) = other.frames(keys.OBU_V2X, "obu-sim", spat_frame(1.0, 10.0), 1.0)
    assert frame["phase"] is None  # no such group in the SPaT: no timing shown
    assert FrameBuilder().frames(keys.OBU_V2X, "obu-sim", spat_frame(1.0, 10.0), 1.0) == []


def test_frames_are_json() -> None:
    builder = FrameBuilder()
    frames = builder.frames(keys.WARNER_WARNING, "rlrws-warner", warning(1, 50).to_json_bytes(), 1)
    assert json.loads(json.dumps(frames, allow_nan=False)) == frames


FUZZ = settings(max_examples=60, deadline=None)
SPAT = spat_frame(1.0, 10.0)
"""A SPaT sent at t = 1 s of group 2's red ending at t = 10 s (the tests' clock: UTC `T0`)."""
SHOWN_KEYS = (
    keys.WARNER_WARNING,
    keys.shadow_warning("baseline"),
    keys.TRUTH_SIGNAL,
    keys.TRUTH_VEHICLES,
    keys.OBU_V2X,
    keys.node_status("rsu-sim"),
)


@FUZZ
@given(
    key=st.sampled_from(SHOWN_KEYS),
    payload=st.one_of(
        st.binary(max_size=200),
        st.just(SPAT),
        st.binary(min_size=1, max_size=40).map(lambda tail: SPAT[:20] + tail),
        st.dictionaries(st.text(max_size=8), st.none() | st.floats() | st.text(max_size=5)).map(
            lambda d: json.dumps(d).encode()
        ),
    ),
)
def test_any_payload_gives_frames_or_is_counted(key: str, payload: bytes) -> None:
    """Whatever comes on a shown key, the builder answers with frames or counts a reject:
    it never raises (a replay or a live display must not stop on one bad message)."""
    builder = FrameBuilder(signal_group=2, utc_epoch=T0)
    frames = builder.frames(key, "someone", payload, 1.0)
    json.dumps(frames, allow_nan=False)  # what the page gets is JSON
