"""The documentation: its reference pages are those the code generates (every command, flag and
file-format key documented), and the README's two commands are where CI finds them."""

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def test_the_reference_pages_are_current():
    """Regenerating the reference (commands, file formats, JSON Schemas, FMU variables) changes nothing."""
    r = subprocess.run(
        [sys.executable, str(DOCS / "generate_reference.py"), "--check"], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr


def test_every_command_and_flag_is_in_the_command_reference():
    from amb_cosim.orchestrator.cli.main import parser, subcommands

    page = (DOCS / "reference" / "cli.md").read_text()
    for name, sub in subcommands(parser()).items():
        section = page.split(f"\n## {name}\n", 1)[1].split("\n## ", 1)[0]
        for a in sub._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            for flag in a.option_strings or [a.metavar or a.dest]:
                assert f"`{flag}" in section, (name, flag)


@pytest.mark.parametrize("stem", ["run-file", "sweep-file", "machine-file", "shaft-file"])
def test_every_key_of_every_file_format_is_in_its_page(stem):
    from amb_cosim.models.machine_schema import MachineDoc
    from amb_cosim.orchestrator.amb.analysis.shaft_schema import ShaftDoc
    from amb_cosim.orchestrator.engine.config.runfile_schema import RunDoc
    from amb_cosim.orchestrator.sweeps.spec import SweepDoc

    model = {"run-file": RunDoc, "sweep-file": SweepDoc, "machine-file": MachineDoc, "shaft-file": ShaftDoc}[stem]
    page = (DOCS / "reference" / f"{stem}-keys.md").read_text()
    schema = model.model_json_schema(by_alias=True)
    tables = [schema, *schema.get("$defs", {}).values()]
    keys = [k for t in tables for k in t.get("properties", {})]
    assert len(keys) > 10
    for k in keys:
        assert f"| `{k}` |" in page, k
    for t in tables:  # every key has its meaning
        for k, p in t.get("properties", {}).items():
            assert p.get("description") or k == "kind", (stem, k)


def test_the_readme_fits_on_a_screen_and_a_half_and_holds_the_two_commands():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, re.S)
    install, tests = blocks[:2]
    assert "pip install . " in install and "amb-cosim run models/lantto/hammer.toml" in install
    assert 'pip install ".[test]"' in tests and tests.endswith("pytest")
