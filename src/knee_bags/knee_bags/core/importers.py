"""Experimental data (CSV, C3D) into run bags the comparison reads.

The CSV layout is documented in the package README ("Importing experiments").
Units are in the column names and converted to SI here, at the edge.

Output topics (types from ``knee_msgs``):

- ``/experiment/mocap`` ``MotionCaptureFrame``: rigid-body poses
  ``T_camera_body`` and markers, camera frame, m.
- ``/experiment/kinematics`` ``KneeKinematics`` (source ``experiment``):
  only when joint-coordinate columns are given (the lab's own Grood-Suntay
  output); poses alone need the anatomical frames of a specimen.
- ``/experiment/rig_state`` ``RigState``: machine channels. Quantities the
  file does not hold (setpoint, command, output, velocity) are NaN.

Log times are the file's times shifted to start at ``start_ns`` (default 0).
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import channels as ch
from .bagio import BagSummary, BagWriter, RunProvenance
from .cdr import TypeRegistry
from .msgdefs import MessageDefinitions

MOCAP_TOPIC = '/experiment/mocap'
KINEMATICS_TOPIC = ch.EXPERIMENT_KINEMATICS_TOPIC
RIG_TOPIC = '/experiment/rig_state'
POSE_FIELDS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')
_LENGTH = {'m': 1.0, 'mm': 1e-3}
_ANGLE = {'rad': 1.0, 'deg': math.pi / 180.0}
_LOAD = {'n': 1.0, 'nm': 1.0}
_QUAT_TOL = 1e-3


class ImportDataError(ValueError):
    """Bad experimental input; names the file, column or row."""


@dataclass(frozen=True)
class BodyTrack:
    """Pose track of one rigid marker body in the camera frame.

    Attributes
    ----------
    position_m : ndarray, shape (n, 3), float64, m
    quaternion_xyzw : ndarray, shape (n, 4), float64
        Unit quaternions of ``T_camera_body``.
    valid : ndarray, shape (n,), bool
    markers_used : ndarray, shape (n,), int64
    fit_rms_m : ndarray, shape (n,), float64, m
    """

    position_m: np.ndarray
    quaternion_xyzw: np.ndarray
    valid: np.ndarray
    markers_used: np.ndarray
    fit_rms_m: np.ndarray


@dataclass(frozen=True)
class ExperimentData:
    """One experimental trial, SI, on one time base.

    Attributes
    ----------
    time_s : ndarray, shape (n,), float64, s
        Strictly increasing.
    bodies : dict of str to BodyTrack
    marker_labels : tuple of (str, int)
        ``(rigid body, marker id)`` per marker column.
    marker_positions_m : ndarray, shape (n, k, 3), float64, m
        Camera frame; NaN where occluded.
    kinematics : dict of str to ndarray, shape (n,)
        Channel keys ``tf.*`` / ``pf.*``, rad or m.
    machine : dict of str to ndarray, shape (n,)
        Channel keys ``machine.<actuator>.<position|load>``, SI.
    meta : dict of str to str
        Free facts from the file (``# key: value`` lines, C3D header).
    """

    time_s: np.ndarray
    bodies: Mapping[str, BodyTrack] = field(default_factory=dict)
    marker_labels: tuple[tuple[str, int], ...] = ()
    marker_positions_m: np.ndarray | None = None
    kinematics: Mapping[str, np.ndarray] = field(default_factory=dict)
    machine: Mapping[str, np.ndarray] = field(default_factory=dict)
    meta: Mapping[str, str] = field(default_factory=dict)


# --------------------------------------------------------------------------- CSV


_KIN_COLUMN = re.compile(r'^(tf|pf)_([a-z_]+?)_(deg|rad|mm|m)$')
_MACHINE_COLUMN = re.compile(r'^([a-z_]+?)_(position|load)_(m|mm|rad|deg|n|nm)$')
_POSE_COLUMN = re.compile(r'^([a-z][a-z0-9]*)_(x|y|z)_(m|mm)$|^([a-z][a-z0-9]*)_(qx|qy|qz|qw)$')


def _column(rows: list[list[str]], index: int, name: str, path: Path) -> np.ndarray:
    out = np.empty(len(rows))
    for r, row in enumerate(rows):
        text = row[index].strip() if index < len(row) else ''
        try:
            out[r] = float(text) if text != '' else np.nan
        except ValueError:
            raise ImportDataError(f'{path}: column {name!r}, data row {r + 1}: '
                                  f'{text!r} is not a number') from None
    return out


def read_experiment_csv(path: os.PathLike | str) -> ExperimentData:
    """Parse the documented CSV layout.

    Raises
    ------
    ImportDataError
        Naming the file and the column or row at fault.
    """
    source = Path(path)
    if not source.is_file():
        raise ImportDataError(f'{source}: no such file')
    meta: dict[str, str] = {}
    lines = source.read_text(encoding='utf-8').splitlines()
    body_lines = []
    for line in lines:
        stripped = line.strip()
        if stripped.startswith('#'):
            key, sep, value = stripped[1:].partition(':')
            if sep and key.strip():
                meta[key.strip()] = value.strip()
        elif stripped:
            body_lines.append(line)
    if not body_lines:
        raise ImportDataError(f'{source}: no header row')
    table = list(csv.reader(body_lines))
    header = [h.strip().lower() for h in table[0]]
    rows = table[1:]
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise ImportDataError(f'{source}: duplicate column(s) {", ".join(dup)}')
    if 'time_s' not in header:
        raise ImportDataError(f'{source}: required column time_s is missing')
    if len(rows) < 2:
        raise ImportDataError(f'{source}: fewer than 2 data rows')
    cols = {name: _column(rows, i, name, source) for i, name in enumerate(header)}
    time_s = cols.pop('time_s')
    if not np.all(np.isfinite(time_s)) or not np.all(np.diff(time_s) > 0):
        raise ImportDataError(f'{source}: time_s must be finite and strictly increasing')

    kinematics, machine, pose_parts = {}, {}, {}
    used = set()
    for name, values in cols.items():
        if (m := _KIN_COLUMN.match(name)) is not None:
            group, dof, unit = m.groups()
            key = f'{group}.{dof}'
            spec = ch.CHANNELS_BY_KEY.get(key)
            if spec is None:
                raise ImportDataError(f'{source}: column {name!r}: unknown DOF {key!r}')
            scale = (_ANGLE if spec.si_unit == 'rad' else _LENGTH).get(unit)
            if scale is None:
                raise ImportDataError(f'{source}: column {name!r}: unit {unit} does not fit '
                                      f'{spec.label} ({spec.si_unit})')
            kinematics[key] = values * scale
            used.add(name)
        elif (m := _MACHINE_COLUMN.match(name)) is not None and m.group(1) in ch.ACTUATOR_NAMES:
            actuator, quantity, unit = m.groups()
            rotary = actuator in ch.ACTUATOR_ROTARY
            table_units = (_ANGLE if rotary else _LENGTH) if quantity == 'position' else _LOAD
            if unit not in table_units or (quantity == 'load' and unit != ('nm' if rotary
                                                                            else 'n')):
                raise ImportDataError(f'{source}: column {name!r}: unit {unit} does not fit '
                                      f'{"rotary" if rotary else "linear"} {quantity}')
            machine[f'machine.{actuator}.{quantity}'] = values * table_units[unit]
            used.add(name)
        elif (m := _POSE_COLUMN.match(name)) is not None:
            if m.group(1):
                body, part, unit = m.group(1), m.group(2), m.group(3)
                pose_parts.setdefault(body, {})[part] = values * _LENGTH[unit]
            else:
                body, part = m.group(4), m.group(5)
                pose_parts.setdefault(body, {})[part] = values
            used.add(name)
    for name in cols:
        if name.endswith('_valid') and name[:-len('_valid')] in pose_parts:
            used.add(name)
    unknown = sorted(set(cols) - used)
    if unknown:
        raise ImportDataError(f'{source}: unrecognized column(s) {", ".join(unknown)} '
                              '(see the CSV layout in the knee_bags README)')
    bodies = {}
    for body, parts in sorted(pose_parts.items()):
        missing = [p for p in POSE_FIELDS if p not in parts]
        if missing:
            raise ImportDataError(f'{source}: body {body!r} lacks column(s) '
                                  + ', '.join(f'{body}_{p}' for p in missing))
        position = np.stack([parts['x'], parts['y'], parts['z']], axis=1)
        quat = np.stack([parts['qx'], parts['qy'], parts['qz'], parts['qw']], axis=1)
        valid = np.all(np.isfinite(position), axis=1) & np.all(np.isfinite(quat), axis=1)
        if f'{body}_valid' in cols:
            valid &= cols[f'{body}_valid'] > 0.5
        norm = np.linalg.norm(np.where(np.isfinite(quat), quat, 0.0), axis=1)
        bad = valid & (np.abs(norm - 1.0) > _QUAT_TOL)
        if bad.any():
            row = int(np.flatnonzero(bad)[0]) + 1
            raise ImportDataError(f'{source}: body {body!r}, data row {row}: quaternion norm '
                                  f'{norm[row - 1]:.6f} is not 1')
        quat = np.where(valid[:, None], quat / np.where(norm > 0, norm, 1.0)[:, None], np.nan)
        position = np.where(valid[:, None], position, np.nan)
        bodies[body] = BodyTrack(np.ascontiguousarray(position), np.ascontiguousarray(quat),
                                 valid, np.zeros(len(time_s), dtype=np.int64),
                                 np.full(len(time_s), np.nan))
    for key, values in list(kinematics.items()) + list(machine.items()):
        if not np.all(np.isfinite(values)):
            row = int(np.flatnonzero(~np.isfinite(values))[0]) + 1
            raise ImportDataError(f'{source}: channel {key}: missing value in data row {row}')
    if not (bodies or kinematics or machine):
        raise ImportDataError(f'{source}: no pose, kinematics or machine columns')
    return ExperimentData(time_s=time_s, bodies=bodies, kinematics=kinematics,
                          machine=machine, meta=meta)


# --------------------------------------------------------------------------- C3D


_MARKER_LABEL = re.compile(r'^([A-Za-z][A-Za-z0-9]*)[_:\-](\d+)$')


def fit_rigid_body(local_m: np.ndarray, observed_m: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares rigid transform (Kabsch) taking local marker points to observed.

    Parameters
    ----------
    local_m : ndarray, shape (k, 3), float64, m
        Marker coordinates in the body frame, k >= 3, not collinear.
    observed_m : ndarray, shape (k, 3), float64, m
        The same markers in the camera frame.

    Returns
    -------
    R_camera_body : ndarray, shape (3, 3)
    p_camera_body_m : ndarray, shape (3,), m
    rms_m : float
        RMS residual of the fit, m.
    """
    mean_l = local_m.mean(axis=0)
    mean_o = observed_m.mean(axis=0)
    h = (local_m - mean_l).T @ (observed_m - mean_o)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    translation = mean_o - rotation @ mean_l
    residual = observed_m - (local_m @ rotation.T + translation)
    return rotation, translation, float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1))))


def quaternion_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix (3, 3)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def read_c3d(path: os.PathLike | str, *,
             body_markers: Mapping[str, Mapping[int, Sequence[float]]] | None = None
             ) -> ExperimentData:
    """Markers (and analog machine channels) of a C3D file.

    Marker labels ``<body>_<id>`` (or ``<body>:<id>``) give each marker its
    rigid body; other labels keep an empty body name. A point whose residual
    is negative or whose coordinates are not finite is occluded. Analog
    channels named like the CSV machine columns (``quadriceps_load_n`` ...)
    are sampled at each point frame. With ``body_markers`` (marker positions
    in each body's frame, m, by marker id) rigid-body poses are fitted to
    every frame with at least 3 visible markers.

    Raises
    ------
    ImportDataError
        Unreadable file, unknown length unit, bad body marker set.
    """
    import ezc3d

    source = Path(path)
    if not source.is_file():
        raise ImportDataError(f'{source}: no such file')
    try:
        c3d = ezc3d.c3d(str(source))
    except Exception as exc:  # ezc3d raises plain RuntimeError/IOError variants
        raise ImportDataError(f'{source}: not a readable C3D file ({exc})') from exc
    params = c3d['parameters']
    rate_hz = float(np.asarray(params['POINT']['RATE']['value']).ravel()[0])
    if not rate_hz > 0:
        raise ImportDataError(f'{source}: POINT:RATE is {rate_hz}')
    unit_values = params['POINT'].get('UNITS', {}).get('value', ['mm'])
    unit = (list(unit_values) or ['mm'])[0].strip().lower()
    if unit not in _LENGTH:
        raise ImportDataError(f'{source}: POINT:UNITS {unit!r} is not mm or m')
    points = np.asarray(c3d['data']['points'], dtype=np.float64)   # (4, k, n)
    n_frames = points.shape[2]
    if n_frames < 2:
        raise ImportDataError(f'{source}: fewer than 2 frames')
    first = int(c3d['header']['points']['first_frame'])
    time_s = (first + np.arange(n_frames)) / rate_hz
    labels = [str(x).strip() for x in params['POINT']['LABELS']['value']][:points.shape[1]]
    marker_labels = []
    for index, label in enumerate(labels):
        m = _MARKER_LABEL.match(label)
        marker_labels.append((m.group(1).lower(), int(m.group(2))) if m else ('', index))
    positions = np.transpose(points[:3], (2, 1, 0)) * _LENGTH[unit]   # (n, k, 3)
    residuals = np.asarray(c3d['data']['meta_points']['residuals'], dtype=np.float64)
    occluded = ~np.all(np.isfinite(positions), axis=2)
    if residuals.size:
        occluded |= residuals[0].T < 0
    positions = np.where(occluded[:, :, None], np.nan, positions)

    machine = {}
    analog_labels = [str(x).strip().lower() for x in params['ANALOG']['LABELS']['value']] \
        if 'ANALOG' in params and 'LABELS' in params['ANALOG'] else []
    analogs = np.asarray(c3d['data']['analogs'], dtype=np.float64)
    if analog_labels and analogs.size:
        analog_rate = float(np.asarray(params['ANALOG']['RATE']['value']).ravel()[0])
        ratio = analog_rate / rate_hz
        index = np.minimum(np.round(np.arange(n_frames) * ratio).astype(int),
                           analogs.shape[2] - 1)
        for a, label in enumerate(analog_labels[:analogs.shape[1]]):
            m = _MACHINE_COLUMN.match(label)
            if m is None or m.group(1) not in ch.ACTUATOR_NAMES:
                continue
            actuator, quantity, unit_name = m.groups()
            rotary = actuator in ch.ACTUATOR_ROTARY
            table_units = (_ANGLE if rotary else _LENGTH) if quantity == 'position' else _LOAD
            if unit_name not in table_units:
                raise ImportDataError(f'{source}: analog {label!r}: unit does not fit')
            machine[f'machine.{actuator}.{quantity}'] = analogs[0, a, index] * \
                table_units[unit_name]

    bodies = {}
    for body, local in sorted((body_markers or {}).items()):
        ids = sorted(local)
        columns = [marker_labels.index((body, i)) if (body, i) in marker_labels else -1
                   for i in ids]
        if any(c < 0 for c in columns) or len(ids) < 3:
            raise ImportDataError(f'{source}: body {body!r} needs >= 3 labelled markers '
                                  f'{body}_<id> for ids {ids}; file has {labels}')
        local_m = np.asarray([local[i] for i in ids], dtype=np.float64)
        pos = np.full((n_frames, 3), np.nan)
        quat = np.full((n_frames, 4), np.nan)
        valid = np.zeros(n_frames, dtype=bool)
        used = np.zeros(n_frames, dtype=np.int64)
        rms = np.full(n_frames, np.nan)
        for f in range(n_frames):
            seen = ~occluded[f, columns]
            used[f] = int(seen.sum())
            if used[f] < 3:
                continue
            rotation, translation, rms[f] = fit_rigid_body(
                local_m[seen], positions[f, np.asarray(columns)[seen]])
            pos[f], quat[f], valid[f] = translation, quaternion_from_matrix(rotation), True
        bodies[body] = BodyTrack(pos, quat, valid, used, rms)
    meta = {'c3d_file': source.name, 'point_rate_hz': f'{rate_hz:g}'}
    return ExperimentData(time_s=time_s, bodies=bodies, marker_labels=tuple(marker_labels),
                          marker_positions_m=np.ascontiguousarray(positions), machine=machine,
                          meta=meta)


# --------------------------------------------------------------------------- bag


def _time_msg(registry: TypeRegistry, ns: int) -> Any:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return registry.new('builtin_interfaces/msg/Time', sec=sec, nanosec=nsec)


def _header(registry: TypeRegistry, ns: int, frame_id: str) -> Any:
    return registry.new('std_msgs/msg/Header', stamp=_time_msg(registry, ns), frame_id=frame_id)


def _pose(registry: TypeRegistry, p: np.ndarray, q: np.ndarray) -> Any:
    return registry.new(
        'geometry_msgs/msg/Pose',
        position=registry.new('geometry_msgs/msg/Point', x=float(p[0]), y=float(p[1]),
                              z=float(p[2])),
        orientation=registry.new('geometry_msgs/msg/Quaternion', x=float(q[0]), y=float(q[1]),
                                 z=float(q[2]), w=float(q[3])))


def write_experiment_bag(data: ExperimentData, path: os.PathLike | str, *, activity: str,
                         run_id: str | None = None, side: str = 'right', start_ns: int = 0,
                         software_revision: str = '', source_file: str = '',
                         definitions: MessageDefinitions | None = None,
                         overwrite: bool = False) -> BagSummary:
    """Write experimental data as a run bag (topics in the module docstring).

    Parameters
    ----------
    data : ExperimentData
    path : path-like
        New bag directory.
    activity : str
        ``deep_knee_bend`` or ``gait`` (stored in the provenance).
    run_id : str, optional
        Default: the bag directory name.
    side : {'right', 'left'}
        Leg side written into ``KneeKinematics.side``.
    start_ns : int
        Log time of the first sample, ns.
    definitions : MessageDefinitions, optional
        Where ``knee_msgs`` definitions are found (default: ament prefixes).
    """
    if side not in ('right', 'left'):
        raise ImportDataError(f'side must be right or left, got {side!r}')
    bag = Path(path)
    registry = TypeRegistry(definitions)
    times_ns = start_ns + np.round((data.time_s - data.time_s[0]) * 1e9).astype(np.int64)
    extra = {k: str(v) for k, v in data.meta.items()}
    if source_file:
        extra['source_file'] = source_file
    extra['source'] = 'experiment'
    provenance = RunProvenance(run_id=run_id or bag.name, activity=activity, seed=None,
                               software_revision=software_revision, extra=extra)
    kinematics_cls_side = 0 if side == 'right' else 1
    nan = float('nan')
    with BagWriter(bag, registry=registry, overwrite=overwrite) as writer:
        writer.write_provenance(provenance)
        if data.bodies or data.marker_positions_m is not None:
            writer.add_topic(MOCAP_TOPIC, ch.MOCAP_FRAME_TYPE)
        if data.kinematics:
            writer.add_topic(KINEMATICS_TOPIC, ch.KINEMATICS_TYPE)
        if data.machine:
            writer.add_topic(RIG_TOPIC, ch.RIG_STATE_TYPE)
        period = float(np.median(np.diff(data.time_s)))
        for i, ns in enumerate(times_ns):
            ns = int(ns)
            if data.bodies or data.marker_positions_m is not None:
                markers = []
                if data.marker_positions_m is not None:
                    for (body, marker_id), p in zip(data.marker_labels,
                                                    data.marker_positions_m[i]):
                        visible = bool(np.all(np.isfinite(p)))
                        markers.append(registry.new(
                            'knee_msgs/msg/Marker', rigid_body=body, id=int(marker_id),
                            visible=visible,
                            position_m=registry.new('geometry_msgs/msg/Point', x=float(p[0]),
                                                    y=float(p[1]), z=float(p[2]))))
                bodies = [registry.new(
                    'knee_msgs/msg/RigidBodyPose', name=name, valid=bool(track.valid[i]),
                    markers_used=int(track.markers_used[i]), fit_rms_m=float(track.fit_rms_m[i]),
                    pose=_pose(registry, track.position_m[i], track.quaternion_xyzw[i]))
                    for name, track in data.bodies.items()]
                writer.write_message(MOCAP_TOPIC, ns, registry.new(
                    ch.MOCAP_FRAME_TYPE, header=_header(registry, ns, 'optotrak'),
                    frame_number=i, markers=markers, bodies=bodies))
            if data.kinematics:
                writer.write_message(KINEMATICS_TOPIC, ns, _kinematics_message(
                    registry, ns, kinematics_cls_side, data.kinematics, i))
            if data.machine:
                actuators = []
                for actuator in ch.ACTUATOR_NAMES:
                    pos = data.machine.get(f'machine.{actuator}.position')
                    load = data.machine.get(f'machine.{actuator}.load')
                    if pos is None and load is None:
                        continue
                    actuators.append(registry.new(
                        'knee_msgs/msg/ActuatorState', name=actuator,
                        kind=1 if actuator in ch.ACTUATOR_ROTARY else 0, mode=0,
                        position=float(pos[i]) if pos is not None else nan, velocity=nan,
                        load=float(load[i]) if load is not None else nan, setpoint=nan,
                        command=nan, output=nan, fault=0, fault_reason=''))
                writer.write_message(RIG_TOPIC, ns, registry.new(
                    ch.RIG_STATE_TYPE, header=_header(registry, ns, 'rig'), tick=i,
                    control_period_s=period, run_state=1, fault_reason='',
                    actuators=actuators))
    return writer.close()


def _kinematics_message(registry: TypeRegistry, ns: int, side: int,
                        kinematics: Mapping[str, np.ndarray], i: int) -> Any:
    def group_message(type_name: str, group: Sequence[ch.Channel]) -> Any:
        # every float field the file does not provide is NaN (fields beyond the
        # compared channels, e.g. patellar flexion relative to the tibia)
        by_field = {c.field.split('.', 1)[1]: c.key for c in group}
        values = {name: float(kinematics[by_field[name]][i])
                  if name in by_field and by_field[name] in kinematics else float('nan')
                  for name in registry.field_names(type_name)}
        return registry.new(type_name, **values)

    return registry.new(
        ch.KINEMATICS_TYPE, header=_header(registry, ns, 'femur_anatomical'), side=side,
        source='experiment', valid=True,
        tibiofemoral=group_message(ch.TIBIOFEMORAL_TYPE, ch.TIBIOFEMORAL),
        patellofemoral=group_message(ch.PATELLOFEMORAL_TYPE, ch.PATELLOFEMORAL))


def import_csv(csv_path: os.PathLike | str, bag_path: os.PathLike | str, *,
               activity: str | None = None, **kwargs: Any) -> BagSummary:
    """CSV file -> run bag. ``activity`` defaults to the file's ``# activity:`` line."""
    data = read_experiment_csv(csv_path)
    activity = activity or data.meta.get('activity', '')
    if not activity:
        raise ImportDataError(f'{csv_path}: no activity (add "# activity: deep_knee_bend" '
                              'or pass it)')
    kwargs.setdefault('side', data.meta.get('side', 'right'))
    return write_experiment_bag(data, bag_path, activity=activity,
                                source_file=Path(csv_path).name, **kwargs)


def import_c3d(c3d_path: os.PathLike | str, bag_path: os.PathLike | str, *, activity: str,
               body_markers: Mapping[str, Mapping[int, Sequence[float]]] | None = None,
               **kwargs: Any) -> BagSummary:
    """C3D file -> run bag (markers, fitted bodies, analog machine channels)."""
    data = read_c3d(c3d_path, body_markers=body_markers)
    return write_experiment_bag(data, bag_path, activity=activity,
                                source_file=Path(c3d_path).name, **kwargs)
