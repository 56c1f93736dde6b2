"""The receiver's checks at their edges, on frames signed with a test PKI made here: a
certificate (or its root) past its validity and at its last microsecond, the freshness
tolerance at exactly its bound either way (and the replay cache holding a message exactly
as long as it is fresh), the signer and replay caches at and past their bounds."""

from __future__ import annotations

from datetime import datetime, timedelta
from pathlib import Path

import pytest
from cryptography.hazmat.primitives.asymmetric import ec
from support.signed_spat import SPAT, T0

from rlrws.app.shell import message_psid
from rlrws.dot2.certificates import CURVE, PSID_SPAT_MAP, issue
from rlrws.dot2.pki import generate, load_certificate, load_private_key, load_signer
from rlrws.dot2.secured import Signer, parse
from rlrws.dot2.verify import Reason, Refused, Verifier

US = timedelta(microseconds=1)
BOUND = 4  # the caches' bound in these tests


def at(s: float) -> datetime:
    return T0 + timedelta(seconds=s)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A root and `BOUND + 1` RSU certificates, valid from an hour before T0 for 3 h."""
    out = tmp_path_factory.mktemp("pki")
    generate(out, T0 - timedelta(hours=1), 3, {f"rsu{k}": (PSID_SPAT_MAP,) for k in range(5)})
    return out


def signer(pki: Path, name: str = "rsu0") -> Signer:
    """A signer that sends its certificate with its first message only (then digests)."""
    return load_signer(pki / f"{name}.cert", pki / f"{name}.key", 3600.0)


def verifier(pki: Path, tolerance_s: float = 1.0, **bounds: int) -> Verifier:
    return Verifier([load_certificate(pki / "root.cert")], message_psid, tolerance_s, **bounds)


def refusal(v: Verifier, data: bytes, now: datetime) -> Refused:
    with pytest.raises(Refused) as info:
        v.verify(data, now)
    return info.value


def test_an_expired_certificate_is_refused_its_last_microsecond_is_not(tmp_path: Path) -> None:
    """Valid for 1 h from 3 h before T0: expired at T0; the validity period ends exclusive."""
    generate(tmp_path, T0 - timedelta(hours=3), 1)
    cert = load_certificate(tmp_path / "rsu.cert")
    assert cert.valid_until == T0 - timedelta(hours=2)
    s = load_signer(tmp_path / "rsu.cert", tmp_path / "rsu.key", 0.0)
    expired = refusal(verifier(tmp_path), s.sign(SPAT, PSID_SPAT_MAP, T0, 0.0), T0)
    assert expired.reason is Reason.BAD_CERTIFICATE and "not valid at" in expired.detail
    end = cert.valid_until
    assert verifier(tmp_path).verify(s.sign(SPAT, PSID_SPAT_MAP, end - US, 1.0), end) == SPAT
    at_end = refusal(verifier(tmp_path), s.sign(SPAT, PSID_SPAT_MAP, end, 2.0), end)
    assert at_end.reason is Reason.BAD_CERTIFICATE


def test_a_certificate_of_an_expired_root_is_refused(tmp_path: Path) -> None:
    """The root valid for 1 h from 3 h before T0, the RSU certificate it issued (before it
    expired) valid until after T0: the chain is not valid at T0."""
    generate(tmp_path, T0 - timedelta(hours=3), 1)
    root = load_certificate(tmp_path / "root.cert")
    root_key = load_private_key(tmp_path / "root.key")
    key = ec.generate_private_key(CURVE)
    cert = issue(
        "rsu", key.public_key(), T0 - timedelta(hours=3), 6, psids=(PSID_SPAT_MAP,),
        issuer=(root, root_key),
    )  # fmt: skip
    data = Signer(cert, key).sign(SPAT, PSID_SPAT_MAP, T0, 0.0)
    refused = refusal(verifier(tmp_path), data, T0)
    assert refused.reason is Reason.BAD_CERTIFICATE and "root" in refused.detail
    before = Signer(cert, key).sign(SPAT, PSID_SPAT_MAP, root.valid_until - US, 0.0)
    assert verifier(tmp_path).verify(before, root.valid_until) == SPAT


@pytest.mark.parametrize("tolerance_s", [1.0, 0.3])
def test_the_freshness_tolerance_at_its_exact_edge_either_way(
    pki: Path, tolerance_s: float
) -> None:
    tolerance = timedelta(seconds=tolerance_s)
    for now in (T0 + tolerance, T0 - tolerance):  # generated exactly that long ago, ahead
        data = signer(pki).sign(SPAT, PSID_SPAT_MAP, T0, 0.0)
        assert verifier(pki, tolerance_s).verify(data, now) == SPAT
    for now in (T0 + tolerance + US, T0 - tolerance - US):
        data = signer(pki).sign(SPAT, PSID_SPAT_MAP, T0, 0.0)
        assert refusal(verifier(pki, tolerance_s), data, now).reason is Reason.STALE


def test_a_message_is_a_replay_for_exactly_as_long_as_it_is_fresh(pki: Path) -> None:
    """Taken at once, replayed at the tolerance's edge (after another message made the
    cache forget what is older): a replay; a microsecond later: stale."""
    s, v = signer(pki), verifier(pki, tolerance_s=1.0)
    data = s.sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0)
    assert v.verify(data, at(0.0)) == SPAT
    assert v.verify(s.sign(SPAT, PSID_SPAT_MAP, at(1.0), 1.0), at(1.0)) == SPAT
    assert refusal(v, data, at(1.0)).reason is Reason.REPLAY
    assert refusal(v, data, at(1.0) + US).reason is Reason.STALE


def _kind(data: bytes) -> str:
    signed = parse(data).signed
    assert signed is not None
    return signed.signer_kind


def test_the_signer_cache_at_and_past_its_bound_forgets_the_least_recently_heard(
    pki: Path,
) -> None:
    """`BOUND` signers' certificates are all remembered (their digests pass); one more
    makes it forget one: the signer heard least recently, not the one whose certificate
    came first while it went on signing by digest. A forgotten signer is learnt again from
    its next certificate."""
    v = verifier(pki, max_signers=BOUND)
    signers = [signer(pki, f"rsu{k}") for k in range(BOUND + 1)]
    t = iter(0.01 * k for k in range(100))

    def heard(s: Signer) -> bytes:
        now = next(t)
        data = s.sign(SPAT, PSID_SPAT_MAP, at(now), now)
        assert v.verify(data, at(now)) == SPAT
        return data

    for s in signers[:BOUND]:
        assert _kind(heard(s)) == "certificate"
    for s in signers[:BOUND]:  # at the bound: every one held
        assert _kind(heard(s)) == "digest"
    heard(signers[0])  # the first goes on signing: heard most recently
    assert _kind(heard(signers[BOUND])) == "certificate"  # past the bound
    assert _kind(heard(signers[0])) == "digest"
    now = next(t)
    forgotten = signers[1].sign(SPAT, PSID_SPAT_MAP, at(now), now)
    assert _kind(forgotten) == "digest"
    assert refusal(v, forgotten, at(now)).reason is Reason.UNKNOWN_SIGNER
    again = load_signer(pki / "rsu1.cert", pki / "rsu1.key", 3600.0)
    assert _kind(heard(again)) == "certificate" and _kind(heard(signers[1])) == "digest"


def test_the_replay_cache_at_and_past_its_bound_lets_no_fresh_replay_through(pki: Path) -> None:
    """`BOUND` messages are all remembered (each refused again); one more makes the cache
    forget the first while it is still fresh: its replay is still refused, as is any message
    generated no later than it (the cache cannot tell it from a replay), and a newer one is
    taken."""
    s, v = signer(pki), verifier(pki, tolerance_s=1.0, max_recent=BOUND)
    sent = [s.sign(SPAT, PSID_SPAT_MAP, at(0.01 * k), 0.01 * k) for k in range(BOUND + 1)]
    for data in sent[:BOUND]:
        assert v.verify(data, at(0.1)) == SPAT
    for data in sent[:BOUND]:  # at the bound
        assert refusal(v, data, at(0.1)).reason is Reason.REPLAY
    assert v.verify(sent[BOUND], at(0.1)) == SPAT  # past it: the first is forgotten
    for data in sent:
        replayed = refusal(v, data, at(0.2))
        assert replayed.reason is Reason.REPLAY
    assert "forgot" in refusal(v, sent[0], at(0.2)).detail
    other = signer(pki, "rsu1")
    assert refusal(v, other.sign(SPAT, PSID_SPAT_MAP, at(0.0), 0.0), at(0.2)).reason is (
        Reason.REPLAY
    )
    assert v.verify(other.sign(SPAT, PSID_SPAT_MAP, at(0.15), 0.15), at(0.2)) == SPAT
