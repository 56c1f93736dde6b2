"""Each warning-quality score on a hand-made trajectory whose right answer is known."""

import math

import pytest
from support.received import received

from hil.judge.metrics import red_left_s
from hil.judge.need import Need
from hil.judge.quality import NeedStep, flip_flops, warning_quality
from rlrws.common.types import Phase

DT = 0.1


def steps(*spans: tuple[int, Need, float, float | None, str | None]) -> list[NeedStep]:
    """Spans of `n` steps: (n, need, speed, shown u, shown colour), driving 400 m out on a
    green (the light matters to `green_at_red_s` alone)."""
    out: list[NeedStep] = []
    for n, need, v, u, color in spans:
        for _ in range(n):
            t = len(out) * DT
            out.append(NeedStep(t, -400.0 + 10.0 * t, v, need, u, color, DT, Phase.GREEN))
    return out


def at_the_light(
    *spans: tuple[int, float, float, Phase, str | None], need: Need = Need.STOP
) -> list[NeedStep]:
    """Spans of `n` steps: (n, position, speed, the ego's signal, shown colour)."""
    out: list[NeedStep] = []
    for n, x, v, signal, color in spans:
        for _ in range(n):
            u = None if color is None else 0.0
            out.append(NeedStep(len(out) * DT, x, v, need, u, color, DT, signal))
    return out


def test_a_missed_warning() -> None:
    run = steps((50, Need.GO, 20.0, 0.0, "green"), (30, Need.STOP, 20.0, 5.0, "green"))
    q = warning_quality(run, [])
    assert q["stop_needed"] and q["missed"] and q["lead_time_s"] is None
    assert q["false_green_s"] == pytest.approx(3.0)


def test_a_warning_in_time_is_not_missed_and_has_its_lead_time() -> None:
    run = steps((10, Need.GO, 20.0, 0.0, "green"), (10, Need.STOP, 20.0, 30.0, "yellow"))
    q = warning_quality(run, [])
    assert not q["missed"]
    first = run[10]  # 390 m out at 20 m/s: a comfortable stop takes 20 + 66.7 m
    assert q["lead_time_s"] == pytest.approx((-first.x_m - 20.0 - 400.0 / 6.0) / 20.0)


def test_a_nuisance_warning() -> None:
    run = steps((20, Need.GO, 20.0, 40.0, "yellow"), (10, Need.GO, 20.0, 0.0, "green"))
    q = warning_quality(run, [])
    assert q["nuisance_s"] == pytest.approx(2.0)
    assert not q["stop_needed"] and not q["missed"]


def test_acceleration_advice_in_the_yellow() -> None:
    run = steps(
        (10, Need.STOP, 15.0, 13.0, "yellow"),
        (20, Need.STOP, 15.0, -7.6, "green"),
        (5, Need.STOP, 0.0, -2.0, "green"),  # standing: no longer counted
    )
    q = warning_quality(run, [])
    assert q["accel_advice_when_stop_needed_s"] == pytest.approx(2.0)
    assert q["false_green_s"] == pytest.approx(2.0)


def test_no_advice_is_never_scored_as_advice() -> None:
    run = steps((20, Need.STOP, 15.0, 0.0, "none"), (10, Need.STOP, 15.0, None, None))
    q = warning_quality(run, [])
    assert q["missed"] and q["accel_advice_when_stop_needed_s"] == 0.0
    assert q["false_green_s"] == 0.0


def test_a_flip_flop() -> None:
    colors = ["green", "yellow", "yellow", "green", "yellow", "red"]
    decisions = [received(float(k), 0.0, c, "ok") for k, c in enumerate(colors)]
    assert warning_quality(steps((1, Need.GO, 1.0, 0.0, "green")), decisions)["flip_flops"] == 2
    assert flip_flops(["green", "yellow", "red", "yellow", "green"]) == 1
    assert flip_flops(["green", "yellow", "red"]) == 0
    assert flip_flops(["yellow", "none", "yellow"]) == 0


def test_the_degraded_share_counts_decisions() -> None:
    decisions = [received(0.0, 0.0, "none", "degraded"), received(1.0, 0.0, "green", "ok")]
    q = warning_quality(steps((1, Need.GO, 1.0, 0.0, "green")), decisions)
    assert q["degraded_share"] == pytest.approx(0.5)
    assert warning_quality([], [])["degraded_share"] is None


def test_a_green_to_an_ego_standing_at_the_bar_on_red_is_green_at_red() -> None:
    run = at_the_light((30, -2.4, 0.0, Phase.RED, "green"), (10, -2.4, 0.0, Phase.RED, "red"))
    q = warning_quality(run, [])
    assert q["green_at_red_s"] == pytest.approx(3.0)
    assert q["false_green_s"] == 0.0  # under 2 m/s: the score this one exists beside


def test_a_green_far_out_to_an_ego_that_arrives_after_the_red_is_not_green_at_red() -> None:
    """platoon-queue's case: 458 m out at 24.6 m/s, the red ending in 6 s: no way of driving
    reaches the bar in the red (24.6 * 6 + 2.6 * 6^2 / 2 = 194.4 m), so the green (glide on)
    is right; the same ego 150 m out would be in the red by then."""

    def run(x_m: float) -> list[NeedStep]:
        return [
            NeedStep(k * DT, x_m, 24.6, Need.GO, 0.0, "green", DT, Phase.RED, 6.0 - k * DT)
            for k in range(10)
        ]

    assert warning_quality(run(-458.0), [])["green_at_red_s"] == 0.0
    assert warning_quality(run(-150.0), [])["green_at_red_s"] == pytest.approx(1.0)


def test_a_steps_red_lasts_until_the_first_step_that_is_not_red() -> None:
    times = [0.0, 0.1, 0.2, 0.3, 0.4]
    signals = [Phase.GREEN, Phase.RED, Phase.RED, Phase.GREEN, Phase.RED]
    assert red_left_s(times, signals) == pytest.approx([0.0, 0.2, 0.1, 0.0, math.inf])


def test_a_green_at_red_counts_at_any_speed_and_whatever_the_need() -> None:
    moving = at_the_light((20, -100.0, 12.0, Phase.RED, "green"), need=Need.GO)
    creeping = at_the_light((20, -3.0, 0.5, Phase.RED, "green"))
    assert warning_quality(moving, [])["green_at_red_s"] == pytest.approx(2.0)
    assert warning_quality(creeping, [])["green_at_red_s"] == pytest.approx(2.0)


def test_a_green_past_the_bar_on_a_green_or_in_the_yellow_is_not_green_at_red() -> None:
    past = at_the_light((10, 0.0, 5.0, Phase.RED, "green"), (10, 3.0, 5.0, Phase.RED, "green"))
    on_green = at_the_light((20, -50.0, 10.0, Phase.GREEN, "green"), need=Need.GO)
    in_yellow = at_the_light((20, -50.0, 10.0, Phase.YELLOW, "green"))
    for run in (past, on_green, in_yellow):
        assert warning_quality(run, [])["green_at_red_s"] == 0.0


def test_no_colour_and_a_stop_colour_at_red_are_not_green_at_red() -> None:
    run = at_the_light(
        (10, -2.4, 0.0, Phase.RED, None),
        (10, -2.4, 0.0, Phase.RED, "none"),
        (10, -2.4, 0.0, Phase.RED, "yellow"),
        (10, -2.4, 0.0, Phase.RED, "red"),
    )
    assert warning_quality(run, [])["green_at_red_s"] == 0.0
