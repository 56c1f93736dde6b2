"""The attack of the security finding, through real processes: it changes nothing of a run.

A process that knows a lockstep run's endpoint and run id (from the recorder's config, as
anyone on the machine can) tries to join its bus without credentials and forges SPaTs and
grants; a second one holds the obu-sim's own credentials file (a process of the same user can
read it) and forges the same on keys the obu-sim does not own. The run's `metrics.json`,
`trajectory.csv` and `warnings.csv` are byte-identical to a clean run's, and `run.json` counts
the handshakes the hub refused.
"""

from __future__ import annotations

import base64
import json
import tomllib
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from support import bus_attacker
from support.lockstep_runs import run_ok
from support.shared_runs import SharedRuns

pytestmark = pytest.mark.hil

OUTPUTS = ("metrics.json", "trajectory.csv", "warnings.csv")


def _raw(recording: Path) -> list[tuple[str, bytes]]:
    """The raw channels of a recording: topic and payload as sent."""
    with recording.open("rb") as f:
        return [
            (channel.topic, base64.b64decode(json.loads(message.data)["data"]))
            for _schema, channel, message in make_reader(f).iter_messages()
            if channel.topic.startswith("/raw/")
        ]


def test_an_attacker_without_the_runs_credentials_changes_nothing(
    tmp_path: Path, shared_runs: SharedRuns
) -> None:
    clean = shared_runs.run_ok("single-red")
    assert clean.refused == {"auth_failed": 0}
    clean_raw = _raw(clean.out_dir / "recording.mcap")
    frames = tmp_path / "frames.hex"  # the rsu-sim's SPaT and MAP frames, to replay
    air = [data.hex() for topic, data in clean_raw if topic == "/raw/rsu-sim/v2x/air"]
    frames.write_text("\n".join(air[:50]))
    attacked_dir = tmp_path / "attacked"
    attackers = [
        bus_attacker.start([str(attacked_dir), str(frames), who]) for who in ("none", "obu-sim")
    ]
    attacked = run_ok("single-red", attacked_dir)
    reports = []
    for proc in attackers:
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        reports.append(json.loads(out))
    none, holder = reports
    assert none == {"attempts": 4, "connected": False, "sent": 0}
    assert holder["connected"] and holder["sent"] > 0
    for name in OUTPUTS:
        assert (attacked_dir / name).read_bytes() == (clean.out_dir / name).read_bytes(), name
    # the run's credentials were files of their own, gone with the run
    bus = tomllib.loads((attacked_dir / "config" / "obu-sim.toml").read_text())["node"]["bus"]
    assert not Path(bus["credentials_file"]).parent.exists()
    run_json = json.loads((attacked_dir / "run.json").read_text())
    assert run_json["bus_refused"]["auth_failed"] >= none["attempts"]
    assert attacked.refused == run_json["bus_refused"]
    # nothing forged reached the recording: as many messages on every topic as in the clean
    # run, and the same payloads on the air (a forgery would add some under rsu-sim's name)
    attacked_raw = _raw(attacked_dir / "recording.mcap")
    data_topics = Counter(t for t, _ in attacked_raw if "/node/" not in t)
    assert data_topics == Counter(t for t, _ in clean_raw if "/node/" not in t)
    assert [d for t, d in attacked_raw if t.endswith("v2x/air")] == [
        d for t, d in clean_raw if t.endswith("v2x/air")
    ]
