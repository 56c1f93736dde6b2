"""Explicit IEEE 1609.2 certificates with ECDSA NIST P-256 keys: issue, parse, check.

An explicit certificate carries its holder's verification key and its issuer's signature
over the COER encoding of its `toBeSigned` (1609.2 clause 5.3.1: the hash of the hash of
that encoding and the hash of the issuer's certificate, or of the empty string for a
self-signed root). A certificate is named by its HashedId8: the last 8 bytes of the SHA-256
of its COER encoding, which is how a SignedData names its signer by digest.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec, utils

from rlrws.dot2.schema import Dot2Error, decode, encode
from rlrws.dot2.timebase import time32, utc_of_time32

PSID_BSM = 0x20
"""IEEE 1609.12: Vehicle-to-Vehicle Safety and Awareness, the BSM (32)."""
PSID_SPAT_MAP = 0x82
"""IEEE 1609.12: Intersection Safety and Awareness, SPaT and MAP (130; p-encoded 0x80-02)."""
PSID_OF_MESSAGE_ID = {18: PSID_SPAT_MAP, 19: PSID_SPAT_MAP, 20: PSID_BSM}
"""J2735 messageId (MAP, SPaT, BSM) -> the PSID it is signed under."""
CURVE = ec.SECP256R1()


def sha256(data: bytes) -> bytes:
    return hashlib.sha256(data).digest()


def hashed_id8(encoded: bytes) -> bytes:
    """HashedId8 of a COER encoding: the low-order 8 bytes of its SHA-256."""
    return sha256(encoded)[-8:]


def signing_digest(data: bytes, signer_certificate: bytes) -> bytes:
    """1609.2 5.3.1: H(H(data input) || H(signer identifier input)); a self-signed
    structure's signer identifier input is the empty string (pass b"")."""
    return sha256(sha256(data) + sha256(signer_certificate))


def sign(key: ec.EllipticCurvePrivateKey, data: bytes, signer_certificate: bytes) -> Any:
    """The EcdsaP256Signature value of `data` signed by `key` (r as an x-only point)."""
    der = key.sign(
        signing_digest(data, signer_certificate), ec.ECDSA(utils.Prehashed(hashes.SHA256()))
    )
    r, s = utils.decode_dss_signature(der)
    return ("ecdsaNistP256Signature", {"rSig": ("x-only", r.to_bytes(32)), "sSig": s.to_bytes(32)})


def check_signature(
    key: ec.EllipticCurvePublicKey, signature: Any, data: bytes, signer_certificate: bytes
) -> bool:
    """Whether `signature` (a Signature value) is `key`'s over `data`."""
    kind, value = signature
    if kind != "ecdsaNistP256Signature":
        return False
    point_kind, r = value["rSig"]
    if point_kind not in ("x-only", "compressed-y-0", "compressed-y-1"):
        return False
    der = utils.encode_dss_signature(int.from_bytes(r), int.from_bytes(value["sSig"]))
    try:
        key.verify(
            der,
            signing_digest(data, signer_certificate),
            ec.ECDSA(utils.Prehashed(hashes.SHA256())),
        )
    except InvalidSignature:
        return False
    return True


def curve_point(key: ec.EllipticCurvePublicKey) -> tuple[str, bytes]:
    """The EccP256CurvePoint of a public key, compressed."""
    raw = key.public_bytes(serialization.Encoding.X962, serialization.PublicFormat.CompressedPoint)
    return ("compressed-y-0" if raw[0] == 2 else "compressed-y-1", raw[1:])


def public_key(point: Any) -> ec.EllipticCurvePublicKey:
    """The public key of an EccP256CurvePoint; Dot2Error if it is not a point of P-256."""
    kind, value = point
    try:
        if kind in ("compressed-y-0", "compressed-y-1"):
            raw = bytes([2 if kind == "compressed-y-0" else 3]) + value
        elif kind == "uncompressedP256":
            raw = b"\x04" + value["x"] + value["y"]
        else:
            raise Dot2Error("EccP256CurvePoint", f"{kind} is not a verification key")
        return ec.EllipticCurvePublicKey.from_encoded_point(CURVE, raw)
    except ValueError as exc:
        raise Dot2Error("EccP256CurvePoint", f"not a point of P-256: {exc}") from exc


@dataclass(frozen=True, slots=True)
class Certificate:
    """One explicit certificate: its encoding, and what a verifier reads from it."""

    encoded: bytes
    value: Any
    name: str
    digest: bytes
    issuer: bytes | None
    """HashedId8 of the issuer; None for a self-signed certificate."""
    key: ec.EllipticCurvePublicKey
    psids: frozenset[int]
    """The PSIDs its holder may sign (appPermissions)."""
    issues: bool
    """Whether it may issue certificates (certIssuePermissions)."""
    valid_from: datetime
    valid_until: datetime

    @property
    def tbs_encoded(self) -> bytes:
        return encode("ToBeSignedCertificate", self.value["toBeSigned"])

    def valid_at(self, utc: datetime) -> bool:
        return self.valid_from <= utc < self.valid_until


_GROUP_DEFAULTS = {"minChainLength": 1, "chainLengthRange": 0, "eeType": (b"\x80", 1)}
"""PsidGroupPermissions' DEFAULT members, as asn1tools' decoder fills them in."""


def _canonical(value: Any) -> Any:
    """A decoded certificate with the DEFAULT members of its permission groups left out
    again, as COER encodes them (and as the issuer's signature covers them)."""
    tbs = dict(value["toBeSigned"])
    for member in ("certIssuePermissions", "certRequestPermissions"):
        if member in tbs:
            tbs[member] = [
                {k: v for k, v in group.items() if _GROUP_DEFAULTS.get(k, object()) != v}
                for group in tbs[member]
            ]
    return {**value, "toBeSigned": tbs}


def parse_certificate(value: Any) -> Certificate:
    """A Certificate value (decoded) -> Certificate; Dot2Error for what this verifier does
    not take (implicit certificates, other curves, durations it cannot place)."""
    value = _canonical(value)
    if value.get("type") != "explicit":
        raise Dot2Error("Certificate", f"{value.get('type')} certificates are not supported")
    tbs = value["toBeSigned"]
    key_kind, key_value = tbs["verifyKeyIndicator"]
    if key_kind != "verificationKey" or key_value[0] != "ecdsaNistP256":
        raise Dot2Error("Certificate", "verification key is not an explicit NIST P-256 key")
    if "signature" not in value:
        raise Dot2Error("Certificate", "explicit certificate without a signature")
    issuer_kind, issuer = value["issuer"]
    if issuer_kind not in ("self", "sha256AndDigest"):
        raise Dot2Error("Certificate", f"issuer {issuer_kind} is not supported")
    if issuer_kind == "self" and issuer != "sha256":
        raise Dot2Error("Certificate", f"self-signed with {issuer}, not sha256")
    unit, count = tbs["validityPeriod"]["duration"]
    seconds = {
        "seconds": 1,
        "minutes": 60,
        "hours": 3600,
        "sixtyHours": 216000,
        "years": 31556952,
    }.get(unit)
    if seconds is None:
        raise Dot2Error("Certificate", f"validity duration in {unit} is not supported")
    start = utc_of_time32(tbs["validityPeriod"]["start"])
    name_kind, name = tbs["id"]
    encoded = encode("Certificate", value)
    return Certificate(
        encoded=encoded,
        value=value,
        name=name if name_kind == "name" else name_kind,
        digest=hashed_id8(encoded),
        issuer=issuer if issuer_kind == "sha256AndDigest" else None,
        key=public_key(key_value[1]),
        psids=frozenset(p["psid"] for p in tbs.get("appPermissions", ())),
        issues=bool(tbs.get("certIssuePermissions")),
        valid_from=start,
        valid_until=start + timedelta(seconds=seconds * count),
    )


def decode_certificate(encoded: bytes) -> Certificate:
    return parse_certificate(decode("Certificate", encoded))


def issue(
    name: str,
    key: ec.EllipticCurvePublicKey,
    valid_from: datetime,
    valid_hours: int,
    *,
    psids: tuple[int, ...] = (),
    issuer: tuple[Certificate, ec.EllipticCurvePrivateKey] | None = None,
    self_key: ec.EllipticCurvePrivateKey | None = None,
) -> Certificate:
    """An explicit certificate for `key`: issued by `issuer` (its certificate and key) to an
    end entity allowed `psids`, or, without issuer, a self-signed root CA signed with
    `self_key` (the private half of `key`) that may issue certificates for any PSID."""
    tbs: dict[str, Any] = {
        "id": ("name", name),
        "cracaId": b"\0\0\0",
        "crlSeries": 0,
        "validityPeriod": {"start": time32(valid_from), "duration": ("hours", valid_hours)},
        "verifyKeyIndicator": ("verificationKey", ("ecdsaNistP256", curve_point(key))),
    }
    if psids:
        tbs["appPermissions"] = [{"psid": p} for p in psids]
    if issuer is None:
        if self_key is None:
            raise ValueError("a self-signed certificate needs its own private key")
        tbs["certIssuePermissions"] = [{"subjectPermissions": ("all", None)}]
        signer_cert, signer_key, issuer_id = b"", self_key, ("self", "sha256")
    else:
        cert, signer_key = issuer
        signer_cert, issuer_id = cert.encoded, ("sha256AndDigest", cert.digest)
    tbs_encoded = encode("ToBeSignedCertificate", tbs)
    value = {
        "version": 3,
        "type": "explicit",
        "issuer": issuer_id,
        "toBeSigned": tbs,
        "signature": sign(signer_key, tbs_encoded, signer_cert),
    }
    return parse_certificate(value)
