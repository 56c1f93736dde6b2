"""The rig's test PKI: a root CA and the explicit certificates it issues, as files.

`python -m rlrws.dot2.pki OUT_DIR` writes `root.cert` (the trust anchor a warner is given),
`rsu.cert` (PSID 0x82: SPaT and MAP) and `obu.cert` (PSID 0x20: BSM), each a COER-encoded
IEEE 1609.2 Certificate, and their private keys `NAME.key` (PKCS#8 PEM, mode 0600). The keys
are made at run time for a run or a bench: test material, never committed, never a
deployment's credentials.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime, timedelta
from pathlib import Path

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ec

from rlrws.common.input_errors import OneLineParser
from rlrws.dot2.certificates import (
    CURVE,
    PSID_BSM,
    PSID_SPAT_MAP,
    Certificate,
    curve_point,
    decode_certificate,
    issue,
)
from rlrws.dot2.schema import Dot2Error
from rlrws.dot2.secured import Signer

ROOT = "root"
END_ENTITIES: dict[str, tuple[int, ...]] = {"rsu": (PSID_SPAT_MAP,), "obu": (PSID_BSM,)}
"""The certificates a test PKI issues and the PSIDs each may sign."""


class PkiError(ValueError):
    """A certificate or key file that is missing or not what it must be (names the file)."""


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    pem = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)  # an existing file keeps its mode through O_CREAT: closed before writing
    with os.fdopen(fd, "wb") as out:
        out.write(pem)


def generate(
    out_dir: Path,
    valid_from: datetime,
    valid_hours: int,
    entities: Mapping[str, tuple[int, ...]] = END_ENTITIES,
) -> dict[str, Path]:
    """Write a root CA and one certificate per entity into `out_dir`; name -> .cert path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    root_key = ec.generate_private_key(CURVE)
    root = issue(ROOT, root_key.public_key(), valid_from, valid_hours, self_key=root_key)
    written = {ROOT: _save(out_dir, ROOT, root, root_key)}
    for name, psids in entities.items():
        key = ec.generate_private_key(CURVE)
        cert = issue(
            name, key.public_key(), valid_from, valid_hours, psids=psids, issuer=(root, root_key)
        )
        written[name] = _save(out_dir, name, cert, key)
    return written


def _save(out_dir: Path, name: str, cert: Certificate, key: ec.EllipticCurvePrivateKey) -> Path:
    _write_key(out_dir / f"{name}.key", key)
    path = out_dir / f"{name}.cert"
    path.write_bytes(cert.encoded)
    return path


def load_certificate(path: Path) -> Certificate:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PkiError(f"certificate file {path}: {exc.strerror}") from None
    try:
        return decode_certificate(data)
    except Dot2Error as exc:
        raise PkiError(
            f"certificate file {path} is not a usable 1609.2 certificate: {exc}"
        ) from None


def load_private_key(path: Path) -> ec.EllipticCurvePrivateKey:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PkiError(f"key file {path}: {exc.strerror}") from None
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as exc:
        raise PkiError(f"key file {path} is not an unencrypted PEM private key: {exc}") from None
    if not isinstance(key, ec.EllipticCurvePrivateKey) or key.curve.name != CURVE.name:
        raise PkiError(f"key file {path} is not a NIST P-256 (secp256r1) key")
    return key


def load_signer(cert_file: Path, key_file: Path, certificate_period_s: float) -> Signer:
    """The Signer of a certificate and its key; PkiError if either file is bad or the key
    is not the certificate's."""
    cert = load_certificate(cert_file)
    key = load_private_key(key_file)
    if curve_point(key.public_key()) != curve_point(cert.key):
        raise PkiError(f"key file {key_file} is not the key of certificate {cert_file}")
    if cert.issuer is None:
        raise PkiError(f"certificate file {cert_file} is a root CA, not a signing certificate")
    return Signer(cert, key, certificate_period_s)


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m rlrws.dot2.pki", description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument(
        "--valid-from",
        type=datetime.fromisoformat,
        default=None,
        help="UTC start of validity (ISO 8601; default: an hour ago)",
    )
    parser.add_argument("--hours", type=int, default=169, help="validity (default 169: a week)")
    args = parser.parse_args(argv)
    start = args.valid_from or datetime.now(UTC) - timedelta(hours=1)
    if start.tzinfo is None:
        parser.error("--valid-from needs a time zone, e.g. 2026-06-01T00:00:00Z")
    if not 0 < args.hours < 65536:
        parser.error("--hours must be 1..65535")
    for name, path in generate(args.out_dir, start, args.hours).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
