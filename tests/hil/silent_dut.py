"""A device under test that connects and says it is alive, then never does anything: the
rig must fail its run, naming it, instead of waiting for it for ever."""

from __future__ import annotations

import os
import time

import zenoh

session = zenoh.open(zenoh.Config.from_file(os.environ["RLRWS_ZENOH_CONFIG"]))
prefix, name = os.environ["RLRWS_KEY_PREFIX"], os.environ["RLRWS_NODE_NAME"]
token = session.liveliness().declare_token(f"{prefix}/node/{name}/alive")
time.sleep(600)
