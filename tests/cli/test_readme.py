"""The README tour lists every command and links every page of docs/; examples in the README
and docs/ use only the current option names."""

import re
from pathlib import Path

import click

from fricq.cli import COMMANDS, cli

ROOT = Path(__file__).parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")

# an option that was renamed, with the commands it was renamed on (None: on every command)
RETIRED = {"--workers": None, "--compare": None, "--i-max": None, "--out": {"batch"},
           "--log": {"run", "compensate"}, "--plot": {"trend"}}


def test_the_first_two_commands_stay():
    block = README.split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert block[0] == ('pip install -e ".[all]" && fricq identify '
                        "fixtures/limit_cycle/seed_rig_40s.csv.gz "
                        "--rig fixtures/limit_cycle/rig.toml")
    assert block[1] == "pytest -q"


def test_the_tour_lists_every_command_and_subcommand():
    tour = README.split("## A short tour", 1)[1].split("### One vocabulary", 1)[0]
    ctx = click.Context(cli)
    for name in COMMANDS:
        cmd = cli.get_command(ctx, name)
        subs = cmd.list_commands(ctx) if isinstance(cmd, click.Group) else [""]
        for sub in subs:
            assert f"`fricq {name} {sub}".rstrip() in tour, (name, sub)


def test_the_readme_links_every_page_of_docs():
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f"(docs/{page.name})" in README, page.name


def _examples(text: str) -> list[str]:
    """Command lines in code: fenced lines and inline code that start with ``fricq``."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("fricq ")]
    lines += re.findall(r"`(fricq [^`]+)`", text)
    return lines


def test_examples_use_only_the_current_names():
    pages = {p.name: p.read_text(encoding="utf-8") for p in (ROOT / "docs").glob("*.md")}
    pages["README.md"] = README.split("| old | new |", 1)[0]  # the rename table aside
    for page, text in pages.items():
        for line in _examples(text):
            words = line.split()
            command = words[1] if len(words) > 1 else ""
            for old, where in RETIRED.items():
                assert not (old in words and (where is None or command in where)), (
                    f"{page}: {line!r} uses {old}")
