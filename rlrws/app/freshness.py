"""When each input was last received, and which are too old to act on.

The warner must never show a green computed from a SPaT or a position that stopped
arriving: the shell asks this tracker before every warning and reports `degraded` instead.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import ConfigDict, Field

from rlrws.common.settings_file import StrictNumbers


class Input(StrEnum):
    """The inputs the warner decodes, each with its own age."""

    SPAT = "spat"
    MAP = "map"
    GNSS = "gnss"
    CAN = "can"
    RADAR = "radar"


class StalenessSettings(StrictNumbers):
    """Age limits (seconds since the last good message) before an input counts as stale.

    SPaT and GNSS stale make the warning `degraded`. A stale CAN falls back to the BSM's
    speed; a stale radar means no lead. MAP geometry is static, so it only has to have
    arrived once, but a limit still catches a MAP that stopped for much longer than its 1 Hz.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    spat_max_age_s: float = Field(
        0.5, gt=0, description="five SPaTs at 10 Hz: an outage shows at the next warning"
    )
    gnss_max_age_s: float = Field(0.5, gt=0)
    map_max_age_s: float = Field(10.0, gt=0)
    can_max_age_s: float = Field(0.2, gt=0)
    radar_max_age_s: float = Field(0.2, gt=0)
    spat_clock_tolerance_s: float = Field(
        0.5,
        gt=0,
        description="a SPaT whose own timestamp is further than this ahead of its arrival "
        "(an RSU clock ahead) makes the warning degraded; one behind by up to this is the "
        "link's nominal latency, its timing taken as sent (further behind: "
        "spat_timing.lag_bound_s, rlrws.app.spat_timing)",
    )

    def limit_s(self, name: Input) -> float:
        return float(getattr(self, f"{name.value}_max_age_s"))


DEGRADING = (Input.SPAT, Input.MAP, Input.GNSS)
"""Inputs without which no warning can be trusted."""


class Freshness:
    """Last arrival time of each input on the warner's clock."""

    def __init__(self, settings: StalenessSettings) -> None:
        self._settings = settings
        self._last_s: dict[Input, float] = {}

    def seen(self, name: Input, now_s: float) -> None:
        self._last_s[name] = now_s

    def heard(self, name: Input, last_s: float | None) -> None:
        """Set when the input last arrived (None: never), for inputs whose last arrival
        another holder knows (SPaT and MAP: the intersection in use's)."""
        if last_s is None:
            self._last_s.pop(name, None)
        else:
            self._last_s[name] = last_s

    def age_s(self, name: Input, now_s: float) -> float | None:
        """Seconds since the last good message; None if none ever arrived."""
        last = self._last_s.get(name)
        return None if last is None else now_s - last

    def fresh(self, name: Input, now_s: float) -> bool:
        age = self.age_s(name, now_s)
        return age is not None and age <= self._settings.limit_s(name)

    def stale(self, now_s: float) -> tuple[Input, ...]:
        """The degrading inputs that are missing or too old, in a fixed order."""
        return tuple(n for n in DEGRADING if not self.fresh(n, now_s))

    def ages(self, now_s: float) -> dict[str, float | None]:
        return {n.value: self.age_s(n, now_s) for n in Input}
