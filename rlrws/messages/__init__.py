"""The messages between processes, declared once for the publisher and the subscriber.

One model per message: the signal and vehicle truth the rig publishes (`truth`), the world
geometry file the rig writes (`geometry`), the warning and the prediction the warner publishes
(`warning`, `prediction`), every node's heartbeat (`heartbeat`) and the meaning of the vehicle
network's CAN frames (`can_frames`; their bytes are `rlrws.bus.dbc`'s). A bus sample's model is
a `msgspec.Struct` (`base.BusMessage`), a file's a pydantic model (`base.Message`). Subscribers
validate what they receive, so a malformed sample is rejected naming the message and the bad
field. This package sits below the bus, the warner and the simulators: it imports only
`rlrws.common`, msgspec, pydantic and the standard library.
"""
