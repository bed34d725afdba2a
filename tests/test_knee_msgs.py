"""knee_msgs: every message, service and action part survives a CDR round trip,
and every numeric field is documented with its unit."""

import array
import importlib
import math
import random
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser import definition as d

REPO = Path(__file__).resolve().parents[1]
MSG_DIR = REPO / "src" / "knee_msgs"


def _interface_classes():
    classes = []
    for path in sorted((MSG_DIR / "msg").glob("*.msg")):
        classes.append(getattr(importlib.import_module("knee_msgs.msg"), path.stem))
    for path in sorted((MSG_DIR / "srv").glob("*.srv")):
        srv = getattr(importlib.import_module("knee_msgs.srv"), path.stem)
        classes += [srv.Request, srv.Response]
    for path in sorted((MSG_DIR / "action").glob("*.action")):
        act = getattr(importlib.import_module("knee_msgs.action"), path.stem)
        classes += [act.Goal, act.Result, act.Feedback]
    return classes


def _random_value(slot, rng: random.Random, depth=0):
    if isinstance(slot, d.BasicType):
        t = slot.typename
        if t in ("float", "double"):
            return rng.uniform(-1e3, 1e3)
        if t == "boolean":
            return rng.random() < 0.5
        if t in ("octet", "uint8", "char"):
            return rng.randint(0, 255) if t != "octet" else bytes([rng.randint(0, 255)])
        if t.startswith("uint"):
            return rng.randint(0, 2 ** min(int(t[4:]), 32) - 1)
        if t.startswith("int"):
            bits = int(t[3:])
            return rng.randint(-(2 ** (min(bits, 32) - 1)), 2 ** (min(bits, 32) - 1) - 1)
    if isinstance(slot, (d.UnboundedString, d.BoundedString)):
        return "".join(rng.choice("abcxyz_019 :") for _ in range(rng.randint(0, 12)))
    if isinstance(slot, d.NamespacedType):
        module = importlib.import_module(".".join(slot.namespaces))
        return _random_message(getattr(module, slot.name), rng, depth + 1)
    if isinstance(slot, (d.UnboundedSequence, d.BoundedSequence, d.Array)):
        n = slot.size if isinstance(slot, d.Array) else rng.randint(0, 3)
        return [_random_value(slot.value_type, rng, depth) for _ in range(n)]
    raise NotImplementedError(slot)


def _random_message(cls, rng, depth=0):
    msg = cls()
    for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, name, _random_value(slot, rng, depth))
    return msg


def _plain(value):
    if hasattr(value, "get_fields_and_field_types"):
        return {k: _plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple, array.array)) or hasattr(value, "tolist"):
        return [_plain(v) for v in (value.tolist() if hasattr(value, "tolist") else value)]
    return value


@pytest.mark.parametrize("cls", _interface_classes(), ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_cdr_round_trip(cls):
    rng = random.Random(1234)
    for _ in range(5):
        msg = _random_message(cls, rng)
        data = serialize_message(msg)
        back = deserialize_message(data, cls)
        assert _plain(back) == _plain(msg)
        # (Byte-for-byte equality of re-serialization is not asserted: rclpy
        # leaves padding bytes uninitialized; knee_bags sanitizes what it writes.)


NUMERIC = {"float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
UNITLESS_OK = ("tick", "step", "cycle", "id", "frame_number", "side", "mode", "kind", "fault", "status",
               "run_state", "request", "nfev", "nit", "temperature", "trials_", "workers", "markers_used",
               "load_kind", "seed", "cycles", "output_lengths", "next_tick")


def _numeric_field_lines(path: Path):
    for raw in path.read_text().splitlines():
        code = raw.split("#", 1)[0].strip()
        if not code or code == "---":
            continue
        parts = code.split()
        base = parts[0].split("[")[0]
        if base in NUMERIC and "=" not in code:
            yield parts[1], raw


@pytest.mark.parametrize("path", sorted(MSG_DIR.glob("*/*.*")), ids=lambda p: p.name)
def test_numeric_fields_have_units(path):
    if path.suffix not in (".msg", ".srv", ".action"):
        pytest.skip("not an interface")
    for name, raw in _numeric_field_lines(path):
        comment = raw.split("#", 1)[1] if "#" in raw else ""
        if name.startswith(UNITLESS_OK) or name in UNITLESS_OK:
            continue
        assert "[" in comment and "]" in comment, f"{path.name}: field '{name}' has no [unit] comment: {raw.strip()}"
