"""Which topic, type and field is which compared DOF or machine channel.

This is the only module that knows ``knee_msgs`` field names; renaming a
field means editing a string here. Values are SI (rad, m, N, N m); the
``display_scale`` turns them into the units the tables and plots show.

Kinematics come from ``knee_msgs/msg/KneeKinematics`` (fields
``tibiofemoral.*`` and ``patellofemoral.*``); machine channels from
``knee_msgs/msg/RigState`` (``actuators[]``, matched by ``name``, with
``position`` and ``load``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

KINEMATICS_TYPE = 'knee_msgs/msg/KneeKinematics'
TIBIOFEMORAL_TYPE = 'knee_msgs/msg/TibiofemoralKinematics'
PATELLOFEMORAL_TYPE = 'knee_msgs/msg/PatellofemoralKinematics'
RIG_STATE_TYPE = 'knee_msgs/msg/RigState'
MOCAP_FRAME_TYPE = 'knee_msgs/msg/MotionCaptureFrame'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'

# Default topic names; a bag with exactly one topic of the type is used whatever its name.
KINEMATICS_TOPIC = '/knee/kinematics'
EXPERIMENT_KINEMATICS_TOPIC = '/experiment/kinematics'
RIG_STATE_TOPIC = '/rig/state'
MOCAP_TOPIC = '/mocap/frame'

ACTUATOR_NAMES = ('hip_is', 'hip_flexion', 'ankle_flexion', 'ankle_ie', 'ankle_ml',
                  'ankle_vv', 'quadriceps')
ACTUATOR_ROTARY = frozenset({'hip_flexion', 'ankle_flexion', 'ankle_ie', 'ankle_vv'})

RAD_TO_DEG = 180.0 / math.pi
M_TO_MM = 1000.0


@dataclass(frozen=True)
class Channel:
    """One compared quantity.

    Attributes
    ----------
    key : str
        Stable identifier (``tf.flexion``, ``machine.quadriceps.load``).
    label : str
        Human label for tables and plots.
    group : str
        ``tibiofemoral``, ``patellofemoral`` or ``machine``.
    field : str
        Dotted field path in the source message; for machine channels
        ``<actuator name>.<field>``.
    si_unit : str
        Unit of the stored value.
    display_unit : str
        Unit shown (``deg``, ``mm``, ``N``...).
    display_scale : float
        Factor from SI to display unit.
    """

    key: str
    label: str
    group: str
    field: str
    si_unit: str
    display_unit: str
    display_scale: float


def _tf(key: str, label: str, field: str, rotation: bool) -> Channel:
    return Channel(f'tf.{key}', label, 'tibiofemoral', f'tibiofemoral.{field}',
                   'rad' if rotation else 'm', 'deg' if rotation else 'mm',
                   RAD_TO_DEG if rotation else M_TO_MM)


def _pf(key: str, label: str, field: str, rotation: bool) -> Channel:
    return Channel(f'pf.{key}', label, 'patellofemoral', f'patellofemoral.{field}',
                   'rad' if rotation else 'm', 'deg' if rotation else 'mm',
                   RAD_TO_DEG if rotation else M_TO_MM)


TIBIOFEMORAL = (
    _tf('flexion', 'TF flexion', 'flexion_rad', True),
    _tf('varus', 'TF V-V', 'varus_rad', True),
    _tf('internal_rotation', 'TF I-E', 'internal_rad', True),
    _tf('medial', 'TF M-L', 'medial_m', False),
    _tf('anterior', 'TF A-P', 'anterior_m', False),
    _tf('superior', 'TF I-S', 'superior_m', False),
)
PATELLOFEMORAL = (
    _pf('flexion', 'PF flexion', 'flexion_rad', True),
    _pf('spin', 'PF spin', 'spin_lateral_rad', True),
    _pf('tilt', 'PF tilt', 'tilt_lateral_rad', True),
    _pf('shift', 'PF M-L', 'shift_lateral_m', False),
    _pf('anterior', 'PF A-P', 'anterior_m', False),
    _pf('superior', 'PF I-S', 'superior_m', False),
)


def _machine(actuator: str, quantity: str, label: str) -> Channel:
    rotary = actuator in ACTUATOR_ROTARY
    if quantity == 'position':
        si, shown, scale = ('rad', 'deg', RAD_TO_DEG) if rotary else ('m', 'mm', M_TO_MM)
    else:
        si, shown, scale = ('N m', 'N m', 1.0) if rotary else ('N', 'N', 1.0)
    return Channel(f'machine.{actuator}.{quantity}', label, 'machine', f'{actuator}.{quantity}',
                   si, shown, scale)


MACHINE = (
    _machine('quadriceps', 'load', 'Quadriceps load'),
    _machine('hip_flexion', 'position', 'Hip flexion'),
    _machine('hip_is', 'position', 'Hip translation'),
    _machine('ankle_flexion', 'position', 'Ankle flexion'),
    _machine('hip_is', 'load', 'Hip I-S load'),
    _machine('ankle_flexion', 'load', 'Ankle flexion torque'),
    _machine('ankle_ie', 'position', 'Ankle I-E'),
    _machine('ankle_vv', 'position', 'Ankle V-V'),
    _machine('ankle_ml', 'position', 'Ankle M-L'),
    _machine('quadriceps', 'position', 'Quadriceps translation'),
)
ALL_CHANNELS = TIBIOFEMORAL + PATELLOFEMORAL + MACHINE
CHANNELS_BY_KEY = {c.key: c for c in ALL_CHANNELS}
FLEXION_KEY = 'tf.flexion'


def get_field(message: Any, path: str) -> Any:
    """Follow a dotted attribute path (``tibiofemoral.flexion_rad``).

    Raises
    ------
    KeyError
        Naming the missing field and the message type.
    """
    value = message
    for part in path.split('.'):
        try:
            value = getattr(value, part)
        except AttributeError:
            kind = getattr(message, '__msgtype__', type(message).__name__)
            raise KeyError(f'{kind} has no field {path!r} (at {part!r})') from None
    return value


def kinematics_values(message: Any) -> dict[str, float]:
    """TF and PF channel values (SI) of one ``KneeKinematics`` message."""
    return {c.key: float(get_field(message, c.field)) for c in TIBIOFEMORAL + PATELLOFEMORAL}


def kinematics_valid(message: Any) -> bool:
    """Whether a kinematics sample holds tracked (not held-over) values."""
    return bool(getattr(message, 'valid', True))


def rig_values(message: Any) -> dict[str, float]:
    """Machine channel values (SI) of one ``RigState`` message (present ones only)."""
    by_name = {a.name: a for a in get_field(message, 'actuators')}
    out = {}
    for channel in MACHINE:
        actuator, quantity = channel.field.split('.')
        if actuator in by_name:
            out[channel.key] = float(get_field(by_name[actuator], quantity))
    return out
