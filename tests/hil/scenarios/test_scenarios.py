"""Scenario files: the built-ins load, bad files fail naming the bad key, timing is as designed."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.scenarios.loader import (
    BUILTIN_DIR,
    BUILTIN_SCENARIOS,
    ScenarioError,
    builtin_names,
    load_scenario,
)
from hil.scenarios.model import Check
from hil.scenarios.signal import GroupTimeline, SignalPhase, SignalPlan, group_truth
from rlrws.common.types import Phase

FREE_FLOW_MPS = 24.6


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtin_loads_with_defaults_from_the_paper(name: str) -> None:
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.link.latency_s == pytest.approx(0.150)
    assert sc.v2x_range_m == 500.0 and sc.radar_range_m == 150.0
    assert sc.utc_t0.utcoffset() is not None
    metrics = {c.metric for c in sc.acceptance}
    assert {"red_light_violation", "collision"} <= metrics
    never_green_at_red = Check(
        name="no green shown at a red, at any speed",
        metric="warning_quality.green_at_red_s",
        op="<=",
        limit=0.0,
    )
    assert never_green_at_red in sc.acceptance
    assert sc.lead_info == ("none" if name.startswith("road-") else "radar")


def test_builtin_files_and_names_agree() -> None:
    assert sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")) == sorted(BUILTIN_SCENARIOS)


def test_the_builtins_come_in_their_files_order_the_suite_reports_in() -> None:
    orders = [load_scenario(name).builtin_order for name in BUILTIN_SCENARIOS]
    assert None not in orders and orders == sorted(orders) and len(set(orders)) == len(orders)
    assert BUILTIN_SCENARIOS[:3] == ("single-red", "single-green-to-red", "single-ignore")
    assert BUILTIN_SCENARIOS[-1] == "flow-red"


def test_a_file_in_the_folder_is_a_builtin_in_its_place(tmp_path: Path) -> None:
    """A built-in is its file alone: its `builtin_order` places it, one without comes last,
    ties and the unordered by name."""
    for name, order in [("b", 20), ("a", 20), ("c", 10), ("z", None), ("y", None)]:
        line = "" if order is None else f"builtin_order = {order}\n"
        (tmp_path / f"{name}.toml").write_text(f'name = "{name}"\n{line}')
    assert builtin_names(tmp_path) == ("c", "a", "b", "y", "z")
    (tmp_path / "bad.toml").write_text('builtin_order = "first"\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml.*builtin_order"):
        builtin_names(tmp_path)


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(ScenarioError, match="single-red.*platoon-queue"):
        load_scenario("no-such-scenario")


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _base() -> str:
    return (BUILTIN_DIR / "single-red.toml").read_text()


def test_unknown_key_is_named(tmp_path: Path) -> None:
    path = _write(tmp_path, _base().replace("speed_mps = 24.6", "speedd_mps = 24.6"))
    with pytest.raises(ScenarioError, match=r"ego\.speedd_mps: unknown key"):
        load_scenario(path)


def test_misspelt_link_key_fails_at_load_on_one_line(tmp_path: Path) -> None:
    text = _base().replace("link = { latency_s = 0.150 }", "link = { latecny_s = 0.15 }")
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, text))
    message = str(err.value)
    assert "link.latecny_s: unknown key" in message and "\n" not in message


def test_bad_link_value_is_named(tmp_path: Path) -> None:
    text = _base().replace("link = { latency_s = 0.150 }", "link = { loss_p = 7 }")
    with pytest.raises(ScenarioError, match=r"link\.loss_p: .*less than or equal to 1"):
        load_scenario(_write(tmp_path, text))


def test_the_link_config_is_the_keys_the_scenario_sets(tmp_path: Path) -> None:
    for name in BUILTIN_SCENARIOS:
        assert load_scenario(name).link.model_dump(exclude_unset=True) == {"latency_s": 0.150}
    text = _base().replace("link = { latency_s = 0.150 }\n", "")
    default = load_scenario(_write(tmp_path, text)).link
    assert default.model_dump(exclude_unset=True) == {"latency_s": 0.150}
    jittery = _base().replace("latency_s = 0.150", 'distribution = "normal", jitter_s = 0.01')
    assert load_scenario(_write(tmp_path, jittery)).link.model_dump(exclude_unset=True) == {
        "distribution": "normal",
        "jitter_s": 0.01,
    }


def test_bad_driver_param_is_named(tmp_path: Path) -> None:
    text = _base().replace('name = "compliant"', 'name = "partial"\nparams = { fracton = 0.5 }')
    with pytest.raises(ScenarioError, match="driver.params.*fracton"):
        load_scenario(_write(tmp_path, text))


def test_naive_utc_t0_is_rejected(tmp_path: Path) -> None:
    text = _base().replace("2026-06-15T14:30:00Z", "2026-06-15T14:30:00")
    with pytest.raises(ScenarioError, match="utc_t0.*time zone"):
        load_scenario(_write(tmp_path, text))


def test_signal_groups_must_all_be_in_the_plan(tmp_path: Path) -> None:
    text = _base().replace("signal_groups = [4, 8]", "signal_groups = [4]")
    with pytest.raises(ScenarioError, match=r"signal.*\[2, 4, 6, 8\]"):
        load_scenario(_write(tmp_path, text))


def test_broken_toml_and_missing_file_are_clear(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "name = "))
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "absent.toml")


def _at(plan: SignalPlan, t_s: float) -> tuple[Phase, float]:
    now = plan.group_intervals(2, t_s)[0]
    return now.state, now.end_s


def test_single_red_is_red_until_55_s() -> None:
    plan = load_scenario("single-red").signal
    assert _at(plan, 0.1) == (Phase.RED, 55.0)
    assert _at(plan, 55.1)[0] is Phase.GREEN
    # The ego at free flow reaches the bar (800 m) well inside the red.
    assert 800.0 / FREE_FLOW_MPS < 55.0


def test_single_green_to_red_turns_red_before_the_ego_arrives() -> None:
    sc = load_scenario("single-green-to-red")
    assert _at(sc.signal, 0.1) == (Phase.GREEN, 24.0)
    assert _at(sc.signal, 24.1) == (Phase.YELLOW, 29.0)
    assert _at(sc.signal, 29.1) == (Phase.RED, 88.0)
    t_spat_s = (sc.ego.distance_to_stop_bar_m - sc.v2x_range_m) / FREE_FLOW_MPS
    # Baseline condition at SPaT reception: trip time exceeds the green + yellow left.
    assert sc.v2x_range_m / FREE_FLOW_MPS > 29.0 - t_spat_s
    # at free flow the ego would arrive in the red, 3.5 s after its onset
    assert sc.ego.distance_to_stop_bar_m / FREE_FLOW_MPS == pytest.approx(29.0 + 3.5, abs=0.05)
    assert t_spat_s < 24.0  # SPaT arrives while still green: rlrws can brake before yellow


def test_platoon_green_to_red_lead_clears_on_yellow_ego_alone_would_too() -> None:
    sc = load_scenario("platoon-green-to-red")
    red_s = sc.signal.group_intervals(2, 0.1)[1].end_s
    assert red_s == 34.0
    lead = next(v for v in sc.vehicles if v.role == "lead")
    lead_arrival_s = lead.distance_to_stop_bar_m / lead.speed_mps
    assert red_s - 1.0 < lead_arrival_s < red_s  # the lead crosses at the end of the yellow
    assert sc.ego.distance_to_stop_bar_m / FREE_FLOW_MPS < red_s  # alone, the ego clears
    assert lead.krauss.max_speed_mps < FREE_FLOW_MPS  # but it catches the slower platoon


def test_plan_steps_and_step_at_agree() -> None:
    plan = SignalPlan(
        phases=[
            SignalPhase(signal_groups=[2, 6], green_s=10, yellow_s=3, all_red_s=1),
            SignalPhase(signal_groups=[4, 8], green_s=6, yellow_s=3, all_red_s=0),
        ],
        cycle_position_at_t0_s=12.0,
    )
    assert plan.cycle_s == 23.0
    assert len(plan.steps()) == 5  # the zero all-red is dropped
    index, end_s = plan.step_at(0.0)
    assert plan.steps()[index][0][2] is Phase.YELLOW and end_s == pytest.approx(1.0)
    index, end_s = plan.step_at(23.0)  # one cycle later: the same step
    assert plan.steps()[index][0][2] is Phase.YELLOW and end_s == pytest.approx(24.0)
    # Group 4 after group 2's yellow and all-red: green from 2 s to 8 s.
    assert plan.group_intervals(4, 2.05)[0].state is Phase.GREEN
    with pytest.raises(KeyError):
        plan.group_intervals(3, 0.0)


def test_a_group_timeline_asked_in_any_order_answers_as_a_fresh_one() -> None:
    plan = SignalPlan(
        phases=[
            SignalPhase(signal_groups=[2, 6], green_s=10, yellow_s=3, all_red_s=1),
            SignalPhase(signal_groups=[4, 8], green_s=6, yellow_s=3, all_red_s=0),
        ],
        cycle_position_at_t0_s=12.0,
    )
    shared = GroupTimeline(plan, 4)
    times_s = [k * 0.1 for k in range(700)]  # three cycles, every switch on a step
    times_s += times_s[::-7]  # then back again: cycles it has left behind
    for t_s in times_s:
        fresh = GroupTimeline(plan, 4).intervals(t_s)
        assert shared.intervals(t_s) == fresh == plan.group_intervals(4, t_s)
        assert len(fresh) == 3 and fresh[0].start_s - 1e-9 <= t_s <= fresh[0].end_s + 1e-9
        for state in (Phase.GREEN, Phase.RED):  # the state SUMO shows, which may lag the plan
            assert shared.truth(state, t_s) == group_truth(state, fresh)


def test_plan_rejects_a_group_in_two_phases_and_a_position_past_the_cycle() -> None:
    with pytest.raises(ValueError, match="more than one phase"):
        SignalPlan(
            phases=[
                SignalPhase(signal_groups=[2], green_s=10, yellow_s=3, all_red_s=1),
                SignalPhase(signal_groups=[2], green_s=10, yellow_s=3, all_red_s=1),
            ]
        )
    with pytest.raises(ValueError, match="below the cycle"):
        SignalPlan(
            phases=[SignalPhase(signal_groups=[2], green_s=10, yellow_s=3, all_red_s=1)],
            cycle_position_at_t0_s=14.0,
        )


@pytest.mark.parametrize(
    ("op", "value", "ok"),
    [("<=", 1.25, True), ("<=", 1.3, False), (">", 1.0, False), ("==", False, True)],
)
def test_check_ops(op: str, value: float | bool, ok: bool) -> None:
    limit: float | bool = False if isinstance(value, bool) else 1.25 if op == "<=" else 1.0
    assert Check(name="c", metric="m", op=op, limit=limit).passes(value) is ok


def test_warner_settings_overrides_are_validated_and_merged() -> None:
    sc = load_scenario("single-red")
    tuned = sc.with_warner_settings({"mpc": {"ref_decel_mps2": 1.0}})
    merged = tuned.with_warner_settings({"mpc": {"lead_speed_cap": False}})
    assert merged.warner_settings == {"mpc": {"ref_decel_mps2": 1.0, "lead_speed_cap": False}}
    assert merged.link == sc.link and sc.warner_settings == {}
    with pytest.raises(ValueError, match=r"mpc\.ref_decl_mps2"):
        sc.with_warner_settings({"mpc": {"ref_decl_mps2": 1.0}})


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("duration_s = 70.0", "duration_s = inf", r"duration_s: Input should be a finite number"),
        ("duration_s = 70.0", "duration_s = nan", r"duration_s: Input should be a finite number"),
        ("duration_s = 70.0", "duration_s = 1e9", r"duration_s: .*less than or equal to 3600"),
        ("seed = 1", "seed = -5", r"seed: Input should be greater than or equal to 0"),
        ("seed = 1", "seed = 9223372036854775808", r"seed: Input should be less than 2147483648"),
        ("seed = 1", "seed = 2147483648", r"seed: Input should be less than 2147483648"),
        ("speed_mps = 24.6", "speed_mps = inf", r"ego\.speed_mps: Input should be a finite"),
        ("green_s = ", "green_s = nan #", r"signal\.phases\.0\.green_s: Input should be a finite"),
    ],
)
def test_bad_numbers_are_refused_at_load_naming_the_field(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    assert old in _base()
    with pytest.raises(ScenarioError, match=message) as err:
        load_scenario(_write(tmp_path, _base().replace(old, new, 1)))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "\n[signal]",
            "warner_settings = { mpc = { ref_decel_mps2 = inf } }\n[signal]",
            r"warner_settings: .*mpc\.ref_decel_mps2: inf is not a finite number",
        ),
        (
            'name = "compliant"',
            'name = "reaction-delay"\nparams = { delay_s = nan }',
            r"driver\.params: .*delay_s: nan is not a finite number",
        ),
    ],
)
def test_free_tables_hold_only_finite_numbers(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    assert old in _base()
    with pytest.raises(ScenarioError, match=message):
        load_scenario(_write(tmp_path, _base().replace(old, new, 1)))


def test_an_ego_departing_after_the_end_is_refused(tmp_path: Path) -> None:
    text = _base().replace("[ego]\n", "[ego]\ndepart_s = 80.0\n", 1)
    with pytest.raises(ScenarioError, match="ego.depart_s 80.0 is not before duration_s 70.0"):
        load_scenario(_write(tmp_path, text))


@pytest.mark.parametrize(
    "metric",
    ["violation", "warning_quality.flipflops", "shadows.rlrws.nope", "shadows.x.warning_max"],
)
def test_a_check_on_a_metric_that_does_not_exist_is_refused_at_load(
    tmp_path: Path, metric: str
) -> None:
    text = _base().replace('metric = "red_light_violation"', f'metric = "{metric}"', 1)
    with pytest.raises(ScenarioError, match=f"no metric '{metric}'"):
        load_scenario(_write(tmp_path, text))


@pytest.mark.parametrize(
    "metric",
    ["cycle_ms_p99", "warning_quality.flip_flops", "shadows.baseline.warning_quality.missed"],
)
def test_checks_may_name_nested_and_shadow_metrics(tmp_path: Path, metric: str) -> None:
    limit = "false" if metric.endswith("missed") else "0"
    text = _base().replace(
        'metric = "red_light_violation"\nop = "=="\nlimit = false',
        f'metric = "{metric}"\nop = "=="\nlimit = {limit}',
        1,
    )
    assert f'metric = "{metric}"' in text
    assert load_scenario(_write(tmp_path, text)).acceptance[0].metric == metric


RSU = r"rsus\[[a-z-]+\]"  # an extra RSU is named by its name


def _two_rsus() -> str:
    return (BUILTIN_DIR / "single-red-two-rsus.toml").read_text()


@pytest.mark.parametrize(
    ("change", "error"),
    [
        (('name = "rsu-east"', 'name = "rsu-sim"'), RSU + r": .*rsu-sim is the rig's own RSU"),
        (('name = "rsu-east"', 'name = "north"'), RSU + r"\.name: String should match"),
        (("intersection_id = 1822", "intersection_id = 1821"), RSU + r": .*1821 is the rig's"),
        (("east_m = 1000.0", "east_m = 400.0"), RSU + r": .*400 m from the rig's junction"),
        (
            (
                "signal_groups = [4, 8]\ngreen_s = 50.0\nyellow_s = 5.0\nall_red_s = 2.0\n\n[ego]",
                "signal_groups = [4]\ngreen_s = 50.0\nyellow_s = 5.0\nall_red_s = 2.0\n\n[ego]",
            ),
            RSU + r": .*signal\.phases must cover",
        ),
        (("[[rsus]]", "[[rsus]]\nnorth_mm = 3.0"), RSU + r"\.north_mm: unknown key"),
    ],
)
def test_a_bad_extra_rsu_is_named_at_load(
    tmp_path: Path, change: tuple[str, str], error: str
) -> None:
    text = _two_rsus()
    assert change[0] in text
    with pytest.raises(ScenarioError, match=error):
        load_scenario(_write(tmp_path, text.replace(*change)))


def test_two_extra_rsus_need_their_own_names_and_ids(tmp_path: Path) -> None:
    text = _two_rsus()
    table = text[text.index("[[rsus]]") : text.index("[ego]")]
    twice = text.replace(table, table + table.replace("east_m", "north_m"))
    with pytest.raises(ScenarioError, match="two RSUs with one name"):
        load_scenario(_write(tmp_path, twice))
    other_name = table.replace('"rsu-east"', '"rsu-north"').replace("east_m", "north_m")
    with pytest.raises(ScenarioError, match="two RSUs with one intersection_id"):
        load_scenario(_write(tmp_path, text.replace(table, table + other_name)))
