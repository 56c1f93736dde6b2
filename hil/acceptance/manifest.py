"""The manifest of an acceptance folder, `manifest.sha256`, and its check.

The manifest holds the SHA-256 of every regular file of the folder (the evidence, the report
files and the run locks, which hold the pid of the run that held them), sorted, in
`sha256sum -c` format: all of the folder but the manifest itself and its signature files
(`hil.acceptance.signing`). `sha256sum -c` only recomputes what the manifest lists, so a file
added after the run passes it; `check_folder` also walks the folder and names every entry the
manifest does not list, so evidence can neither change, go nor grow without it showing.

Names are written as coreutils writes them: a name holding a backslash, a newline or a
carriage return is escaped (`\\\\`, `\\n`, `\\r`) and its line starts with a backslash.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

MANIFEST = "manifest.sha256"
SIGNATURE = MANIFEST + ".sig"
PUBLIC_KEY = MANIFEST + ".pub"
NOT_COVERED = frozenset({MANIFEST, SIGNATURE, PUBLIC_KEY})
"""The folder's top-level files the manifest does not list: itself and its signature's."""

_LINE = re.compile(r"(\\?)([0-9a-f]{64}) [ *](.+)")
_ESCAPES = {"\\": "\\\\", "\n": "\\n", "\r": "\\r"}
_UNESCAPE = re.compile(r"\\(.)")


class EvidenceFolderError(ValueError):
    """The folder to check is not an acceptance folder (absent, not a folder, no manifest)."""


def file_sha256(path: Path) -> str:
    with path.open("rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _entries(folder: Path) -> tuple[list[str], list[str]]:
    """The folder's regular files and its other entries that are not folders (symbolic
    links, which are never followed, fifos, sockets), by relative POSIX path, the manifest's
    own files left out."""
    files, others = [], []
    for root, dirs, names in os.walk(folder):
        base = Path(root)
        for name in [*dirs, *names]:
            path = base / name
            rel = path.relative_to(folder).as_posix()
            if rel in NOT_COVERED:
                continue
            mode = path.lstat().st_mode
            if stat.S_ISREG(mode):
                files.append(rel)
            elif not stat.S_ISDIR(mode):
                others.append(rel)
    return sorted(files), sorted(others)


def shown(rel: str) -> str:
    """`rel` as the manifest writes it: one line whatever it holds."""
    return "".join(_ESCAPES.get(c, c) for c in rel)


def _line(digest: str, rel: str) -> str:
    escaped = shown(rel)
    mark = "\\" if escaped != rel else ""
    return f"{mark}{digest}  {escaped}"


def write_manifest(out_dir: Path) -> str:
    """Write `manifest.sha256` of every regular file under `out_dir` (`NOT_COVERED` aside);
    returns the manifest's own SHA-256. Another kind of entry (a symbolic link) is no
    evidence this project writes: it is left out, and `check_folder` names it."""
    files, _others = _entries(out_dir)
    text = "".join(_line(file_sha256(out_dir / rel), rel) + "\n" for rel in files)
    (out_dir / MANIFEST).write_text(text, encoding="utf-8")
    return hashlib.sha256(text.encode()).hexdigest()


def _unescaped(match: re.Match[str]) -> str:
    return {"n": "\n", "r": "\r"}.get(match[1], match[1])


def _parse(text: str) -> tuple[dict[str, str], list[str]]:
    """The manifest's entries (relative path: SHA-256) and a problem for each line that is
    not one, names a path outside the folder, or repeats a path."""
    listed: dict[str, str] = {}
    problems = []
    for number, line in enumerate(text.splitlines(), 1):
        match = _LINE.fullmatch(line)
        if match is None:
            problems.append(f"manifest line {number}: not '<sha256>  <file>'")
            continue
        escaped, digest, name = match.groups()
        rel = _UNESCAPE.sub(_unescaped, name) if escaped else name
        parts = PurePosixPath(rel).parts
        if rel.startswith("/") or ".." in parts or rel != PurePosixPath(*parts).as_posix():
            problems.append(
                f"manifest line {number}: not a plain path inside the folder: {shown(rel)}"
            )
        elif rel in listed:
            problems.append(f"manifest line {number}: {shown(rel)} listed twice")
        else:
            listed[rel] = digest
    return listed, problems


@dataclass
class FolderCheck:
    """What `check_folder` found: one line per problem (none: every file matches)."""

    files: int
    manifest_sha256: str
    problems: list[str] = field(default_factory=list)


def check_folder(folder: Path) -> FolderCheck:
    """Compare `folder` with its manifest: every listed file present, a regular file and
    unchanged, and no file, link or other entry the manifest does not list.
    EvidenceFolderError if `folder` is no acceptance folder."""
    if not folder.is_dir():
        raise EvidenceFolderError(f"{folder}: {'not a' if folder.exists() else 'no such'} folder")
    manifest = folder / MANIFEST
    if not manifest.is_file():
        raise EvidenceFolderError(
            f"{folder}: no {MANIFEST} (not an acceptance folder, or its run did not finish)"
        )
    data = manifest.read_bytes()
    check = FolderCheck(0, hashlib.sha256(data).hexdigest())
    try:
        listed, check.problems = _parse(data.decode("utf-8"))
    except UnicodeDecodeError:
        check.problems.append(f"{MANIFEST}: not UTF-8 text")
        return check
    check.files = len(listed)
    files, others = _entries(folder)
    present = set(files)
    by_path = []
    for rel, digest in listed.items():
        path = folder / rel
        if rel in present:
            if file_sha256(path) != digest:
                by_path.append((rel, f"changed: {shown(rel)}"))
        elif rel in others:
            by_path.append((rel, f"not a regular file: {shown(rel)}"))
        else:
            by_path.append((rel, f"missing: {shown(rel)}"))
    by_path += [
        (rel, f"not in the manifest: {shown(rel)}")
        for rel in [*files, *others]
        if rel not in listed
    ]
    check.problems += [line for _rel, line in sorted(by_path)]
    return check
