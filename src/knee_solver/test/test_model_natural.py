"""KneeModel on the bundled natural knee in the full KKS rig: the deep knee bend.

The assertions are the physical requirements with stated tolerances; the numbers
measured when the test was added are in its docstring.
"""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import test_model_knee as kf  # noqa: E402
from knee_solver.core import model as km
from knee_solver.core import rig as rg
from knee_solver.core.specimen import bundled_specimen_path, load_specimen


@pytest.fixture(scope="module")
def specimen():
    return load_specimen(bundled_specimen_path("natural"))


def test_natural_deep_knee_bend_passes_the_activity_range_and_returns(specimen):
    """The natural knee's deep knee bend (200 N hip load, 12 s, flexion target 10 -> 115 ->
    10 deg) passes 112 deg, the top of the rig's deep knee bend activity (110 deg) with
    margin, and comes back within 5 deg of its start, quasi-static (kinetic energy < 1 J)
    and with the patella on the femur throughout.

    With the patellar cartilage covering only the central 85 % x 80 % of the patella, the
    patella ran out of articular surface: its two facet patches, straddling the
    intercondylar notch, reached the cartilage's medial, lateral and superior edges, and at
    94 deg the patella pitched over its superior edge into the notch (the run diverged).
    With the anatomical articular surface (95 % of the width, the proximal 75 % of the
    height) the same run reached 117.6 deg and returned to 9.8 deg (measured)."""
    m = km.KneeModel(specimen, rg.load_rig_config())
    r = kf.deep_knee_bend(m, duration_s=12.0, hip_load_n=-200.0, low_deg=10.0, high_deg=115.0,
                          record_every_ticks=10)
    flex = np.degrees(r["flexion_rad"])
    assert np.all(np.isfinite(r["q"])) and np.all(np.isfinite(m.state_vector()))
    assert flex.max() >= 112.0, flex.max()
    assert abs(flex[-1] - 10.0) < 5.0, flex[-1]
    assert np.max(r["kinetic_j"]) < 1.0
    pf = r["contact_n"][5:, 2]
    assert np.min(pf) > 10.0, np.min(pf)
    # both tibiofemoral compartments carry load throughout
    assert np.min(r["contact_n"][5:, :2]) > 10.0
