"""The processes of one rig run, as data: one `Participant` entry per process.

An entry names the process, its console script (and the module `python -m` runs where the
script is not installed), how it takes part in lockstep, the keys it reads and writes, and how
its settings are built from the run, with the process's own settings model. The rig derives
everything else from the table: the configs (validated before any process starts), the launch
order (the table's), the lockstep participants in dependency order (from the keys), the
observers the rig waits for and stops last, the process under test, and the hub's access
control (`access_policy`: each process may put only on the keys it writes and subscribe only to
the keys it reads). A new process of a run (a fault injector, a shadow warner, a display) is one
more entry.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ValidationError

from hil.faults import FaultPlan
from hil.scenarios.model import RsuSpec, Scenario
from obu_sim.settings import ObuSettings
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import keys
from rlrws.bus.access import HUB_MODULE, AccessPolicy, UserAccess
from rlrws.bus.recorder import RecorderSettings
from rlrws.dot2.pki import ROOT, generate
from rlrws.messages.faults import AIR, GNSS, OBU, RSU, Location
from rsu_sim.settings import RsuSettings

Mode = Literal["lockstep", "realtime"]
Role = Literal["participant", "observer"]
"""A participant is granted simulated time and acks it (the barrier waits for it); an
observer sees the run from outside the barrier and never holds it up."""
RECORDING_FILE = "recording.mcap"
"""The run's recording, in the run's folder: raw frames, its decoded channels added by the rig
once every process has exited when asked for (`run_scenario(decode=True)`) and otherwise on
first use (`rlrws.bus.recording_views.ensure_decoded`)."""
GEOMETRY_FILE = "geometry.json"
"""The intersection geometry, beside the configs; relative, so a run's folder can be moved
and re-run."""
PKI_DIR = "pki"
"""A signed run's test PKI (`rlrws.dot2.pki`), beside the configs: made for the run, the
private keys mode 0600."""


class ParticipantSettingsError(ValueError):
    """A participant's settings, built for a run, do not validate (names the process and
    the field)."""


@dataclass(frozen=True, slots=True)
class RunContext:
    """What a participant's settings are built from: the run's scenario (overrides applied),
    its bus, its clock and where the run's credentials are (`credentials_dir`: each process's
    `<name>.json`; None for an unauthenticated bus). `lockstep_batches`: the processes put a
    grant's messages on a key as one sample (`NodeSettings.lockstep_batches`); for a table of
    this project's processes only (`batches_for`). `foxglove_port`: the recorder serves the run
    live to Foxglove on this port (`rlrws.bus.foxglove_live`); None: no live view."""

    scenario: Scenario
    mode: Mode
    run_id: str
    port: int
    epoch_unix_s: float
    out_dir: Path
    credentials_dir: Path | None = None
    lockstep_batches: bool = False
    foxglove_port: int | None = None

    @property
    def link(self) -> dict[str, Any]:
        """The link keys the scenario sets (the RSU's air link and the OBU's GNSS fix), so a
        process's config holds exactly what the scenario file says."""
        return self.scenario.link.model_dump(exclude_unset=True)

    @property
    def faults(self) -> FaultPlan:
        """The scenario's faults by where they are applied."""
        return FaultPlan.of(self.scenario.fault_specs())

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def node(self, name: str, time_mode: Mode | None = None) -> dict[str, Any]:
        """The `node` table of a process called `name` (time_mode: the run's by default)."""
        mode = time_mode or self.mode
        node: dict[str, Any] = {
            "name": name,
            "time_mode": mode,
            "utc_epoch": self.scenario.utc_t0,
            "epoch_unix_s": self.epoch_unix_s,
            "bus": self.bus(name),
        }
        if self.lockstep_batches and mode == "lockstep":
            node["lockstep_batches"] = True
        return node

    def bus(self, name: str) -> dict[str, Any]:
        """The `bus` table of the process called `name`: the run's hub and its credentials
        file (a path; the secret stays in the file)."""
        bus: dict[str, Any] = {"run_id": self.run_id, "endpoints": [self.endpoint]}
        if self.credentials_dir is not None:
            bus["credentials_file"] = self.credentials_dir / f"{name}.json"
        return bus


def batches_for(table: Sequence[Participant]) -> bool:
    """Whether a run of `table` may batch (`RunContext.lockstep_batches`): every process is
    one of this project's, which all read batches; a process started by its own command (a
    DUT speaking docs/protocol.md) reads single envelopes only."""
    return all(p.launch is None for p in table)


SettingsBuilder = Callable[[RunContext], dict[str, Any]]
Launch = Callable[[BaseModel, Path], tuple[list[str], dict[str, str]]]
"""How a process that is not one of this project's is started: from its validated settings
and the run's config folder, its argv and the environment it reads them from
(`hil.run.dut_command`)."""


@dataclass(frozen=True, slots=True)
class Participant:
    """One process of a run. `settings` builds its config as a dict, validated with `model`
    and handed to the process as `--config FILE`; `under_test`: the device under test (gets a
    CPU core of its own while it starts, `hil.run.cpus`). `launch`: how to start it when it is
    not `script --config FILE` (None: it is). `faults`: the fault locations it applies; its
    share of each (`FaultPlan.share` by its name) goes at the location's `settings_key` of
    its settings (`with_faults`)."""

    name: str
    script: str
    module: str
    role: Role
    model: type[BaseModel]
    settings: SettingsBuilder
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    under_test: bool = False
    launch: Launch | None = None
    faults: tuple[Location, ...] = ()


WARNER = "rlrws-warner"
"""The process of the warner under test."""
WARNER_SCRIPT = "rlrws-warner"
WARNER_MODULE = "rlrws.app.main"
"""The warner's console script and module (the warner under test's and every shadow's)."""
RSU_SCRIPT = "rsu-sim"
RSU_MODULE = "rsu_sim.main"
"""The RSU simulator's console script and module (the RSU's and every extra RSU's)."""


def _signed(ctx: RunContext) -> bool:
    return ctx.scenario.v2x_security == "signed"


def _signing(ctx: RunContext, holder: str, certificate_period_s: float) -> dict[str, Any]:
    """The `signing` table of a simulator signing as `holder` (empty: an unsigned run)."""
    if not _signed(ctx):
        return {}
    pki = f"{PKI_DIR}/{holder}"
    return {
        "signing": {
            "certificate_file": f"{pki}.cert",
            "key_file": f"{pki}.key",
            "certificate_period_s": certificate_period_s,
        }
    }


def _security(ctx: RunContext) -> dict[str, Any]:
    """The `security` table of a warner (empty: an unsigned run)."""
    if not _signed(ctx):
        return {}
    anchor = f"{PKI_DIR}/{ROOT}.cert"
    return {"security": {"require_signatures": True, "trust_anchor_files": [anchor]}}


def write_pki(ctx: RunContext, cfg_dir: Path) -> None:
    """A signed run's test PKI into `cfg_dir/pki`, valid from an hour before the scenario's
    t = 0 to a day after its end; nothing for an unsigned run."""
    if not _signed(ctx):
        return
    start = ctx.scenario.utc_t0 - timedelta(hours=1)
    generate(cfg_dir / PKI_DIR, start, math.ceil(ctx.scenario.duration_s / 3600) + 25)


def _warner(ctx: RunContext) -> dict[str, Any]:
    sc = ctx.scenario
    return {
        **sc.warner_app,
        "node": ctx.node(WARNER),
        "warner": {**sc.warner_settings, "algorithm": sc.warner},
        **_security(ctx),
    }


def _recorder(ctx: RunContext) -> dict[str, Any]:
    return {
        # outside the barrier its clock is the wall's; log_time is the delivery time
        "node": ctx.node("recorder", time_mode="realtime"),
        "out": ctx.out_dir / RECORDING_FILE,
        "log_time": "delivery" if ctx.mode == "lockstep" else "clock",
        "decode": False,  # the views come after the run, if at all: the recorder exits at once
        **({} if ctx.foxglove_port is None else {"foxglove": {"port": ctx.foxglove_port}}),
    }


def _rsu(ctx: RunContext) -> dict[str, Any]:
    return {
        "node": ctx.node("rsu-sim"),
        "geometry_file": GEOMETRY_FILE,
        "air": ctx.link,
        # the certificate in every SPaT and MAP: a vehicle entering the RSU's range can check
        # the first it hears (BSMs name theirs by digest between two, J2945/1's 1 s cadence)
        **_signing(ctx, "rsu", certificate_period_s=0.0),
    }


def _obu(ctx: RunContext) -> dict[str, Any]:
    sc = ctx.scenario
    return {
        "node": ctx.node("obu-sim"),
        "geometry_file": GEOMETRY_FILE,
        "v2x_range_m": sc.v2x_range_m,
        "v2v_range_m": sc.v2v_range_m,
        "radar_range_m": sc.radar_range_m,
        "radar_enabled": sc.lead_info == "radar",
        "seed": sc.seed,
        "gnss": ctx.link,  # the fix reaches the warner through the latency
        **_signing(ctx, "obu", certificate_period_s=1.0),
    }


VEHICLE_CAN = keys.can("vehicle")
"""The vehicle CAN key of the simulators' and the warner's default channel."""
WARNER_READS = (keys.OBU_V2X, keys.OBU_GNSS, VEHICLE_CAN)
"""What every warner process hears: the OBU's V2X and GNSS, the vehicle CAN."""

PARTICIPANTS: tuple[Participant, ...] = (
    # launch order: the warner first (its start-up is the longest); the recorder must be up
    # by t = 0 too
    Participant(
        WARNER,
        WARNER_SCRIPT,
        WARNER_MODULE,
        "participant",
        WarnerAppSettings,
        _warner,
        reads=WARNER_READS,
        writes=(keys.WARNER_WARNING, keys.WARNER_PREDICTION, VEHICLE_CAN),
        under_test=True,
    ),
    Participant(
        "recorder",
        "rlrws-record",
        "rlrws.bus.recorder",
        "observer",
        RecorderSettings,
        _recorder,
        reads=("**",),
    ),
    Participant(
        "rsu-sim",
        RSU_SCRIPT,
        RSU_MODULE,
        "participant",
        RsuSettings,
        _rsu,
        reads=(keys.TRUTH_SIGNAL,),
        writes=(keys.V2X_AIR,),
        faults=(RSU, AIR),
    ),
    Participant(
        "obu-sim",
        "obu-sim",
        "obu_sim.main",
        "participant",
        ObuSettings,
        _obu,
        reads=(keys.TRUTH_VEHICLES, keys.V2X_AIR),
        writes=(keys.OBU_GNSS, keys.OBU_V2X, VEHICLE_CAN),
        faults=(OBU, GNSS),
    ),
)
"""Every process of a rig run, in launch order."""


def warm_modules(table: Sequence[Participant] = PARTICIPANTS) -> tuple[str, ...]:
    """The modules a launcher starts warm (`hil.run.zygote.warm` imports them once): the hub's
    and those of the table's processes of this project (no `launch`), each once."""
    return tuple(dict.fromkeys((HUB_MODULE, *(p.module for p in table if p.launch is None))))


def shadow(warner: str) -> Participant:
    """A shadow warner: the registered warner `warner` as a warner process of its own on the
    same inputs, publishing on `shadow/<warner>/warning` and sending no cluster frame. The rig
    records, scores and draws its warnings; no driver ever sees them."""
    name = f"shadow-{warner}"
    key = keys.shadow_warning(warner)

    def settings(ctx: RunContext) -> dict[str, Any]:
        return {
            "node": ctx.node(name),
            "warner": {"algorithm": warner},
            "warning_key": key,
            "prediction_key": None,  # what a shadow believed is not scored
            "cluster_frame": False,
            **_security(ctx),
        }

    return Participant(
        name,
        WARNER_SCRIPT,
        WARNER_MODULE,
        "participant",
        WarnerAppSettings,
        settings,
        reads=WARNER_READS,
        writes=(key,),
    )


def geometry_file(rsu: RsuSpec) -> str:
    """The geometry file of an extra RSU's intersection, beside the configs."""
    return f"geometry-{rsu.name}.json"


def extra_rsu(rsu: RsuSpec) -> Participant:
    """An extra RSU (a scenario's `[[rsus]]` entry): `rsu-sim` as a process of its own, its
    intersection's geometry and id from `geometry_file(rsu)`, its controller's truth on
    `truth/signal/<name>` (the rig computes it from the entry's plan), broadcasting on the same
    `v2x/air` through the scenario's link with its faults, as the rig's own RSU: the air
    faults that name no RSU (each on a stream of its own) and those naming it (`air:<name>`).
    The SPaT and MAP faults (`rsu`) are the rig's own RSU's."""
    truth_key = keys.truth_signal(rsu.name)

    def settings(ctx: RunContext) -> dict[str, Any]:
        return {
            "node": ctx.node(rsu.name),
            "geometry_file": geometry_file(rsu),
            "truth_key": truth_key,
            "air": ctx.link,
            **_signing(ctx, "rsu", certificate_period_s=0.0),  # the run's one RSU certificate
        }

    return Participant(
        rsu.name,
        RSU_SCRIPT,
        RSU_MODULE,
        "participant",
        RsuSettings,
        settings,
        reads=(truth_key,),
        writes=(keys.V2X_AIR,),
        faults=(RSU, AIR),
    )


RIG = "rig"
"""The rig's node: it publishes the truth, grants lockstep time and hears the warnings."""
RIG_WRITES = (keys.TRUTH_SIGNAL, keys.TRUTH_VEHICLES)


def rig_reads(table: Sequence[Participant]) -> tuple[str, ...]:
    """The warnings the rig hears: the warner's (ours or a command's) and every shadow
    warner's (the warning keys the table's processes write); and the warner's prediction
    beside its warnings if a process of the table writes it (a command under test does not)."""
    return tuple(
        key
        for p in table
        for key in p.writes
        if key.endswith("/warning") or key == keys.WARNER_PREDICTION
    )


def rig_writes(table: Sequence[Participant]) -> tuple[str, ...]:
    """The truth the rig publishes: SUMO's, and the plan of each extra RSU's controller
    that a process of `table` reads (`truth/signal/<name>`)."""
    extra = (k for p in table for k in p.reads if k.startswith(keys.TRUTH_SIGNAL + "/"))
    return (*RIG_WRITES, *dict.fromkeys(extra))


@dataclass(frozen=True, slots=True)
class Driver:
    """The node that drives a run of a table from outside it: it publishes `writes`, grants
    the lockstep time and hears the table's warnings, the acks, the heartbeats and the
    liveliness tokens. A rig run's is the rig (`rig_driver`: SUMO's truth); a replay's is the
    replay node (the recorded inputs of the warner, `hil.recordings.warner_replay`)."""

    name: str
    writes: tuple[str, ...]


def rig_driver(table: Sequence[Participant]) -> Driver:
    """The rig as the driver of a run of `table`: it publishes the truth (`rig_writes`)."""
    return Driver(RIG, rig_writes(table))


def access_policy(
    table: Sequence[Participant],
    run_id: str,
    can_tools: Sequence[str] = (),
    driver: Driver | None = None,
    can_readers: Sequence[str] = (),
) -> AccessPolicy:
    """The hub's access control for a run of `table`: each process may put only on what it
    writes and subscribe only to what it reads; the driver (default: the rig) publishes its
    keys, grants time and hears the warnings, the acks, the heartbeats and the liveliness
    tokens. `can_tools`: users for python-can tools on the vehicle CAN (a logger, a viewer, a
    frame sender: runs by hand), which may read and write it; `can_readers`: tools that may
    only read it (`rlrws-hil run --can-tool`: a tool watching a rig's run puts nothing in)."""
    driver = rig_driver(table) if driver is None else driver
    users = {p.name: UserAccess(publishes=p.writes, subscribes=p.reads) for p in table}
    if driver.name in users:
        raise ValueError(f"the run's driver cannot be called {driver.name!r}: a process is")
    tools = [(t, (VEHICLE_CAN,)) for t in can_tools] + [(t, ()) for t in can_readers]
    for tool, publishes in tools:
        if tool in users or tool == driver.name:
            raise ValueError(f"a CAN tool cannot be called {tool!r}: a process of the run is")
        users[tool] = UserAccess(publishes=publishes, subscribes=(VEHICLE_CAN,))
    users[driver.name] = UserAccess(
        publishes=driver.writes,
        subscribes=(*rig_reads(table), keys.NODE_STATUS_ALL, keys.CLOCK_ACK_ALL),
        watches=(keys.NODE_ALIVE_ALL,),
    )
    return AccessPolicy(run_id=run_id, users=users, clock=driver.name)


def build_settings(table: Sequence[Participant], ctx: RunContext) -> dict[str, BaseModel]:
    """Each process's settings, validated with its model; ParticipantSettingsError naming the
    process and the field on the first that does not validate (nothing has started yet)."""
    built: dict[str, BaseModel] = {}
    plan = ctx.faults
    for p in table:
        try:
            built[p.name] = p.model.model_validate(with_faults(p.settings(ctx), plan, p))
        except ValidationError as err:
            raise ParticipantSettingsError(f"{p.name} settings: {err}") from None
    return built


def with_faults(settings: dict[str, Any], plan: FaultPlan, p: Participant) -> dict[str, Any]:
    """`settings` with the share of each location `p` applies at the location's
    `settings_key` (`faults`, `air.faults`, ...); a location with none adds no key, so a run
    without faults writes the configs it wrote before."""
    for loc in p.faults:
        share = plan.share(loc, p.name)
        if share:
            dumped = [f.model_dump(exclude_none=True) for f in share]
            settings = _put(settings, loc.settings_key, dumped)
    return settings


def _put(table: dict[str, Any], path: tuple[str, ...], value: Any) -> dict[str, Any]:
    head, *rest = path
    if not rest:
        return {**table, head: value}
    return {**table, head: _put(dict(table.get(head, {})), tuple(rest), value)}


def settings_toml(settings: BaseModel) -> dict[str, Any]:
    """The settings as the TOML file gives them: what was set, paths as text, no None."""
    return _toml_ready(settings.model_dump(exclude_unset=True))


def _toml_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _toml_ready(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_toml_ready(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def lockstep_order(table: Sequence[Participant]) -> tuple[str, ...]:
    """The lockstep participants, each after those writing a key it reads (table order
    among equals; a cycle is broken in table order)."""
    todo = [p for p in table if p.role == "participant"]
    order: list[Participant] = []
    while todo:
        ready = [p for p in todo if not any(_feeds(u, p) for u in todo if u is not p)]
        nxt = ready[0] if ready else todo[0]
        order.append(nxt)
        todo.remove(nxt)
    return tuple(p.name for p in order)


def _feeds(upstream: Participant, downstream: Participant) -> bool:
    return bool(set(upstream.writes) & set(downstream.reads))


def observers(table: Sequence[Participant]) -> tuple[str, ...]:
    """The processes outside the barrier: waited for before t = 0, stopped last (a recorder
    drains what is still in flight)."""
    return tuple(p.name for p in table if p.role == "observer")


def subject_of(table: Sequence[Participant]) -> str:
    """The name of the one process under test."""
    (subject,) = (p.name for p in table if p.under_test)
    return subject
