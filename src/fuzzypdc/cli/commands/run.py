"""``fuzzypdc run``: the default study (or a user's, with ``--config``) into a report folder."""

from __future__ import annotations

import json

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    p = subparsers.add_parser(
        "run",
        help="run the study and write the report folder",
        description="Run the study (default: the paper's path (a), every controller, every "
        "figure) and write results.json, report.html, summary.md, CSV tables and figures.",
    )
    p.add_argument("--config", help="study configuration (TOML); see `fuzzypdc init`")
    p.add_argument("--out", default="fuzzypdc-report", help="report folder [fuzzypdc-report]")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an existing report folder (only once the new one is complete)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print results.json to stdout")
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    from fuzzypdc.io import to_jsonable
    from fuzzypdc.report.study import run_study
    from fuzzypdc.study.config import load_config

    config = load_config(args.config)
    results = run_study(config, args.out, force=args.force, quiet=args.quiet or args.json)
    if args.json:
        print(json.dumps(to_jsonable(results), indent=2))
    elif not args.quiet:
        print(f"report written to {args.out}/report.html")
    return 0
