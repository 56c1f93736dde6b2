"""The receiver's checks, one refusal reason each, on frames signed with a test PKI made here.

Every check must fail for its own reason: a flipped signature bit (bad signature), a
certificate of another root (unknown signer), a PSID the certificate or the message type does
not allow (wrong PSID), a generation time outside the tolerance (stale), the same message
again (replay), a bare or unsecured frame (unsigned).
"""

from __future__ import annotations

from datetime import datetime, timedelta
from pathlib import Path

import pytest
from cryptography.hazmat.primitives.asymmetric import ec
from support.signed_spat import SPAT, T0

from rlrws.app.shell import message_psid
from rlrws.dot2.certificates import CURVE, PSID_BSM, PSID_SPAT_MAP, issue
from rlrws.dot2.pki import generate, load_certificate, load_private_key, load_signer
from rlrws.dot2.secured import Signer, parse, wrap_unsecured
from rlrws.dot2.verify import AnchorError, Reason, Refused, Verifier
from rlrws.j2735 import decode_frame


def at(s: float) -> datetime:
    return T0 + timedelta(seconds=s)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pki")
    generate(out, T0 - timedelta(hours=1), 3)
    return out


@pytest.fixture(scope="module")
def other_pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("other-pki")
    generate(out, T0 - timedelta(hours=1), 3)
    return out


def signer(pki: Path, name: str = "rsu", period_s: float = 1.0) -> Signer:
    return load_signer(pki / f"{name}.cert", pki / f"{name}.key", period_s)


def verifier(pki: Path, tolerance_s: float = 1.0) -> Verifier:
    return Verifier([load_certificate(pki / "root.cert")], message_psid, tolerance_s)


def refusal(v: Verifier, data: bytes, now: datetime) -> Reason:
    with pytest.raises(Refused) as info:
        v.verify(data, now)
    return info.value.reason


def test_a_signed_spat_passes_and_gives_its_frame(pki: Path) -> None:
    data = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert data[0] == 3 and data != SPAT
    assert verifier(pki).verify(data, at(0.15)) == SPAT
    assert decode_frame(data) == decode_frame(SPAT)  # unwrapped, unverified, by the codec


def test_the_certificate_then_digests_within_the_period(pki: Path) -> None:
    s, v = signer(pki, period_s=1.0), verifier(pki)
    kinds = []
    for k in range(12):
        data = s.sign(SPAT, PSID_SPAT_MAP, at(0.1 * k), 0.1 * k)
        kinds.append(parse(data).signed.signer_kind)  # type: ignore[union-attr]
        assert v.verify(data, at(0.1 * k + 0.15)) == SPAT
    assert kinds == ["certificate"] + ["digest"] * 9 + ["certificate", "digest"]


def test_a_digest_before_any_certificate_is_an_unknown_signer(pki: Path) -> None:
    s = signer(pki)
    s.sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)  # the certificate went to someone else
    later = s.sign(SPAT, PSID_SPAT_MAP, at(0.1), 0.1)
    assert refusal(verifier(pki), later, at(0.2)) is Reason.UNKNOWN_SIGNER


def test_bad_signature(pki: Path) -> None:
    data = bytearray(signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0))
    data[-1] ^= 0x01  # the last byte of sSig
    assert refusal(verifier(pki), bytes(data), at(0.1)) is Reason.BAD_SIGNATURE


def test_a_changed_frame_breaks_the_signature(pki: Path) -> None:
    data = bytearray(signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0))
    offset = bytes(data).index(SPAT)
    data[offset + len(SPAT) - 1] ^= 0x80
    assert refusal(verifier(pki), bytes(data), at(0.1)) is Reason.BAD_SIGNATURE


def test_wrong_root(pki: Path, other_pki: Path) -> None:
    data = signer(other_pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(pki), data, at(0.1)) is Reason.UNKNOWN_SIGNER


def test_a_certificate_not_signed_by_the_root_it_names(pki: Path) -> None:
    """A forger who copies the root's HashedId8 into a certificate he signs himself."""
    root = load_certificate(pki / "root.cert")
    fake_key = ec.generate_private_key(CURVE)
    fake_root = issue("root", root.key, T0 - timedelta(hours=1), 3, self_key=fake_key)
    fake_root = type(fake_root)(**{**_fields(fake_root), "digest": root.digest})
    key = ec.generate_private_key(CURVE)
    cert = issue(
        "rsu", key.public_key(), T0, 3, psids=(PSID_SPAT_MAP,), issuer=(fake_root, fake_key)
    )
    data = Signer(cert, key).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(pki), data, at(0.1)) is Reason.BAD_CERTIFICATE


def _fields(cert: object) -> dict[str, object]:
    return {name: getattr(cert, name) for name in cert.__slots__}  # type: ignore[attr-defined]


def test_a_psid_the_certificate_does_not_allow(pki: Path) -> None:
    data = signer(pki, "obu").sign(SPAT, PSID_BSM, at(0.0), 0.0)  # the OBU may sign BSMs only
    # the header says BSM, the frame is a SPaT: refused either way
    assert refusal(verifier(pki), data, at(0.1)) is Reason.WRONG_PSID
    data = signer(pki, "obu").sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(pki), data, at(0.1)) is Reason.WRONG_PSID


def test_a_psid_the_message_type_is_not_sent_under(tmp_path: Path) -> None:
    generate(tmp_path, T0 - timedelta(hours=1), 3, {"both": (PSID_SPAT_MAP, PSID_BSM)})
    data = signer(tmp_path, "both").sign(SPAT, PSID_BSM, at(0.0), 0.0)
    with pytest.raises(Refused, match="the message needs 0x82") as info:
        verifier(tmp_path).verify(data, at(0.1))
    assert info.value.reason is Reason.WRONG_PSID


@pytest.mark.parametrize("age_s", [1.5, -1.5, 3600.0])
def test_stale_or_from_the_future(pki: Path, age_s: float) -> None:
    data = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(pki, tolerance_s=1.0), data, at(age_s)) is Reason.STALE


def test_within_the_tolerance_is_fresh(pki: Path) -> None:
    data = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert verifier(pki, tolerance_s=1.0).verify(data, at(0.99)) == SPAT


def test_a_certificate_out_of_its_validity_is_refused(tmp_path: Path) -> None:
    generate(tmp_path, T0 + timedelta(hours=1), 3)  # not valid yet at T0
    data = signer(tmp_path).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(tmp_path), data, at(0.1)) is Reason.BAD_CERTIFICATE


def test_replay(pki: Path) -> None:
    v = verifier(pki)
    data = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert v.verify(data, at(0.1)) == SPAT
    assert refusal(v, data, at(0.5)) is Reason.REPLAY
    # the same frame signed again (a new generation time) is a new message
    again = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.2), 0.2)
    assert v.verify(again, at(0.5)) == SPAT


def test_unsigned_bare_and_unsecured(pki: Path) -> None:
    v = verifier(pki)
    assert refusal(v, SPAT, at(0.0)) is Reason.UNSIGNED
    assert refusal(v, wrap_unsecured(SPAT), at(0.0)) is Reason.UNSIGNED


def test_malformed_envelope(pki: Path) -> None:
    data = signer(pki).sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert refusal(verifier(pki), data[:40], at(0.1)) is Reason.MALFORMED


def test_a_trust_anchor_must_be_a_self_signed_ca(pki: Path) -> None:
    with pytest.raises(AnchorError, match="not self-signed"):
        Verifier([load_certificate(pki / "rsu.cert")], message_psid)
    root = load_certificate(pki / "root.cert")
    forged = type(root)(**{**_fields(root), "key": load_private_key(pki / "rsu.key").public_key()})
    with pytest.raises(AnchorError, match="self-signature"):
        Verifier([forged], message_psid)
