"""Cost of IEEE 1609.2 per message (`python -m rlrws.j2735.dot2_bench`): sign and verify the
rig's SPaT with a test PKI made in a temporary folder (here, not in `rlrws.dot2`: it needs the
J2735 codec, which sits above it).

`verify_us_p50` is the warner's cost per signed frame once the signer's certificate is known
(parse the envelope, the checks, one ECDSA P-256 verification); `verify_new_signer_us_p50`
adds the certificate's own verification (the first message of each signer) and building a
verifier (its trust anchor's self-signature);
`unwrap_us_p50` is what reading the frame out of an envelope costs without any check;
`sign_us_p50` the RSU's cost. Medians of single calls on one core.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

from rlrws.dot2.certificates import PSID_OF_MESSAGE_ID, PSID_SPAT_MAP
from rlrws.dot2.pki import generate, load_certificate, load_signer
from rlrws.dot2.secured import unwrap
from rlrws.dot2.verify import Verifier
from rlrws.j2735.codec import encode_frame
from rlrws.j2735.examples import rig_spat
from rlrws.j2735.frame import peek_message_id

T0 = datetime(2026, 12, 14, 21, 30, tzinfo=UTC)


def _p50_us(calls: list[Callable[[], object]]) -> float:
    calls[0]()  # warm caches (schema compilation)
    samples = []
    for call in calls[1:]:
        start = time.perf_counter_ns()
        call()
        samples.append((time.perf_counter_ns() - start) / 1000.0)
    return statistics.median(samples)


def run_dot2_bench(n: int = 1000) -> dict[str, float]:
    spat = encode_frame(rig_spat(T0))
    with tempfile.TemporaryDirectory() as tmp:
        pki = Path(tmp)
        generate(pki, T0 - timedelta(hours=1), 2)
        signer = load_signer(pki / "rsu.cert", pki / "rsu.key", 1.0)
        root = load_certificate(pki / "root.cert")
    at = [T0 + timedelta(seconds=0.1 * k) for k in range(n + 1)]
    signed = [signer.sign(spat, PSID_SPAT_MAP, t, 0.1 * k) for k, t in enumerate(at)]

    def psid_for(frame: bytes) -> int | None:
        message_id = peek_message_id(frame)
        return None if message_id is None else PSID_OF_MESSAGE_ID.get(message_id)

    verifier = Verifier([root], psid_for, 2.0)
    with_cert = [signer.sign(spat, PSID_SPAT_MAP, T0, -1.0 - k) for k in range(n // 10 + 1)]
    return {
        "sign_us_p50": _p50_us(
            [lambda k=k: signer.sign(spat, PSID_SPAT_MAP, T0, k) for k in range(n)]
        ),
        "verify_us_p50": _p50_us(
            [lambda d=d, t=t: verifier.verify(d, t) for d, t in zip(signed, at, strict=True)]
        ),
        "verify_new_signer_us_p50": _p50_us(
            [lambda d=d: Verifier([root], psid_for, 2.0).verify(d, T0) for d in with_cert]
        ),
        "unwrap_us_p50": _p50_us([lambda d=d: unwrap(d) for d in signed]),
        "signed_spat_bytes": float(len(signed[0])),
        "digest_signed_spat_bytes": float(len(signed[1])),
        "bare_spat_bytes": float(len(spat)),
    }


if __name__ == "__main__":
    print(json.dumps(run_dot2_bench(), indent=1))
