"""The `P/warner/prediction` sample: built from what the proposed core believed, through JSON
and back; its covariance packed and unpacked; bad shapes refused naming what is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest
from msgspec.structs import replace

from rlrws.app.shell import believed
from rlrws.baseline.warner import BaselineWarner
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState
from rlrws.messages.base import MessageError
from rlrws.messages.prediction import (
    PREDICTION_HORIZONS_S,
    PredictionMessage,
    packed_size,
    unpack,
)
from rlrws.proposed.warner import ProposedWarner

RED = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=1000.0),))


@pytest.fixture(scope="module")
def core() -> ProposedWarner:
    """The proposed core after 3 s of an ego at 20 m/s behind a lead and a connected car."""
    warner = ProposedWarner()
    warner.observe_signal(RED)
    for tick in range(31):
        t = tick / 10
        warner.observe_ego(VehicleState(t, -250.0 + 20.0 * t, 20.0))
        warner.observe_lead(VehicleState(t, -150.0 + 15.0 * t, 15.0))
        warner.observe_connected((VehicleState(t, -120.0 + 15.0 * t, 15.0),))
        if tick % 2 == 0:
            warner.predict(t)
    warner.warn(3.0)
    return warner


def test_the_core_says_what_it_believed_and_the_sample_carries_it(core) -> None:
    diag = core.diagnostics
    assert diag.prediction is not None and diag.estimate is not None
    est = diag.estimate
    assert est.t_s == pytest.approx(3.0)
    assert est.innovation_t_s == pytest.approx(3.0)
    assert est.innovation is not None and est.innovation.size == 3  # ego, lead, connected
    n = est.density_veh_per_m.size
    assert est.covariance.shape == (2 * n, 2 * n)

    sample = believed(3.0, diag).message()
    assert sample is not None
    back = PredictionMessage.from_json(sample.to_json_bytes())
    assert back.horizons_s == PREDICTION_HORIZONS_S
    k = [round(h / diag.prediction.dt_s) for h in PREDICTION_HORIZONS_S]
    assert back.lead_x_m == pytest.approx(diag.prediction.lead_x_m[k])
    assert back.lead_v_mps == pytest.approx(diag.prediction.lead_v_mps[k])
    assert back.ego_x_m == pytest.approx(diag.prediction.ego_x_m[k])
    assert back.t0_s == pytest.approx(3.0)
    assert back.estimate is not None
    assert back.estimate.density_veh_per_m == pytest.approx(est.density_veh_per_m)
    assert np.allclose(back.estimate.covariance(), est.covariance, rtol=1e-8, atol=0)
    s = back.estimate.innovation_covariance()
    assert s is not None and np.allclose(s, est.innovation_covariance, rtol=1e-8, atol=0)
    assert len(sample.to_json_bytes()) < 40_000  # well within one bus sample


def test_a_core_without_a_prediction_publishes_none() -> None:
    baseline = BaselineWarner()
    baseline.observe_signal(RED)
    baseline.observe_ego(VehicleState(0.0, -100.0, 15.0))
    baseline.predict(0.0)
    baseline.warn(0.0)
    assert believed(0.0, baseline.diagnostics) is None
    assert believed(0.0, object()) is None


def test_packing_is_the_upper_triangle_and_refuses_a_wrong_length() -> None:
    m = [[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [3.0, 5.0, 6.0]]
    assert packed_size(3) == 6
    assert unpack([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 3) == m
    with pytest.raises(ValueError, match="5 entries are not the upper triangle of 3 x 3"):
        unpack([1.0] * 5, 3)


def test_a_sample_of_the_wrong_shape_is_refused_naming_it(core) -> None:
    body = believed(3.0, core.diagnostics).message().to_dict()
    with pytest.raises(MessageError, match="lead_x_m has 3 values for 4 horizons"):
        PredictionMessage.from_dict({**body, "lead_x_m": [1.0, 2.0, 3.0]})
    estimate = {**body["estimate"], "covariance_upper": [1.0, 2.0]}
    with pytest.raises(MessageError, match="upper triangle"):
        PredictionMessage.from_dict({**body, "estimate": estimate})
    with pytest.raises(MessageError):  # JSON has no NaN; a non-finite number is refused
        PredictionMessage.from_dict({**body, "t0_s": math.inf})


def test_a_non_finite_estimate_is_left_out_of_the_sample(core) -> None:
    sample = believed(3.0, core.diagnostics).message()
    est = sample.estimate
    bad = replace(est, speed_mps=(math.nan, *est.speed_mps[1:]))
    body = PredictionMessage.from_json(replace(sample, estimate=bad).to_json_bytes())
    assert body.estimate is None and body.lead_x_m == sample.lead_x_m


def test_a_prediction_that_is_not_finite_cannot_be_sent(core) -> None:
    sample = believed(3.0, core.diagnostics).message()
    bad = replace(sample, lead_x_m=(math.nan, *sample.lead_x_m[1:]))
    with pytest.raises(ValueError, match="t_s=3.0 has a value that is not finite"):
        bad.to_json_bytes()
