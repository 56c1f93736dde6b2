"""The test PKI on disk and the settings that name its files: what is written, with which
modes, and the clear error for each file that is missing or wrong."""

from __future__ import annotations

import stat
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from pydantic import ValidationError

from rlrws.app.shell import message_psid
from rlrws.bus.config import load_settings_file
from rlrws.dot2.certificates import PSID_BSM, PSID_SPAT_MAP
from rlrws.dot2.pki import PkiError, generate, load_certificate, main
from rlrws.dot2.settings import SecuritySettings, SigningSettings

T0 = datetime(2026, 6, 1, 12, tzinfo=UTC)


def test_the_cli_writes_a_root_and_two_end_entities(tmp_path: Path) -> None:
    assert main([str(tmp_path), "--valid-from", "2026-06-01T11:00:00Z", "--hours", "5"]) == 0
    root, rsu, obu = (load_certificate(tmp_path / f"{n}.cert") for n in ("root", "rsu", "obu"))
    assert root.issuer is None and root.issues and not root.psids
    assert rsu.issuer == root.digest and rsu.psids == {PSID_SPAT_MAP} and not rsu.issues
    assert obu.issuer == root.digest and obu.psids == {PSID_BSM}
    assert rsu.valid_from == T0 - timedelta(hours=1) and rsu.valid_until == T0 + timedelta(hours=4)
    for name in ("root", "rsu", "obu"):
        assert stat.S_IMODE((tmp_path / f"{name}.key").stat().st_mode) == 0o600


def test_a_key_file_left_open_is_closed_again(tmp_path: Path) -> None:
    (tmp_path / "rsu.key").write_text("old")
    (tmp_path / "rsu.key").chmod(0o644)
    generate(tmp_path, T0, 1)
    assert stat.S_IMODE((tmp_path / "rsu.key").stat().st_mode) == 0o600


def test_the_cli_refuses_a_naive_start(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        main([str(tmp_path), "--valid-from", "2026-06-01T11:00:00"])


@pytest.fixture
def pki(tmp_path: Path) -> Path:
    generate(tmp_path / "pki", T0, 2)
    return tmp_path / "pki"


def signing(pki: Path, cert: str = "rsu.cert", key: str = "rsu.key") -> SigningSettings:
    return SigningSettings(certificate_file=pki / cert, key_file=pki / key)


def test_signing_settings_load_their_signer(pki: Path) -> None:
    assert signing(pki).signer().certificate.name == "rsu"


@pytest.mark.parametrize(
    ("cert", "key", "match"),
    [
        ("missing.cert", "rsu.key", r"certificate file .*missing.cert: No such file"),
        ("rsu.cert", "missing.key", r"key file .*missing.key: No such file"),
        ("rsu.key", "rsu.key", r"certificate file .*rsu.key is not a usable 1609.2 certificate"),
        ("rsu.cert", "rsu.cert", r"key file .*rsu.cert is not an unencrypted PEM private key"),
        ("rsu.cert", "obu.key", r"key file .*obu.key is not the key of certificate .*rsu.cert"),
        ("root.cert", "root.key", r"root.cert is a root CA, not a signing certificate"),
    ],
)
def test_a_bad_signing_file_is_named(pki: Path, cert: str, key: str, match: str) -> None:
    with pytest.raises(PkiError, match=match):
        signing(pki, cert, key).signer()


def test_security_is_off_by_default_and_needs_an_anchor_when_on(pki: Path) -> None:
    assert SecuritySettings().verifier(message_psid) is None
    with pytest.raises(ValidationError, match="at least one trust_anchor_files"):
        SecuritySettings(require_signatures=True)
    with pytest.raises(ValidationError, match="greater than 0"):
        SecuritySettings(freshness_tolerance_s=0.0)
    on = SecuritySettings(require_signatures=True, trust_anchor_files=[pki / "root.cert"])
    assert on.verifier(message_psid) is not None
    wrong = SecuritySettings(require_signatures=True, trust_anchor_files=[pki / "rsu.cert"])
    with pytest.raises(PkiError, match="trust anchor: certificate 'rsu' is not self-signed"):
        wrong.verifier(message_psid)


def test_relative_files_are_read_beside_the_settings_file(pki: Path) -> None:
    config = pki.parent / "warner-security.toml"
    config.write_text('require_signatures = true\ntrust_anchor_files = ["pki/root.cert"]\n')
    settings = load_settings_file(SecuritySettings, config)
    assert settings.trust_anchor_files == [pki / "root.cert"]
    assert settings.verifier(message_psid) is not None
