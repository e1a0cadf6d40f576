"""The ``dmg-gym`` command line: one subcommand per module of this package."""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

from planners.errors import DmgError

#: Subcommand modules; each defines ``register(subparsers)`` that adds its parser and sets
#: ``func(args) -> int`` as the parser default.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "dmg_gym.cli.build",
    "dmg_gym.cli.show",
    "dmg_gym.cli.demo",
    "dmg_gym.cli.plan",
    "dmg_gym.cli.train",
    "dmg_gym.cli.push_demos",
    "dmg_gym.cli.evaluate_push",
    "dmg_gym.cli.rollouts",
    "dmg_gym.cli.objects",
)


#: The distribution name of this project (``pip show dmg-gym``).
DISTRIBUTION = "dmg-gym"


def package_version() -> str:
    """The installed distribution's version, else the ``version`` of ``pyproject.toml``.

    The fallback serves a source tree run without installing (``PYTHONPATH=.``).
    """
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    try:
        text = pyproject.read_text(encoding="utf-8")
    except OSError:
        return "unknown"
    found = re.search(r'^version\s*=\s*"([^"]+)"', text, flags=re.MULTILINE)
    return found.group(1) if found else "unknown"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one ``error:`` line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The full ``dmg-gym`` argument parser."""
    parser = _Parser(
        prog="dmg-gym",
        description="Dexterous Manipulation Graphs for the dual-arm YuMi in MuJoCo.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dmg-gym`` console script.

    Returns:
        The exit code: 0 on success, 2 on invalid input (one ``error:`` line on stderr).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except DmgError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
