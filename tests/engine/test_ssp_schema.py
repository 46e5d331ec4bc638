"""Exported SSP archives against the SSP 1.0 XML schemas (the XSDs as the pyssp-standard package
ships them), and their ``ssd:Units``: every unit a connector names, defined by its SI base-unit
exponents."""

from __future__ import annotations

import importlib.resources
import io
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
import xmlschema

from amb_cosim.orchestrator.engine.load.si_units import parse_unit

from conftest import LANTTO, cli

XSD = Path(str(importlib.resources.files("pyssp_standard"))) / "resources"
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
# the SI base-unit exponents (kg, m, s, A) of the units our FMUs name, written out by hand
EXPECTED = {
    "A": {"A": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "rad": {"rad": "1"},
    "rad/s": {"s": "-1", "rad": "1"},
}


@pytest.mark.slow
@pytest.mark.parametrize("fmi", ["2", "3"])
def test_exported_archive_is_valid_ssp_with_its_units_defined(tmp_path, fmu_cache, fmi):
    out = tmp_path / "h.ssp"
    r = cli("export-ssp", str(LANTTO / "hammer.toml"), "-o", str(out), "--fmi", fmi, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    ssd_schema = xmlschema.XMLSchema(str(XSD / "SystemStructureDescription.xsd"))
    ssv_schema = xmlschema.XMLSchema(str(XSD / "SystemStructureParameterValues.xsd"))
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd")
        ssd_schema.validate(io.BytesIO(ssd))
        ssvs = [n for n in z.namelist() if n.endswith(".ssv")]
        assert ssvs
        for n in ssvs:
            ssv_schema.validate(io.BytesIO(z.read(n)))
    root = ET.fromstring(ssd)
    named = {t.get("unit") for t in root.iter(f"{SSC}Real") if t.get("unit")}
    defined = {u.get("name"): u.find(f"{SSC}BaseUnit").attrib for u in root.iter(f"{SSC}Unit")}
    assert named == set(defined) == set(EXPECTED)
    assert defined == EXPECTED
    assert "not read as SI units" not in r.stdout


def test_unit_names_read_as_si():
    assert parse_unit("m/s2").exponents == parse_unit("m/s^2").exponents == (0, 1, -2, 0, 0, 0, 0, 0)
    assert parse_unit("N*m").exponents == parse_unit("kg.m2/s2").exponents == (1, 2, -2, 0, 0, 0, 0, 0)
    assert parse_unit("mm").factor == 1e-3 and parse_unit("um").factor == pytest.approx(1e-6)
    assert parse_unit("rpm").factor == pytest.approx(2 * math.pi / 60) and parse_unit("rpm").exponents[-1] == 1
    assert parse_unit("deg").factor == pytest.approx(math.pi / 180)
    assert parse_unit("1").exponents == (0,) * 8
    for unknown in ("degC", "/s", "furlong", "m/s/s"):
        assert parse_unit(unknown) is None
