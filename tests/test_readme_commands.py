"""Every command of the README's bash blocks runs as written, with small sizes.

Each command (a line of a ```bash block, ``&&`` parts apart) must match a rule of
:data:`RULES`, which says how to run it cheaply: ``dmg-gym`` commands run in this process
(``dmg_gym.cli.main``, from an empty folder as on a fresh clone) with their sizes made small
(``--episodes 1``...) and must exit 0 and write the files they name with ``-o``; scripts run
in this process as ``__main__``; ``pip install`` is checked against pyproject's extras and
the test command is collected with the same options. A README command without a rule fails
:func:`test_every_readme_command_has_a_rule`: add a rule when adding a command.
"""

from __future__ import annotations

import runpy
import shlex
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


@dataclass(frozen=True)
class Command:
    """One README command: its words and the variables assigned before it."""

    argv: tuple[str, ...]
    env: tuple[tuple[str, str], ...] = ()
    text: str = ""


def readme_commands(text: str) -> list[Command]:
    """The commands of the ```bash blocks of ``text`` (continuations joined, comments cut)."""
    out: list[Command] = []
    in_bash = False
    pending = ""
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("```"):
            in_bash = not in_bash and line[3:].strip() in ("bash", "sh", "shell", "console")
            continue
        if not in_bash or not line:
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        words = shlex.split(pending + line, comments=True)
        pending = ""
        part: list[str] = []
        for w in [*words, "&&"]:
            if w in ("&&", ";"):
                if part:
                    out.append(_command(part))
                part = []
            elif w in ("|", "||", ">", ">>", "<"):
                raise AssertionError(f"README command with {w!r} needs a rule: {line}")
            else:
                part.append(w)
    return out


def _command(words: list[str]) -> Command:
    env = []
    while words and "=" in words[0] and not words[0].startswith("-"):
        name, _, value = words.pop(0).partition("=")
        env.append((name, value))
    return Command(tuple(words), tuple(env), shlex.join(words))


def small(argv: tuple[str, ...], sizes: dict[str, Callable[[str], str]]) -> list[str]:
    """``argv`` with the values of the options in ``sizes`` replaced by small ones."""
    out = list(argv)
    for i, w in enumerate(out[:-1]):
        if w in sizes:
            out[i + 1] = sizes[w](out[i + 1])
    return out


def _first(value: str) -> str:
    return value.split(",")[0]


def _one(_: str) -> str:
    return "1"


@dataclass(frozen=True)
class Rule:
    """How to run the README commands that start with ``prefix``.

    Attributes:
        prefix: The command's first words.
        kind: ``cli`` (``dmg_gym.cli.main`` in this process), ``script`` (a Python file
            run as ``__main__``), ``pytest`` (collected in a subprocess) or ``pip``
            (the extras checked).
        sizes: Options whose values are made small.
        extra: Options appended.
        sim: The command simulates (the test case carries the ``sim`` marker).
    """

    prefix: tuple[str, ...]
    kind: str
    sizes: dict[str, Callable[[str], str]] = field(default_factory=dict)
    extra: tuple[str, ...] = ()
    sim: bool = False


#: The rules, first match wins.
RULES = (
    Rule(("pip", "install"), "pip"),
    Rule(("python", "-m", "pytest"), "pytest"),
    # the simulation of the demo runs in tests/dmg_gym/cli/test_cli_build.py::test_demo
    Rule(("dmg-gym", "demo"), "cli", extra=("--no-sim",)),
    Rule(("dmg-gym", "build"), "cli"),
    Rule(("dmg-gym", "show"), "cli"),
    Rule(("dmg-gym", "plan"), "cli"),
    Rule(("dmg-gym", "objects"), "cli"),
    Rule(
        ("dmg-gym", "rollouts"),
        "cli",
        sizes={"--episodes": _one, "--workers": _one},
        extra=("--no-progress",),
        sim=True,
    ),
    Rule(
        ("python", "bench/bench_expert.py"),
        "script",
        sizes={"--objects": _first, "--episodes": _one, "--workers": _one},
        sim=True,
    ),
)


def rule_of(cmd: Command) -> Rule | None:
    """The first rule whose prefix starts ``cmd``, else ``None``."""
    for rule in RULES:
        if cmd.argv[: len(rule.prefix)] == rule.prefix:
            return rule
    return None


COMMANDS = readme_commands(README.read_text(encoding="utf-8"))


def _cases() -> list[object]:
    cases: list[object] = []
    for cmd in COMMANDS:
        rule = rule_of(cmd)
        marks = [pytest.mark.sim] if rule is not None and rule.sim else []
        cases.append(pytest.param(cmd, rule, marks=marks, id=cmd.text))
    return cases


def test_the_readme_has_commands_and_the_parser_reads_them() -> None:
    assert any(c.argv[:1] == ("dmg-gym",) for c in COMMANDS)
    got = readme_commands(
        "```bash\nA=1 x --n 2 \\\n  --m 'a b'  # note\npip install . && y\n```\n```python\nz\n```\n"
    )
    assert got == [
        Command(("x", "--n", "2", "--m", "a b"), (("A", "1"),), "x --n 2 --m 'a b'"),
        Command(("pip", "install", "."), (), "pip install ."),
        Command(("y",), (), "y"),
    ]
    assert small(("r", "--episodes", "20", "--objects", "a,b"), {"--episodes": _one}) == [
        "r",
        "--episodes",
        "1",
        "--objects",
        "a,b",
    ]


def test_every_readme_command_has_a_rule() -> None:
    missing = [c.text for c in COMMANDS if rule_of(c) is None]
    assert not missing, f"README commands without a rule in {__file__}: {missing}"


def _mesh_files(argv: list[str], folder: Path) -> None:
    """Make the mesh files a command names but a fresh clone lacks (the box, in mm)."""
    from planners.mesh.objects import load_builtin

    for w in argv:
        if Path(w).suffix.lower() in (".stl", ".obj", ".ply") and not (folder / w).exists():
            mesh = load_builtin("box").copy()
            mesh.apply_scale(1000.0)  # the README's own scans are in mm
            mesh.export(str(folder / w))


def _outputs(argv: list[str]) -> list[str]:
    return [argv[i + 1] for i, w in enumerate(argv[:-1]) if w in ("-o", "--output")]


def _check_pip(argv: tuple[str, ...]) -> None:
    import tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for w in argv[2:]:
        if w.startswith("-"):
            continue
        path, _, names = w.partition("[")
        assert (ROOT / path / "pyproject.toml").is_file(), w
        for name in names.rstrip("]").split(","):
            assert not name or name in extras, f"{w}: no extra {name!r} in pyproject.toml"


@pytest.mark.parametrize(("cmd", "rule"), _cases())
def test_readme_command_runs(
    cmd: Command,
    rule: Rule | None,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert rule is not None, f"no rule for the README command {cmd.text!r}"
    for name, value in cmd.env:
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    argv = [*small(cmd.argv, rule.sizes), *rule.extra]
    if rule.kind == "pip":
        _check_pip(cmd.argv)
        return
    if rule.kind == "pytest":  # this suite is the command: check its options and selection
        opts = [w for w in argv[3:] if not (ROOT / w).exists()]
        done = subprocess.run(
            [sys.executable, "-m", "pytest", *opts, "--collect-only", "-q", __file__],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        return
    if rule.kind == "script":
        monkeypatch.setattr(sys, "argv", argv[1:])
        monkeypatch.chdir(ROOT)
        try:
            runpy.run_path(str(ROOT / argv[1]), run_name="__main__")
        except SystemExit as exc:
            assert exc.code in (0, None), f"{cmd.text}: exit {exc.code}"
        assert capsys.readouterr().out.strip()
        return
    from dmg_gym.cli import main

    monkeypatch.chdir(tmp_path)  # an empty folder, as on a fresh clone
    _mesh_files(argv, tmp_path)
    code = main(argv[1:])
    out, err = capsys.readouterr()
    assert code == 0, f"{shlex.join(argv)}: exit {code}\n{err}"
    assert out.strip()
    for path in _outputs(argv):
        assert (tmp_path / path).is_file(), f"{shlex.join(argv)} did not write {path}"
