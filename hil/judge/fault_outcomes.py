"""What each fault of a run did: detected or not, how fast, how fast the warner recovered,
and what the driver was shown meanwhile. Written under `faults` in metrics.json for a run
with faults (`python -m hil.run.fault_run` runs one scenario with one fault).

Per fault, from the warnings the rig received and the oracle's need at every step:

- `detected`: a `degraded` warning from the fault's start (or, for a fault that starts
  before it, the warner's first warning that is not degraded: until then it has no inputs
  yet) to `RECOVERY_S` after the fault's end; `degraded_at_start`: the warner was degraded
  when the fault started (the warning before was, or it had not warned otherwise yet), so
  the detection says little; `time_to_degraded_s`: from the start to the first degraded
  warning;
  `recovered_after_s`: from the end to the first warning that is not degraded after the
  last degraded one (None: the fault lasts to the end, or nothing came after);
- `false_green_s`, `green_at_red_s`, `accel_advice_when_stop_needed_s`, `nuisance_s`: the
  warning-quality scores (`hil.judge.quality`) of the steps from the start to `RECOVERY_S`
  after the end, i.e. the consequences of a fault the warner did not see.

The run's own `red_light_violation` and `peak_decel_mps2` are in metrics.json beside them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from hil.judge.metrics import need_steps, round_metric
from hil.judge.oracle import OracleResult
from hil.judge.quality import QualitySettings, warning_quality
from hil.sim.trajectory import TrajectoryRow
from hil.sim.warning import ReceivedWarning
from rlrws.common.types import WarningStatus
from rlrws.messages.faults import FaultSpec

RECOVERY_S = 2.0
"""How long after a fault's end its consequences still count as its own (a 1 Hz warner
shows a recovery at the latest one warning period plus the link latency later)."""
WINDOW_SCORES = (
    "false_green_s",
    "green_at_red_s",
    "accel_advice_when_stop_needed_s",
    "nuisance_s",
)


def fault_outcomes(
    faults: Sequence[FaultSpec],
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    quality: QualitySettings | None = None,
) -> list[dict[str, Any]]:
    """One entry per fault, in the scenario's order (see the module's docstring)."""
    warnings = sorted(warnings, key=lambda w: w.t_s)
    steps = need_steps(rows, verdict)
    first_good = next((w.t_s for w in warnings if not _degraded(w)), math.inf)
    out = []
    for spec in faults:
        end = spec.end_s
        until = end + RECOVERY_S
        # before the warner's first good warning it is degraded anyway (no inputs yet)
        onset = max(spec.start_s, first_good)
        degraded = [w for w in warnings if onset <= w.t_s < until and _degraded(w)]
        before = [w for w in warnings if w.t_s < spec.start_s]
        recovered = None
        if degraded and math.isfinite(end):
            after = [w for w in warnings if w.t_s > degraded[-1].t_s and not _degraded(w)]
            recovered = after[0].t_s - end if after else None
        scores = warning_quality(
            [st for st in steps if spec.start_s <= st.t_s < until],
            warnings,
            quality,
        )
        out.append(
            {
                "kind": spec.kind,
                "target": spec.target,
                "start_s": round_metric(spec.start_s),
                "end_s": round_metric(end) if math.isfinite(end) else None,
                "detected": bool(degraded),
                "degraded_at_start": spec.start_s < first_good
                or (bool(before) and _degraded(before[-1])),
                "time_to_degraded_s": round_metric(degraded[0].t_s - spec.start_s)
                if degraded
                else None,
                "recovered_after_s": round_metric(recovered),
                **{k: round_metric(scores[k]) for k in WINDOW_SCORES},  # type: ignore[arg-type]
            }
        )
    return out


def _degraded(w: ReceivedWarning) -> bool:
    return w.status == WarningStatus.DEGRADED
