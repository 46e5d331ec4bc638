"""The import rules between the rooms hold in the installed package (import-linter contracts
in pyproject.toml), and the package installs under one namespace, amb_cosim."""

import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def test_import_contracts_hold(tmp_path):
    exe = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run(
        [str(exe), "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "8 kept, 0 broken" in r.stdout, r.stdout


def test_a_forbidden_import_is_caught(tmp_path):
    """The contracts can fail: a copy of the engine rule aimed at a module that does import the
    components (the AMB layer) is reported broken."""
    text = (ROOT / "pyproject.toml").read_text()
    rule = text[text.index("[tool.importlinter]") :]
    rule = rule.replace(
        'source_modules = ["amb_cosim.orchestrator.engine"]', 'source_modules = ["amb_cosim.orchestrator.amb"]'
    )
    cfg = tmp_path / "contracts.toml"
    cfg.write_text(rule)
    exe = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run(
        [str(exe), "--config", str(cfg), "--no-cache"], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert r.returncode != 0 and "BROKEN" in r.stdout, r.stdout


def test_a_mis_aimed_engine_layer_is_caught(tmp_path):
    """The engine's sub-room layers can fail too: with stepping put below the errors module (which
    it imports), the contract of the engine's rooms is reported broken, and only that one."""
    text = (ROOT / "pyproject.toml").read_text()
    rule = text[text.index("[tool.importlinter]") :]
    step, errors = '"amb_cosim.orchestrator.engine.step",', '"amb_cosim.orchestrator.engine.errors",'
    assert step in rule and errors in rule
    rule = rule.replace(step, "@STEP@").replace(errors, step).replace("@STEP@", errors)
    cfg = tmp_path / "contracts.toml"
    cfg.write_text(rule)
    exe = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run(
        [str(exe), "--config", str(cfg), "--no-cache"], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert r.returncode != 0 and "7 kept, 1 broken" in r.stdout, r.stdout
    assert "inside the engine" in r.stdout.split("Broken contracts")[1], r.stdout


def test_installed_under_one_namespace():
    import amb_cosim.orchestrator.engine as engine

    f = Path(engine.__file__).resolve()
    site = f.parents[2]
    assert site.name == "amb_cosim" and site.parent.name == "site-packages", f
    assert str(ROOT) not in sys.path and not f.is_relative_to(ROOT / "orchestrator")
    for name in ("models", "components", "fmus", "orchestrator"):
        assert not (site.parent / name).exists(), f"top-level {name} installed"
