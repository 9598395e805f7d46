"""docs/cli.md cannot drift from the code: its tables are generated and checked here."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from fuzzypdc.cli import docs
from fuzzypdc.study.config import DEFAULT_CONFIG

CLI_MD = Path(__file__).resolve().parents[1] / "docs" / "cli.md"


@pytest.fixture(scope="module")
def text() -> str:
    return CLI_MD.read_text(encoding="utf-8")


def test_cli_md_is_what_the_generator_writes(text):
    assert docs.render(text) == text, (
        "docs/cli.md differs from the code's argparse definitions or configuration keys; "
        "run `python -m fuzzypdc.cli.docs` and commit the result"
    )


def test_every_command_has_a_section_and_every_option_a_row(text):
    parsers = docs.command_parsers()
    assert set(parsers) >= {"run", "reference", "design", "compare", "sweep", "init"}
    for name, parser in parsers.items():
        assert f"## `fuzzypdc {name}`" in text, name
        block = re.search(
            rf"<!-- generated: options-{name} -->\n(.*?)<!-- end generated: options-{name} -->",
            text,
            re.S,
        )
        assert block, f"docs/cli.md has no options table for fuzzypdc {name}"
        for action in parser._actions:
            if "--help" in action.option_strings:
                continue
            for opt in action.option_strings:
                assert re.search(rf"`{re.escape(opt)}[ `]", block.group(1)), (
                    f"fuzzypdc {name} {opt} is missing from docs/cli.md"
                )


def test_every_config_key_has_a_row(text):
    block = text.split("<!-- generated: config -->")[1].split("<!-- end generated: config -->")[0]
    for table, values in DEFAULT_CONFIG.items():
        for key in values:
            assert f"| `[{table}]` | `{key}` |" in block, f"[{table}] {key} is not documented"
    assert "`[comparison]` | `scenarios`" in block and "`[type1]` | `input_bound`" in block


def test_design_is_documented_as_present(text):
    assert "not part of this build" not in text
    assert "| `--decay-rate DECAY_RATE` |" in text


def test_check_mode_fails_on_a_stale_file(text, tmp_path, capsys):
    stale = tmp_path / "cli.md"
    stale.write_text(text.replace("| `--json` | off |", "| `--json` | on |", 1), encoding="utf-8")
    assert docs.main(["--check", str(stale)]) == 1
    assert "out of date" in capsys.readouterr().err
    assert docs.main([str(stale)]) == 0  # rewrite
    assert stale.read_text(encoding="utf-8") == text
    assert docs.main(["--check", str(stale)]) == 0


def test_a_missing_block_or_section_is_named(text, tmp_path, capsys):
    broken = tmp_path / "cli.md"
    broken.write_text(
        re.sub(
            r"<!-- generated: options-design -->.*?<!-- end generated: options-design -->\n",
            "",
            text,
            flags=re.S,
        ).replace("## `fuzzypdc init`", "## init"),
        encoding="utf-8",
    )
    assert docs.main(["--check", str(broken)]) == 2
    err = capsys.readouterr().err
    assert "options-design" in err and "fuzzypdc init" in err and "Traceback" not in err


def test_an_undocumented_config_key_fails_the_generator(monkeypatch):
    monkeypatch.setitem(DEFAULT_CONFIG, "robot", {**DEFAULT_CONFIG["robot"], "mass": 1.0})
    with pytest.raises(docs.DocsError, match=r"undocumented: \[robot\] mass"):
        docs.config_table()


def test_a_new_option_changes_the_table():
    parser = argparse.ArgumentParser()
    parser.add_argument("--widgets", type=int, default=3, help="how many widgets [1]")
    parser.add_argument("--mode", choices=["x", "y"])
    parser.add_argument("--dry", action="store_true", help="do nothing")
    table = docs.options_table(parser).splitlines()
    assert table[2:] == [
        "| `--widgets WIDGETS` | `3` | how many widgets [1] |",
        "| `--mode {x,y}` | - | one of `x`, `y` |",
        "| `--dry` | off | do nothing |",
    ]
