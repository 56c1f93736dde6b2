"""The rig, in rooms by role. Each room is a package; a room imports only the rooms below it
(`tests/architecture/test_import_graph.py` checks this, function-level imports included):

    world < faults < scenarios < sim < judge < suite < writeup < run < recordings
          < acceptance | campaign | display < cli

- `world`: the paper's intersection as plain files, its SUMO network and lane geometry.
- `faults`: the fault kinds of every place they are applied, and a run's plan of them.
- `scenarios`: scenario files, their model, loader and the built-in set.
- `sim`: the simulated world in motion: SUMO and its truth, the simulated drivers, the
  trajectory rows.
- `judge`: scoring only: the oracle of violations, the need, warning quality, metrics, fault
  outcomes and what the warner believed against the truth.
- `suite`: the suite's matrix of runs (variants, specs, outcomes) and the paper's targets.
- `writeup`: the run folder's layout, the run report, the suite report, the figures.
- `run`: one run of the rig: launch plan, participants, processes, hub and credentials, the
  rig's bus session, the closed loop, the lifecycle; MIL and the penetration study.
- `recordings`: recordings into a warner again, field logs into a recording, a run replayed
  in SUMO.
- `acceptance`: acceptance plans, their runs and their report.
- `campaign`: campaigns on dask.distributed.
- `display`: the driver's display and the rig's live view in a browser (`rlrws-display`).
- `cli`: `rlrws-hil`, one module per command.
"""
