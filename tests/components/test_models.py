"""The model data: the Lantto machine's shapes and the numbers Lantto (1999) states, and the schemas every
machine folder and shaft file is read through."""

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.rotor import RotorModel


def test_rotor_data_matches_appendix_c():
    d = models.load("lantto", "rotor")
    m = RotorModel.from_dict(d)
    assert m.n == 4
    np.testing.assert_array_equal(m.B_b[0], [1.0, 1.0])  # no stray third 1 (OCR)
    assert m.B_b.shape == (4, 2) and m.C_S.shape == (2, 4) and m.B_bal.shape == (4, 3)
    assert m.M[0] == 79.6  # rotor weight, Appendix C
    np.testing.assert_allclose(m.G, m.G.T)  # gyroscopic matrix symmetric


def test_high_frequency_asymptote_eq32():
    m = RotorModel.from_dict(models.load("lantto", "rotor"))
    R = m.C_S[:, :2] @ np.diag(1 / m.M[:2]) @ m.B_b[:2, :]
    np.testing.assert_allclose(R / 0.0418, [[1, -0.442], [-0.435, 1.081]], atol=0.004)


def test_bad_rotor_data_is_rejected():
    d = dict(models.load("lantto", "rotor"))
    d["B_b"] = [[1, 1, 1], [0.344, -0.365], [0.153, 0.252], [-0.148, -0.080]]
    try:
        RotorModel.from_dict(d)
    except ValueError as e:
        assert "B_b" in str(e)
    else:
        raise AssertionError("a ragged B_b must be rejected")


def test_every_shipped_machine_and_shaft_follows_its_schema():
    """machine.toml of every shipped machine reads through its schema; the shipped shaft file too."""
    import tomllib

    from amb_cosim import models
    from amb_cosim.orchestrator.amb.analysis.shaft_schema import check_shaft

    names = sorted(p.parent.name for p in models.DATA.glob("*/machine.toml"))
    assert names == ["ackermann", "lantto", "mbc500", "msd", "wie_bernstein"]
    for n in names:
        assert models.machine(models.DATA / n).files
    for f in (models.DATA / "shafts").glob("*.toml"):
        check_shaft(tomllib.loads(f.read_text()), str(f))


@pytest.mark.parametrize(
    "edit,needle",
    [
        (
            '[data]\nrotor = "rotor.toml"\nstator = "x.toml"\n',
            "data.stator: extra inputs are not permitted (known: rotor,",
        ),
        ('[analysis]\nmax_speed = "540"\n', "analysis.max_speed: input should be a valid number"),
        ("[controller]\nsample_period = 0.0\n", "controller.sample_period: input should be greater than 0"),
        ("[balance]\nmodes = 0\n", "balance.modes: input should be greater than or equal to 1"),
    ],
)
def test_a_bad_machine_toml_is_one_line_naming_the_key(tmp_path, edit, needle):
    from amb_cosim.models import MachineError, machine

    (tmp_path / "rotor.toml").write_text("")
    (tmp_path / "machine.toml").write_text('name = "m"\n' + edit)
    with pytest.raises(MachineError) as e:
        machine(tmp_path)
    assert needle in str(e.value) and "machine.toml" in str(e.value) and "\n" not in str(e.value), str(e.value)
