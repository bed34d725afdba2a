"""CSV and C3D import into bags, and the bag-level comparison on imported runs."""

import math

import numpy as np
import pytest

from knee_bags.core import compare as cmp
from knee_bags.core import importers as imp
from knee_bags.core.bagio import BagError, BagReader


def _dkb_csv(path, *, peak_deg=110.0, offset_mm=0.0, load_gain=1.0, activity='deep_knee_bend',
             n=201):
    t = np.linspace(0.0, 20.0, n)
    phase = t / t[-1]
    flex = np.where(phase <= 0.5, 10 + (peak_deg - 10) * phase / 0.5,
                    peak_deg - (peak_deg - 10) * (phase - 0.5) / 0.5)
    header = ['time_s', 'tf_flexion_deg', 'tf_anterior_mm', 'pf_tilt_deg',
              'quadriceps_load_n', 'hip_is_position_mm', 'ankle_flexion_position_deg',
              'femur_x_mm', 'femur_y_mm', 'femur_z_mm', 'femur_qx', 'femur_qy', 'femur_qz',
              'femur_qw', 'femur_valid']
    lines = [f'# activity: {activity}', '# specimen: S1', '# side: left', ','.join(header)]
    for i in range(n):
        half = flex[i] * math.pi / 360.0
        row = [t[i], flex[i], -0.05 * flex[i] + offset_mm, 0.02 * flex[i],
               load_gain * (200 + 5 * flex[i]), 400 - flex[i], 0.3 * flex[i],
               100.0, 200.0 + i, 300.0, math.sin(half), 0.0, 0.0, math.cos(half),
               0 if i == 5 else 1]
        lines.append(','.join(f'{v:.9g}' for v in row))
    path.write_text('\n'.join(lines) + '\n')
    return path


def test_csv_import_converts_units_and_writes_topics(tmp_path, definitions):
    csv_path = _dkb_csv(tmp_path / 'trial.csv')
    data = imp.read_experiment_csv(csv_path)
    assert data.meta['specimen'] == 'S1'
    np.testing.assert_allclose(data.kinematics['tf.flexion'][0], math.radians(10.0))
    np.testing.assert_allclose(data.machine['machine.hip_is.position'][0], 0.390)
    np.testing.assert_allclose(data.bodies['femur'].position_m[1], [0.1, 0.201, 0.3])
    assert not data.bodies['femur'].valid[5]
    summary = imp.import_csv(csv_path, tmp_path / 'bag', definitions=definitions)
    counts = {t.name: t.message_count for t in summary.topics}
    assert counts == {imp.MOCAP_TOPIC: 201, imp.KINEMATICS_TOPIC: 201, imp.RIG_TOPIC: 201}
    reader = BagReader(tmp_path / 'bag')
    assert reader.provenance().activity == 'deep_knee_bend'
    assert reader.provenance().extra['source_file'] == 'trial.csv'
    kin = [m for _, m in reader.decoded([imp.KINEMATICS_TOPIC])]
    assert kin[0].side == 1 and kin[0].source == 'experiment'
    assert kin[-1].tibiofemoral.flexion_rad == pytest.approx(math.radians(10.0))
    frames = [m for _, m in reader.decoded([imp.MOCAP_TOPIC])]
    assert frames[5].bodies[0].valid is False and frames[6].bodies[0].valid is True
    assert reader.end_ns == 20_000_000_000


def test_csv_errors_name_column_and_row(tmp_path):
    bad = tmp_path / 'bad.csv'
    bad.write_text('time_s,tf_flexion_deg\n0,1\n1,x\n')
    with pytest.raises(imp.ImportDataError, match=r"tf_flexion_deg.*row 2"):
        imp.read_experiment_csv(bad)
    bad.write_text('time_s,wobble\n0,1\n1,2\n')
    with pytest.raises(imp.ImportDataError, match='unrecognized column.*wobble'):
        imp.read_experiment_csv(bad)
    bad.write_text('time_s,tibia_x_m\n0,1\n1,2\n')
    with pytest.raises(imp.ImportDataError, match='tibia_qw'):
        imp.read_experiment_csv(bad)
    bad.write_text('time_s,quadriceps_load_nm\n0,1\n1,2\n')
    with pytest.raises(imp.ImportDataError, match='does not fit'):
        imp.read_experiment_csv(bad)


def test_c3d_import_fits_bodies_and_reads_analogs(tmp_path, definitions):
    import ezc3d

    rng = np.random.default_rng(3)
    local_mm = {1: (0.0, 0.0, 0.0), 2: (60.0, 0.0, 0.0), 3: (0.0, 45.0, 0.0),
                4: (0.0, 0.0, 30.0)}
    n = 50
    angle = np.linspace(0.0, 1.0, n)
    points = np.ones((4, 5, n))
    for f in range(n):
        c, s = math.cos(angle[f]), math.sin(angle[f])
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        for k, mid in enumerate(sorted(local_mm)):
            points[:3, k, f] = rot @ np.array(local_mm[mid]) + [500.0, -20.0 + f, 1000.0]
    points[:3, 4, :] = rng.normal(size=(3, n))                   # an unlabelled marker
    points[:3, 0, 10] = np.nan                                   # occluded frame
    c3d = ezc3d.c3d()
    c3d['parameters']['POINT']['RATE']['value'] = [100.0]
    c3d['parameters']['POINT']['UNITS']['value'] = ['mm']
    c3d['parameters']['POINT']['LABELS']['value'] = ('femur_1', 'femur_2', 'femur_3',
                                                     'femur_4', 'stray')
    c3d['data']['points'] = points
    c3d['parameters']['ANALOG']['RATE']['value'] = [1000.0]
    c3d['parameters']['ANALOG']['LABELS']['value'] = ('quadriceps_load_n', 'emg1')
    analogs = np.zeros((1, 2, n * 10))
    analogs[0, 0, :] = np.arange(n * 10) * 0.5
    c3d['data']['analogs'] = analogs
    path = tmp_path / 'trial.c3d'
    c3d.write(str(path))

    body_markers = {'femur': {k: tuple(np.array(v) / 1000.0) for k, v in local_mm.items()}}
    data = imp.read_c3d(path, body_markers=body_markers)
    assert data.marker_labels[:2] == (('femur', 1), ('femur', 2))
    assert data.marker_labels[4] == ('', 4)
    femur = data.bodies['femur']
    assert femur.valid.all() and femur.markers_used[10] == 3
    assert np.nanmax(femur.fit_rms_m) < 1e-6
    np.testing.assert_allclose(femur.position_m[7], [0.5, -0.013, 1.0], atol=1e-6)
    # rotation about z by angle[f]: quaternion (0, 0, sin(a/2), cos(a/2))
    np.testing.assert_allclose(femur.quaternion_xyzw[20],
                               [0, 0, math.sin(angle[20] / 2), math.cos(angle[20] / 2)],
                               atol=1e-6)
    np.testing.assert_allclose(data.machine['machine.quadriceps.load'][3], 15.0)
    summary = imp.import_c3d(path, tmp_path / 'c3dbag', activity='gait',
                             definitions=definitions)
    assert {t.name for t in summary.topics} == {imp.MOCAP_TOPIC, imp.RIG_TOPIC}
    frame = next(m for _, m in BagReader(tmp_path / 'c3dbag').decoded([imp.MOCAP_TOPIC]))
    assert len(frame.markers) == 5 and frame.markers[0].rigid_body == 'femur'


def test_compare_bags_table_csv_plots(tmp_path, definitions):
    models, experiments = [], []
    for k, offset in enumerate((1.0, 3.0)):
        experiments.append(tmp_path / f'exp{k}')
        imp.import_csv(_dkb_csv(tmp_path / f'exp{k}.csv'), experiments[-1],
                       definitions=definitions)
        models.append(tmp_path / f'model{k}')
        imp.import_csv(_dkb_csv(tmp_path / f'model{k}.csv', offset_mm=offset, load_gain=1.1),
                       models[-1], definitions=definitions)
    result = cmp.compare_bags(models, experiments)
    assert result.activity == 'deep_knee_bend'
    assert result.mean['tf.anterior'] == pytest.approx(2.0, abs=1e-6)
    assert result.sd['tf.anterior'] == pytest.approx(math.sqrt(2.0), abs=1e-6)
    assert result.mean['tf.flexion'] == pytest.approx(0.0, abs=1e-9)
    # 10 % more load: d = 0.1 (200 + 5 g) N at g = 10..110 deg (both halves), peak 750 N
    grid = np.arange(10.0, 111.0, 5.0)
    expected = 100 * 0.1 * math.sqrt(np.mean((200 + 5 * grid) ** 2)) / 750.0
    assert result.mean['machine.quadriceps.load'] == pytest.approx(expected, rel=1e-9)
    table = cmp.format_table(result)
    assert 'TF A-P' in table and 'Quadriceps load' in table
    out_csv = cmp.write_csv(result, tmp_path / 'table.csv')
    assert 'tf.anterior' in out_csv.read_text()
    figures = cmp.plot_run(result.runs[0], tmp_path / 'plots', set_result=result)
    assert [f.name for f in figures] == ['compare_tibiofemoral.png',
                                         'compare_patellofemoral.png', 'compare_machine.png']
    assert all(f.stat().st_size > 10_000 for f in figures)


def test_compare_bags_mismatches(tmp_path, definitions):
    dkb = tmp_path / 'dkb'
    imp.import_csv(_dkb_csv(tmp_path / 'a.csv'), dkb, definitions=definitions)
    gait = tmp_path / 'gait'
    imp.import_csv(_dkb_csv(tmp_path / 'b.csv', activity='gait'), gait, definitions=definitions)
    with pytest.raises(cmp.ComparisonError, match='activities differ'):
        cmp.compare_bags([dkb], [gait])
    low = tmp_path / 'low'
    imp.import_csv(_dkb_csv(tmp_path / 'c.csv', peak_deg=12.0), low, definitions=definitions)
    shallow = tmp_path / 'shallow.csv'
    text = _dkb_csv(tmp_path / 'd.csv').read_text().splitlines()
    header = text[3].split(',')
    idx = header.index('tf_flexion_deg')
    rows = [r.split(',') for r in text[4:]]
    for r in rows:
        r[idx] = f'{60 + float(r[idx]) / 10:.6g}'
    shallow.write_text('\n'.join(text[:4] + [','.join(r) for r in rows]) + '\n')
    high = tmp_path / 'high'
    imp.import_csv(shallow, high, definitions=definitions)
    with pytest.raises(cmp.ComparisonError, match='no flexion overlap'):
        cmp.compare_bags([low], [high])
    mocap_only = tmp_path / 'mocap.csv'
    mocap_only.write_text('# activity: gait\ntime_s,femur_x_m,femur_y_m,femur_z_m,femur_qx,'
                          'femur_qy,femur_qz,femur_qw\n0,0,0,0,0,0,0,1\n1,0,0,0,0,0,0,1\n')
    imp.import_csv(mocap_only, tmp_path / 'nokin', definitions=definitions)
    with pytest.raises(BagError, match='no topic of type knee_msgs/msg/KneeKinematics'):
        cmp.compare_bags([tmp_path / 'nokin'], [dkb])
    with pytest.raises(cmp.ComparisonError, match='as many model bags'):
        cmp.compare_bags([dkb, dkb], [dkb])
