import math

import pytest

from kks_rig.core.run_monitor import RunMonitor


def test_tracking_rms_flexion_range_and_real_time_factor():
    m = RunMonitor()
    for i, (sp, y) in enumerate([(10.0, 7.0), (10.0, 14.0), (10.0, 10.0)]):
        m.add_tracking("hip_is", sp, y, "N")
        m.mark(sim_time_s=0.005 * i, wall_time_s=0.001 * i)
    assert m.tracking_rms()["hip_is"] == (pytest.approx(math.sqrt((9 + 16 + 0) / 3)), "N")
    assert m.real_time_factor == pytest.approx(5.0)
    for f in (0.2, 2.0, float("nan"), 1.0):
        m.add_flexion(f)
    assert (m.flexion_min_rad, m.flexion_max_rad) == (0.2, 2.0)
    m.add_quadriceps_load(-900.0)
    m.add_quadriceps_load(300.0)
    assert m.peak_quadriceps_load_n == 900.0
