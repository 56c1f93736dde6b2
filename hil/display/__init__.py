"""The driver's display and the rig's live view in a browser (`rlrws-display`, docs/display.md).

A Starlette app served by uvicorn on 127.0.0.1 only: the driver's view (the paper's circle,
painted by `rlrws/common/cue.js` from each warning's own colour and diameter, the advice in
words and the status) and the rig's view (the space-time diagram, the signal, SPaT, faults,
link statistics, the shadow warners), fed over a WebSocket from one source: a run's bus, live
(`live`), or a recording replayed (`replay`). The frames the pages get are built in one place
(`frames`) from the project's message models and J2735 decoding; the pages paint them and
decide nothing.

May import `hil.recordings`, `hil.run` and the rooms below them; a peer of `hil.acceptance`
and `hil.campaign`, imported by neither.
"""
