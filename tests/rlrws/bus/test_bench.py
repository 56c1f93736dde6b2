"""The bus bench's bus (`rlrws.bus.bench.bench_bus`): authenticated as a run's, open only with
the explicit `--no-auth`; the lockstep bench runs through it."""

from __future__ import annotations

import pytest

from rlrws.bus import keys
from rlrws.bus.bench import CHAIN_ACCESS, bench_bus, lockstep_step_ms
from rlrws.bus.config import open_session
from rlrws.bus.envelope import Envelope, encode

pytestmark = pytest.mark.processes


def test_a_client_without_credentials_cannot_join_the_benchs_bus() -> None:
    with bench_bus("bench-t", CHAIN_ACCESS, "rig") as bus:
        attacker = bus("attacker").model_copy(update={"connect_timeout_s": 1.0})
        assert attacker.credentials_file is None
        with pytest.raises(ConnectionError, match="unauthenticated"):
            open_session(attacker)
        open_session(bus("rsu")).close()  # a bench node has its credentials


def test_no_auth_is_the_explicit_way_to_an_open_bench_bus() -> None:
    with bench_bus("bench-t", CHAIN_ACCESS, "rig", auth=False) as bus:
        session = open_session(bus("attacker"))
        env = encode(Envelope("rsu", 1, 0.0, 0.0))
        session.put(keys.full_key(bus("rsu").prefix, keys.V2X_AIR), b"spat", attachment=env)
        session.close()


def test_the_lockstep_bench_runs_on_the_authenticated_bus() -> None:
    _ms, rounds = lockstep_step_ms(n_steps=20)
    assert rounds == 2.0  # each step one grant to each of the two relays, none refused
