"""The HIL suite: its matrix of runs (`matrix`: variants, run specs, outcomes, the sequential
runner around an injected run function), the paper's reproduction targets judged across
its outcomes (`targets`) and the command lines that re-run one run alone (`repro`).

May import `hil.judge` and the rooms below it; it never imports the rig (the run function is
handed in by the CLI).
"""
