"""`rlrws-hil`: run one scenario, the whole suite, a campaign, replay a recording, accept a
warner against a plan, import field logs, or the benchmarks.

Exit codes: 0 success; 1 a run, the suite or a benchmark failed (the reason is printed);
2 the command line or an input file was wrong (unknown name; a scenario, plan, campaign,
recording or field log that does not load; a size past its bound), with what was wrong, in
one line naming the file, the key (a list's item by its id or name) and what was expected,
with the closest known name for a mistyped one ("did you mean"), never a traceback
(`rlrws.common.input_errors`). A quoted number (`limit = "1.25"`) is refused, not read as a
number (`rlrws.common.settings_file.StrictNumbers`).
The rig's `run_scenario` is looked up only when a command needs it and can be injected
(`main(argv, run_fn=...)`); a campaign's workers call it themselves (`hil.campaign.runner`).
"""
