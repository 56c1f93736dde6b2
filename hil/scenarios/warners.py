"""The warner names the rig accepts: every registered warner, and `none`.

`none` is the rig's own: no warner process runs, for drivers that never look at a warning
(the SUMO default comparison). Every other name comes from `rlrws.core.registry`.
"""

from __future__ import annotations

from rlrws.common.input_errors import did_you_mean
from rlrws.core.registry import warner_names

NO_WARNER = "none"


def warner_choices() -> tuple[str, ...]:
    """What `--warner` and a scenario's `warner` may say."""
    return (*warner_names(), NO_WARNER)


def check_warner(name: str, *, allow_none: bool = True) -> str:
    """`name` if it is registered (or `none`, where allowed); ValueError naming the known."""
    known = warner_choices() if allow_none else warner_names()
    if name not in known:
        hint = did_you_mean(name, known)
        raise ValueError(f"unknown warner {name!r}{hint} (registered: {', '.join(known)})")
    return name
