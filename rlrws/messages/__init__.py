"""The messages between processes, declared once for the publisher and the subscriber.

One model per message: the signal and vehicle truth the rig publishes (`truth`), the world
geometry file the rig writes (`geometry`), the warning the warner publishes (`warning`), every
node's heartbeat (`heartbeat`) and the meaning of the vehicle network's CAN frames
(`can_frames`; their bytes are `rlrws.bus.dbc`'s). Subscribers validate what they receive, so a
malformed sample is rejected naming the bad field. This package sits below the bus, the warner
and the simulators: it imports only `rlrws.common`, pydantic and the standard library.
"""
