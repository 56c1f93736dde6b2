"""The warner process: the I/O shell that feeds `rlrws.core` from the bus and publishes it."""
