"""Junk and damaged envelopes: the verifier only ever refuses (Refused), the codec only ever
fails with DecodeError, and what a damaged signed message yields, if anything, is the frame
that was signed (no bit of the frame or the header changes unnoticed)."""

from __future__ import annotations

import contextlib
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rlrws.app.shell import message_psid
from rlrws.dot2.certificates import PSID_SPAT_MAP
from rlrws.dot2.pki import generate, load_certificate, load_signer
from rlrws.dot2.secured import parse, wrap_unsecured
from rlrws.dot2.verify import Refused, Verifier
from rlrws.j2735 import DecodeError, decode_frame, encode_frame
from rlrws.j2735.examples import rig_spat

T0 = datetime(2026, 6, 1, 12, tzinfo=UTC)
SPAT = encode_frame(rig_spat(T0))


@pytest.fixture(scope="module")
def signed(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, Path]:
    pki = tmp_path_factory.mktemp("pki")
    generate(pki, T0 - timedelta(hours=1), 3)
    signer = load_signer(pki / "rsu.cert", pki / "rsu.key", 1.0)
    return signer.sign(SPAT, PSID_SPAT_MAP, T0, 0.0), pki


def fresh_verifier(pki: Path) -> Verifier:
    return Verifier([load_certificate(pki / "root.cert")], message_psid, 2.0)


def test_every_single_bit_flip_is_refused_or_yields_the_signed_frame(
    signed: tuple[bytes, Path],
) -> None:
    """What passes despite a flip is a flip outside the signed bytes that changes no meaning:
    the padding bits of an OER presence bitmap, or r's point type (the same r)."""
    data, pki = signed
    signed_bytes = parse(data).signed.tbs_encoded  # type: ignore[union-attr]
    refused = 0
    for bit in range(len(data) * 8):
        damaged = bytearray(data)
        damaged[bit // 8] ^= 0x80 >> (bit % 8)
        try:
            frame = fresh_verifier(pki).verify(bytes(damaged), T0)
        except Refused:
            refused += 1
            continue
        assert frame == SPAT, bit
        assert parse(bytes(damaged)).signed.tbs_encoded == signed_bytes, bit  # type: ignore[union-attr]
    assert refused >= len(data) * 8 - 32


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_random_bytes_are_refused_never_raised(data: bytes) -> None:
    verifier = Verifier([], message_psid, 2.0)
    with pytest.raises(Refused):
        verifier.verify(data, T0)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_random_envelopes_fail_decoding_as_decode_errors(body: bytes) -> None:
    for data in (b"\x03" + body, b"\x03\x81" + body, b"\x03\x81\x00\x40\x03\x80" + body):
        with contextlib.suppress(DecodeError):
            decode_frame(data)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0), st.binary(min_size=1, max_size=8))
def test_damaged_signed_messages_never_raise_anything_but_refused(
    signed: tuple[bytes, Path], at: int, junk: bytes
) -> None:
    data, pki = signed
    at %= len(data)
    damaged = data[:at] + junk + data[at + len(junk) :]
    with contextlib.suppress(Refused):
        assert fresh_verifier(pki).verify(damaged, T0) == SPAT


def test_an_unsecured_wrapper_is_parsed_not_skipped() -> None:
    data = wrap_unsecured(SPAT)
    assert data[:2] == b"\x03\x80" and decode_frame(data) == decode_frame(SPAT)
    with pytest.raises(DecodeError, match="Ieee1609Dot2Data"):
        decode_frame(data[:-3])  # the length says more than there is
