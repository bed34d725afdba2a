"""Evidence: calibrating a specimen whose true ligament parameters are known recovers its envelope.

The 'true' knee is ps_tka with a reduced variable set perturbed (sMCL bundle
stiffness +40 %, LCL reference strain +0.02) and its collaterals as
fibre-reinforced sheets, the richer model; its I-E curve at 30 deg
(+/-5 and +/-8 N m) is 'measured' with Gaussian noise (0.2 deg, seeded) and
calibration starts from the literature values. Both phases run, as in
chapter 7: phase I on spring ligaments, phase II re-optimizes the LCL strain
with the sheets. Tolerance: RMS after < 1 deg (our target; the seed reached
2.4 deg) and below the uncalibrated RMS. The full 16-variable run is the
benchmark's (bench_calibration.py).
"""

import math

import numpy as np
import pytest
import yaml

from calibration.core.cost import evaluate_curves
from calibration.core.curves import Curve, write_curves_csv
from calibration.core.study import costs_for, load_study, resolve_specimen, rms_deg, run_calibration

pytestmark = [pytest.mark.slow]  # about 50 model evaluations

TRUE = {"ligaments.sMCL.linear_stiffness_n_per_strain": 3080.0, "ligaments.LCL.reference_strain": 0.08}
SHEETS = {"LCL": "fibre_reinforced", "sMCL": "fibre_reinforced"}
NOISE_RAD = math.radians(0.2)


def test_calibration_recovers_a_known_specimens_envelope(tmp_path):
    protocol = {"format": "kneesim-laxity/1", "name": "evidence_ie", "flexion_deg": [30.0], "compression_n": 50.0,
                "settle": {"force_tol_n": 0.5, "moment_tol_nm": 0.05, "kinetic_energy_tol_j": 1.0e-5},
                "tests": [{"name": "ie_torque", "load_kind": "ie_torque", "loads": [-8, -5, 5, 8]}]}
    (tmp_path / "protocol.yaml").write_text(yaml.safe_dump(protocol))
    config = {"format": "kneesim-calibration/1", "specimen": "ps_tka", "protocol": "protocol.yaml",
              "cost": {"tests": ["ie_torque"], "flexion_deg": [30.0], "load_abs_min": 5, "load_abs_max": 10,
                       "norm": "sum_abs"},
              "representation": {"I": "spring", "II": SHEETS},
              "annealing": {"seed": 11, "phases": [{"name": "I", "T0": 0.02, "rt": 0.5, "ns": 2, "nt": 2,
                                                     "neps": 2, "eps": 1e-3, "max_evals": 60},
                                                    {"name": "II", "T0": 0.005, "rt": 0.5, "ns": 2, "nt": 1,
                                                     "neps": 2, "eps": 1e-3, "max_evals": 24}],
                            "variables": [
                                {"name": "ligaments.sMCL.linear_stiffness_n_per_strain", "initial": 2200.0, "lower": 880.0, "upper": 3520.0,
                                 "phases": ["I"]},
                                {"name": "ligaments.LCL.reference_strain", "initial": 0.06, "lower": 0.02, "upper": 0.1,
                                 "phases": ["I", "II"]}]}}
    (tmp_path / "cal.yaml").write_text(yaml.safe_dump(config))
    study = load_study(tmp_path / "cal.yaml")
    truth = evaluate_curves(resolve_specimen("ps_tka"), study.protocol, TRUE, representation=SHEETS)
    rng = np.random.default_rng(2024)
    measured = [Curve(c.test, "experiment", c.flexion_rad, c.load_kind, c.load,
                      c.response + rng.normal(0.0, NOISE_RAD, c.response.shape), c.converged) for c in truth]
    write_curves_csv(tmp_path / "experiment.csv", measured)
    result, summary = run_calibration(study, tmp_path / "experiment.csv", tmp_path / "out", workers=2, outputs=False)
    phase_1, phase_2 = result.phases
    sheets = costs_for(study, measured)["II"]
    rms_1 = rms_deg(sheets.curves(phase_1.values), measured, study.cost)
    assert summary["rms_after_deg"] < 1.0
    assert summary["rms_after_deg"] < summary["rms_before_deg"]
    # phase II starts from phase I's optimum with the sheets and never ends worse than it
    assert phase_2.start == phase_1.values
    assert phase_2.result.fun <= sheets(phase_1.values)
    # Both phases stop at their NEPS criterion within budget. Measured: 41 + 7 evaluations;
    # RMS 1.91 deg before, 0.22 with phase I's values on the sheets, 0.18 after phase II.
    assert 0 < phase_1.result.nfev <= 60 and 0 < phase_2.result.nfev <= 24 and result.success
    assert rms_1 < summary["rms_before_deg"]
