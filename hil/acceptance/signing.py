"""The signature of an acceptance folder's manifest, with a key the user holds.

A manifest can be rewritten to match altered evidence; its signature by a private key that
never was in the folder cannot. `rlrws-hil accept --sign KEY` signs the bytes of
`manifest.sha256` with KEY, an Ed25519 or ECDSA P-256 private key in PEM (unencrypted), and
writes beside it `manifest.sha256.sig` (Ed25519: the 64-byte signature; ECDSA: DER, over
SHA-256) and `manifest.sha256.pub` (the public key, PEM), both as `openssl` reads them.

The public key in the folder tells only that whoever wrote the folder held its private key:
`check_signature` names its SHA-256 (of the DER SubjectPublicKeyInfo) so that it can be
compared with the signer's; given the signer's public key, it requires a signature by it.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from cryptography.exceptions import InvalidSignature, UnsupportedAlgorithm
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec, ed25519

from hil.acceptance.manifest import MANIFEST, PUBLIC_KEY, SIGNATURE

PrivateKey = ed25519.Ed25519PrivateKey | ec.EllipticCurvePrivateKey
PublicKey = ed25519.Ed25519PublicKey | ec.EllipticCurvePublicKey
KINDS = "an Ed25519 or ECDSA P-256 key"


class SigningError(ValueError):
    """A key that cannot be read or is not of a kind that signs manifests."""


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise SigningError(f"{what} {path}: {exc.strerror or exc}") from None


def _check_kind(key: object, path: Path, what: str) -> None:
    """SigningError unless `key` is of a kind that signs or checks a manifest."""
    if isinstance(key, ec.EllipticCurvePrivateKey | ec.EllipticCurvePublicKey):
        if not isinstance(key.curve, ec.SECP256R1):
            raise SigningError(f"{what} {path}: an ECDSA key on {key.curve.name}; give {KINDS}")
    elif not isinstance(key, ed25519.Ed25519PrivateKey | ed25519.Ed25519PublicKey):
        raise SigningError(f"{what} {path}: a {type(key).__name__}; give {KINDS}")


def load_private_key(path: Path) -> PrivateKey:
    """The signing key in the PEM file `path`; SigningError naming the file and the fault."""
    data = _read(path, "--sign")
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except TypeError:
        raise SigningError(f"--sign {path}: the key is encrypted; give it unencrypted") from None
    except (ValueError, UnsupportedAlgorithm):
        raise SigningError(f"--sign {path}: not a private key in PEM; give {KINDS}") from None
    _check_kind(key, path, "--sign")
    return cast(PrivateKey, key)


def load_public_key(path: Path, what: str = "--key") -> PublicKey:
    """The public key in the PEM file `path`; SigningError naming the file and the fault."""
    data = _read(path, what)
    try:
        key = serialization.load_pem_public_key(data)
    except (ValueError, UnsupportedAlgorithm):
        raise SigningError(f"{what} {path}: not a public key in PEM; give {KINDS}") from None
    _check_kind(key, path, what)
    return cast(PublicKey, key)


def fingerprint(key: PublicKey) -> str:
    """The SHA-256 of the key's DER SubjectPublicKeyInfo (`openssl pkey -pubin -outform DER
    | sha256sum`)."""
    der = key.public_bytes(
        serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo
    )
    return hashlib.sha256(der).hexdigest()


def sign_manifest(folder: Path, key: PrivateKey) -> str:
    """Write the manifest's signature and the public key beside it; returns its fingerprint."""
    data = (folder / MANIFEST).read_bytes()
    if isinstance(key, ed25519.Ed25519PrivateKey):
        signature = key.sign(data)
    else:
        signature = key.sign(data, ec.ECDSA(hashes.SHA256()))
    public = key.public_key()
    (folder / SIGNATURE).write_bytes(signature)
    (folder / PUBLIC_KEY).write_bytes(
        public.public_bytes(
            serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo
        )
    )
    return fingerprint(public)


def _valid(key: PublicKey, signature: bytes, data: bytes) -> bool:
    try:
        if isinstance(key, ed25519.Ed25519PublicKey):
            key.verify(signature, data)
        else:
            key.verify(signature, data, ec.ECDSA(hashes.SHA256()))
    except InvalidSignature:
        return False
    return True


@dataclass
class SignatureCheck:
    """What `check_signature` found: `said` for the report, one line per problem."""

    said: str
    problems: list[str] = field(default_factory=list)


def check_signature(folder: Path, key: PublicKey | None = None) -> SignatureCheck:
    """Check the manifest's signature, when there is one, by the public key in the folder;
    with `key`, require a signature by `key` (and the folder's public key to be it)."""
    sig_path, pub_path = folder / SIGNATURE, folder / PUBLIC_KEY
    has_sig, has_pub = sig_path.is_file(), pub_path.is_file()
    if key is None and not has_sig and not has_pub:
        return SignatureCheck("not signed")
    if not has_sig:
        need = "--key asks for one" if key is not None else f"{PUBLIC_KEY} is there"
        return SignatureCheck("", [f"signature: no {SIGNATURE} ({need})"])
    check = SignatureCheck("")
    if key is None:
        if not has_pub:
            check.problems.append(
                f"signature: {SIGNATURE} without {PUBLIC_KEY}; give the signer's key with --key"
            )
            return check
        try:
            key = load_public_key(pub_path, "signature:")
        except SigningError as exc:
            check.problems.append(str(exc))
            return check
        whose = f"the key in the folder, SHA-256 {fingerprint(key)}: compare it with the signer's"
    else:
        whose = f"the given key, SHA-256 {fingerprint(key)}"
        if has_pub:
            try:
                same = fingerprint(load_public_key(pub_path, "signature:")) == fingerprint(key)
            except SigningError:
                same = False
            if not same:
                check.problems.append(f"signature: {PUBLIC_KEY} is not the given key")
    if _valid(key, sig_path.read_bytes(), (folder / MANIFEST).read_bytes()):
        check.said = f"signed by {whose}"
    else:
        check.problems.append(f"signature: {SIGNATURE} is not a signature of {MANIFEST} by {whose}")
    return check
