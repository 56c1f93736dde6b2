"""The base of every JSON message: frozen, finite numbers only, unknown fields ignored.

Unknown fields are ignored so a publisher may add fields without breaking its subscribers.
"""

from __future__ import annotations

import json

from pydantic import BaseModel, ConfigDict


class Message(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)

    def to_json_bytes(self) -> bytes:
        """The sample's payload: the model as JSON with the standard library's separators."""
        return json.dumps(self.model_dump(mode="json")).encode()
