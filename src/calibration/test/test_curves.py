"""Curve CSV format: round trip, import errors naming file/line/column, point matching."""

import numpy as np
import pytest

from calibration.core.curves import Curve, CurveFileError, match_points, read_curves_csv, write_curves_csv


def _curve(source="model", flex=0.5, resp=(-0.1, 0.0, 0.2)):
    return Curve("ie_torque", source, flex, "ie_torque", np.array([-5.0, 0.0, 5.0]), np.array(resp),
                 np.array([True, True, False]))


def test_round_trip_is_exact(tmp_path):
    curves = [_curve(), _curve("experiment", 1.0, (0.3, 0.0, -0.1))]
    path = write_curves_csv(tmp_path / "c.csv", curves, comment="two curves")
    back = read_curves_csv(path)
    assert len(back) == 2
    for a, b in zip(curves, back):
        assert (a.test, a.source, a.flexion_rad, a.load_kind) == (b.test, b.source, b.flexion_rad, b.load_kind)
        assert np.array_equal(a.load, b.load) and np.array_equal(a.response, b.response)
        assert np.array_equal(a.converged, b.converged)


def test_experimental_rows_in_any_order_are_grouped_and_sorted(tmp_path):
    p = tmp_path / "exp.csv"
    p.write_text("# measured\ntest,source,flexion_rad,load_kind,load,response,converged\n"
                 "ie_torque,experiment,0.5236,ie_torque,6,0.11,true\n"
                 "ie_torque,experiment,0.5236,ie_torque,5,0.10,true\n"
                 "ap_drawer,experiment,0.0,ap_force,-134,-0.004,1\n")
    curves = {c.test: c for c in read_curves_csv(p)}
    assert list(curves["ie_torque"].load) == [5.0, 6.0]
    assert curves["ap_drawer"].load_kind == "ap_force"


@pytest.mark.parametrize("body, where", [
    ("test,source,flexion_rad,load_kind,load,response\n", "header misses column(s) ['converged']"),
    ("test,source,flexion_rad,load_kind,load,response,converged\nie,m,0.1,ie_torque,x,0.1,true\n", ":2: column 'load'"),
    ("test,source,flexion_rad,load_kind,load,response,converged\nie,m,0.1,twist,1,0.1,true\n", ":2: column 'load_kind'"),
    ("test,source,flexion_rad,load_kind,load,response,converged\nie,m,0.1,ie_torque,1,0.1,maybe\n", ":2: column 'converged'"),
    ("test,source,flexion_rad,load_kind,load,response,converged\nie,m,0.1,ie_torque,1,0.1\n", ":2: expected 7 fields"),
    ("test,source,flexion_rad,load_kind,load,response,converged\nie,m,0.1,ie_torque,1,0.1,true\n"
     "ie,m,0.1,ie_torque,1,0.2,true\n", ":3: load 1.0 repeated"),
])
def test_import_errors_name_file_line_and_column(tmp_path, body, where):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(CurveFileError) as err:
        read_curves_csv(p)
    assert str(p) in str(err.value) and where in str(err.value)


def test_match_points_selects_loads_and_angles_and_reports_missing_model_points():
    model = [_curve(resp=(-0.1, 0.0, 0.2))]
    exp = [_curve("experiment", resp=(-0.2, 0.0, 0.25))]
    mr, er, cv, keys = match_points(model, exp, flexion_rad=[0.5], load_abs_min=5, load_abs_max=10)
    assert np.allclose(mr - er, [0.1, -0.05]) and list(cv) == [True, False]
    assert keys == [("ie_torque", 0.5, -5.0), ("ie_torque", 0.5, 5.0)]
    assert match_points(model, exp, flexion_rad=[1.0])[0].size == 0
    with pytest.raises(ValueError, match="no model point"):
        match_points([], exp)
