"""No traceback from any input file or option: every loader of `rlrws-hil` (scenario, plan,
campaign, recording, each import format) answers a bad file with exit 2 and one error line,
never an exception.

Hand-made files reproduce what was found (deep nesting, a 10^8-point grid, time stamps of
400 digits, NMEA values no BSM carries, a random BLF, a 100-byte CAN frame, values SUMO or
the clock cannot take); hypothesis varies each loader's file around a valid one. A file
that loads reaches the run (the injected `run_fn` stops there) or, for a campaign, the
cluster (`--scheduler` on a closed loopback port): both are fine; no rig is started.
"""

from __future__ import annotations

import contextlib
import struct
import tempfile
from collections.abc import Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.cli_errors import assert_refused, cli

from hil.acceptance.plan import PLANS_DIR
from hil.campaign import execute
from hil.campaign.model import BUILTIN_DIR as CAMPAIGNS_DIR
from hil.scenarios.loader import BUILTIN_DIR as SCENARIOS_DIR
from rlrws.j2735.codec import encode_frame
from rlrws.j2735.examples import rig_spat

FUZZ = settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
CLOSED_PORT = "tcp://127.0.0.1:1"
T0 = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
SPAT_HEX = encode_frame(rig_spat(T0)).hex()
NASTY = [
    "1e300", "-1e300", "nan", "inf", "-inf", "1e17", "0", "-1", "9" * 400, "0.0",
    "2147483648", '"x"', "[]", "{}", "true", "9999-12-31T23:59:59Z", "0001-01-01T00:00:00Z",
    "[" * 2000 + "]" * 2000, "{a = " * 1500 + "1" + "}" * 1500,
]  # fmt: skip
"""Values put in place of a file's values: huge, not finite, of another type, nested."""


@contextlib.contextmanager
def _quick_scheduler() -> Iterator[None]:
    """A closed scheduler port refused within 0.2 s, not dask's 20 s."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(execute, "SCHEDULER_TIMEOUT_S", 0.2)
        yield


def assert_answered(code: int | None, stderr: str, ok: tuple[int | None, ...]) -> None:
    """Either `ok` (loaded, or imported) or refused as `assert_refused` says."""
    if code not in ok or stderr:
        assert_refused(code, stderr)


def _nmea(body: str) -> str:
    check = 0
    for ch in body:
        check ^= ord(ch)
    return f"${body}*{check:02X}\n"


def _rmc(lat: str = "4230.0000", knots: str = "10.0", course: str = "90.0") -> str:
    return _nmea(f"GPRMC,143000.00,A,{lat},N,08330.0000,W,{knots},{course},150626,,,A")


def _pcap(records: Sequence[tuple[int, bytes]], link: int = 1) -> bytes:
    out = struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, link)
    for sec, frame in records:
        out += struct.pack("<IIII", sec, 0, len(frame), len(frame)) + frame
    return out


def _can_log(path: Path, data: bytes = bytes(8)) -> Path:
    message = can.Message(timestamp=T0.timestamp(), arbitration_id=0x100, data=data)
    with can.Logger(str(path)) as out:
        out.on_message_received(message)
    return path


def _builtin(folder: Path, name: str) -> str:
    return (folder / f"{name}.toml").read_text(encoding="utf-8")


SCENARIO = _builtin(SCENARIOS_DIR, "single-red")
PLAN = _builtin(PLANS_DIR, "pre-field")
CAMPAIGN = _builtin(CAMPAIGNS_DIR, "smoke")
GRID_1E8 = """name = "huge"
scenarios = ["single-red"]
[factors]
"link.latency_s" = { start = 0, stop = 9.999, step = 0.001 }
seed = { start = 0, stop = 9999, step = 1 }
"""


def _write(folder: Path, name: str, data: str | bytes) -> str:
    path = folder / name
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return str(path)


def _handmade(d: Path) -> dict[str, tuple[list[str], str]]:
    """argv of each crafted input and a piece of the error it must give."""
    deep = "a = " + "[" * 3000 + "]" * 3000 + "\n"
    blf = _can_log(d / "good.blf").read_bytes()
    out = str(d / "drive.mcap")

    def imp(flag: str, name: str, data: str | bytes) -> list[str]:
        return ["import", flag, _write(d, name, data), "--out", out]

    return {
        "scenario nested 3,000 deep": (
            ["run", _write(d, "deep.toml", deep)],
            "nested deeper than the parser goes",
        ),
        "plan nested 3,000 deep": (
            ["accept", _write(d, "plan.toml", deep), "--out", str(d / "acc")],
            "nested deeper",
        ),
        "campaign nested 3,000 deep": (
            ["campaign", _write(d, "camp.toml", deep), "--out", str(d / "c")],
            "nested deeper",
        ),
        "campaign grid of 10^8 points": (
            ["campaign", _write(d, "grid.toml", GRID_1E8), "--out", str(d / "c")],
            "100,000,000 points",
        ),
        "campaign search of 10^9 bisections": (
            [
                "campaign",
                _write(d, "bisect.toml", CAMPAIGN.replace("tolerance = 1.0", "tolerance = 1e-9")),
                "--out",
                str(d / "c"),
            ],
            "more than 30 bisections",
        ),
        "scheduler on a closed port": (
            ["campaign", "smoke", "--scheduler", CLOSED_PORT, "--out", str(d / "c")],
            f"--scheduler {CLOSED_PORT}",
        ),
        "scenario green_s = 1e300": (
            ["run", _write(d, "green.toml", SCENARIO.replace("green_s = 30.0", "green_s = 1e300"))],
            "green_s: Input should be less than or equal to 3600",
        ),
        "scenario utc_t0 = 9999-12-31T23:59:59Z": (
            [
                "run",
                _write(
                    d, "utc.toml", SCENARIO.replace("2026-06-15T14:30:00Z", "9999-12-31T23:59:59Z")
                ),
            ],
            "not within the times a recording holds",
        ),
        "recording of random bytes": (
            ["replay", _write(d, "random.mcap", bytes(range(256)) * 4)],
            "not a replayable recording",
        ),
        "j2735 time stamp of 400 digits": (
            imp("--j2735", "t400.txt", f"{'9' * 400} {SPAT_HEX}\n"),
            "t400.txt:1: time stamp",
        ),
        "j2735 time stamp 1e17": (
            imp("--j2735", "t17.txt", f"100000000000000000 {SPAT_HEX}\n"),
            "t17.txt:1: time stamp",
        ),
        "pcap shorter than its header": (
            imp("--pcap", "short.pcap", _pcap([])[:10]),
            "not a pcap or pcapng file",
        ),
        "nmea speed nan": (imp("--nmea", "nan.nmea", _rmc(knots="nan")), "nan.nmea:1: "),
        "nmea speed inf": (imp("--nmea", "inf.nmea", _rmc(knots="inf")), "inf.nmea:1: "),
        "nmea speed 99999 kn": (imp("--nmea", "fast.nmea", _rmc(knots="99999")), "fast.nmea:1: "),
        "nmea latitude 99 degrees": (
            imp("--nmea", "lat.nmea", _rmc(lat="9900.0000")),
            "lat.nmea:1: ",
        ),
        "blf of random bytes": (
            imp("--can", "random.blf", bytes(range(256)) * 8),
            "not a CAN log python-can reads",
        ),
        "blf truncated": (imp("--can", "cut.blf", blf[: len(blf) // 2]), "cut.blf"),
        "can frame of 100 bytes": (
            imp("--can", "big.log", f"({T0.timestamp():.6f}) can0 100##0{'00' * 100}\n"),
            "big.log: frame 1: 100 data bytes, more than CAN FD's 64",
        ),
    }


HANDMADE = list(_handmade(Path(tempfile.mkdtemp(prefix="handmade-names-"))))


@pytest.mark.parametrize("name", HANDMADE)
def test_a_crafted_input_is_refused_in_one_line(name: str, tmp_path: Path) -> None:
    argv, expected = _handmade(tmp_path)[name]
    with _quick_scheduler() if CLOSED_PORT in argv else contextlib.nullcontext():
        code, stderr = cli(argv)
    assert_refused(code, stderr)
    assert expected in stderr


def test_import_replaces_an_existing_recording_only_with_force(tmp_path: Path) -> None:
    hex_file = _write(tmp_path, "spat.txt", f"{T0.timestamp()} {SPAT_HEX}\n")
    out = tmp_path / "drive.mcap"
    out.write_bytes(b"an earlier recording")
    code, stderr = cli(["import", "--j2735", hex_file, "--out", str(out)])
    assert_refused(code, stderr)
    assert "give --force" in stderr and out.read_bytes() == b"an earlier recording"
    assert cli(["import", "--j2735", hex_file, "--out", str(out), "--force"]) == (0, "")
    assert out.read_bytes().startswith(b"\x89MCAP")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive.mcap", "spat.txt"]
    code, stderr = cli(["import", "--j2735", hex_file, "--out", str(tmp_path), "--force"])
    assert_refused(code, stderr)
    assert "is a folder" in stderr


def _mutated(text: str) -> st.SearchStrategy[str]:
    """`text` with one of its values replaced by a nasty one, or cut short."""
    lines = text.splitlines(keepends=True)
    valued = [k for k, line in enumerate(lines) if " = " in line and not line.startswith("#")]

    def replace(k: int, value: str) -> str:
        key = lines[k].split(" = ", 1)[0]
        return "".join([*lines[:k], f"{key} = {value}\n", *lines[k + 1 :]])

    cut = st.integers(0, len(text)).map(lambda n: text[:n])
    return st.one_of(st.builds(replace, st.sampled_from(valued), st.sampled_from(NASTY)), cut)


@FUZZ
@given(text=_mutated(SCENARIO))
def test_fuzzed_scenarios_are_run_or_refused(text: str, tmp_path: Path) -> None:
    code, stderr = cli(["run", _write(tmp_path, "fuzz.toml", text), "--out", str(tmp_path / "o")])
    assert_answered(code, stderr, ok=(None,))


@FUZZ
@given(text=_mutated(PLAN))
def test_fuzzed_plans_are_run_or_refused(text: str, tmp_path: Path) -> None:
    code, stderr = cli(
        ["accept", _write(tmp_path, "fuzz.toml", text), "--out", str(tmp_path / "a")]
    )
    assert_answered(code, stderr, ok=(None,))


@FUZZ
@given(text=_mutated(CAMPAIGN))
def test_fuzzed_campaigns_are_refused_before_a_cluster(text: str, tmp_path: Path) -> None:
    argv = ["campaign", _write(tmp_path, "fuzz.toml", text), "--scheduler", CLOSED_PORT]
    with _quick_scheduler():
        code, stderr = cli([*argv, "--out", str(tmp_path / "c")])
    assert_refused(code, stderr)  # a campaign that loads is refused by the closed port


@FUZZ
@given(data=st.binary(max_size=600), header=st.sampled_from([b"", b"\x89MCAP0\r\n"]))
def test_fuzzed_recordings_are_refused(data: bytes, header: bytes, tmp_path: Path) -> None:
    recording = _write(tmp_path, "fuzz.mcap", header + data)
    assert_refused(*cli(["replay", recording, "--out", str(tmp_path / "r")]))


def _import(tmp_path: Path, flag: str, name: str, data: str | bytes) -> None:
    argv = ["import", flag, _write(tmp_path, name, data), "--out", str(tmp_path / "d.mcap")]
    assert_answered(*cli([*argv, "--force"]), ok=(0,))


@FUZZ
@given(
    stamp=st.one_of(st.sampled_from(NASTY[:10]), st.floats().map(repr), st.text(max_size=30)),
    frame=st.one_of(st.just(SPAT_HEX), st.binary(max_size=40).map(bytes.hex)),
)
def test_fuzzed_j2735_lines_are_imported_or_refused(stamp: str, frame: str, tmp_path: Path) -> None:
    _import(tmp_path, "--j2735", "fuzz.txt", f"{stamp} {frame}\n")


@FUZZ
@given(
    records=st.lists(st.tuples(st.integers(0, 2**32 - 1), st.binary(max_size=80)), max_size=4),
    link=st.sampled_from([1, 12, 101, 105, 113, 127]),
    cut=st.integers(0, 200),
)
def test_fuzzed_pcaps_are_imported_or_refused(
    records: list[tuple[int, bytes]], link: int, cut: int, tmp_path: Path
) -> None:
    data = _pcap(records, link)
    _import(tmp_path, "--pcap", "fuzz.pcap", data[: max(0, len(data) - cut)])


@FUZZ
@given(pcapng=st.binary(max_size=300))
def test_fuzzed_pcapngs_are_imported_or_refused(pcapng: bytes, tmp_path: Path) -> None:
    header = b"\x0a\x0d\x0d\x0a" + struct.pack("<I", 28) + b"\x4d\x3c\x2b\x1a"
    _import(tmp_path, "--pcap", "fuzz.pcapng", header + pcapng)


NUMBERS = st.one_of(st.sampled_from(NASTY[:10]), st.floats().map(repr), st.text(max_size=12))


@FUZZ
@given(lat=NUMBERS, knots=NUMBERS, course=NUMBERS)
def test_fuzzed_nmea_fixes_are_imported_or_refused(
    lat: str, knots: str, course: str, tmp_path: Path
) -> None:
    _import(tmp_path, "--nmea", "fuzz.nmea", _rmc(lat.replace(",", ""), knots, course))


@FUZZ
@given(
    suffix=st.sampled_from([".asc", ".blf", ".log", ".trc"]),
    cut=st.floats(0, 1),
    junk=st.binary(max_size=64),
)
def test_fuzzed_can_logs_are_imported_or_refused(
    suffix: str, cut: float, junk: bytes, tmp_path: Path
) -> None:
    good = _can_log(tmp_path / f"good{suffix}").read_bytes()
    data = good[: int(len(good) * cut)] + junk
    _import(tmp_path, "--can", f"fuzz{suffix}", data)


def test_a_scheduler_that_cannot_be_reached_leaves_the_earlier_results(tmp_path: Path) -> None:
    out = tmp_path / "c"
    (out / "parts").mkdir(parents=True)
    earlier = {out / "results.parquet": b"earlier results", out / "parts" / "p.parquet": b"a part"}
    for path, data in earlier.items():
        path.write_bytes(data)
    with _quick_scheduler():
        code, stderr = cli(["campaign", "smoke", "--scheduler", CLOSED_PORT, "--out", str(out)])
    assert_refused(code, stderr)
    assert {path: path.read_bytes() for path in earlier} == earlier
    assert not (out / "campaign.json").exists()
