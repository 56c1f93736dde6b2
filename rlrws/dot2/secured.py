"""The Ieee1609Dot2Data envelope of a V2X frame: recognise, parse, wrap unsecured, sign.

A J2735 MessageFrame sent over the air in a deployment is the payload of an
Ieee1609Dot2Data (COER): `unsecuredData` (the frame as it is) or `signedData` (the frame
inside an unsecured Ieee1609Dot2Data, with a header giving the PSID and generation time, the
signer's certificate or its digest, and an ECDSA signature). A bare UPER MessageFrame starts
with the high bits of its messageId, 0x00 for every J2735 message (ids 0..255); an envelope
starts with its protocolVersion, 3. That first byte tells the two apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from cryptography.hazmat.primitives.asymmetric import ec

from rlrws.dot2.certificates import Certificate, sign
from rlrws.dot2.schema import Dot2Error, decode, encode, encoded_length
from rlrws.dot2.timebase import time64

PROTOCOL_VERSION = 3


def is_secured(data: bytes) -> bool:
    """Whether `data` is an Ieee1609Dot2Data rather than a bare MessageFrame."""
    return len(data) > 0 and data[0] == PROTOCOL_VERSION


_UNSECURED = bytes([PROTOCOL_VERSION, 0x80])
_SIGNED_UNSECURED = bytes([PROTOCOL_VERSION, 0x81, 0x00, 0x40, PROTOCOL_VERSION, 0x80])
"""The prefixes of an unsecured envelope and of a SHA-256 SignedData whose payload is data
(no extension, no external hash) unsecured: the forms every deployed sender uses."""


TBS_OFFSET = 3
"""Where a SHA-256 SignedData's tbsData starts: after the protocolVersion, the content's
CHOICE tag (0x81) and the hashId (one byte)."""


def peek_frame(data: bytes) -> bytes:
    """Where the frame of an envelope starts, without parsing it: the bytes from there for
    the two usual prefixes; `data` itself when it is not an envelope or not one of those
    (then only `parse` can tell)."""
    for prefix in (_SIGNED_UNSECURED, _UNSECURED):
        if data.startswith(prefix) and len(data) > len(prefix):
            first = data[len(prefix)]  # the OER length determinant of the frame
            skip = 1 if first < 0x80 else 1 + (first & 0x7F)
            return data[len(prefix) + skip :]
    return data


@dataclass(frozen=True, slots=True)
class Signed:
    """The parts of a SignedData a verifier checks."""

    tbs_encoded: bytes
    """COER of tbsData: the data the signature covers."""
    psid: int
    generation_time: int | None
    """Time64 (microseconds of TAI since 2004), None if the header carries none."""
    signer_kind: str
    """"certificate", "digest" or "self"."""
    signer_digest: bytes | None
    """HashedId8 named by a digest signer."""
    certificates: tuple[Any, ...]
    """The Certificate values a certificate signer carries (the signer's first)."""
    signature: Any


@dataclass(frozen=True, slots=True)
class Secured:
    """One parsed envelope: the frame it carries and, if signed, what signs it."""

    frame: bytes
    signed: Signed | None


def parse(data: bytes) -> Secured:
    """Parse an Ieee1609Dot2Data down to its frame; Dot2Error if it is not one, or is one
    that carries no frame (encrypted data, an external hash, a wrong version)."""
    value = decode("Ieee1609Dot2Data", data)
    if value["protocolVersion"] != PROTOCOL_VERSION:
        raise Dot2Error("Ieee1609Dot2Data", f"protocolVersion {value['protocolVersion']}")
    kind, content = value["content"]
    if kind == "unsecuredData":
        return Secured(content, None)
    if kind != "signedData":
        raise Dot2Error("Ieee1609Dot2Data", f"{kind} content carries no readable frame")
    if content["hashId"] != "sha256":
        raise Dot2Error("SignedData", f"hashId {content['hashId']} is not supported")
    tbs = content["tbsData"]
    inner = tbs["payload"].get("data")
    if inner is None:
        raise Dot2Error("SignedData", "payload without data (external data hash)")
    inner_kind, frame = inner["content"]
    if inner["protocolVersion"] != PROTOCOL_VERSION or inner_kind != "unsecuredData":
        raise Dot2Error("SignedData", f"payload is {inner_kind}, not unsecuredData")
    signer_kind, signer = content["signer"]
    header = tbs["headerInfo"]
    signed = Signed(
        tbs_encoded=data[
            TBS_OFFSET : TBS_OFFSET + encoded_length("ToBeSignedData", data[TBS_OFFSET:])
        ],
        psid=header["psid"],
        generation_time=header.get("generationTime"),
        signer_kind=signer_kind,
        signer_digest=signer if signer_kind == "digest" else None,
        certificates=tuple(signer) if signer_kind == "certificate" else (),
        signature=content["signature"],
    )
    return Secured(frame, signed)


def unwrap(data: bytes) -> bytes:
    """The frame of an envelope, unverified; a bare frame as it is."""
    return parse(data).frame if is_secured(data) else data


def wrap_unsecured(frame: bytes) -> bytes:
    """`frame` as Ieee1609Dot2Data unsecuredData."""
    return encode(
        "Ieee1609Dot2Data",
        {"protocolVersion": PROTOCOL_VERSION, "content": ("unsecuredData", frame)},
    )


class Signer:
    """Signs frames as one certificate holder. The certificate itself goes in the signer
    field once every `certificate_period_s` (and in the first message), its digest in
    between, as deployed units do to keep messages short."""

    def __init__(
        self,
        certificate: Certificate,
        key: ec.EllipticCurvePrivateKey,
        certificate_period_s: float = 1.0,
    ) -> None:
        self.certificate = certificate
        self._key = key
        self._period_s = certificate_period_s
        self._certificate_sent_s: float | None = None

    def sign(self, frame: bytes, psid: int, generated: datetime, now_s: float) -> bytes:
        """The SignedData of `frame` under `psid`, generated at `generated` (UTC); `now_s`
        (the sender's clock) says whether the certificate is due."""
        tbs = {
            "payload": {
                "data": {"protocolVersion": PROTOCOL_VERSION, "content": ("unsecuredData", frame)}
            },
            "headerInfo": {"psid": psid, "generationTime": time64(generated)},
        }
        last = self._certificate_sent_s
        if last is None or now_s - last >= self._period_s or now_s < last:
            signer: tuple[str, Any] = ("certificate", [self.certificate.value])
            self._certificate_sent_s = now_s
        else:
            signer = ("digest", self.certificate.digest)
        tbs_encoded = encode("ToBeSignedData", tbs)
        signed = {
            "hashId": "sha256",
            "tbsData": tbs,
            "signer": signer,
            "signature": sign(self._key, tbs_encoded, self.certificate.encoded),
        }
        return encode(
            "Ieee1609Dot2Data",
            {"protocolVersion": PROTOCOL_VERSION, "content": ("signedData", signed)},
        )
