"""The proposed warner's registration (entry point `rlrws` of `rlrws.warners`).

Kept apart from `rlrws.core.warner`, which imports the prediction's filter stack and CasADi:
reading the plugin costs the process nothing while its core loads in the background.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rlrws.core.protocol import WarnerCore, WarnerPlugin

if TYPE_CHECKING:
    from rlrws.core.settings import WarnerSettings


def build_proposed(settings: WarnerSettings) -> WarnerCore:
    """The proposed warner; its module is imported here, when the core is built."""
    from rlrws.core.warner import ProposedWarner

    return ProposedWarner(settings)


PROPOSED = WarnerPlugin(
    name="rlrws",
    graded=True,
    summary="Payne-Whitham prediction with a UKF, then the MPC's graded warning (the paper's)",
    build=build_proposed,
)
