"""Start-up work of the warner process, done in a thread while the first inputs come in.

The first prediction loads the compiled PW kernels from numba's on-disk cache (about 0.2 s of
CPU: numba sets up its compiler the first time), and the first warning of each horizon stage
builds its QP solver. Paid in the first cycles that need them, that is a late first
prediction in a vehicle and, in a lockstep run, a pause of the whole rig. `WarmedCore` does
both in a thread started with the first timer (once the process is up and the run has begun),
while the warner has nothing to predict yet: a throwaway `TrafficPredictor` runs one update
and one look-ahead with a lead in front of a red (the same array types as the real calls, so
the same compiled code is loaded) and the real warner builds its solvers (`Warner.prepare`).

`WarmedCore` stands for the core in the shell; its `predict` and `warn` wait for the thread
first, so the warner's own predictor and MPC are never used while it runs: results do not
depend on when it finishes. A failure in it is logged and changes nothing else (the first
cycles then load what they need themselves).
"""

from __future__ import annotations

import logging
import sys
import threading
import time

from rlrws.core.types import (
    Phase,
    PhaseEvent,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
)
from rlrws.core.warner import Warner, WarnerDiagnostics
from rlrws.prediction.predictor import TrafficPredictor

log = logging.getLogger("rlrws.app")


def warm_up_prediction(warner: Warner) -> None:
    """One update and one look-ahead of a throwaway predictor with the warner's settings."""
    settings = warner.settings
    predictor = TrafficPredictor(settings.traffic, settings.predictor)
    red = SignalTiming(0.0, (PhaseEvent(Phase.RED, min_end_s=30.0), PhaseEvent(Phase.GREEN)))
    dt = settings.traffic.dt_s
    for k in range(2):  # the first update starts the filter, the second steps it
        t = 2 * k * dt
        ego = VehicleState(t, -200.0 + 20.0 * t, 20.0)
        lead = VehicleState(t, -150.0 + 18.0 * t, 18.0)
        predictor.update(t, ego, lead, [lead], red)
    predictor.predict(t, ego, lead, red)


class WarmedCore:
    """The warner core with its warm-up: `start()` runs `warm_up_prediction` and
    `Warner.prepare` in a daemon thread; `predict` and `warn` wait for it to end (and start
    it themselves if nobody did). Observations pass straight through."""

    def __init__(self, warner: Warner) -> None:
        self.warner = warner
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name="warner-warmup", daemon=True)

    def start(self) -> None:
        """Begin the warm-up (idempotent; called from the node's thread only)."""
        if self._thread.ident is None:
            self._thread.start()

    def _run(self) -> None:
        try:
            warm_up_prediction(self.warner)
            self.warner.prepare()
        except Exception as exc:  # the first cycles then load what they need themselves
            self.error = f"{type(exc).__name__}: {exc}"
            log.warning("warm-up failed (the first cycles will be slower): %s", self.error)

    def _ready(self) -> None:
        self.start()
        self._thread.join()

    def observe_signal(self, timing: SignalTiming | None) -> None:
        self.warner.observe_signal(timing)

    def observe_ego(self, ego: VehicleState) -> None:
        self.warner.observe_ego(ego)

    def observe_lead(self, lead: VehicleState | None) -> None:
        self.warner.observe_lead(lead)

    def observe_connected(self, vehicles: tuple[VehicleState, ...]) -> None:
        self.warner.observe_connected(vehicles)

    def predict(self, now_s: float) -> TrafficPrediction | None:
        self._ready()
        return self.warner.predict(now_s)

    def warn(self, now_s: float) -> WarningOutput:
        self._ready()
        return self.warner.warn(now_s)

    @property
    def diagnostics(self) -> WarnerDiagnostics:
        return self.warner.diagnostics


def main() -> int:
    """`python -m rlrws.app.warmup`: compile the warner's kernels into numba's on-disk cache
    now (the bootstrap does it, `make compiled`), so that no run pays the first compile: about
    5 s here, inside the first prediction of a lockstep run, where a grant waits for it."""
    started = time.monotonic()
    warm_up_prediction(Warner())
    print(f"warner kernels ready in {time.monotonic() - started:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
