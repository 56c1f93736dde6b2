"""`rlrws-hil accept`: an acceptance plan run against a warner, its tamper-evident report, and
the check of a report's folder (`--verify DIR`)."""

from __future__ import annotations

import argparse
import contextlib
import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import CliError, add_dut_arguments, dut_kwargs, parse_out_dir, warm_runs
from hil.suite.matrix import RunFn
from hil.suite.progress import step_progress
from hil.writeup.run_folder import say_unfinished, unfinished_runs
from rlrws.core.registry import warner_names

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands


def add_parser(sub: Subcommands) -> None:
    accept = sub.add_parser(
        "accept",
        help="run an acceptance plan and write a tamper-evident report, or check one",
        description="Run every requirement of PLAN against a warner and write report.html, "
        "report.json, junit.xml and manifest.sha256 into a new or empty --out folder "
        "(docs/acceptance.md). Exit 0 only if every requirement passes. With --verify DIR: "
        "check a report's folder against its manifest (and signature); exit 0 if every file "
        "matches, 1 naming each file changed, missing or not in the manifest, 2 if DIR is "
        "no report's folder.",
    )
    accept.add_argument(
        "plan", metavar="PLAN", nargs="?", help="a built-in plan (paper, pre-field) or a file"
    )
    accept.add_argument("--warner", choices=warner_names(), help="default: each scenario's")
    add_dut_arguments(accept)
    accept.add_argument("--out", type=parse_out_dir, help="output folder (new or empty)")
    accept.add_argument(
        "--force", action="store_true", help="clear --out of everything it holds first"
    )
    accept.add_argument(
        "--sign",
        type=Path,
        metavar="KEY",
        help="sign the manifest with this Ed25519 or ECDSA P-256 private key (PEM): "
        "manifest.sha256.sig and the public key manifest.sha256.pub beside it",
    )
    accept.add_argument(
        "--verify",
        type=Path,
        metavar="DIR",
        help="check the report folder DIR instead of running a plan",
    )
    accept.add_argument(
        "--key",
        type=Path,
        metavar="PUB",
        help="with --verify: require a signature by this public key (PEM)",
    )
    accept.set_defaults(handler=handle)


def handle(args: argparse.Namespace, run_fn: RunFn | None, console: Console) -> int:
    if args.verify is not None:
        return verify(args, console)
    from hil.acceptance.plan import PlanError
    from hil.acceptance.report import requirement_verdict
    from hil.acceptance.runs import run_plan
    from hil.acceptance.signing import fingerprint, load_private_key

    if args.plan is None or args.out is None:
        raise CliError("accept needs a PLAN and --out DIR (or --verify DIR)", 2)
    if args.key is not None:
        raise CliError("--key goes with --verify (--sign KEY signs a run's manifest)", 2)
    dut = dut_kwargs(args)
    _say_unfinished(console, args.out, force=args.force)
    try:
        key = load_private_key(args.sign) if args.sign is not None else None
        with contextlib.ExitStack() as stack:
            if run_fn is None:  # the plan's runs start warm (hil.campaign.warm_runs)
                run_fn = stack.enter_context(warm_runs())
            progress = stack.enter_context(step_progress(console, "runs"))
            body = run_plan(
                args.plan,
                args.out,
                warner=args.warner,
                warner_cmd=dut.get("warner_cmd"),
                dut_timeout_s=dut.get("dut_timeout_s"),
                run_fn=run_fn,
                force=args.force,
                signing_key=key,
                progress=progress,
            )
    except (PlanError, ValueError) as exc:
        raise CliError(str(exc), 2) from None
    for req in body["requirements"]:
        verdict = requirement_verdict(req)  # ERROR: evidence that did not run to the end
        style = {"PASS": "green", "FAIL": "red", "ERROR": "yellow"}[verdict]
        console.print(f"[{style}]{verdict}[/] {req['id']}: {req['text']}")
    verdict = "[green]accepted[/]" if body["passed"] else "[red]not accepted[/]"
    manifest = args.out / "manifest.sha256"
    digest = hashlib.sha256(manifest.read_bytes()).hexdigest()
    console.print(f"{verdict}: report in {args.out / 'report.html'}")
    console.print(f"sha256 of {manifest}: {digest} (keep it apart from the folder)")
    if key is not None:
        console.print(f"signed by the key with SHA-256 {fingerprint(key.public_key())}")
    return 0 if body["passed"] else 1


def _say_unfinished(console: Console, out: Path, *, force: bool) -> None:
    """Say of each unfinished run in `out` (a run folder a killed rig left without `run.json`;
    `out` itself is accept's, locked like a run's) that it is no evidence: cleared with the
    folder (`force`) or the folder refused."""
    action = (
        "cleared with the folder (--force)"
        if force
        else "no evidence; the folder is refused (--force clears it)"
    )
    say_unfinished(console, [f for f in unfinished_runs(out) if f != out], lambda _f: action)


def verify(args: argparse.Namespace, console: Console) -> int:
    """`--verify DIR`: one line per problem and exit 1, or a line saying all match and 0."""
    from hil.acceptance.manifest import EvidenceFolderError, check_folder
    from hil.acceptance.signing import SigningError, check_signature, load_public_key

    given = [
        name
        for name, value in (
            ("PLAN", args.plan),
            ("--out", args.out),
            ("--sign", args.sign),
            ("--warner", args.warner),
            ("--warner-cmd", args.warner_cmd),
        )
        if value is not None
    ]
    given += ["--force"] if args.force else []
    if given:
        raise CliError(f"--verify DIR checks a report folder; it takes no {', '.join(given)}", 2)
    try:
        key = load_public_key(args.key) if args.key is not None else None
        found = check_folder(args.verify)
    except (EvidenceFolderError, SigningError) as exc:
        raise CliError(str(exc), 2) from None
    signed = check_signature(args.verify, key)
    problems = found.problems + signed.problems
    for line in problems:
        console.print(line, markup=False, highlight=False, soft_wrap=True)
    if problems:
        return 1
    console.print(
        f"{args.verify}: all {found.files} files match manifest.sha256 (its SHA-256 "
        f"{found.manifest_sha256}), nothing else in the folder; {signed.said}",
        markup=False,
        highlight=False,
        soft_wrap=True,
    )
    return 0
