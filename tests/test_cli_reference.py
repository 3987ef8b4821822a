"""The command line describes itself: every command has a description, every argument a help text, and the
command reference and the README's Commands section agree with the parser."""

from __future__ import annotations

import re
from pathlib import Path

from t4t_ar.cli.common import subcommands
from t4t_ar.cli.main import build_parser
from t4t_ar.cli.reference import commands_reference

ROOT = Path(__file__).resolve().parents[1]
PARSER = build_parser()
COMMANDS = {name: parser for name, parser, _summary in subcommands(PARSER)}


def readme_commands_section() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("\n## Commands")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def test_every_command_has_a_description_and_every_argument_a_help_text() -> None:
    assert {"run", "demo", "view", "export", "info", "palette check", "model export"} <= set(COMMANDS)
    for name, parser in COMMANDS.items():
        assert parser.description and parser.description.endswith("."), name
        unexplained = [action.dest for action in parser._actions
                       # a _SubParsersAction is described by its commands
                       if not action.help and action.__class__.__name__ != "_SubParsersAction"]
        assert unexplained == [], f"t4t-ar {name}: arguments without help: {unexplained}"


def test_the_command_reference_is_the_parser_s_own() -> None:
    written = (ROOT / "docs" / "commands.md").read_text()
    assert written == commands_reference(PARSER), ("docs/commands.md has drifted from the parser; write it anew: "
                                                  "python -m t4t_ar.cli.reference > docs/commands.md")
    for name, parser in COMMANDS.items():
        if not any(action.__class__.__name__ == "_SubParsersAction" for action in parser._actions):
            assert f"## t4t-ar {name}\n" in written
            assert all(flag in written for action in parser._actions for flag in action.option_strings)


def test_the_readme_names_every_command_and_only_options_that_exist() -> None:
    section = readme_commands_section()
    top_level = {name for name in COMMANDS if " " not in name}
    missing = sorted(name for name in top_level if not re.search(rf"t4t-ar {re.escape(name)}\b", section))
    assert missing == [], f"the README's Commands section leaves out: {missing}"
    for command, rest in re.findall(r"t4t-ar ((?:palette|model) \w+|\w+)([^`\n]*)", section):
        if command not in COMMANDS:
            continue
        known = {flag for action in COMMANDS[command]._actions for flag in action.option_strings}
        named = set(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", rest))
        assert named <= known, f"t4t-ar {command}: the README names options it lacks: {sorted(named - known)}"
    assert "docs/commands.md" in section
