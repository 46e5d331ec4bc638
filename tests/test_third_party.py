"""Third-party FMUs (Modelica Reference FMUs, FMI 2.0) in our orchestrator."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import LANTTO, simulate
from reference_fmus import reference_fmus

SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}"><ssd:Elements>
"""


@pytest.fixture(scope="module")
def refs():
    return reference_fmus()


def test_dahlquist_matches_fmpy(tmp_path, refs, fmu_dir):
    fmu = refs["Dahlquist_2.0"]
    (tmp_path / "d.ssd").write_text(SSD_HEAD.format(name="d") + f"""
    <ssd:Component name="dahlquist" source="{fmu.as_posix()}"/>
  </ssd:Elements></ssd:System></ssd:SystemStructureDescription>""")
    (tmp_path / "d.toml").write_text('system = "d.ssd"\nstop_time = 1.0\nstep = 0.01\n')
    res, rec = simulate(tmp_path / "d.toml", fmu_dir)
    assert res.status == "ok"
    ref = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, output_interval=0.01, output=["x"])
    np.testing.assert_allclose(rec.t, ref["time"])
    np.testing.assert_allclose(rec["dahlquist"]["x"], ref["x"], rtol=1e-12)
    assert rec["dahlquist"]["x"][-1] < rec["dahlquist"]["x"][0]          # it decays (x' = -k x)


def test_feedthrough_in_the_loop_leaves_the_hammer_unchanged(tmp_path, refs, fmu_dir):
    """Four Reference Feedthrough FMUs between controller and actuator: bit-identical response."""
    ft = refs["Feedthrough_2.0"].as_posix()
    ssd = (LANTTO / "system.ssd").read_text().replace('source="resources/', f'source="{(fmu_dir).as_posix()}/')
    comps = "".join(f'      <ssd:Component name="ft_{c}" source="{ft}"/>\n' for c in ("1x", "2x", "1y", "2y"))
    ssd = ssd.replace("    </ssd:Elements>", comps + "    </ssd:Elements>")
    for c in ("1x", "2x", "1y", "2y"):
        ssd = ssd.replace(
            f'<ssd:Connection startElement="controller" startConnector="i_ref_{c}" endElement="actuator" endConnector="i_ref_{c}"/>',
            f'<ssd:Connection startElement="controller" startConnector="i_ref_{c}" endElement="ft_{c}" endConnector="Float64_continuous_input"/>'
            f'<ssd:Connection startElement="ft_{c}" startConnector="Float64_continuous_output" endElement="actuator" endConnector="i_ref_{c}"/>')
    (tmp_path / "ft.ssd").write_text(ssd)
    body = """stop_time = 0.05
step = 1e-5
start = "levitated"
[parameters.actuator]
linear = false
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.005
amplitude = 2500.0
duration = 1e-3
[log]
variables = { rotor = ["y_*"] }
"""
    (tmp_path / "ft.toml").write_text('system = "ft.ssd"\n' + body)
    (tmp_path / "plain.toml").write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n' + body)
    res_ft, rec_ft = simulate(tmp_path / "ft.toml", fmu_dir)
    res, rec = simulate(tmp_path / "plain.toml", fmu_dir)
    assert res_ft.status == "ok" and res.status == "ok"
    for c in ("y_1x", "y_2x", "y_1y", "y_2y"):
        np.testing.assert_array_equal(rec_ft["rotor"][c], rec["rotor"][c])
    assert np.max(np.abs(rec["rotor"]["y_1x"])) > 50e-6
