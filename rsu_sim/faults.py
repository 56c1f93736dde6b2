"""Faults of the roadside unit: what a deployed RSU gets wrong in its SPaT and MAP.

Each kind changes the typed J2735 message (`rlrws.j2735`) the RSU is about to encode, before
any signing: the bytes on the air are a well-formed SPaT or MAP with wrong content, or none.
The RSU calls every fault on every message (`RsuFault.spat`, `RsuFault.map`) with the send
time; a fault acts inside its window (`FaultSpec.active`) and may keep state across it (a
frozen SPaT, a restart's revision count). Outside its window a fault returns the message
unchanged and draws nothing, so a run without faults sends exactly the bytes it sent before.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from rlrws.j2735 import (
    GenericLane,
    IntersectionState,
    MapData,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.geometry import LocalFrame
from rlrws.j2735.timefields import (
    TENTHS_PER_HOUR,
    moy_and_dsecond,
    moy_dsecond_to_utc,
    resolve_year,
    time_mark,
)
from rlrws.messages.faults import RSU, Fault, FaultParams, FaultSpec

MSG_COUNT_MODULO = 128
TimeField = Literal["min_end", "max_end", "likely_time"]
ALL_TIME_FIELDS: tuple[TimeField, ...] = ("min_end", "max_end", "likely_time")
SATURATED_TIME_MARK = TENTHS_PER_HOUR - 1
HALF_HOUR_S = 1800.0
"""A TimeMark names an instant within +-30 min of its reference: a shift must stay under it."""
RED = (MovementPhaseState.STOP_AND_REMAIN, MovementPhaseState.STOP_THEN_PROCEED)
PERMITTED = (
    MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED,
    MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED,
)
CLEARANCE = (MovementPhaseState.PROTECTED_CLEARANCE, MovementPhaseState.PERMISSIVE_CLEARANCE)
SignalGroup = Annotated[int, Field(ge=1, le=255)]
"""A SignalGroupID a SPaT carries (0 is "not available": no movement state has it)."""


@dataclass(frozen=True, slots=True)
class RsuContext:
    """What an RSU fault may need of its RSU: its clock's UTC mapping and intersection id."""

    utc_at: Callable[[float], datetime]
    intersection_id: int


class RsuFault(Fault):
    """The interface of an RSU kind, built as `cls(spec, params, context)`: the SPaT or MAP
    about to be sent at `now_s` in, the one to send out (None: send nothing). The defaults
    pass the message on."""

    locations = (RSU,)

    def __init__(self, spec: FaultSpec, params: FaultParams, ctx: RsuContext) -> None:
        super().__init__(spec, params, ctx)
        self.ctx = ctx

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        return spat

    def map(self, map_data: MapData, now_s: float) -> MapData | None:
        return map_data


# --- helpers on the typed messages ---------------------------------------------------------


def _states(
    inter: IntersectionState, edit: Callable[[MovementState], MovementState], target: object
) -> IntersectionState:
    """`inter` with `edit` applied to each movement of signal group `target` (None: all)."""
    states = [
        edit(state) if target is None or state.signal_group == target else state
        for state in inter.states
    ]
    return dataclasses.replace(inter, states=states)


def _groups(spat: Spat, edit: Callable[[MovementState], MovementState], target: object) -> Spat:
    """`spat` with `edit` applied to each movement of signal group `target` (None: all)."""
    intersections = [_states(inter, edit, target) for inter in spat.intersections]
    return dataclasses.replace(spat, intersections=intersections)


def _events(
    spat: Spat, edit: Callable[[int, MovementEvent], MovementEvent], target: object
) -> Spat:
    """`spat` with `edit(index, event)` applied to every event of the targeted groups."""

    def movement(state: MovementState) -> MovementState:
        return dataclasses.replace(state, events=[edit(k, e) for k, e in enumerate(state.events)])

    return _groups(spat, movement, target)


def shift_time_mark(tm: int | None, offset_s: float) -> int | None:
    """A TimeMark `offset_s` later, wrapped in the hour; unknown and leap values unchanged."""
    if tm is None or tm >= TENTHS_PER_HOUR:
        return tm
    return round(tm + offset_s * 10) % TENTHS_PER_HOUR


def _shift_fields(
    ev: MovementEvent, offset_s: float, fields: tuple[TimeField, ...]
) -> MovementEvent:
    return dataclasses.replace(ev, **{f: shift_time_mark(getattr(ev, f), offset_s) for f in fields})


def stamp_time_mark(inter: IntersectionState, send_utc: datetime) -> int:
    """The intersection's own time stamp (its moy and DSecond) as a TimeMark: the instant a
    receiver reads the SPaT as made at. The send time where it carries no valid moy."""
    stamp = None
    if inter.moy is not None:
        year = resolve_year(inter.moy, send_utc)
        stamp = moy_dsecond_to_utc(inter.moy, inter.timestamp_ms, year)
    return time_mark(stamp if stamp is not None else send_utc)


def _stamped(spat: Spat, utc: datetime) -> Spat:
    """`spat` stamped (moy and DSecond, intersection and message) at `utc`."""
    moy, dsecond_ms = moy_and_dsecond(utc)
    intersections = [
        dataclasses.replace(i, moy=moy, timestamp_ms=dsecond_ms) for i in spat.intersections
    ]
    return dataclasses.replace(spat, intersections=intersections, timestamp_moy=moy)


# --- SPaT timing --------------------------------------------------------------------------


class EndTimeOffset(RsuFault):
    summary = "min/max/likely end times shifted by offset_s"
    target = "signal_group"

    class Params(FaultParams):
        offset_s: float = Field(
            5.0, description="seconds added to the end times (negative: earlier)"
        )
        fields: tuple[TimeField, ...] = Field(ALL_TIME_FIELDS, min_length=1)

    def __init__(self, spec: FaultSpec, p: EndTimeOffset.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        return _events(
            spat, lambda _k, ev: _shift_fields(ev, self.p.offset_s, self.p.fields), self.spec.target
        )


class LikelyJump(RsuFault):
    """The current phase's likelyTime moved by a new draw of U(-jump_s, +jump_s) every
    period_s, from the fault's own stream."""

    summary = "the likely time jumps back and forth (adaptive control)"
    target = "signal_group"

    class Params(FaultParams):
        jump_s: float = Field(5.0, gt=0, description="the likely time moves by up to this, +-")
        period_s: float = Field(1.0, gt=0, description="a new jump this often")

    def __init__(self, spec: FaultSpec, p: LikelyJump.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p
        self._rng = spec.rng()
        self._next_draw_s = spec.start_s
        self._offset_s = 0.0

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        while now_s >= self._next_draw_s:
            self._offset_s = self._rng.uniform(-self.p.jump_s, self.p.jump_s)
            self._next_draw_s += self.p.period_s

        def edit(k: int, ev: MovementEvent) -> MovementEvent:
            return _shift_fields(ev, self._offset_s, ("likely_time",)) if k == 0 else ev

        return _events(spat, edit, self.spec.target)


class TimingMissing(RsuFault):
    summary = "timing fields absent"
    target = "signal_group"

    class Params(FaultParams):
        fields: Literal["all", "max_end", "likely_time", "max-and-likely"] = Field(
            "all", description="all: no TimeChangeDetails at all; else these optional fields absent"
        )

    def __init__(self, spec: FaultSpec, p: TimingMissing.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.drop: tuple[str, ...] = {
            "all": ("min_end", "max_end", "likely_time", "confidence"),
            "max_end": ("max_end",),
            "likely_time": ("likely_time", "confidence"),
            "max-and-likely": ("max_end", "likely_time", "confidence"),
        }[p.fields]

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        return _events(
            spat,
            lambda _k, ev: dataclasses.replace(ev, **dict.fromkeys(self.drop)),
            self.spec.target,
        )


class TimeMarkRollover(RsuFault):
    """An RSU that does not wrap at the top of the hour: an end time in the next hour is
    sent as the last tenth of this one (35999), so a receiver sees the phase end at the top
    of the hour. Only a window across the top of the hour changes anything."""

    summary = "end times past the top of the hour not wrapped (saturated at 35999)"
    target = "signal_group"

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        now_tm = time_mark(self.ctx.utc_at(now_s))

        def saturate(tm: int | None) -> int | None:
            if tm is None or tm >= TENTHS_PER_HOUR or now_tm - tm <= TENTHS_PER_HOUR // 2:
                return tm
            return SATURATED_TIME_MARK  # wrapped past the top of the hour

        def edit(_k: int, ev: MovementEvent) -> MovementEvent:
            return dataclasses.replace(ev, **{f: saturate(getattr(ev, f)) for f in ALL_TIME_FIELDS})

        return _events(spat, edit, self.spec.target)


class ClockOffset(RsuFault):
    """Every time field as a clock `offset_s` off would stamp it: moy/DSecond and the end
    times (the controller's true end times read on the wrong clock)."""

    summary = "every time field stamped by a clock offset_s off"

    class Params(FaultParams):
        offset_s: float = Field(
            2.0, description="the RSU's clock ahead of UTC by this (negative: behind)"
        )

        @model_validator(mode="after")
        def _nonzero(self) -> Self:
            if self.offset_s == 0:
                raise ValueError("offset_s must not be 0")
            return self

    def __init__(self, spec: FaultSpec, p: ClockOffset.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.offset_s = p.offset_s

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        shifted = _events(
            spat, lambda _k, ev: _shift_fields(ev, self.offset_s, ALL_TIME_FIELDS), None
        )
        return _stamped(shifted, self.ctx.utc_at(now_s) + timedelta(seconds=self.offset_s))


class StaleTimestamp(RsuFault):
    summary = "the SPaT's own timestamp lags the send time"

    class Params(FaultParams):
        age_s: float = Field(
            2.0, gt=0, description="the SPaT's timestamp lags the send time by this"
        )

    def __init__(self, spec: FaultSpec, p: StaleTimestamp.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.age_s = p.age_s

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        return _stamped(spat, self.ctx.utc_at(now_s) - timedelta(seconds=self.age_s))


class Frozen(RsuFault):
    """The SPaT of the window's first send repeated unchanged (its timestamps, end times and
    revision frozen) until the window ends."""

    summary = "the same SPaT repeated, timestamps frozen"

    def __init__(self, spec: FaultSpec, p: FaultParams, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self._frozen: Spat | None = None

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            self._frozen = None
            return spat
        if self._frozen is None:
            self._frozen = spat
        return self._frozen


class EndUnknown(RsuFault):
    """The current phase's end not known, as several deployments send it: minEndTime the
    SPaT's own time stamp (its moy and DSecond as a TimeMark, `before_s` earlier), no
    maxEndTime, no likelyTime. J2735 makes minEndTime the earliest the phase can end; a
    controller that cannot say when an actuated phase or a held red ends sends "now", and
    an RSU that fills the field from it sends the instant of the message. Imported field
    streams show it on reds; `during = "always"` sends it for every phase.
    The next phases of the list keep their timing."""

    summary = "the current phase's end unknown: minEndTime = the SPaT's time stamp, no max/likely"
    target = "signal_group"

    class Params(FaultParams):
        before_s: float = Field(
            0.0,
            ge=0,
            lt=HALF_HOUR_S,
            description="minEndTime this much before the SPaT's time stamp (0: equal to it, as "
            "most field streams send it; some lie a tenth or two before)",
        )
        during: Literal["red", "always"] = Field(
            "red",
            description="red: only while the current event is a red (stop-And-Remain, "
            "stop-Then-Proceed), as in the field streams; always: whatever the phase",
        )

    def __init__(self, spec: FaultSpec, p: EndUnknown.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        send_utc = self.ctx.utc_at(now_s)

        def unknown(inter: IntersectionState) -> IntersectionState:
            end = shift_time_mark(stamp_time_mark(inter, send_utc), -self.p.before_s)

            def edit(state: MovementState) -> MovementState:
                if not state.events:
                    return state
                now, *after = state.events
                if self.p.during == "red" and now.phase not in RED:
                    return state
                now = dataclasses.replace(
                    now, min_end=end, max_end=None, likely_time=None, confidence=None
                )
                return dataclasses.replace(state, events=[now, *after])

            return _states(inter, edit, self.spec.target)

        return dataclasses.replace(spat, intersections=[unknown(i) for i in spat.intersections])


class MinAboveMax(RsuFault):
    """The current phase's maxEndTime `by_s` before its minEndTime: the phase is sent as
    ending at the latest before it can end at the earliest (J2735 orders min <= likely <=
    max). Field streams show it where the two are filled from different sources (the
    controller's minimum and a stale plan's maximum, a clearance counted in one only). An
    event without a known minEndTime is left as it is."""

    summary = "the current phase's maxEndTime by_s before its minEndTime"
    target = "signal_group"

    class Params(FaultParams):
        by_s: float = Field(
            5.0,
            gt=0,
            lt=HALF_HOUR_S,
            description="maxEndTime this much before minEndTime (under 30 min, the TimeMark's "
            "reach)",
        )

    def __init__(self, spec: FaultSpec, p: MinAboveMax.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.by_s = p.by_s

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat

        def edit(k: int, ev: MovementEvent) -> MovementEvent:
            if k != 0 or ev.min_end is None or ev.min_end >= TENTHS_PER_HOUR:
                return ev
            return dataclasses.replace(ev, max_end=shift_time_mark(ev.min_end, -self.by_s))

        return _events(spat, edit, self.spec.target)


class EndJump(RsuFault):
    """The current phase's end (minEndTime, maxEndTime and likelyTime together) moved by
    `jump_s` every `every_spats` SPaTs of the window, from its first: time-change details
    that jump between consecutive SPaTs. `alternate`: `jump_s` later, back, later again (an
    RSU that mixes two sources' plans); `later` or `earlier`: one more step each time (an
    end that keeps moving, as an actuated extension or a re-planning adaptive controller
    sends it). Counted in SPaTs sent, so the jumps are the same at any SPaT rate."""

    summary = "the current phase's end moves by jump_s every every_spats SPaTs"
    target = "signal_group"

    class Params(FaultParams):
        jump_s: float = Field(
            5.0,
            gt=0,
            lt=HALF_HOUR_S,
            description="each jump moves the end by this (imported field streams: several "
            "seconds; 5 as spat-likely-time-jump's)",
        )
        every_spats: int = Field(
            10, ge=1, description="a jump every this many SPaTs (10: once a second at 10 Hz)"
        )
        direction: Literal["alternate", "later", "earlier"] = Field(
            "alternate",
            description="alternate: jump_s later, then back; later/earlier: one more step "
            "each jump",
        )

    def __init__(self, spec: FaultSpec, p: EndJump.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p
        self._sent = 0

    def offset_s(self, step: int) -> float:
        """The end's offset at jump number `step` (1: the window's first SPaT)."""
        if self.p.direction == "alternate":
            return self.p.jump_s if step % 2 else 0.0
        return step * self.p.jump_s * (1 if self.p.direction == "later" else -1)

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        offset_s = self.offset_s(self._sent // self.p.every_spats + 1)
        self._sent += 1

        def edit(k: int, ev: MovementEvent) -> MovementEvent:
            return _shift_fields(ev, offset_s, ALL_TIME_FIELDS) if k == 0 else ev

        return _events(spat, edit, self.spec.target)


# --- SPaT content ---------------------------------------------------------------------------


class StateWrong(RsuFault):
    summary = "eventState differs from the controller (a movement allowed during the red)"
    target = "signal_group"

    class Params(FaultParams):
        state: MovementPhaseState = Field(
            MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED,
            description="the eventState sent instead of the controller's",
        )
        during: Literal["red", "always"] = Field(
            "red", description="red: only while the controller shows stop-And-Remain"
        )

    def __init__(self, spec: FaultSpec, p: StateWrong.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat

        def edit(k: int, ev: MovementEvent) -> MovementEvent:
            red = ev.phase is MovementPhaseState.STOP_AND_REMAIN
            if k == 0 and (red or self.p.during == "always"):
                return dataclasses.replace(ev, phase=self.p.state)
            return ev

        return _events(spat, edit, self.spec.target)


class GroupSwap(RsuFault):
    """The states (events) of two signal groups exchanged: each group's number carries the
    other's movement, as a controller-to-RSU channel mapping that is wired crossed."""

    summary = "two signal groups' states exchanged"

    class Params(FaultParams):
        groups: tuple[int, int] = Field((2, 4), description="the two signal groups exchanged")

        @model_validator(mode="after")
        def _two(self) -> Self:
            if self.groups[0] == self.groups[1]:
                raise ValueError("groups must be two different signal groups")
            return self

    def __init__(self, spec: FaultSpec, p: GroupSwap.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        a, b = p.groups
        self._other = {a: b, b: a}

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        intersections = []
        for inter in spat.intersections:
            by_group = {s.signal_group: s for s in inter.states}
            states = [
                dataclasses.replace(
                    by_group[self._other[s.signal_group]], signal_group=s.signal_group
                )
                if self._other.get(s.signal_group) in by_group
                else s
                for s in inter.states
            ]
            intersections.append(dataclasses.replace(inter, states=states))
        return dataclasses.replace(spat, intersections=intersections)


class IntersectionIdWrong(RsuFault):
    summary = "the SPaT names another intersection than the MAP"

    class Params(FaultParams):
        id: int | None = Field(None, ge=0, le=65535, description="default: the true id + 1")

    def __init__(self, spec: FaultSpec, p: IntersectionIdWrong.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.wrong_id = p.id if p.id is not None else (ctx.intersection_id + 1) % 65536
        if self.wrong_id == ctx.intersection_id:
            raise ValueError(f"spat-intersection-id-wrong: id {self.wrong_id} is the true id")

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        intersections = [dataclasses.replace(i, id=self.wrong_id) for i in spat.intersections]
        return dataclasses.replace(spat, intersections=intersections)


class RevisionMismatch(RsuFault):
    """The SPaT made for another MAP revision than the one broadcast: its signal groups are
    not the MAP's (each renumbered by `group_offset`), so no MAP lane finds its group."""

    summary = "the SPaT made for another MAP revision: its signal groups are not the MAP's"

    class Params(FaultParams):
        group_offset: int = Field(
            10, ge=1, le=200, description="the SPaT's signal groups are numbered this much higher"
        )

    def __init__(self, spec: FaultSpec, p: RevisionMismatch.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.offset = p.group_offset

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        return _groups(
            spat,
            lambda s: dataclasses.replace(s, signal_group=(s.signal_group + self.offset) % 256),
            None,
        )


class ConflictingGreen(RsuFault):
    """Two crossing movements permitted at once: while one of `groups` is permitted
    (protected or permissive green), the other is sent as `state` too, its timing kept. On
    the street the cabinet's conflict monitor (MMU) forbids it; in a SPaT it comes from a
    wrong channel map, an RSU that merges two controllers, or an overlap mapped to the wrong
    group (imported field streams show the ego's protected movement and the opposing through
    both protected).
    The default pair crosses in the built-in world: 2 is the ego's northbound through (the
    south leg), 4 the cross road's through from the east leg (`hil/world/reference.py`; 6
    opposes 2 and does not cross it). While 2 is green, 4 is shown green as well; while 4
    is (single-red), 2 is: a green at the ego's red."""

    summary = "a crossing movement shown permitted while the other one is"

    class Params(FaultParams):
        groups: tuple[SignalGroup, SignalGroup] = Field(
            (2, 4),
            description="two signal groups whose movements cross (built-in world: 2 the ego's "
            "through, 4 the cross road's from the east)",
        )
        state: MovementPhaseState = Field(
            MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED,
            description="what the other one is sent as: protected-Movement-Allowed or "
            "permissive-Movement-Allowed",
        )

        @model_validator(mode="after")
        def _conflict(self) -> Self:
            if self.groups[0] == self.groups[1]:
                raise ValueError("groups must be two different signal groups")
            if self.state not in PERMITTED:
                raise ValueError(
                    f"state {self.state.value!r} is not a permitted movement "
                    f"({', '.join(s.value for s in PERMITTED)})"
                )
            return self

    def __init__(self, spec: FaultSpec, p: ConflictingGreen.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat
        return dataclasses.replace(
            spat, intersections=[self._conflicting(i) for i in spat.intersections]
        )

    def _conflicting(self, inter: IntersectionState) -> IntersectionState:
        permitted = {
            s.signal_group
            for s in inter.states
            if s.signal_group in self.p.groups and s.events and s.events[0].phase in PERMITTED
        }
        if len(permitted) != 1:  # neither (nothing to copy) or both (a conflict already)
            return inter
        (other,) = set(self.p.groups) - permitted

        def edit(state: MovementState) -> MovementState:
            if not state.events:
                return state
            now, *after = state.events
            return dataclasses.replace(
                state, events=[dataclasses.replace(now, phase=self.p.state), *after]
            )

        return _states(inter, edit, other)


class SkipYellow(RsuFault):
    """The yellow dropped from the SPaT: every clearance event of the target group removed,
    so in the message the movement goes from green straight to red. During the real yellow
    the SPaT shows the red that follows, with that red's end; before it, the green's next
    event is the red. A clearance with no event after it (the list ends with it) is sent as
    stop-And-Remain without timing: the red's end is not in the message. Deployments: a
    SPaT built from the controller's green and red outputs only, or an RSU that maps the
    clearance interval to red (the 2016 edition's reading of an "amber" it does not carry)."""

    summary = "the yellow (clearance) dropped: green straight to red, the red shown in the yellow"
    target = "signal_group"

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if not self.spec.active(now_s):
            return spat

        def edit(state: MovementState) -> MovementState:
            events = [
                ev
                for k, ev in enumerate(state.events)
                if ev.phase not in CLEARANCE or k == len(state.events) - 1
            ]
            if events and events[-1].phase in CLEARANCE:
                events[-1] = MovementEvent(phase=MovementPhaseState.STOP_AND_REMAIN)
            return dataclasses.replace(state, events=events)

        return _groups(spat, edit, self.spec.target)


# --- MAP --------------------------------------------------------------------------------------


class MapMissing(RsuFault):
    summary = "no MAP broadcast"

    def map(self, map_data: MapData, now_s: float) -> MapData | None:
        return None if self.spec.active(now_s) else map_data


class MapUpdate(RsuFault):
    """A wrong MAP pushed to the RSU and later corrected: in the window, `changed(map)` with
    the revisions one up; after it, the right content two up (a receiver takes a MAP of the
    same intersection only with a newer revision)."""

    def changed(self, map_data: MapData) -> MapData:
        raise NotImplementedError

    def map(self, map_data: MapData, now_s: float) -> MapData | None:
        if now_s < self.spec.start_s:
            return map_data
        active = self.spec.active(now_s)
        bump = 1 if active else 2
        content = self.changed(map_data) if active else map_data
        intersections = [
            dataclasses.replace(i, revision=(i.revision + bump) % MSG_COUNT_MODULO)
            for i in content.intersections
        ]
        return dataclasses.replace(
            content,
            intersections=intersections,
            msg_issue_revision=(content.msg_issue_revision + bump) % MSG_COUNT_MODULO,
        )


class LaneOffset(MapUpdate):
    """The whole geometry shifted by (east_m, north_m): the reference point moved, every lane
    node kept relative to it (a survey or datum error)."""

    summary = "the MAP geometry shifted by metres (new revision, corrected after)"

    class Params(FaultParams):
        east_m: float = Field(0.0, ge=-100, le=100)
        north_m: float = Field(
            3.0, ge=-100, le=100, description="north: along the ego's approach (stop bar moved)"
        )

        @model_validator(mode="after")
        def _nonzero(self) -> Self:
            if self.east_m == 0 and self.north_m == 0:
                raise ValueError("give east_m or north_m")
            return self

    def __init__(self, spec: FaultSpec, p: LaneOffset.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.p = p

    def changed(self, map_data: MapData) -> MapData:
        intersections = []
        for inter in map_data.intersections:
            if inter.ref_lat_deg is None or inter.ref_lon_deg is None:
                intersections.append(inter)
                continue
            lat, lon = LocalFrame(inter.ref_lat_deg, inter.ref_lon_deg).to_latlon(
                self.p.east_m, self.p.north_m
            )
            intersections.append(dataclasses.replace(inter, ref_lat_deg=lat, ref_lon_deg=lon))
        return dataclasses.replace(map_data, intersections=intersections)


class WrongConnection(MapUpdate):
    """Every connection governed by the target signal group (default 2, the ego's) linked to
    `signal_group` instead."""

    summary = "lanes of the target signal group linked to another one"
    target = "signal_group"

    class Params(FaultParams):
        signal_group: int = Field(4, ge=0, le=255, description="the wrong signal group")

    def __init__(self, spec: FaultSpec, p: WrongConnection.Params, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.source = spec.target if spec.target is not None else 2
        self.wrong = p.signal_group
        if self.wrong == self.source:
            raise ValueError("map-wrong-connection: signal_group is the target itself")

    def changed(self, map_data: MapData) -> MapData:
        return _relinked(map_data, self.source, self.wrong)


class SignalGroupZero(MapUpdate):
    """Signal group 0 on every connection governed by the target signal group. J2735
    SignalGroupID 0 is "not available": deployments send it on movements with no signal of
    their own (a free right turn, a U-turn) or not wired to the RSU. No SPaT carries group
    0, so a receiver that demands every MAP group in the SPaT finds it missing (imported
    field streams show a whole run degraded for a lane the ego does not take). The default
    target is 4, the cross road's approach from the east in the built-in world: the ego's
    own movement (2) stays signalled, as in that field case; with target 2 the ego's
    movement is the one without a signal."""

    summary = "signal group 0 (not available) on the target group's connections (default 4)"
    target = "signal_group"

    def __init__(self, spec: FaultSpec, p: FaultParams, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self.source = spec.target if spec.target is not None else 4
        if self.source == 0:
            raise ValueError("map-signal-group-zero: the target is signal group 0 already")

    def changed(self, map_data: MapData) -> MapData:
        return _relinked(map_data, self.source, 0)


def _relinked(map_data: MapData, source: int, to: int) -> MapData:
    """`map_data` with every connection of signal group `source` given group `to`."""

    def lane(lane: GenericLane) -> GenericLane:
        connections = [
            dataclasses.replace(c, signal_group=to) if c.signal_group == source else c
            for c in lane.connections
        ]
        return dataclasses.replace(lane, connections=connections)

    intersections = [
        dataclasses.replace(i, lanes=[lane(ln) for ln in i.lanes]) for i in map_data.intersections
    ]
    return dataclasses.replace(map_data, intersections=intersections)


# --- the RSU as a whole -----------------------------------------------------------------------


class Outage(RsuFault):
    """Nothing on the air: no SPaT, no MAP."""

    summary = "the RSU silent: no SPaT, no MAP"

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        return None if self.spec.active(now_s) else spat

    def map(self, map_data: MapData, now_s: float) -> MapData | None:
        return None if self.spec.active(now_s) else map_data


class Restart(Outage):
    """Silent in the window (the RSU rebooting), then back with its counters reset: the
    SPaT's revision (its msgCount) counts from 0 again, the MAP's revisions are 0."""

    summary = "silent, then back with the SPaT revision (msgCount) and MAP revisions reset"

    def __init__(self, spec: FaultSpec, p: FaultParams, ctx: RsuContext) -> None:
        super().__init__(spec, p, ctx)
        self._sent_since = 0

    def spat(self, spat: Spat, now_s: float) -> Spat | None:
        if now_s < self.spec.start_s or self.spec.active(now_s):
            return super().spat(spat, now_s)
        revision = self._sent_since % MSG_COUNT_MODULO
        self._sent_since += 1
        intersections = [dataclasses.replace(i, revision=revision) for i in spat.intersections]
        return dataclasses.replace(spat, intersections=intersections)

    def map(self, map_data: MapData, now_s: float) -> MapData | None:
        if now_s < self.spec.start_s or self.spec.active(now_s):
            return super().map(map_data, now_s)
        intersections = [dataclasses.replace(i, revision=0) for i in map_data.intersections]
        return dataclasses.replace(map_data, intersections=intersections, msg_issue_revision=0)
