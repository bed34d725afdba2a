"""Published laxity corridors: the bundled file, its mapping to SI and signs, and a model judged against it."""

import math

import numpy as np
import pytest

from calibration.core import cli
from calibration.core import literature as lit
from calibration.core.curves import Curve, read_curves_csv

HEADER = ",".join(lit.CORRIDOR_COLUMNS)


def _write(tmp_path, *rows):
    path = tmp_path / "corridors.csv"
    path.write_text("# test corridors\n" + HEADER + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_bundled_corridors_carry_the_published_table():
    rows = lit.read_corridors(lit.BUNDLED_CORRIDORS)
    ksska = {r.flexion_deg: r for r in rows if r.source_id.startswith("KSSTA2020") and r.knee_state == "intact"}
    # the figures METHODS A9 quotes (90 N anterior, n = 12)
    assert [(ksska[a].mean, ksska[a].sd) for a in (0, 30, 60, 90)] == [(4.0, 1.4), (6.0, 2.5), (4.7, 2.4), (3.7, 2.3)]
    assert all(r.n == 12 and r.load == 90 and r.load_unit == "N" for r in ksska.values())
    assert all(r.citation and r.where_found for r in rows)
    points, skipped = lit.corridor_points(rows, knee_state="intact")
    assert len(points) == 11 and {r.source_id for r, _ in skipped} == {"Komzak2013"}


def test_points_are_signed_and_in_si(tmp_path):
    path = _write(tmp_path,
                  "A,intact,cadaver,ap_drawer,30,90,N,6.0,2.5,12,mm,anterior,c,w",
                  "A,intact,cadaver,ap_drawer,30,90,N,3.0,1.0,12,mm,posterior,c,w",
                  "B,intact,cadaver,ie_torque,60,5,N m,12.0,3.0,8,deg,external,c,w",
                  "B,intact,cadaver,vv_torque,0,10,N m,4.0,,8,deg,valgus,c,w",
                  "C,intact,in_vivo,ap_drawer,30,90,N,5.0,1.0,20,mm,anterior,c,w",
                  "D,tka,cadaver,vv_torque,80,50,N,3.4,1.4,41,deg,valgus,c,w")
    rows = lit.read_corridors(path)
    points, skipped = lit.corridor_points(rows, knee_state="intact")
    by = {(p.row.source_id, p.row.direction): p for p in points}
    ant, post, ext = by[("A", "anterior")], by[("A", "posterior")], by[("B", "external")]
    assert (ant.load_kind, ant.load, ant.mean, ant.sd) == ("ap_force", 90.0, pytest.approx(6.0e-3), pytest.approx(2.5e-3))
    assert (post.load, post.mean) == (-90.0, pytest.approx(-3.0e-3))
    assert (ext.load_kind, ext.load, ext.mean) == ("ie_torque", -5.0, pytest.approx(-math.radians(12.0)))
    assert ext.flexion_rad == pytest.approx(math.radians(60.0))
    assert [why for _, why in skipped] == ["no SD given"]                 # the in vivo row is another setting
    tka, tka_skipped = lit.corridor_points(rows, knee_state="tka")
    assert not tka and "load in N, the test needs N m" in tka_skipped[0][1]
    protocol = lit.corridor_protocol(points)
    tests = {t["load_kind"]: t for t in protocol["tests"]}
    assert tests["ap_force"]["loads"] == [-90.0, 0.0, 90.0] and tests["ap_force"]["flexion_deg"] == [30.0]
    assert tests["ie_torque"]["loads"] == [-5.0, 0.0] and protocol["flexion_deg"] == [30.0, 60.0]


@pytest.mark.parametrize("row, where", [
    ("A,intact,cadaver,drawer,30,90,N,6,2.5,12,mm,anterior,c,w", "column 'test'"),
    ("A,intact,cadaver,ap_drawer,thirty,90,N,6,2.5,12,mm,anterior,c,w", "column 'flexion_deg'"),
    ("A,intact,cadaver,ap_drawer,30,90,N,6,-1,12,mm,anterior,c,w", "column 'sd': must be > 0"),
    ("A,intact,cadaver,ap_drawer,30,90,N,6,2.5,12,mm,,c,w", "column 'direction': empty"),
    ("A,intact,cadaver,ap_drawer,30,90,N,6,2.5", "expected 14 fields"),
])
def test_bad_rows_name_file_line_and_column(tmp_path, row, where):
    path = _write(tmp_path, row)
    with pytest.raises(lit.CorridorError, match=f"corridors.csv:3: .*{where}"):
        lit.read_corridors(path)


def test_judge_finds_each_point_in_the_model_curves():
    row = lit.CorridorRow(1, "A", "intact", "cadaver", "ap_drawer", 30.0, 90.0, "N", 6.0, 2.0, 12, "mm",
                          "anterior", "c", "w")
    point = lit.CorridorPoint(row, "ap_force", math.radians(30.0), 90.0, 6.0e-3, 2.0e-3)
    curve = Curve("ap_force", "model", math.radians(30.0), "ap_force", np.array([0.0, 90.0]),
                  np.array([0.0, 3.0e-3]), np.array([True, True]))
    (v,) = lit.judge([point], [curve])
    assert v.z == pytest.approx(-1.5) and not v.within_one_sd
    (missing,) = lit.judge([point], [])
    assert missing.model is None and not missing.within_one_sd
    assert "| 30 | 90 N | 6 +/- 2 mm (n 12) | 3.00 mm | -1.50 | no |" in lit.verdict_table([v])


def test_corridors_command_runs_the_specimen_at_the_points(tmp_path, capsys):
    # Two points on the bundled natural knee: the table's model column is the
    # laxity test's response at that load, in the published unit.
    path = _write(tmp_path,
                  "A,intact,cadaver,ap_drawer,30,90,N,6.0,2.5,12,mm,anterior,c,w",
                  "A,intact,cadaver,ie_torque,30,5,N m,12.0,4.0,12,deg,internal,c,w")
    out = tmp_path / "out"
    code = cli.corridors_main(["--specimen", "natural", "--corridors", str(path), "--report", str(out) + ".md",
                               "--curves", str(out) + "_model.csv", "--experiment-curves", str(out) + "_lit.csv"])
    assert code == 0
    text = capsys.readouterr().out
    assert text.startswith("natural against 2 published intact corridor points (cadaver): ")
    model = {c.load_kind: c for c in read_curves_csv(str(out) + "_model.csv")}
    ap = model["ap_force"].response[model["ap_force"].load == 90.0][0]
    ie = model["ie_torque"].response[model["ie_torque"].load == 5.0][0]
    assert f"| {ap * 1e3:.2f} mm |" in text and f"| {math.degrees(ie):.2f} deg |" in text
    lit_curves = {c.load_kind: c for c in read_curves_csv(str(out) + "_lit.csv")}
    assert lit_curves["ie_torque"].response.tolist() == [0.0, pytest.approx(math.radians(12.0))]
    assert (tmp_path / "out.md").read_text().startswith("natural against 2")


def test_corridors_command_names_a_state_without_points(tmp_path, capsys):
    path = _write(tmp_path, "A,intact,cadaver,ap_drawer,30,,N,6.0,2.5,12,mm,anterior,c,w")
    assert cli.corridors_main(["--corridors", str(path)]) == 2
    err = capsys.readouterr().err
    assert "no comparable corridor point for state 'intact'" in err and "Traceback" not in err


def test_bundled_natural_knee_lies_within_one_sd_of_every_drawer_corridor_at_0_30_60_90_deg():
    """Issue 20's goal for the re-derived natural knee, checked against the bundled CSV.

    The natural knee was calibrated to these corridor means (config/natural_corridors.yaml),
    so this checks the bundled file is that calibration's result, not an independent validation.
    """
    from knee_solver.core.protocols import parse_protocol

    from calibration.core.cost import evaluate_curves
    from calibration.core.study import resolve_specimen

    rows = lit.read_corridors(lit.BUNDLED_CORRIDORS)
    points, _ = lit.corridor_points(rows, knee_state="intact")
    points = [p for p in points if p.row.flexion_deg in (0, 30, 60, 90)]
    assert len(points) == 4
    protocol = parse_protocol(lit.corridor_protocol(points), source="corridors")
    curves = evaluate_curves(resolve_specimen("natural"), protocol, {}, representation=None)
    verdicts = lit.judge(points, curves)
    assert all(v.converged for v in verdicts)
    assert all(v.within_one_sd for v in verdicts), lit.verdict_table(verdicts)
