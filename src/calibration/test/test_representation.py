"""The laxity CLI's and node's representation text, and the phase II model through the CLI."""

from pathlib import Path

import numpy as np
import pytest

from calibration.core.cli import laxity_main
from calibration.core.cost import evaluate_curves
from calibration.core.curves import read_curves_csv
from calibration.core.representation import parse_representation_text
from calibration.core.study import resolve_protocol, resolve_specimen

TINY = Path(__file__).parent / "data" / "tiny_ie.yaml"
SHEETS = {"LCL": "fibre_reinforced", "sMCL": "fibre_reinforced"}


@pytest.mark.parametrize("text, expected", [
    ("own", None), ("spring", "spring"), (" fibre_reinforced ", "fibre_reinforced"),
    ("LCL=fibre_reinforced,sMCL=fibre_reinforced", SHEETS),
    ("LCL = fibre_reinforced, sMCL_anterior=spring", {"LCL": "fibre_reinforced", "sMCL_anterior": "spring"}),
])
def test_representation_text_parses_to_the_models_override(text, expected):
    assert parse_representation_text(text, "--representation") == expected


@pytest.mark.parametrize("text, message", [
    ("rope", "--representation: 'rope' is not own, spring, fibre_reinforced or NAME=REP"),
    ("LCL=rope", "--representation: 'LCL=rope': 'rope' not spring or fibre_reinforced"),
    ("=spring", "is not own, spring"),
    ("LCL=spring,LCL=fibre_reinforced", "'LCL' named twice"),
])
def test_bad_representation_text_names_the_item(text, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_representation_text(text, "--representation")


def test_laxity_cli_runs_the_phase_ii_model_named_by_ligament(tmp_path, capsys):
    out = tmp_path / "sheets.csv"
    assert laxity_main(["--protocol", str(TINY), "--specimen", "ps_tka", "--out", str(out),
                        "--representation", "LCL=fibre_reinforced,sMCL=fibre_reinforced"]) == 0
    cli = read_curves_csv(out)
    protocol, specimen = resolve_protocol(str(TINY)), resolve_specimen("ps_tka")
    direct = evaluate_curves(specimen, protocol, {}, representation=SHEETS)
    own = evaluate_curves(specimen, protocol, {}, representation=None)
    assert len(cli) == len(direct) == 1
    np.testing.assert_allclose(cli[0].response, direct[0].response, rtol=0, atol=1e-12)
    # The sheets are a different model from the specimen's own springs.
    assert np.abs(cli[0].response - own[0].response).max() > np.radians(0.05)


def test_laxity_cli_names_a_ligament_the_specimen_lacks(tmp_path, capsys):
    code = laxity_main(["--protocol", str(TINY), "--specimen", "ps_tka", "--out", str(tmp_path / "x.csv"),
                        "--representation", "ACL=fibre_reinforced"])
    assert code == 2
    assert "representation.ACL: no ligament or bundle of that name" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
