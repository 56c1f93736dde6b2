"""What a run and a suite leave for a reader: the run folder's layout and lock (`run_folder`),
the run's report (`run_report`), the suite's (`suite_report`), the figures (`figures`) and
the one JUnit XML writer of the suite, acceptance and campaigns (`junit`).

May import `hil.suite`, `hil.judge` and the rooms below them; nothing that starts a run.
"""
