"""The warner core, loaded and warmed up in a thread while the process already serves the bus.

Most of the warner process's start-up is the core's: importing the traffic prediction's filter
stack (filterpy imports every subpackage, with them scipy.stats) is about 0.3 s of CPU, and
building the MPC's symbolic problems and QP solvers 0.1 s (a fork of a warmed process,
`hil.run.zygote`, has the imports and, for the same MPC settings, the symbolic problems
already: its core builds only its own QP solvers, about 15 ms). Done before the node is up,
all of it delays the first message the process can take, and a lockstep rig waits for it with
every other process idle. Done in the first cycles that need it, it is a late first
prediction in a vehicle and a pause of the rig.

`BackgroundCore` stands for the core in the shell and does that work in a thread started with
the process: it builds the registered warner named by `WarnerSettings.algorithm` (its plugin
imports the core's modules then) and calls its `prepare` (for the proposed warner: the MPC's
solvers). Until the core is ready its observations and predictions (the shell uses no
prediction's return value) are kept in call order; the first
call after that, or `warn`, which waits for the core, replays them first. All of it happens
in the caller's thread, so the core sees exactly the calls, in the same order and with the
same times, that a core built up front would have seen: results do not depend on when the
thread finishes. The warnings that need no core (stale inputs, no ego) are given while it
loads.

A failed warm-up is logged and changes nothing else (the first cycles then load what they
need themselves). A core that cannot be built at all (an import error) fails the `warn` that
needs it with `CoreLoadError`, and `on_failure` is told once, from the thread, at once; a core
that is built, `on_ready` (the process then says `"ready": true` in its heartbeat).
"""

from __future__ import annotations

import logging
import sys
import threading
from collections.abc import Callable
from typing import Any

from rlrws.common.startup import gc_paused
from rlrws.common.types import (
    SignalTiming,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
)
from rlrws.core.protocol import Diagnostics, WarnerCore
from rlrws.core.registry import warner_plugin, warner_settings
from rlrws.core.settings import WarnerSettings

log = logging.getLogger("rlrws.app")


class CoreLoadError(RuntimeError):
    """The warner core could not be built (its modules failed to import, or building it raised)."""


def build_warner(settings: WarnerSettings) -> WarnerCore:
    """The core of the registered warner `settings.algorithm`, from its own settings model's
    settings (`rlrws.core.registry.warner_settings`; its plugin imports the core's modules only
    now, off the process's start-up); ValueError for settings of another warner's model."""
    return warner_plugin(settings.algorithm).build(warner_settings(settings))


class BackgroundCore:
    """The warner core, built in a thread (`prepare`); see the module docstring.

    Called from one thread only (the node's): observations and `predict` are queued until the
    core is ready, `warn` and `diagnostics` wait for it.
    """

    def __init__(
        self,
        settings: WarnerSettings,
        build: Callable[[WarnerSettings], WarnerCore] | None = None,
        on_failure: Callable[[CoreLoadError], None] | None = None,
        on_ready: Callable[[], None] | None = None,
    ) -> None:
        self.settings = settings
        self.warmup_error: str | None = None
        """Why the warm-up failed (the core still works), None if it did not."""
        self._build = build
        """Builds the core (default `build_warner`)."""
        self._on_failure = on_failure
        self._on_ready = on_ready
        """Told once, from the thread, when the core is built (warm-up done or failed)."""
        self._warner: WarnerCore | None = None
        self._load_error: CoreLoadError | None = None
        self._loaded = threading.Event()
        self._pending: list[tuple[str, tuple[Any, ...]]] = []
        self._thread = threading.Thread(target=self._load, name="warner-core", daemon=True)

    def prepare(self) -> None:
        """Begin loading the core, in the thread (idempotent): the one-off work of a core."""
        if self._thread.ident is None:
            self._thread.start()

    def _load(self) -> None:
        # Imports hold the GIL for long stretches: with the default 5 ms switch interval the
        # node's thread would wait up to that long for every message and grant meanwhile. The
        # core's imports and solvers live as long as the process: built with the cyclic GC
        # paused, then frozen (`rlrws.common.startup`).
        interval = sys.getswitchinterval()
        sys.setswitchinterval(0.0005)
        try:
            with gc_paused():
                self._load_core()
        finally:
            sys.setswitchinterval(interval)

    def _load_core(self) -> None:
        try:
            warner = (self._build or build_warner)(self.settings)
        except Exception as exc:  # reported through `warn` and `on_failure`, not lost here
            self._load_error = CoreLoadError(
                f"the warner core could not be built: {type(exc).__name__}: {exc}"
            )
            self._load_error.__cause__ = exc
            self._loaded.set()
            if self._on_failure is not None:
                self._on_failure(self._load_error)
            return
        try:
            warner.prepare()
        except Exception as exc:  # the first cycles then load what they need themselves
            self.warmup_error = f"{type(exc).__name__}: {exc}"
            log.warning("warm-up failed (the first cycles will be slower): %s", self.warmup_error)
        self._warner = warner
        self._loaded.set()
        if self._on_ready is not None:
            self._on_ready()

    @property
    def ready(self) -> bool:
        """Whether the core is built (or failed to be)."""
        return self._loaded.is_set()

    def _core(self, wait: bool) -> WarnerCore | None:
        """The core with every queued call applied; None if not ready and not `wait`."""
        if wait:
            self.prepare()
            self._loaded.wait()
        elif not self._loaded.is_set():
            return None
        if self._load_error is not None:
            raise self._load_error
        warner = self._warner
        assert warner is not None
        pending, self._pending = self._pending, []
        for name, args in pending:
            getattr(warner, name)(*args)
        return warner

    def _call(self, name: str, *args: Any) -> Any:
        warner = self._core(wait=False)
        if warner is None:
            self._pending.append((name, args))
            return None
        return getattr(warner, name)(*args)

    @property
    def warner(self) -> WarnerCore:
        """The core itself, once ready (waits for it)."""
        warner = self._core(wait=True)
        assert warner is not None
        return warner

    def observe_signal(self, timing: SignalTiming | None) -> None:
        self._call("observe_signal", timing)

    def observe_ego(self, ego: VehicleState) -> None:
        self._call("observe_ego", ego)

    def observe_lead(self, lead: VehicleState | None) -> None:
        self._call("observe_lead", lead)

    def observe_connected(self, vehicles: tuple[VehicleState, ...]) -> None:
        self._call("observe_connected", vehicles)

    def predict(self, now_s: float) -> TrafficPrediction | None:
        """The core's prediction, or None while it loads (then it is made once it is ready)."""
        prediction: TrafficPrediction | None = self._call("predict", now_s)
        return prediction

    def warn(self, now_s: float) -> WarningOutput:
        return self.warner.warn(now_s)

    @property
    def diagnostics(self) -> Diagnostics:
        return self.warner.diagnostics
