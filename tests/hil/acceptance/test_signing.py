"""The manifest's signature (`hil.acceptance.signing`) and its check by `rlrws-hil accept
--verify DIR [--key PUB]`, on folders made by hand: a manifest rewritten to match altered
evidence passes `sha256sum -c` and the manifest check, and not the signature."""

from __future__ import annotations

import io
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ec, ed25519, rsa
from rich.console import Console

from hil.acceptance.manifest import MANIFEST, PUBLIC_KEY, SIGNATURE, check_folder, write_manifest
from hil.acceptance.signing import (
    PrivateKey,
    SigningError,
    check_signature,
    fingerprint,
    load_private_key,
    sign_manifest,
)
from hil.cli.main import main

KEYS: dict[str, Callable[[], PrivateKey]] = {
    "ed25519": ed25519.Ed25519PrivateKey.generate,
    "p256": lambda: ec.generate_private_key(ec.SECP256R1()),
}


def _pem(key: object, path: Path, password: bytes | None = None) -> Path:
    encryption = (
        serialization.BestAvailableEncryption(password)
        if password
        else serialization.NoEncryption()
    )
    path.write_bytes(
        key.private_bytes(  # type: ignore[attr-defined]
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, encryption
        )
    )
    return path


def _public_pem(key: PrivateKey, path: Path) -> Path:
    path.write_bytes(
        key.public_key().public_bytes(
            serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo
        )
    )
    return path


def _signed(folder: Path, key: PrivateKey) -> Path:
    (folder / "evidence").mkdir(parents=True)
    (folder / "evidence" / "metrics.json").write_text('{"collision": false}\n')
    (folder / "report.json").write_text('{"passed": false}\n')
    write_manifest(folder)
    sign_manifest(folder, key)
    return folder


def _verify(*argv: str) -> tuple[int, list[str]]:
    buf = io.StringIO()
    code = main(["accept", "--verify", *argv], console=Console(file=buf, width=80))
    return code, buf.getvalue().splitlines()


@pytest.mark.parametrize("kind", KEYS)
def test_a_signed_folder_verifies_by_its_key_and_by_the_given_one(
    tmp_path: Path, kind: str
) -> None:
    key = KEYS[kind]()
    folder = _signed(tmp_path / "acc", key)
    pub = _public_pem(key, tmp_path / "signer.pub")
    assert check_folder(folder).problems == []
    said = check_signature(folder).said
    assert (
        said.startswith("signed by the key in the folder") and fingerprint(key.public_key()) in said
    )
    code, out = _verify(str(folder))
    assert code == 0 and len(out) == 1 and "signed by the key in the folder" in out[0]
    code, out = _verify(str(folder), "--key", str(pub))
    assert code == 0 and "signed by the given key" in out[0]


@pytest.mark.parametrize("kind", KEYS)
def test_openssl_checks_the_signature_as_written(tmp_path: Path, kind: str) -> None:
    tool = shutil.which("openssl")
    if tool is None:
        pytest.skip("openssl is not installed")
    folder = _signed(tmp_path / "acc", KEYS[kind]())
    if kind == "ed25519":
        argv = ["pkeyutl", "-verify", "-pubin", "-inkey", PUBLIC_KEY, "-rawin"]
        argv += ["-in", MANIFEST, "-sigfile", SIGNATURE]
    else:
        argv = ["dgst", "-sha256", "-verify", PUBLIC_KEY, "-signature", SIGNATURE, MANIFEST]
    assert subprocess.run([tool, *argv], cwd=folder, capture_output=True).returncode == 0


@pytest.mark.parametrize("kind", KEYS)
def test_a_manifest_rewritten_to_match_altered_evidence_is_refused(
    tmp_path: Path, kind: str
) -> None:
    key = KEYS[kind]()
    folder = _signed(tmp_path / "acc", key)
    (folder / "report.json").write_text('{"passed": true}\n')
    write_manifest(folder)  # the manifest matches the altered file again
    assert check_folder(folder).problems == []
    code, out = _verify(str(folder))
    assert code == 1 and out == [
        f"signature: {SIGNATURE} is not a signature of {MANIFEST} by the key in the folder, "
        f"SHA-256 {fingerprint(key.public_key())}: compare it with the signer's"
    ]


def test_a_folder_re_signed_by_another_key_passes_alone_and_fails_the_signers_key(
    tmp_path: Path,
) -> None:
    signer = KEYS["ed25519"]()
    folder = _signed(tmp_path / "acc", signer)
    (folder / "report.json").write_text('{"passed": true}\n')
    write_manifest(folder)
    forger = KEYS["ed25519"]()
    sign_manifest(folder, forger)
    code, out = _verify(str(folder))
    assert code == 0 and fingerprint(forger.public_key()) in out[0]  # not the signer's: shown
    code, out = _verify(str(folder), "--key", str(_public_pem(signer, tmp_path / "signer.pub")))
    assert code == 1 and out == [
        f"signature: {PUBLIC_KEY} is not the given key",
        f"signature: {SIGNATURE} is not a signature of {MANIFEST} by the given key, "
        f"SHA-256 {fingerprint(signer.public_key())}",
    ]


def test_a_given_key_requires_a_signature_and_half_a_signature_is_a_problem(
    tmp_path: Path,
) -> None:
    key = KEYS["p256"]()
    pub = _public_pem(key, tmp_path / "signer.pub")
    folder = _signed(tmp_path / "acc", key)
    (folder / SIGNATURE).unlink()
    assert _verify(str(folder)) == (1, [f"signature: no {SIGNATURE} ({PUBLIC_KEY} is there)"])
    (folder / PUBLIC_KEY).unlink()
    code, out = _verify(str(folder))
    assert code == 0 and out[0].endswith("not signed")
    assert _verify(str(folder), "--key", str(pub)) == (
        1,
        [f"signature: no {SIGNATURE} (--key asks for one)"],
    )
    sign_manifest(folder, key)
    (folder / PUBLIC_KEY).unlink()
    assert _verify(str(folder)) == (
        1,
        [f"signature: {SIGNATURE} without {PUBLIC_KEY}; give the signer's key with --key"],
    )
    assert _verify(str(folder), "--key", str(pub))[0] == 0


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: _pem(rsa.generate_private_key(65537, 2048), p), "a RSAPrivateKey; give an"),
        (
            lambda p: _pem(ec.generate_private_key(ec.SECP384R1()), p),
            "an ECDSA key on secp384r1; give an",
        ),
        (
            lambda p: _pem(ed25519.Ed25519PrivateKey.generate(), p, b"secret"),
            "the key is encrypted; give it unencrypted",
        ),
        (lambda p: p.write_text("not a key"), "not a private key in PEM"),
        (lambda p: None, "No such file or directory"),
    ],
)
def test_a_key_that_cannot_sign_is_refused_before_the_run_in_one_line(
    tmp_path: Path, make: Callable[[Path], object], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "key.pem"
    make(path)
    with pytest.raises(SigningError, match=message):
        load_private_key(path)
    out = tmp_path / "acc"
    assert main(["accept", "paper", "--out", str(out), "--sign", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--sign {path}: " in err and message in err
    assert not out.exists()


def test_a_bad_public_key_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = _signed(tmp_path / "acc", KEYS["ed25519"]())
    (tmp_path / "pub.pem").write_text("junk")
    assert _verify(str(folder), "--key", str(tmp_path / "pub.pem")) == (2, [])
    assert "not a public key in PEM" in capsys.readouterr().err
