"""A cold `rlrws-hil run` imports before its first grant what the run needs and no more: the
figures (matplotlib) and the judges' statistics (scipy.stats) come with the write-up, after
the run's last grant."""

from __future__ import annotations

import json
import subprocess
import sys

AFTER_THE_RUN = ("matplotlib", "scipy.stats", "hil.writeup.figures", "hil.writeup.suite_report")


def test_the_rig_and_the_command_line_import_no_write_up() -> None:
    code = (
        "import json, sys\n"
        "import hil.cli.main, hil.run.rig, hil.run.bus_session\n"
        f"print(json.dumps([m for m in {AFTER_THE_RUN!r} if m in sys.modules]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert json.loads(out.stdout) == []
