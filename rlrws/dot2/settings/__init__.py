"""The security sections of the processes' settings: signing (simulators), verifying (warner).

The files are read when the process builds its node (`signer()`, `verifier()`), so a rig
can validate every config before it writes the run's PKI; a missing or bad file is then a
PkiError naming the file, and the process exits with it before it joins the run.

Its settings paths are `rlrws.common.settings_file`'s, below the bus (which decodes J2735,
which reads 1609.2 envelopes): nothing here imports `rlrws.bus`.
"""

from __future__ import annotations

from collections.abc import Callable

from pydantic import ConfigDict, Field, model_validator

from rlrws.common.settings_file import SettingsPath, StrictNumbers
from rlrws.dot2.pki import PkiError, load_certificate, load_signer
from rlrws.dot2.secured import Signer
from rlrws.dot2.verify import AnchorError, Verifier


class SigningSettings(StrictNumbers):
    """Sign what the process sends with this certificate and key (IEEE 1609.2 SignedData)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    certificate_file: SettingsPath = Field(
        description="COER 1609.2 certificate (relative: to this file)"
    )
    key_file: SettingsPath = Field(
        description="its PKCS#8 PEM private key (relative: to this file)"
    )
    certificate_period_s: float = Field(
        1.0, ge=0, description="the full certificate as signer this often, its digest between"
    )

    def signer(self) -> Signer:
        return load_signer(self.certificate_file, self.key_file, self.certificate_period_s)


class SecuritySettings(StrictNumbers):
    """How the warner treats IEEE 1609.2 on its V2X input. Off (the default), frames are
    taken bare or unwrapped from any envelope without checking it; with
    `require_signatures`, only frames whose signature, chain, PSID, freshness and novelty
    check out are taken."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    require_signatures: bool = False
    trust_anchor_files: list[SettingsPath] = Field(
        default_factory=list,
        description="root CA certificates (COER) whose issued certificates are trusted",
    )
    freshness_tolerance_s: float = Field(
        2.0, gt=0, description="a generationTime further than this from the clock is stale"
    )
    replay_window_max: int = Field(
        65536,
        ge=1,
        description="messages remembered for the replay check (within the window); when "
        "more arrive, the oldest is forgotten and every message generated no later than it "
        "is refused as a possible replay (rlrws.dot2.verify)",
    )

    @model_validator(mode="after")
    def _anchors(self) -> SecuritySettings:
        if self.require_signatures and not self.trust_anchor_files:
            raise ValueError("require_signatures needs at least one trust_anchor_files entry")
        return self

    def verifier(self, psid_for: Callable[[bytes], int | None]) -> Verifier | None:
        """The verifier (None when signatures are not required); PkiError for a bad file."""
        if not self.require_signatures:
            return None
        anchors = [load_certificate(path) for path in self.trust_anchor_files]
        try:
            return Verifier(
                anchors, psid_for, self.freshness_tolerance_s, max_recent=self.replay_window_max
            )
        except AnchorError as exc:
            raise PkiError(f"trust anchor: {exc}") from None
