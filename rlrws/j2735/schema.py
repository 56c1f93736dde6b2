"""The project's ASN.1 module, compiled once per process, and the raw UPER entry points.

Everything above this module works on asn1tools' Python values (dicts, tuples, ints); this
module owns the one compilation and turns every asn1tools failure into our error types.
Constraints are checked in both directions so out-of-range values never pass silently (a
UPER field of 16 bits holds 65535 even when the type stops at 36111).

The rig's messages go through the compiled codec (`rlrws.j2735.fast`) first where it is
built; whatever it does not handle (extensions, out-of-range values, malformed bytes) it
gives back, and asn1tools does the work, so values, errors and verdicts are asn1tools'.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rlrws.common.asn1_cache import parsed_modules
from rlrws.j2735 import fast
from rlrws.j2735.constraints import Checker, ConstraintViolation, build_checker
from rlrws.j2735.errors import DecodeError, EncodeError
from rlrws.j2735.uper_compiler import compile_dict

SCHEMA_PATH = Path(__file__).with_name("rlrws-j2735.asn")

#: Supported messageIds and the ASN.1 type each MessageFrame.value holds.
MESSAGE_TYPES: dict[int, str] = {18: "MapData", 19: "SPAT", 20: "BasicSafetyMessage"}

#: Other messageIds of J2735 2016/2020, recognised by name but not decoded.
OTHER_MESSAGE_NAMES: dict[int, str] = {
    21: "CommonSafetyRequest",
    22: "EmergencyVehicleAlert",
    23: "IntersectionCollision",
    24: "NMEAcorrections",
    25: "ProbeDataManagement",
    26: "ProbeVehicleData",
    27: "RoadSideAlert",
    28: "RTCMcorrections",
    29: "SignalRequestMessage",
    30: "SignalStatusMessage",
    31: "TravelerInformation",
    32: "PersonalSafetyMessage",
    **{240 + i: f"TestMessage{i:02d}" for i in range(16)},
}

#: Largest frame accepted. Real MAPs are a few kB at most; anything bigger is refused before
#: any parsing work is spent on it.
MAX_FRAME_BYTES = 8192


@functools.cache
def spec() -> Any:
    """The compiled UPER specification (compiled on first use, then shared), with the
    extensible BIT STRINGs asn1tools leaves out (`rlrws.j2735.uper_compiler`)."""
    return compile_dict(_parsed_module())


def _parsed_module() -> dict[str, Any]:
    """The parsed ASN.1 module, from the cache when this exact text was parsed before
    (`rlrws.common.asn1_cache`)."""
    return parsed_modules("j2735", [SCHEMA_PATH])


def decode_type(type_name: str, data: bytes) -> Any:
    """Decode one value of `type_name` and check its constraints (the lean check of
    `rlrws.j2735.constraints`); any failure becomes a DecodeError.

    The compiled decoder gives a value only where asn1tools gives the same one and the check
    passes (it checks the same ranges); anything else it leaves to asn1tools."""
    compiled = _compiled(type_name, "DECODERS")
    if compiled is not None:
        try:
            return compiled(data)
        except Exception:  # noqa: BLE001 - Fallback, or anything: asn1tools has the last word
            pass
    return reference_decode_type(type_name, data)


def reference_decode_type(type_name: str, data: bytes) -> Any:
    """`decode_type` on asn1tools alone (the reference the compiled codec is held to)."""
    try:
        value = spec().decode(type_name, data)
        check = _checker(type_name)
        if check is not None:
            check(value)
        return value
    except Exception as exc:  # asn1tools raises many kinds; a receiver must see one
        raise DecodeError(type_name, _reason(exc), _decode_field(type_name, exc)) from exc


def _decode_field(type_name: str, exc: Exception) -> str:
    """The dotted path of the member a decoding failure is in, as far as it is known."""
    if isinstance(exc, ConstraintViolation):
        return type_name + "".join(reversed(exc.path))
    location = getattr(exc, "location_str", None)  # asn1tools' errors carry the member path
    return location if isinstance(location, str) and location else type_name


@functools.cache
def _compiled(type_name: str, table: str) -> Callable[[Any], Any] | None:
    """The compiled codec's decoder or encoder ("DECODERS", "ENCODERS") of `type_name`, None
    where it has none or is not in use. Public as `compiled_codec`."""
    module = fast.codec(SCHEMA_PATH)
    return None if module is None else getattr(module, table).get(type_name)


def compiled_codec(type_name: str) -> tuple[Callable[[bytes], Any], Callable[[Any], bytes]] | None:
    """The compiled (decoder, encoder) of `type_name`, None where there is none or the codec
    is not built. Either raises where it gives up (the compiled module's Fallback)."""
    decoder, encoder = _compiled(type_name, "DECODERS"), _compiled(type_name, "ENCODERS")
    return None if decoder is None or encoder is None else (decoder, encoder)


@functools.cache
def _checker(type_name: str) -> Checker | None:
    return build_checker(spec().types[type_name].type)


def encode_type(type_name: str, value: Any) -> bytes:
    """Encode one value of `type_name`; any failure becomes an EncodeError. The compiled
    encoder writes only values within their root ranges; anything else goes to asn1tools."""
    compiled = _compiled(type_name, "ENCODERS")
    if compiled is not None:
        try:
            result: bytes = compiled(value)
            return result
        except Exception:  # noqa: BLE001 - Fallback, or anything: asn1tools has the last word
            pass
    return reference_encode_type(type_name, value)


def reference_encode_type(type_name: str, value: Any) -> bytes:
    """`encode_type` on asn1tools alone (the reference the compiled codec is held to)."""
    try:
        return bytes(spec().encode(type_name, value, check_constraints=True))
    except Exception as exc:
        # asn1tools errors carry the member path (e.g. "SPAT.intersections.revision"): that is
        # the field to name.
        location = getattr(exc, "location_str", None)
        message = getattr(exc, "message", None)
        if isinstance(location, str) and location and isinstance(message, str):
            raise EncodeError(location, message) from exc
        raise EncodeError(type_name, _reason(exc)) from exc


def _reason(exc: Exception) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
