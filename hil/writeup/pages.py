"""The HTML reports' pages: Jinja2 templates shipped in `hil/writeup/templates/` (package
data), one stylesheet (`report.css`) and the player of a run's warnings (`player.html`,
`player.js`, with `rlrws/common/cue.js`), all inlined, so a report opens from its file alone:
no server, no network.

A page that embeds players (`render` with players, or `player_head` and `player_section` for
a page built elsewhere) carries the player's configuration once as JSON (`player_config`: the
cue's palette from `rlrws.common.display.cue_js_config`, the signal's colours of the run's
figure) and each run's `player.json` in its own section.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup
from matplotlib.colors import to_hex

from hil.scenarios.metric_names import metric_label
from hil.suite.matrix import PROPOSED
from hil.suite.targets import with_unit
from hil.writeup.figures import SIGNAL_COLORS, SPACE_TIME_BEYOND_M
from rlrws.common.display import CUE_JS, cue_js_config

_TEMPLATES = Path(__file__).with_name("templates")
LEAD_COLOR = "black"
"""The lead's track, dashed, as in the run's figure."""


@functools.cache
def _environment() -> Environment:
    env = Environment(
        loader=PackageLoader("hil.writeup", "templates"),
        autoescape=True,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    # tojson: compact (the player's data is most of a page) and, as ever, safe in <script>
    env.policies["json.dumps_kwargs"] = {"sort_keys": True, "separators": (",", ":")}
    env.globals["assets"] = _assets()
    env.filters["measured"] = with_unit
    env.filters["label"] = metric_label
    env.filters["verdict_class"] = verdict_class
    return env


def verdict_class(verdict: str | bool) -> str:
    """The CSS class of a verdict cell (report.css colours them): `pass`, `fail` or `error`;
    a boolean is pass or fail."""
    if isinstance(verdict, bool):
        return "verdict pass" if verdict else "verdict fail"
    word = verdict.lower()
    return "verdict " + (
        "pass" if word.startswith("pass") else "error" if word == "error" else "fail"
    )


def player_config() -> dict[str, Any]:
    """What player.js needs from Python: the cue's palette (`cue_js_config`), the stop bar's
    colour per signal state, the ego's and the lead's colours (the run's figure's) and the
    road past the bar the drawing shows (`SPACE_TIME_BEYOND_M`)."""
    return {
        "cue": cue_js_config(),
        "signal": {state: to_hex(color) for state, color in SIGNAL_COLORS.items()},
        "ego": to_hex(PROPOSED.color),
        "lead": to_hex(LEAD_COLOR),
        "beyond_m": SPACE_TIME_BEYOND_M,
    }


def _assets() -> dict[str, Any]:
    """The inlined files: the stylesheet and the player's scripts (trusted: the package's)."""
    return {
        "stylesheet": Markup(_TEMPLATES.joinpath("report.css").read_text(encoding="utf-8")),
        "cue_js": Markup(CUE_JS.read_text(encoding="utf-8")),
        "player_js": Markup(_TEMPLATES.joinpath("player.js").read_text(encoding="utf-8")),
        "player_config": player_config(),
    }


def render(template: str, **context: Any) -> str:
    """The page of `template` (a file of templates/) with `context`."""
    return _environment().get_template(template).render(**context)


def player_head() -> Markup:
    """The stylesheet and the player's scripts, for a page not made from these templates."""
    return Markup(_environment().get_template("player_head.html").render())


def player_section(key: str, title: str, data: dict[str, Any]) -> Markup:
    """One run's player (its `player.json` data) as a page section; `key` unique in the page."""
    macro = _environment().get_template("player.html").module.player  # type: ignore[attr-defined]
    return Markup(macro(key, title, data))
