"""Sampling rules and RMS statistics against hand-computed cases."""

import math

import numpy as np
import pytest

from knee_bags.core import compare as cmp
from knee_bags.core.compare import ComparisonError, Trajectory

DEG = math.pi / 180.0


def _dkb(peak_deg, n=401, extra=None, name='run', activity='deep_knee_bend'):
    """Flexion 10 deg -> peak (linear, first half of the cycle) -> 10 deg."""
    t = np.linspace(0.0, 10.0, n)
    phase = t / t[-1]
    flex_deg = np.where(phase <= 0.5, 10 + (peak_deg - 10) * phase / 0.5,
                        peak_deg - (peak_deg - 10) * (phase - 0.5) / 0.5)
    values = {'tf.flexion': flex_deg * DEG}
    for key, fn in (extra or {}).items():
        values[key] = fn(flex_deg, phase)
    return Trajectory(t, values, activity=activity, name=name)


def test_flexion_grid_multiples_of_step_inside_interval():
    grid = cmp.flexion_grid(12.0 * DEG, 30.0 * DEG, 5.0 * DEG)
    np.testing.assert_allclose(np.degrees(grid), [15, 20, 25, 30])
    assert cmp.flexion_grid(31 * DEG, 34 * DEG, 5 * DEG).size == 0
    assert cmp.cycle_grid(0.05).size == 21
    with pytest.raises(ComparisonError, match='divide'):
        cmp.cycle_grid(0.3)


def test_first_crossings_takes_first_and_interpolates():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y = np.array([0.0, 2.0, 1.0, 3.0, 3.0])   # re-crosses 1.5 on the way down and up
    got = cmp.first_crossings(x, y, np.array([0.0, 1.5, 3.0, 5.0]))
    np.testing.assert_allclose(got[:3], [0.0, 0.75, 3.0])
    assert np.isnan(got[3])


def test_gait_rms_hand_computed():
    """d(phi) = a cos(2 pi phi) on 21 phases: sum cos^2 = 11, so RMS = a sqrt(11/21)."""
    t = np.linspace(0, 1.2, 241)
    phase = t / t[-1]
    a = 0.004                                  # 4 mm
    e = {'tf.anterior': 0.01 * np.sin(2 * np.pi * phase), 'tf.flexion': 0.5 * phase}
    m = {'tf.anterior': e['tf.anterior'] + a * np.cos(2 * np.pi * phase),
         'tf.flexion': 0.5 * phase + 0.01}
    result = cmp.compare_runs(Trajectory(t, m, 'gait', 'm'), Trajectory(t, e, 'gait', 'e'))
    assert result.samples.abscissa.size == 21
    # linear interpolation between samples 0.005 apart: error ~ a (2 pi dphi)^2 / 8
    assert result.rms['tf.anterior'] == pytest.approx(4.0 * math.sqrt(11 / 21), rel=1e-3)
    assert result.units['tf.anterior'] == 'mm'
    assert result.rms['tf.flexion'] == pytest.approx(0.01 / DEG, rel=1e-9)


def test_deep_knee_bend_offset_compared_at_equal_flexion():
    """Model peaks at 100 deg, experiment at 110; a DOF linear in flexion plus 2 mm offset.

    At equal flexion the DOF differs by exactly 2 mm whatever the timing. Flexion
    compared at equal phase: on both halves d = -0.1 (g - 10) deg for g = 10..100,
    so RMS = 0.5 sqrt(sum_{j=0}^{18} j^2 / 19) = 0.5 sqrt(111) deg.
    """
    shape = lambda f, p: 1e-4 * f            # noqa: E731  0.1 mm per deg
    model = _dkb(100.0, extra={'tf.superior': lambda f, p: shape(f, p) + 0.002}, name='m')
    experiment = _dkb(110.0, extra={'tf.superior': shape}, name='e')
    result = cmp.compare_runs(model, experiment)
    s = result.samples
    assert (s.half == 1).sum() == 19 and (s.half == -1).sum() == 19
    np.testing.assert_allclose(np.degrees(s.abscissa[s.half == 1]), np.arange(10, 101, 5))
    np.testing.assert_allclose(np.degrees(s.abscissa[s.half == -1]), np.arange(100, 9, -5))
    assert result.rms['tf.superior'] == pytest.approx(2.0, abs=1e-9)
    assert result.rms['tf.flexion'] == pytest.approx(0.5 * math.sqrt(111.0), rel=1e-9)
    # the phase rule mixes the flexion lag into the DOF: d_j = 2 - 0.05 j mm, j = 0..18,
    # mean d^2 = 4 - 0.2 * 9 + 0.0025 * 111 = 2.4775
    phase_rule = cmp.compare_runs(model, experiment, rule='reference_phase')
    assert phase_rule.rms['tf.superior'] == pytest.approx(math.sqrt(2.4775), rel=1e-9)
    assert phase_rule.rms['tf.flexion'] == pytest.approx(result.rms['tf.flexion'])


def test_deep_knee_bend_halves_are_kept_apart():
    """A hysteresis loop: +1 mm while flexing, -1 mm while extending, in both runs."""
    loop = lambda f, p: np.where(p <= 0.5, 0.001, -0.001)   # noqa: E731
    result = cmp.compare_runs(_dkb(110.0, extra={'tf.anterior': loop}),
                              _dkb(110.0, n=333, extra={'tf.anterior': loop}))
    assert result.rms['tf.anterior'] == pytest.approx(0.0, abs=1e-9)


def test_machine_channel_percent_of_experimental_peak():
    load = lambda f, p: 100.0 + 4.0 * f      # noqa: E731  N, peak 540 N at 110 deg
    model = _dkb(110.0, extra={'machine.quadriceps.load': lambda f, p: load(f, p) + 27.0})
    experiment = _dkb(110.0, extra={'machine.quadriceps.load': load})
    result = cmp.compare_runs(model, experiment)
    assert result.units['machine.quadriceps.load'] == '% peak'
    assert result.rms['machine.quadriceps.load'] == pytest.approx(100 * 27.0 / 540.0)


def test_mean_sd_across_specimens():
    runs = []
    for offset_mm in (1.0, 2.0, 3.0):
        runs.append(cmp.compare_runs(
            _dkb(110.0, extra={'tf.medial': lambda f, p, o=offset_mm: np.full_like(f, o / 1e3)}),
            _dkb(110.0, extra={'tf.medial': lambda f, p: np.zeros_like(f)})))
    summary = cmp.summarize_runs(runs)
    assert summary.mean['tf.medial'] == pytest.approx(2.0)
    assert summary.sd['tf.medial'] == pytest.approx(1.0)
    table = cmp.format_table(summary)
    assert 'TF M-L' in table and '2.00' in table and '1.00' in table
    single = cmp.summarize_runs(runs[:1])
    assert math.isnan(single.sd['tf.medial']) and 'n/a' in cmp.format_table(single)


def test_mismatches_give_clear_errors():
    with pytest.raises(ComparisonError, match='activities differ'):
        cmp.compare_runs(_dkb(110.0, activity='gait'), _dkb(110.0))
    with pytest.raises(ComparisonError, match='no flexion overlap'):
        low = Trajectory(np.linspace(0, 1, 50), {'tf.flexion': np.linspace(0, 4, 50) * DEG},
                         'deep_knee_bend', 'low')
        high = Trajectory(np.linspace(0, 1, 50), {'tf.flexion': np.linspace(50, 90, 50) * DEG},
                          'deep_knee_bend', 'high')
        cmp.compare_runs(low, high)
    with pytest.raises(ComparisonError, match='missing channels'):
        cmp.compare_runs(_dkb(110.0), _dkb(110.0), keys=['tf.varus'])
    with pytest.raises(ComparisonError, match='not one of'):
        cmp.compare_runs(_dkb(110.0, activity=''), _dkb(110.0, activity=''))
    with pytest.raises(ComparisonError, match='strictly increasing'):
        Trajectory(np.array([0.0, 0.0, 1.0]), {}, 'gait')


def test_the_activity_window_fixes_the_cycle_however_much_of_the_run_was_recorded():
    """A recording that starts 3 ticks late and runs 2 ticks past the activity's end puts the
    same instants at other cycle phases: the deep knee bend's TF flexion (compared at equal
    cycle phase) then differs from the full recording's. With the activity's window the phases,
    and so the comparison, are the same. (The knee rests at 10 deg for the first and last 2 %
    of the cycle, as it does while homing, so the late start loses no flexion.)"""
    def bend(peak_deg, t):
        phase = t / 10.0
        rise = np.clip((phase - 0.02) / 0.48, 0.0, 1.0)
        fall = np.clip((0.98 - phase) / 0.48, 0.0, 1.0)
        return (10.0 + (peak_deg - 10.0) * np.where(phase <= 0.5, rise, fall)) * DEG

    t = np.linspace(0.0, 10.0, 401)
    dt = t[1] - t[0]
    exp = Trajectory(t, {'tf.flexion': bend(110.0, t)}, 'deep_knee_bend', 'experiment')
    full = Trajectory(t, {'tf.flexion': bend(100.0, t)}, 'deep_knee_bend', 'model')
    t_late = np.concatenate([t[3:], t[-1] + dt * np.arange(1, 3)])
    clipped = Trajectory(t_late, {'tf.flexion': bend(100.0, t_late)}, 'deep_knee_bend', 'model')
    windowed = Trajectory(t_late[:-2], {'tf.flexion': bend(100.0, t_late[:-2])}, 'deep_knee_bend', 'model',
                          window_s=(t[0], t[-1]))
    reference = cmp.compare_runs(full, exp).rms['tf.flexion']
    assert cmp.compare_runs(clipped, exp).rms['tf.flexion'] != pytest.approx(reference, abs=1e-3)
    assert cmp.compare_runs(windowed, exp).rms['tf.flexion'] == pytest.approx(reference, abs=1e-9)
    np.testing.assert_allclose(windowed.phase, full.phase[3:])
    with pytest.raises(ComparisonError, match='window_s'):
        Trajectory(t, {'tf.flexion': bend(100.0, t)}, window_s=(1.0, 1.0))


def test_the_activity_window_is_read_from_the_provenance_extra():
    from knee_bags.core.bagio import RunProvenance
    run = RunProvenance(run_id='r', activity='deep_knee_bend', seed=1, software_revision='x',
                        extra={'activity_start_s': '0.005', 'activity_end_s': '23.005'})
    assert cmp.activity_window_s(run) == (0.005, 23.005)
    assert cmp.activity_window_s(RunProvenance(run_id='r', activity='', seed=None, software_revision='')) is None
    assert cmp.activity_window_s(None) is None
