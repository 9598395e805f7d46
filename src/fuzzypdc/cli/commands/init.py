"""``fuzzypdc init``: write a commented example study configuration."""

from __future__ import annotations

from fuzzypdc.cli._boundary import guarded

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    p = subparsers.add_parser("init", help="write a commented example study.toml")
    p.add_argument("file", nargs="?", default="study.toml", help="where to write [study.toml]")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(run=run)
    return p


@guarded("init")
def run(args) -> int:
    from fuzzypdc.io import atomic_write_text, check_output_path
    from fuzzypdc.study.config import EXAMPLE_CONFIG

    path = check_output_path(args.file, option="FILE", kind="file", force=args.force)
    atomic_write_text(path, EXAMPLE_CONFIG)
    print(f"wrote {path}; run it with `fuzzypdc run --config {path}`")
    return 0
