"""Points: a factor's dotted path sets that field of the scenario, validated by its model."""

from __future__ import annotations

import pytest

from hil.campaign.model import CampaignError, Case
from hil.campaign.points import effective_data, make_point, set_path, validated
from hil.scenarios import load_scenario

CODE = "src-test"


def test_paths_set_tables_lists_free_params_and_the_seed() -> None:
    base = load_scenario("platoon-red")
    assert base.vehicles, "platoon-red has other vehicles"
    factors = {
        "link.latency_s": 0.4,
        "vehicles[0].speed_mps": 12.5,
        "ego.krauss.sigma": 0.2,
        "seed": 7,
        "driver.params.delay_s": 2.5,
    }
    p = make_point(base, "rlrws", "reaction-delay", factors, mode="lockstep", code=CODE)
    sc = validated(dict(p.scenario_data), factors)
    assert sc.link.latency_s == 0.4 and sc.vehicles[0].speed_mps == 12.5
    assert sc.vehicles[1:] == base.vehicles[1:]
    assert sc.ego.krauss.sigma == 0.2 and sc.ego.speed_mps == base.ego.speed_mps
    assert sc.seed == 7 == p.seed
    assert sc.driver.name == "reaction-delay" == p.driver
    assert sc.driver.params == {"delay_s": 2.5}
    # only what the file set and the factors are in the point's scenario file
    assert "radar_range_m" not in p.scenario_data or "radar_range_m" in base.model_fields_set


@pytest.mark.parametrize("reliance", ["attentive", "complacent", "blind"])
def test_the_human_drivers_reliance_reaction_and_sight_are_factors(reliance: str) -> None:
    base = load_scenario("single-red")
    factors = {
        "driver.params.reliance": reliance,
        "driver.params.reaction_s": 1.5,
        "driver.params.sight_distance_m": 120.0,
    }
    p = make_point(base, "rlrws", "human", factors, mode="lockstep", code=CODE)
    sc = validated(dict(p.scenario_data), factors)
    assert sc.driver.name == "human" == p.driver
    assert sc.driver.params == {"reliance": reliance, "reaction_s": 1.5, "sight_distance_m": 120.0}
    with pytest.raises(CampaignError, match="reliance"):
        make_point(
            base, "rlrws", "human", {"driver.params.reliance": "asleep"}, mode="lockstep", code=CODE
        )


def test_a_point_id_is_a_hash_of_what_makes_the_run() -> None:
    base = load_scenario("single-red")

    def pid(**kw: object) -> str:
        args = {"warner": "rlrws", "driver": None, "factors": {"link.latency_s": 0.3}, "code": CODE}
        args.update(kw)
        return make_point(
            base,
            args["warner"],
            args["driver"],
            args["factors"],
            mode="lockstep",
            code=args["code"],
        ).point_id  # type: ignore[arg-type]

    assert pid() == pid()
    assert (
        len(
            {
                pid(),
                pid(warner="baseline"),
                pid(driver="partial"),
                pid(code="src-other"),
                pid(factors={"link.latency_s": 0.31}),
                pid(factors={"link.latency_s": 0.3, "seed": 2}),
            }
        )
        == 6
    )
    # the scenario's own seed set again is the same point
    assert pid(factors={"link.latency_s": 0.3, "seed": base.seed}) == pid()


@pytest.mark.parametrize(
    ("factors", "message"),
    [
        ({"link.latency": 0.3}, "link.latency: unknown key"),
        ({"link.latency_s": -1.0}, "link.latency_s: Input should be greater than or equal to 0"),
        ({"vehicles[9].speed_mps": 3.0}, "vehicles[9]: index out of range (4 items)"),
        ({"ego[0]": 1}, "ego is not a list"),
        ({"seed.x": 1}, "seed is not a table"),
        (
            {"driver.params.delay_s": 1.0},
            "driver.params: driver 'compliant': delay_s: unknown key",
        ),
        ({"nosuch.field": 1}, "nosuch: unknown key"),
        ({"seed": 2**31}, "seed: Input should be less than 2147483648"),
    ],
)
def test_a_path_or_value_the_scenario_refuses_is_one_line_naming_it(
    factors: dict[str, object], message: str
) -> None:
    base = load_scenario("platoon-red")
    with pytest.raises(CampaignError) as exc:
        make_point(base, "rlrws", None, factors, mode="lockstep", code=CODE)  # type: ignore[arg-type]
    text = str(exc.value)
    assert message in text and "\n" not in text
    assert list(factors)[0].split(".")[0].split("[")[0] in text


def test_set_path_takes_an_absent_table_from_the_defaults() -> None:
    data: dict[str, object] = {"name": "x"}
    set_path(data, {"link": {"latency_s": 0.15, "seed": 0}}, "link.seed", 4)
    assert data == {"name": "x", "link": {"latency_s": 0.15, "seed": 4}}
    base = load_scenario("single-red")
    assert effective_data(base, "rlrws", "partial", {})["driver"] == {"name": "partial"}


def test_a_case_sets_tables_before_the_factors_and_names_its_row() -> None:
    base = load_scenario("single-red")
    fault = {"kind": "spat-end-time-offset", "start_s": 15.0, "params": {"offset_s": -5.0}}
    case = Case(name="offset", set={"faults": [fault], "link.latency_s": 0.3})
    factors = {"faults[0].params.offset_s": 2.0, "seed": 4}
    p = make_point(base, "rlrws", None, factors, mode="lockstep", code=CODE, case=case)
    sc = validated(dict(p.scenario_data), factors)
    assert [f.kind for f in sc.faults] == ["spat-end-time-offset"]
    assert sc.faults[0].params == {"offset_s": 2.0}, "the factor applies after the case"
    assert sc.link.latency_s == 0.3 and sc.seed == 4
    assert p.extra == {"case": "offset"}
    assert case.set["faults"][0]["params"] == {"offset_s": -5.0}, "the case is not changed"
    plain = make_point(base, "rlrws", None, {"seed": 4}, mode="lockstep", code=CODE)
    assert plain.point_id != p.point_id and "case" not in plain.extra
    # a point's id is its effective scenario's: the case's name is a label only
    renamed = Case(name="other", set=case.set)
    again = make_point(base, "rlrws", None, factors, mode="lockstep", code=CODE, case=renamed)
    assert again.point_id == p.point_id and again.extra == {"case": "other"}


def test_a_case_the_scenario_refuses_is_one_line_naming_the_case() -> None:
    base = load_scenario("single-red")
    case = Case(name="bad", set={"faults": [{"kind": "spat-frozn"}]})
    with pytest.raises(CampaignError) as exc:
        make_point(base, "rlrws", None, {}, mode="lockstep", code=CODE, case=case)
    text = str(exc.value)
    assert "unknown fault kind 'spat-frozn'" in text and "case 'bad'" in text and "\n" not in text
    with pytest.raises(CampaignError, match=r"case 'idx', 'vehicles\[3\].speed_mps'"):
        make_point(
            base,
            "rlrws",
            None,
            {},
            mode="lockstep",
            code=CODE,
            case=Case(name="idx", set={"vehicles[3].speed_mps": 1.0}),
        )
