"""Simulated drivers: pure functions of time, ego truth and warning."""

from __future__ import annotations

import pytest
from pydantic import BaseModel, ConfigDict, Field
from support.ego import ego
from support.received import received

import hil.sim.drivers
from hil.cli.main import build_parser
from hil.scenarios import load_scenario
from hil.scenarios.driver_params import DRIVERS, driver_names, validate_driver_params
from hil.scenarios.model import Scenario
from hil.sim.drivers import DRIVER_CLASSES, FixedView, make_driver, obeys_signals, registered
from hil.sim.warning import ReceivedWarning
from rlrws.bus.envelope import Envelope
from rlrws.common.types import WarningStatus
from rlrws.messages.truth import VehicleTruth
from rlrws.messages.warning import WarningMessage


def warn(
    value: float,
    t_s: float = 0.0,
    status: WarningStatus = WarningStatus.OK,
    graded: bool = True,
) -> ReceivedWarning:
    color = "red" if value > 60 else "yellow" if value >= 10 else "green"
    return received(t_s, value, color, status, graded=graded)


def step(value: float) -> ReceivedWarning:
    """A step warning (warn or not), as the baseline gives."""
    return warn(value, graded=False)


def test_compliant_follows_the_paper_model() -> None:
    d = make_driver("compliant", {})
    assert d.accel(0.0, ego(-300), warn(30.0)) == pytest.approx(-1.5)
    assert d.accel(0.0, ego(-300), warn(-20.0)) == pytest.approx(1.0)
    assert d.accel(0.0, ego(-300), None) is None
    assert d.accel(0.0, ego(-300), warn(30.0, status=WarningStatus.NO_SPAT)) is None
    assert d.accel(0.0, ego(5), warn(0.0, status=WarningStatus.PASSED)) is None
    assert not d.obeys_signals


def test_compliant_with_baseline_brakes_at_fixed_decel_just_in_time() -> None:
    d = make_driver("compliant", {"baseline_decel_mps2": 3.0, "stop_margin_m": 1.0})
    v = 24.6
    brake_from_m = v * v / (2 * 3.0) + 1.0  # 101.9 m
    assert d.accel(0.0, ego(-400, v), step(100.0)) is None  # warned, too early to brake
    a = d.accel(0.0, ego(-brake_from_m + 0.5, v), step(100.0))
    assert a is not None and a == pytest.approx(-3.0, rel=0.02)
    assert d.accel(0.0, ego(-brake_from_m + 0.5, v), step(0.0)) is None  # not warned
    late = d.accel(0.0, ego(-40, v), step(100.0))
    assert late is not None and late < -7.0  # warned late: brakes harder than comfortable
    assert d.accel(0.0, ego(-3, 0.0), step(100.0)) == 0.0  # stopped and warned: stays


def test_baseline_stop_is_smooth_and_ends_just_before_the_bar() -> None:
    d = make_driver("compliant", {})
    x, v, accels = -400.0, 24.6, []
    for k in range(400):
        a = d.accel(0.1 * k, ego(x, v), step(100.0))
        if accels and a is None:
            pytest.fail(f"the stop was abandoned at x = {x:.1f} m")
        if a is not None:
            accels.append(a)
        v_next = max(0.0, v + (a or 0.0) * 0.1)
        x += 0.5 * (v + v_next) * 0.1
        v = v_next
    assert v == 0.0 and -2.0 < x < 0.0
    assert min(accels) == pytest.approx(-3.0, abs=0.1)  # about constant, comfortable


def test_ignore_until_distance_then_latched() -> None:
    d = make_driver("ignore-until", {"distance_m": 100.0, "on_red": False})
    assert d.accel(0.0, ego(-300), warn(90.0)) is None  # red, but on_red is off
    assert d.accel(1.0, ego(-99), warn(40.0)) == pytest.approx(-2.0)
    assert d.accel(2.0, ego(-300), warn(40.0)) == pytest.approx(-2.0)  # latched


def test_ignore_until_red_warning() -> None:
    d = make_driver("ignore-until", {"on_red": True})
    assert d.accel(0.0, ego(-300), warn(60.0)) is None  # 60 is still yellow
    assert d.accel(1.0, ego(-250), warn(61.0)) == pytest.approx(-3.05)
    assert d.accel(2.0, ego(-200), warn(20.0)) == pytest.approx(-1.0)


def test_reaction_delay_acts_on_the_warning_shown_delay_earlier() -> None:
    d = make_driver("reaction-delay", {"delay_s": 1.0})
    seen = []
    for k in range(30):
        t = 0.1 * k
        w = warn(20.0 if t < 1.0 else 80.0, t_s=t)
        seen.append(d.accel(t, ego(-300), w))
    assert seen[0] is None  # nothing shown a second ago yet
    assert seen[10] == pytest.approx(-1.0)  # at 1.0 s: the warning of 0.0 s
    assert seen[19] == pytest.approx(-1.0)  # at 1.9 s: still the one of 0.9 s
    assert seen[20] == pytest.approx(-4.0)  # at 2.0 s: the one of 1.0 s


def test_partial_applies_a_fraction() -> None:
    d = make_driver("partial", {"fraction": 0.25})
    assert d.accel(0.0, ego(-300), warn(80.0)) == pytest.approx(-1.0)
    assert d.accel(0.0, ego(-300), None) is None


def test_sumo_default_and_red_runner_never_act() -> None:
    default = make_driver("sumo-default", {})
    runner = make_driver("red-runner", {})
    assert default.obeys_signals and not runner.obeys_signals
    for d in (default, runner):
        assert d.accel(0.0, ego(-50), warn(100.0)) is None


@pytest.mark.parametrize(
    ("name", "params", "match"),
    [
        ("partial", {"fraction": 2.0}, "fraction"),
        ("partial", {"fracton": 0.5}, "fracton"),
        ("ignore-until", {"on_red": False}, "never acts"),
        ("red-runner", {"delay_s": 1.0}, "delay_s"),
        ("nobody", {}, "unknown driver"),
    ],
)
def test_bad_params_are_named(name: str, params: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate_driver_params(name, params)


def test_a_step_warning_is_answered_by_a_timed_stop_whoever_sends_it() -> None:
    d = make_driver("compliant", {})
    assert d.accel(0.0, ego(-400), warn(100.0)) == pytest.approx(-5.0)  # graded: -u/20
    assert d.accel(0.0, ego(-400), step(100.0)) is None  # step: too early to brake


def test_the_driver_reads_the_warning_message() -> None:
    w = ReceivedWarning.from_message(
        WarningMessage.from_dict(
            {
                "t_s": 1.0,
                "value": 70.0,
                "color": "red",
                "diameter": 1.0,
                "advised_accel_mps2": -3.5,
                "status": "ok",
                "algorithm": "mpc",
                "solver": "qp",
                "solver_status": "solved",
                "solve_ms": 4.0,
                "extra": 1,
            }
        ),
        Envelope("rlrws-warner", 1, created_s=1.25, deliver_at_s=1.4),
    )
    assert w.is_red and w.status is WarningStatus.OK and w.graded
    assert w.created_s == 1.25  # the envelope's, not the message's t_s


def test_every_driver_of_the_table_has_its_class_of_that_name() -> None:
    assert sorted(DRIVER_CLASSES) == sorted(DRIVERS) == list(driver_names())
    for name, cls in DRIVER_CLASSES.items():
        assert cls.name == name
        driver = make_driver(name, {})
        assert isinstance(driver, cls) and driver.obeys_signals is cls.obeys_signals
    assert [n for n in driver_names() if obeys_signals(n)] == ["sumo-default"]


class _HardBrakeParams(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    decel_mps2: float = Field(6.0, gt=0)


def test_a_new_driver_is_one_class_and_one_table_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    """One entry in the table (name and params model), one registered class: the scenario
    file, `make_driver`, whether SUMO lets it run the red and `--driver` all know it."""
    parser = build_parser()
    with pytest.raises(SystemExit):  # not a choice before it exists
        parser.parse_args(["run", "single-red", "--driver", "hard-braker"])
    monkeypatch.setitem(DRIVERS, "hard-braker", _HardBrakeParams)  # the table entry
    monkeypatch.setattr(hil.sim.drivers, "DRIVER_CLASSES", dict(DRIVER_CLASSES))

    @registered
    class HardBraker(FixedView):  # the class: it never looks at the light
        name = "hard-braker"
        obeys_signals = False

        def __init__(self, params: _HardBrakeParams) -> None:
            self.params = params

        def accel(self, now_s: float, ego: VehicleTruth, w: ReceivedWarning | None) -> float | None:
            return None if w is None else -self.params.decel_mps2

    driver = make_driver("hard-braker", {"decel_mps2": 7.5})
    assert isinstance(driver, HardBraker) and not obeys_signals("hard-braker")
    assert driver.accel(0.0, ego(-100), warn(50.0)) == -7.5
    assert not driver.sees_signal(0.0, ego(-100), warn(50.0)) and driver.sumo_driving is None
    with pytest.raises(ValueError, match="decel"):
        make_driver("hard-braker", {"decel": 7.5})
    data = load_scenario("single-red").model_dump(exclude_unset=True)
    sc = Scenario.model_validate({**data, "driver": {"name": "hard-braker"}})
    assert sc.driver.name == "hard-braker"
    args = build_parser().parse_args(["run", "single-red", "--driver", "hard-braker"])
    assert args.driver == "hard-braker"


def test_a_scenario_naming_no_such_driver_is_refused_with_the_known_ones() -> None:
    data = load_scenario("single-red").model_dump(exclude_unset=True)
    with pytest.raises(ValueError, match=r"unknown driver 'nobody' \(known: compliant, "):
        Scenario.model_validate({**data, "driver": {"name": "nobody"}})
    with pytest.raises(ValueError, match="unknown driver 'complaint'; did you mean 'compliant'"):
        Scenario.model_validate({**data, "driver": {"name": "complaint"}})
