"""``amb-cosim validate``: the report's mechanics (printed digits, poles, pointers, causes) on
literature files written here, and the quick report through the installed CLI, whose rows are
checked against the printed values of the documents typed in below (never against our output)."""

import json
import math

import pytest

from amb_cosim import models
from amb_cosim.orchestrator.studies.validation.report import counts, markdown, validate
from amb_cosim.orchestrator.studies.validation.rows import Row, fill, printed_value, read_literature

from conftest import cli


def literature(tmp_path, values: str, sets: str = "[]"):
    (tmp_path / "data.toml").write_text("[published]\nrange = [0.24, 3.78]\n")
    (tmp_path / "literature.toml").write_text(
        f'[document]\nshort = "Doc 2000"\ntitle = "A document"\nsets = {sets}\n\n{values}'
    )
    return read_literature(tmp_path)


def row(tmp_path, printed, ours, **kw):
    extra = "".join(f'{k} = "{v}"\n' for k, v in kw.items())
    lit = literature(
        tmp_path, f'[[value]]\nkey = "q"\nplace = "Eq 1"\nwhat = "a quantity"\nprinted = {printed}\n{extra}'
    )
    fill(lit.rows, {"q": ours})
    return lit.rows[0]


def test_a_value_that_rounds_to_the_printed_digits_is_within_1_percent(tmp_path):
    assert row(tmp_path, '["0.154", "0.003"]', [0.1539, 0.002574]).verdict == "within 1 %"  # 14 % on the 2nd
    assert row(tmp_path, '["0.154", "0.003"]', [0.1539, 0.0036]).verdict == "off"
    assert row(tmp_path, '"1.8e6"', 1.781e6).verdict == "within 1 %"
    r = row(tmp_path, "0.38", 0.3871)  # a float: its digits unknown, the relative difference decides
    assert r.verdict == "within 5 %" and r.difference == pytest.approx(0.0187, abs=1e-4)


def test_poles_are_matched_one_to_one(tmp_path):
    """Each printed pole gets its own nearest pole: two printed poles near one of ours do not both take it."""
    r = row(tmp_path, '["-0.2168", "-0.5658"]', frozenset([-0.22, -2.3, -1.8 + 1.6j]))
    assert sorted(r.ours) == [-2.3, -0.22]
    assert r.verdict == "off"
    r = row(tmp_path, '["-0.539+0.4908j", "-5.179"]', frozenset([-5.18, -0.5392 + 0.4907j, -0.5392 - 0.4907j]))
    assert r.ours == (-0.5392 + 0.4907j, -5.18) and r.verdict == "within 1 %"


def test_a_printed_value_may_point_into_the_machine_data(tmp_path):
    literature(tmp_path, "")  # writes data.toml beside it
    p = printed_value(tmp_path, {"file": "data.toml", "at": "published.range"})
    assert p.values == (0.24, 3.78)
    p = printed_value(tmp_path, [{"file": "data.toml", "at": "published.range", "index": 1}, "-0.14"])
    assert p.values == (3.78, -0.14) and p.decimals[1] == (2, 2)


def test_rows_off_without_a_reason_or_with_an_open_cause_are_counted_as_such(tmp_path):
    values = "".join(
        f'[[value]]\nkey = "k{i}"\nplace = "Table {i}"\nwhat = "q"\nprinted = "1.0"\n{extra}\n'
        for i, extra in enumerate(["", 'reason = "a slip"\ncause = "slip"', 'reason = "unknown"\ncause = "open"'])
    )
    lit = literature(tmp_path, values)
    fill(lit.rows, {"k0": 2.0, "k1": 2.0, "k2": 2.0})
    c = counts(lit.rows)["Doc 2000"]
    assert c["off"] == 3 and c["missing reason"] == 1 and c["slip"] == 1 and c["open"] == 1
    assert [r.explained for r in lit.rows] == [False, True, False]
    assert "| Doc 2000 | 3 | 0 | 0 | 3 | 0 | 1 | 0 | 0 | 0 | 0 | 1 | 1 |" in markdown(lit.rows, quick=False)


def test_a_bad_cause_or_an_unknown_set_is_refused(tmp_path):
    with pytest.raises(ValueError, match="cause 'typo'"):
        literature(
            tmp_path, '[[value]]\nkey = "q"\nplace = "p"\nwhat = "w"\nprinted = 1.0\nreason = "r"\ncause = "typo"\n'
        )
    literature(tmp_path, "", sets='["nonsense"]')
    with pytest.raises(ValueError, match="unknown quantity set 'nonsense'"):
        validate(folders=[tmp_path])


# The documents' printed values for rows the quick report must reproduce (within 1 %), typed from
# the documents: (document, key, printed).
PRINTED = [
    ("Lantto 1999", "force_bandwidth_hz", [177.0]),
    ("Lantto 1999", "unsupported_critical_speed_hz", [685.0]),
    ("Lantto 1999", "rotation_angles_deg", [-42.4, 42.3]),
    ("Lantto 1999", "siso_crossing", [-3.2]),
    ("Lantto 1999", "hinf_gamma", [7.84, 4.35, 4.22]),
    ("Lantto 1999", "backward_critical_speed_hz", [620.0]),
    ("Lantto 1999", "compensation_share_1", [1.0]),  # Sec 4.3: 0.2 e^-j90 robust over 50-100 Hz
    ("Lantto 1999", "compensation_share_2", [1.0]),  # 0.2 e^-j60 over 100-225 Hz
    ("Lantto 1999", "compensation_share_3", [1.0]),  # 0.2 from 225 Hz to 540 Hz
    ("Ackermann 1979", "square_centre", [-0.454545, -10.727272]),
    ("Ackermann 1979", "residual_second", [6.4, 3.0]),
    ("Resnik 1991", "design_a_stable_k", [0.24, 3.78]),
    ("Resnik 1991", "design_a_pm", [52.8, 56.9, 30.1]),
    ("Kim, Jung, Yang 2000", "bias_mass", [0.2629]),
]


def test_the_quick_report_through_the_installed_cli(tmp_path):
    r = cli("validate", "--quick", "-q", "-o", str(tmp_path / "v"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "v" / "validation.json").read_text())
    assert rep["quick"] is True
    assert set(rep["counts"]) == {"Lantto 1999", "Ackermann 1979", "Kim, Jung, Yang 2000", "Resnik 1991"}
    rows = rep["rows"]
    for doc, key, printed in PRINTED:
        (got,) = [x for x in rows if x["document"] == doc and x["key"] == key]
        assert got["ours"] is not None, key
        for o, p in zip(got["ours"], printed):
            assert math.isclose(o, p, rel_tol=0.01), (key, o, p)
    # every row is within 1 %, or has a reason and a cause; the quick report leaves the co-simulations out
    for x in rows:
        assert x["verdict"] == "within 1 %" or x["ours"] is None or (x["reason"] and x["cause"]), x["key"]
    skipped = {x["key"] for x in rows if x["ours"] is None}
    assert skipped == {"fig35_thresholds", "certified_gamma"}
    page = (tmp_path / "v" / "validation.md").read_text()
    assert "### Lantto 1999" in page and "not in --quick" in page
    assert "Lantto 1999" in r.stdout and "validation.md" in r.stdout


def test_the_shipped_literature_files_read():
    folders = sorted(p.parent for p in models.DATA.glob("*/literature.toml"))
    assert [f.name for f in folders] == ["ackermann", "lantto", "mbc500", "msd", "wie_bernstein"]
    for f in folders:
        lit = read_literature(f)
        assert lit.rows and all(isinstance(r, Row) for r in lit.rows)


def test_an_output_folder_that_cannot_be_written_is_one_line_before_any_work(tmp_path):
    (tmp_path / "file").write_text("")
    r = cli("validate", "--quick", "-o", str(tmp_path / "file"), cwd=tmp_path)
    assert r.returncode == 2 and "cannot write to" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert "Lantto" not in r.stderr  # refused before the first quantity set ran


def test_a_documents_figures_are_drawn_and_linked(tmp_path):
    """The report's figures of two documents (Ackermann's Figs 5 and 6, the MBC500's Fig 4; every
    figure of the full report is checked in CI's smoke run) are PNG files the page links to, the
    printed values marked."""
    from amb_cosim.models import DATA
    from amb_cosim.orchestrator.studies.validation.figures import FIGURES
    from amb_cosim.orchestrator.studies.validation.report import SETS, figure_sections

    assert set(FIGURES) <= set(SETS)
    page = figure_sections(tmp_path, [DATA / "ackermann", DATA / "mbc500"])
    for doc, name in (
        ("Ackermann 1979", "ackermann_fig5"),
        ("Ackermann 1979", "ackermann_fig6"),
        ("Kim", "mbc500_fig4"),
    ):
        assert f"### {doc}" in page and f"![{name}](figures/{name}.png)" in page
        assert (tmp_path / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert "the text's two designs" in page and "below the paper's gamma" in page
