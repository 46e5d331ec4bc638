"""The model data of the Lantto machine: shapes and the numbers Lantto (1999) states."""

import numpy as np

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
