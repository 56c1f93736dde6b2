"""Errors of bad input in one style: one line naming the file, the key and what was expected.

Every command of the project reads user input at its edge (settings files, scenarios, plans,
campaigns, fault tables, command lines) and says what is wrong the same way:

- `validation_message`: pydantic's errors of one validation on one line, `key: what` each,
  a list's item named by its `id` or `name` (`requirements[R3-latency]`, not
  `requirements.1`), an unknown key with the closest known one ("did you mean"), the value
  that was refused;
- `did_you_mean`: the closest of the known names, for any name the user typed;
- `OneLineParser`: argparse with one-line errors, exit code 2 and a "did you mean" for a
  mistyped choice or subcommand (argparse prints its whole usage first).
"""

from __future__ import annotations

import argparse
import difflib
import re
from collections.abc import Iterable, Mapping, Sequence
from types import UnionType
from typing import Annotated, Any, NoReturn, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """`; did you mean 'x'?` for the known name closest to `name`, or "" if none is close."""
    close = difflib.get_close_matches(name, [str(k) for k in known], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models a field's type holds (itself, or inside Optional, a union, a tuple,
    a list or a dict's values)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    origin = get_origin(annotation)
    if origin is Annotated:
        return _models_in(get_args(annotation)[0])
    if origin in (Union, UnionType, tuple, list, dict, Sequence, Mapping):
        return [m for arg in get_args(annotation) for m in _models_in(arg)]
    return []


def _known_keys(model: type[BaseModel] | None, loc: Sequence[int | str]) -> list[str]:
    """The field names of the model that `loc` (the path to an unknown key) lies in."""
    models = [model] if model is not None else []
    for part in loc:
        if isinstance(part, int):
            continue
        nested = [
            m
            for owner in models
            if (f := owner.model_fields.get(part)) is not None
            for m in _models_in(f.annotation)
        ]
        models = nested or [m for m in models if part not in m.model_fields]
    return sorted({name for m in models for name in m.model_fields})


def _path(loc: Sequence[int | str], data: Any) -> str:
    """`a.b[ID].c`: a list index replaced by its item's `id` or `name` where the data has one
    (`a.b.0.c` where it has none)."""
    out = ""
    node = data
    for part in loc:
        if isinstance(part, int):
            item = node[part] if isinstance(node, list | tuple) and part < len(node) else None
            label = item.get("id", item.get("name")) if isinstance(item, dict) else None
            out += f"[{label}]" if isinstance(label, str) else f".{part}"
            node = item
        else:
            out += f".{part}" if out else str(part)
            node = node.get(part) if isinstance(node, dict) else None
    return out


def validation_message(
    err: ValidationError, data: Any = None, model: type[BaseModel] | None = None, at: str = ""
) -> str:
    """The errors of one validation on one line: `key: what` for each, `; ` between them.
    `data` (the raw input) names list items by their id; `model` (the validated model) gives
    an unknown key the closest known key; `at` is where the validated table sits in its file
    (`params`: keys read `params.x`)."""
    parts = []
    for e in err.errors():
        loc = [p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
        key = ".".join(filter(None, (at, _path(loc, data)))) or "(top level)"
        kind = e["type"]
        if kind == "extra_forbidden":
            name = str(loc[-1]) if loc else ""
            hint = did_you_mean(name, _known_keys(model, loc[:-1]))
            parts.append(f"{key}: unknown key{hint}")
        elif kind == "missing":
            parts.append(f"{key}: Field required")
        else:
            msg = e["msg"].removeprefix("Value error, ").removeprefix("Assertion failed, ")
            got = e.get("input")
            shown = (
                "" if kind == "value_error" or isinstance(got, dict | list) else f", got {got!r}"
            )
            parts.append(f"{key}: {msg}{shown}")
    return "; ".join(parts)


_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)$")
_UNRECOGNIZED = re.compile(r"unrecognized arguments: (.*)$")


def _option_strings(parser: argparse.ArgumentParser) -> list[str]:
    """Every option of `parser` and of its subcommands' parsers (the top parser reports an
    unknown option after a subcommand)."""
    found: list[str] = []
    for action in parser._actions:
        found += [o for o in action.option_strings if o.startswith("--")]
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found += _option_strings(sub)
    return sorted(set(found))


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser with the project's error style: `PROG: error: WHAT (see PROG
    --help)` on one line, exit code 2, and "did you mean" for a mistyped choice, subcommand
    or option.
    Its subparsers are of this class too (argparse makes them of the parent's)."""

    def error(self, message: str) -> NoReturn:
        match = _INVALID_CHOICE.search(message)
        if match:
            known = [c.strip().strip("'") for c in match.group(2).split(", ")]
            hint = did_you_mean(match.group(1), known)
            message = (
                f"{message[: match.start()]}invalid choice {match.group(1)!r}{hint} "
                f"(known: {', '.join(known)})"
            )
        unknown = _UNRECOGNIZED.search(message)
        if unknown:
            option = unknown.group(1).split()[0].split("=")[0]
            if option.startswith("--"):
                message += did_you_mean(option, _option_strings(self))
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
