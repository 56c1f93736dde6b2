"""qpOASES's notice reaches a process's stdout once, and nothing else is dropped."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from rlrws.mpc import banner


def test_strip_repeats_keeps_the_first_notice_and_everything_around_the_others(
    monkeypatch,
) -> None:
    monkeypatch.setattr(banner, "_shown", False)
    notice = banner.QPOASES_BANNER_START + " (c) ...\n" + banner.QPOASES_BANNER_END
    assert banner.strip_repeats("a" + notice + "b" + notice + "c") == "a" + notice + "bc"
    assert banner.strip_repeats(notice + "d") == "d"
    torn = banner.QPOASES_BANNER_START + " no end"
    assert banner.strip_repeats(torn) == torn


def test_a_process_whose_mpc_builds_and_solves_several_qp_solvers_prints_the_notice_once() -> None:
    """Three problems of the warner's MPC (rlrws.mpc.problem), each built and solved twice:
    qpOASES would print its notice six times."""
    code = textwrap.dedent(
        """
        import numpy as np
        from rlrws.mpc.driver_models import driver_model
        from rlrws.mpc.problem import MpcProblem, ProblemData
        from rlrws.mpc.settings import MpcSettings
        settings = MpcSettings()
        for n in (10, 11, 12):
            problem = MpcProblem(n, driver_model(settings.driver_model), settings)
            data = ProblemData(
                x0_m=-100.0, v0_mps=15.0, a_prev_mps2=0.0, v_ref_mps=np.full(n, 15.0),
                red_ub_m=np.full(n, np.inf), gap_min_ub_m=np.full(n, np.inf),
                gap_max_lb_m=np.full(n, -np.inf), terminal_stop=False, terminal_x_lb_m=-np.inf,
            )
            for _ in range(2):
                problem.solve("qpoases", data, np.zeros(problem.n_decision))
            print(f"solved {n}", flush=True)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert out.count("qpOASES -- An Implementation") == 1
    assert [line for line in out.splitlines() if line.startswith("solved")] == [
        "solved 10",
        "solved 11",
        "solved 12",
    ]
