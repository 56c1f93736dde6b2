"""Warning value -> what the driver sees: one colour and one circle diameter (Section 3.3).

Every display (the rig's figure, the cluster CAN frame, a dashboard) calls `warning_cue` so a
value means the same thing everywhere. Colours follow the paper's Table 1: green below 10
(negative values, i.e. advised acceleration, included), yellow from 10 to 60, red above 60.
The diameter is a fraction of the display's largest circle and grows with the value over the
whole warning range, so a stronger braking advice is always a bigger circle, also within a
colour band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rlrws.common.params import PAPER_MPC, ColorBands

GREEN = "green"
YELLOW = "yellow"
RED = "red"
NO_COLOR = "none"
"""The display of a warning that gives no advice (no SPaT, past the bar, stale or invalid
inputs): no circle at all, so nobody can take it for a green."""

MIN_DIAMETER_FRACTION = 0.2
"""The circle at the lowest value (u_min) still has to be visible."""


@dataclass(frozen=True, slots=True)
class DisplayCue:
    """Colour name and diameter as a fraction (0..1] of the largest circle."""

    color: str
    diameter: float


def warning_color(value: float, bands: ColorBands | None = None) -> str:
    """Colour band of a warning value; raises ValueError on NaN/inf (no colour for garbage)."""
    _check_finite(value)
    bands = bands or ColorBands()
    if value < bands.yellow_from:
        return GREEN
    if value <= bands.red_above:
        return YELLOW
    return RED


def warning_diameter(
    value: float, u_min: float = PAPER_MPC.u_min, u_max: float = PAPER_MPC.u_max
) -> float:
    """Diameter fraction, linear in the value clipped to [u_min, u_max]."""
    _check_finite(value)
    if not u_max > u_min:
        raise ValueError(f"warning range needs u_max > u_min, got [{u_min}, {u_max}]")
    share = (min(max(value, u_min), u_max) - u_min) / (u_max - u_min)
    return MIN_DIAMETER_FRACTION + (1.0 - MIN_DIAMETER_FRACTION) * share


def warning_cue(value: float, bands: ColorBands | None = None) -> DisplayCue:
    """The one mapping every display uses."""
    return DisplayCue(color=warning_color(value, bands), diameter=warning_diameter(value))


NO_CUE = DisplayCue(color=NO_COLOR, diameter=0.0)
"""What a display shows for a warning without advice: nothing."""

CUE_RGB: dict[str, tuple[int, int, int]] = {
    GREEN: (0, 170, 68),
    YELLOW: (255, 204, 0),
    RED: (220, 30, 30),
}
"""The screen colour of each band, for every display that paints the circle (the browser
display, the reports' player, `CUE_JS`): one palette, so a pixel check of a screenshot can
name the band. Saturated and far apart, so that none is taken for another (also with the
common red-green deficiency: the red is darker than the green and the yellow)."""

CUE_JS = Path(__file__).with_name("cue.js")
"""The JavaScript that paints a cue in a browser (`rlrws.common.display.cue_js_config`): it
draws a warning's own `color` and `diameter` (set by `warning_cue` in the warner) and decides
nothing itself, so the mapping stays this module's alone."""


def cue_js_config() -> dict[str, object]:
    """What `cue.js` needs from Python: the palette as CSS colours and the `no advice`
    colour name, given to the page as JSON."""
    return {
        "rgb": {name: f"rgb({r}, {g}, {b})" for name, (r, g, b) in CUE_RGB.items()},
        "no_color": NO_COLOR,
    }


def _check_finite(value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"warning value must be finite, got {value!r}")
