"""The three processes in lockstep with IEEE 1609.2: the RSU and the OBU sign, the warner
requires signatures. It warns from the signed SPaT and MAP as it does from bare ones, and a
bare SPaT and a SPaT signed under another root, put on the warner's V2X key, are refused and
counted by reason while it keeps warning."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

import pytest
from support.chain_world import Chain, lockstep_run, start_chain

from rlrws.bus import BusSettings, NodeSettings, keys
from rlrws.bus.config import free_port
from rlrws.dot2.certificates import PSID_SPAT_MAP
from rlrws.dot2.pki import generate, load_signer
from rlrws.j2735 import (
    IntersectionState,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
    encode_frame,
)

pytestmark = pytest.mark.processes

T0 = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
STEP_S = 0.1
RUN_S = 5.0
INJECT_AT_S = (2.05, 3.05)


def green_spat() -> bytes:
    """A SPaT that says green for the ego's group: what a forger would send."""
    event = MovementEvent(phase=MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED)
    state = MovementState(signal_group=2, events=[event])
    return encode_frame(
        Spat(intersections=[IntersectionState(id=1821, revision=9, states=[state])])
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Chain]:
    tmp = tmp_path_factory.mktemp("chain-signed")
    generate(tmp / "pki", T0 - timedelta(hours=1), 2)
    generate(tmp / "forger", T0 - timedelta(hours=1), 2)
    forger = load_signer(tmp / "forger" / "rsu.cert", tmp / "forger" / "rsu.key", 1.0)
    pki = tmp / "pki"

    def signing(name: str) -> dict[str, object]:
        return {
            "signing": {
                "certificate_file": str(pki / f"{name}.cert"),
                "key_file": str(pki / f"{name}.key"),
            }
        }

    extra = {
        "rsu-sim": signing("rsu"),
        "obu-sim": signing("obu"),
        "rlrws-warner": {
            "security": {"require_signatures": True, "trust_anchor_files": [str(pki / "root.cert")]}
        },
    }
    hub = BusSettings.hub(f"chain-signed-{free_port()}", free_port())
    settings = NodeSettings(name="rig", bus=hub, time_mode="lockstep", utc_epoch=T0)
    chain = start_chain(tmp, settings, T0, extra=extra)
    pub_v2x = chain.node.publisher(keys.OBU_V2X)

    def inject(t_s: float) -> None:
        if any(abs(t_s + 0.05 - t) < 1e-9 for t in INJECT_AT_S):
            forged = forger.sign(green_spat(), PSID_SPAT_MAP, T0 + timedelta(seconds=t_s), t_s)
            pub_v2x.put(green_spat(), created_s=t_s)
            pub_v2x.put(forged, created_s=t_s)

    with lockstep_run(chain, RUN_S, STEP_S, inject) as done:
        yield done


def test_the_warner_warns_from_signed_v2x(run: Chain) -> None:
    assert [w["t_s"] for w in run.warnings] == [float(t) for t in range(int(RUN_S) + 1)]
    advised = [w for w in run.warnings if w["status"] in ("ok", "fallback")]
    assert advised, [w["reason"] for w in run.warnings]
    assert all(w["diagnostics"]["phase_now"] == "R" for w in advised)  # never the forged green
    assert advised[-1]["inputs"]["spat"] == pytest.approx(0.05, abs=1e-6)
    assert run.warnings[-1]["counters"]["v2x.verified"] > 40  # SPaT 10 Hz, MAP, BSMs


def test_the_injected_frames_are_refused_and_counted(run: Chain) -> None:
    counters = run.warnings[-1]["counters"]
    assert counters["v2x.security.unsigned"] == len(INJECT_AT_S)
    assert counters["v2x.security.unknown_signer"] == len(INJECT_AT_S)
    assert counters["v2x.rejected"] == 2 * len(INJECT_AT_S)
    refused = sum(v for k, v in counters.items() if k.startswith("v2x.security."))
    assert refused == 2 * len(INJECT_AT_S)  # nothing the simulators signed was refused
