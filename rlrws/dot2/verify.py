"""What a receiver checks before it believes a signed V2X frame (IEEE 1609.2 clause 5.2).

In order: the frame is signed at all; its signer's certificate chains to a configured trust
anchor (the root CA); the generation time is within `tolerance_s` of the receiver's clock
(exactly `tolerance_s` still passes); the certificate and the anchor that issued it were
valid then (a validity period ends exclusive); the header's PSID is one the certificate
allows and the one the frame's message type is sent under; the signature verifies; the
message was not seen before (a cache of (signer, generationTime, hash of the signed data)
for every message still within the freshness window). Each refusal names one `Reason`.

A certificate is verified once and remembered by its HashedId8, so a message signed by
digest (the certificate sent only once a second) costs one ECDSA verification, like one
carrying its certificate after the first.

Both caches are bounded. The signers' (`max_signers`) forgets the signer heard least
recently: an RSU that signs by digest stays known however many other certificates pass by
(a forgotten one is learnt again from its next certificate). The replay cache
(`max_recent`) forgets its oldest entry when full even though a replay of it would still be
fresh; so that no replay passes through the gap, every message generated no later than the
latest one forgotten that way is refused as a replay (under a flood of more than
`max_recent` messages per freshness window, a late message is refused rather than a
replayed one taken).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable, Iterable
from datetime import datetime, timedelta
from enum import StrEnum

from rlrws.dot2.certificates import Certificate, check_signature, parse_certificate
from rlrws.dot2.schema import Dot2Error
from rlrws.dot2.secured import Secured, Signed, is_secured, parse
from rlrws.dot2.timebase import time64, utc_of_time64


class Reason(StrEnum):
    """Why a frame was refused; the counters' names (`v2x.security.<reason>`)."""

    UNSIGNED = "unsigned"
    MALFORMED = "malformed"
    UNKNOWN_SIGNER = "unknown_signer"
    BAD_CERTIFICATE = "bad_certificate"
    WRONG_PSID = "wrong_psid"
    STALE = "stale"
    BAD_SIGNATURE = "bad_signature"
    REPLAY = "replay"


class Refused(Exception):
    """A frame that does not pass; `reason` is the check, the message the detail."""

    def __init__(self, reason: Reason, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


class AnchorError(ValueError):
    """A trust anchor that cannot be one (not a valid self-signed CA certificate)."""


def check_anchor(anchor: Certificate) -> Certificate:
    """`anchor` if it is a self-signed CA certificate whose signature verifies."""
    if anchor.issuer is not None:
        raise AnchorError(f"certificate {anchor.name!r} is not self-signed")
    if not anchor.issues:
        raise AnchorError(f"certificate {anchor.name!r} has no certIssuePermissions")
    if not check_signature(anchor.key, anchor.value["signature"], anchor.tbs_encoded, b""):
        raise AnchorError(f"certificate {anchor.name!r}: its self-signature does not verify")
    return anchor


class Verifier:
    """Checks signed frames against `anchors`. `psid_for(frame)` gives the PSID the frame's
    message type is sent under (None: any the certificate allows)."""

    def __init__(
        self,
        anchors: Iterable[Certificate],
        psid_for: Callable[[bytes], int | None],
        tolerance_s: float = 2.0,
        max_signers: int = 1024,
        max_recent: int = 65536,
    ) -> None:
        self._anchors = {a.digest: check_anchor(a) for a in anchors}
        self._psid_for = psid_for
        self._tolerance = timedelta(seconds=tolerance_s)
        self._signers: OrderedDict[bytes, tuple[Certificate, Certificate]] = OrderedDict()
        self._max_signers = max_signers
        self._recent: OrderedDict[tuple[bytes, int, bytes], int] = OrderedDict()
        self._max_recent = max_recent
        self._forgotten: int | None = None  # latest generationTime forgotten while fresh

    def verify(self, data: bytes, now_utc: datetime) -> bytes:
        """The frame `data` carries, if it passes every check; Refused otherwise."""
        if not is_secured(data):
            raise Refused(Reason.UNSIGNED, "a bare MessageFrame")
        try:
            secured: Secured = parse(data)
        except Dot2Error as exc:
            raise Refused(Reason.MALFORMED, str(exc)) from None
        signed = secured.signed
        if signed is None:
            raise Refused(Reason.UNSIGNED, "Ieee1609Dot2Data unsecuredData")
        signer, anchor = self._signer(signed)
        if signed.generation_time is None:
            raise Refused(Reason.STALE, "no generationTime in the header")
        age_s = (time64(now_utc) - signed.generation_time) / 1e6  # a Time64 may be any Uint64
        if abs(age_s) > self._tolerance.total_seconds():
            raise Refused(Reason.STALE, f"generated {age_s:+.3f} s from now")
        generated = utc_of_time64(signed.generation_time)
        for cert in (signer, anchor):
            if not cert.valid_at(generated):
                raise Refused(
                    Reason.BAD_CERTIFICATE,
                    f"certificate {cert.name!r} not valid at {generated.isoformat()} "
                    f"(valid {cert.valid_from.isoformat()} to {cert.valid_until.isoformat()})",
                )
        if signed.psid not in signer.psids:
            raise Refused(
                Reason.WRONG_PSID, f"PSID {signed.psid:#x} not allowed to {signer.name!r}"
            )
        expected = self._psid_for(secured.frame)
        if expected is not None and signed.psid != expected:
            raise Refused(
                Reason.WRONG_PSID, f"PSID {signed.psid:#x}, the message needs {expected:#x}"
            )
        if not check_signature(signer.key, signed.signature, signed.tbs_encoded, signer.encoded):
            raise Refused(Reason.BAD_SIGNATURE, f"signature of {signer.name!r} does not verify")
        self._remember(signer, signed.generation_time, signed.tbs_encoded, now_utc)
        return secured.frame

    def _signer(self, signed: Signed) -> tuple[Certificate, Certificate]:
        """The signer's certificate and the anchor that issued it (verified once, then
        remembered, the signer heard least recently forgotten first)."""
        if signed.signer_digest is not None:  # signer_kind "digest"
            known = self._known(signed.signer_digest)
            if known is None:
                raise Refused(
                    Reason.UNKNOWN_SIGNER,
                    f"digest {signed.signer_digest.hex()} of no certificate seen yet",
                )
            return known
        if signed.signer_kind != "certificate" or not signed.certificates:
            raise Refused(Reason.UNKNOWN_SIGNER, f"signer {signed.signer_kind}")
        try:
            cert = parse_certificate(signed.certificates[0])
        except Dot2Error as exc:
            raise Refused(Reason.BAD_CERTIFICATE, str(exc)) from None
        known = self._known(cert.digest)
        if known is not None:
            return known
        anchor = self._anchors.get(cert.issuer) if cert.issuer is not None else None
        if anchor is None:
            issuer = cert.issuer.hex() if cert.issuer else "itself"
            raise Refused(
                Reason.UNKNOWN_SIGNER, f"certificate {cert.name!r} issued by {issuer}, no anchor"
            )
        if not check_signature(
            anchor.key, cert.value["signature"], cert.tbs_encoded, anchor.encoded
        ):
            raise Refused(
                Reason.BAD_CERTIFICATE, f"certificate {cert.name!r}: issuer signature fails"
            )
        self._signers[cert.digest] = (cert, anchor)
        if len(self._signers) > self._max_signers:
            self._signers.popitem(last=False)
        return cert, anchor

    def _known(self, digest: bytes) -> tuple[Certificate, Certificate] | None:
        """A remembered signer, now the one heard most recently."""
        known = self._signers.get(digest)
        if known is not None:
            self._signers.move_to_end(digest)
        return known

    def _remember(
        self, signer: Certificate, generation_time: int, tbs_encoded: bytes, now_utc: datetime
    ) -> None:
        """Refuse a message seen before, or generated no later than one forgotten while
        fresh; forget those too old to pass the freshness check, and the oldest beyond
        `max_recent` (module doc)."""
        if self._forgotten is not None and generation_time <= self._forgotten:
            raise Refused(
                Reason.REPLAY,
                f"message of {signer.name!r} generated no later than one the replay cache "
                f"forgot (full at {self._max_recent} messages): it may be a replay",
            )
        key = (signer.digest, generation_time, hashlib.sha256(tbs_encoded).digest())
        if key in self._recent:
            raise Refused(Reason.REPLAY, f"message of {signer.name!r} seen before")
        self._recent[key] = generation_time
        horizon = now_utc - self._tolerance
        while self._recent:
            oldest_key, oldest = next(iter(self._recent.items()))
            fresh = utc_of_time64(oldest) >= horizon
            if fresh and len(self._recent) <= self._max_recent:
                break
            del self._recent[oldest_key]
            if fresh:
                self._forgotten = max(oldest, self._forgotten or oldest)
