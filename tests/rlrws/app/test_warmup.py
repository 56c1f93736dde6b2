"""The warner's warm-up: same warnings as without it, safe to skip, a failure only logged."""

from __future__ import annotations

import dataclasses
import logging

import pytest

from rlrws.app import warmup
from rlrws.app.warmup import WarmedCore, warm_up_prediction
from rlrws.core.types import Phase, PhaseEvent, SignalTiming, VehicleState, WarningOutput
from rlrws.core.warner import Warner

RED = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=40.0), PhaseEvent(Phase.GREEN)))


def approach(core: Warner | WarmedCore) -> list[WarningOutput]:
    """A lone car 250 m before a red at 24.6 m/s, observed at 10 Hz, 8 s of it."""
    out = []
    core.observe_signal(RED)
    for k in range(81):
        t = k / 10
        core.observe_ego(VehicleState(t, -250.0 + 24.6 * t, 24.6))
        core.observe_lead(None)
        core.observe_connected(())
        if k % 2 == 0:
            core.predict(t)
        if k % 10 == 0:  # compute time aside, every field must be equal
            out.append(dataclasses.replace(core.warn(t), solve_ms=0.0))
    return out


def test_warnings_are_those_of_the_bare_core() -> None:
    warmed = WarmedCore(Warner())
    warmed.start()
    warmed.start()  # idempotent
    got = approach(warmed)
    assert warmed.error is None
    assert got == approach(Warner())
    assert warmed.diagnostics == warmed.warner.diagnostics


def test_a_core_never_started_warms_up_at_its_first_use() -> None:
    warmed = WarmedCore(Warner())
    assert approach(warmed) == approach(Warner())


def test_a_failing_warm_up_is_logged_and_changes_nothing(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def broken(_warner: Warner) -> None:
        raise RuntimeError("no cache here")

    monkeypatch.setattr(warmup, "warm_up_prediction", broken)
    warmed = WarmedCore(Warner())
    with caplog.at_level(logging.WARNING, logger="rlrws.app"):
        got = approach(warmed)
    assert warmed.error == "RuntimeError: no cache here"
    assert "warm-up failed" in caplog.text
    assert got == approach(Warner())


def test_the_throwaway_prediction_leaves_the_warner_alone() -> None:
    warner = Warner()
    warm_up_prediction(warner)
    assert warner.diagnostics == Warner().diagnostics
    assert approach(warner) == approach(Warner())


def test_the_command_compiles_ahead_and_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    assert warmup.main() == 0
    assert "warner kernels ready in" in capsys.readouterr().out
