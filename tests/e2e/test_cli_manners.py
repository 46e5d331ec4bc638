"""The command line's manners: ``--version``, a close match for a mistyped command, shell
completion scripts, and one clear line where a machine lacks what a command needs."""

import subprocess
from importlib.metadata import version

import pytest

from amb_cosim.models import SHIPPED

from conftest import cli


def test_version_is_the_installed_one():
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"amb-cosim {version('amb-cosim')}", r


@pytest.mark.parametrize(
    "typed,needle",
    [("rn", "did you mean run?"), ("analyse", "did you mean analyze?"), ("frobnicate", "the commands are build, ")],
)
def test_an_unknown_command_gets_a_suggestion(typed, needle):
    r = cli(typed, "x")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    (line,) = r.stderr.splitlines()
    assert f"unknown command '{typed}'" in line and needle in line, line


@pytest.mark.parametrize("shell", ["bash", "zsh"])
def test_completion_scripts_cover_every_command(shell):
    from amb_cosim.orchestrator.cli.main import parser, subcommands

    r = cli("--print-completion", shell)
    assert r.returncode == 0, r.stderr
    for name in subcommands(parser()):
        assert name in r.stdout, name
    if shell == "bash":  # the script is valid bash
        subprocess.run(["bash", "-n"], input=r.stdout, text=True, check=True)


def test_design_on_a_machine_without_a_design_table():
    r = cli("design", "--machine", str(SHIPPED))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    (line,) = r.stderr.splitlines()
    assert "has no [design] table" in line and "machine.toml" in line, line
