"""The command reference (docs/commands.md), written from the parser itself so that it cannot drift from it.

`python -m t4t_ar.cli.reference > docs/commands.md` writes it anew; a test fails when the file differs.
"""

from __future__ import annotations

import argparse

from t4t_ar.cli.common import subcommands
from t4t_ar.cli.main import build_parser

HEADER = """# Commands

Every command of `t4t-ar`, its arguments and options, as `t4t-ar COMMAND --help` gives them. This page is
written from the parser (`python -m t4t_ar.cli.reference > docs/commands.md`), and a test fails when it drifts.
A mistake on the command line gets one line naming what is wrong and exit status 2.
"""


def argument_name(action: argparse.Action) -> str:
    """How an argument is written: `SOURCE`, `-o, --output OUTPUT`, `--display {own,video}` or `--json`."""
    if not action.option_strings:
        return str(action.metavar or action.dest)
    takes_value = action.nargs != 0
    if not takes_value:
        return ", ".join(action.option_strings)
    value = action.metavar or ("{" + ",".join(map(str, action.choices)) + "}" if action.choices else
                               action.dest.upper())
    return f"{', '.join(action.option_strings)} {value}"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def command_section(name: str, parser: argparse.ArgumentParser) -> str:
    """One command's heading, description, usage and table of arguments."""
    arguments = [action for action in parser._actions  # argparse's own list of a parser's arguments
                 if not isinstance(action, (argparse._HelpAction, argparse._SubParsersAction))]
    positionals = " ".join(argument_name(action) for action in arguments if not action.option_strings)
    has_options = any(action.option_strings for action in arguments)
    usage = " ".join(part for part in (f"t4t-ar {name}", "[options]" if has_options else "", positionals) if part)
    lines = [f"## t4t-ar {name}", "", parser.description or "", "", f"`{usage}`", ""]
    if arguments:
        lines += ["| argument | meaning |", "|---|---|"]
        lines += [f"| `{_cell(argument_name(action))}` | {_cell(action.help or '')} |" for action in arguments]
        lines.append("")
    return "\n".join(lines)


def commands_reference(parser: argparse.ArgumentParser | None = None) -> str:
    """The whole reference in Markdown: every command that does something (groups list their commands)."""
    parser = parser or build_parser()
    sections = [command_section(name, subparser) for name, subparser, _summary in subcommands(parser)
                if not any(isinstance(action, argparse._SubParsersAction) for action in subparser._actions)]
    return HEADER + "\n" + "\n".join(sections)


if __name__ == "__main__":
    print(commands_reference(), end="")
