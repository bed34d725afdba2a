"""Graph-free message helpers: type lookup, YAML conversion, field assignment."""

from __future__ import annotations

import array
import importlib
import os
from collections import OrderedDict
from pathlib import Path
from typing import Any

import yaml


class InterfaceError(ValueError):
    """An interface name that does not resolve, or values that do not fit it."""


def split_type_name(type_name: str, kind: str = "msg") -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``) into (pkg, kind, Type)."""
    parts = type_name.strip("/").split("/")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 2:
        return parts[0], kind, parts[1]
    raise InterfaceError(f"The passed interface type is invalid: '{type_name}'")


def get_interface(type_name: str, kind: str = "msg") -> Any:
    """Import the Python class of ``pkg/msg/Type``, ``pkg/srv/Type`` or ``pkg/action/Type``."""
    pkg, sub, name = split_type_name(type_name, kind)
    try:
        module = importlib.import_module(f"{pkg}.{sub}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise InterfaceError(f"The passed {sub} type is invalid: '{type_name}'") from exc


def type_string(msg_class: Any) -> str:
    """``std_msgs/msg/String`` for a message class."""
    module = msg_class.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_class.__name__}"


def _to_plain(value: Any, *, no_arr: bool, no_str: bool) -> Any:
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_ordered_dict(value, no_arr=no_arr, no_str=no_str)
    if isinstance(value, (list, tuple, array.array)) or type(value).__module__ == "numpy":
        if hasattr(value, "tolist"):
            value = value.tolist()
        if not isinstance(value, list):
            value = [value] if not isinstance(value, (list, tuple, array.array)) else list(value)
        if no_arr:
            return f"<sequence type: {len(value)} elements>"
        return [_to_plain(v, no_arr=no_arr, no_str=no_str) for v in value]
    if isinstance(value, bytes):
        return list(value)
    if isinstance(value, str) and no_str:
        return "<string length: %d>" % len(value)
    return value


def message_to_ordered_dict(msg: Any, *, no_arr: bool = False, no_str: bool = False) -> OrderedDict:
    """Field name -> plain Python value, in definition order, like rosidl_runtime_py."""
    out: OrderedDict = OrderedDict()
    for field in msg.get_fields_and_field_types():
        out[field] = _to_plain(getattr(msg, field), no_arr=no_arr, no_str=no_str)
    return out


class _Dumper(yaml.SafeDumper):
    pass


def _represent_ordered_dict(dumper: yaml.SafeDumper, data: OrderedDict) -> Any:
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items())


_Dumper.add_representer(OrderedDict, _represent_ordered_dict)


def message_to_yaml(msg: Any, *, flow_style: bool = False, no_arr: bool = False,
                    no_str: bool = False) -> str:
    """The YAML text `ros2 topic echo` prints for one message (without the ``---``)."""
    return yaml.dump(message_to_ordered_dict(msg, no_arr=no_arr, no_str=no_str),
                     Dumper=_Dumper, allow_unicode=True, width=10**6,
                     default_flow_style=flow_style)


def message_to_csv(msg: Any) -> str:
    """Comma-separated leaf values, like `ros2 topic echo --csv`."""
    leaves: list[str] = []

    def walk(value: Any) -> None:
        if isinstance(value, dict):
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)
        else:
            leaves.append(str(value))

    walk(message_to_ordered_dict(msg))
    return ",".join(leaves)


def set_message_fields(msg: Any, values: dict, *, stamp_now: Any = None, path: str = "") -> None:
    """Assign a (YAML-parsed) dict to a message, recursively, naming the bad field on error.

    ``stamp_now`` is a callable returning a builtin_interfaces/Time; it serves
    the ``now`` keyword for time fields and ``auto`` for headers, as in ros2cli.
    """
    if not isinstance(values, dict):
        raise InterfaceError(f"{path or 'message'}: expected a mapping of field names, got {values!r}")
    fields = msg.get_fields_and_field_types()
    for name, value in values.items():
        where = f"{path}.{name}" if path else name
        if name not in fields:
            raise InterfaceError(f"{where}: {type_string(type(msg))} has no field '{name}'")
        current = getattr(msg, name)
        field_type = fields[name]
        if value == "now" and field_type == "builtin_interfaces/Time" and stamp_now:
            setattr(msg, name, stamp_now())
            continue
        if value == "auto" and field_type == "std_msgs/Header" and stamp_now:
            current.stamp = stamp_now()
            continue
        if hasattr(current, "get_fields_and_field_types"):
            set_message_fields(current, value, stamp_now=stamp_now, path=where)
            continue
        if field_type.startswith("sequence<") or "[" in field_type:
            inner = field_type[len("sequence<"):-1] if field_type.startswith("sequence<") else field_type.split("[")[0]
            inner = inner.split(",")[0]
            if "/" in inner:
                element_class = get_interface(inner)
                items = []
                for index, item in enumerate(value or []):
                    element = element_class()
                    set_message_fields(element, item, stamp_now=stamp_now, path=f"{where}[{index}]")
                    items.append(element)
                value = items
        try:
            setattr(msg, name, value)
        except (AssertionError, TypeError, ValueError) as exc:
            raise InterfaceError(f"{where}: cannot set {field_type} field to {value!r} ({exc})") from exc


def interface_file(type_name: str) -> Path:
    """The installed .msg/.srv/.action file of an interface, found via the ament index."""
    pkg, sub, name = split_type_name(type_name)
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if not prefix:
            continue
        candidate = Path(prefix) / "share" / pkg / sub / f"{name}.{sub}"
        if candidate.is_file():
            return candidate
    raise InterfaceError(f"Unknown interface '{type_name}'")


_BUILTINS = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}


def _field_base_type(type_token: str) -> str:
    base = type_token.split("[")[0]
    if base.startswith("string<=") or base.startswith("wstring<="):
        return "string"
    return base


def expand_interface(type_name: str, *, comments: str = "top") -> str:
    """Text of `ros2 interface show`: the definition with nested types expanded by tabs.

    ``comments`` is ``"top"`` (comments of the shown type only, the CLI's
    default), ``"all"`` (``--all-comments``) or ``"none"`` (``--no-comments``).
    """
    pkg, sub, _ = split_type_name(type_name)
    text = interface_file(type_name).read_text()
    lines: list[str] = []

    def emit(definition: str, owner_pkg: str, depth: int, show_comments: bool) -> None:
        for raw in definition.splitlines():
            stripped = raw.strip()
            if not stripped or stripped.startswith("#") or stripped == "---":
                if stripped == "---":
                    lines.append("\t" * depth + "---")
                elif show_comments:
                    lines.append("\t" * depth + raw.rstrip() if stripped else "")
                continue
            code = raw.split("#", 1)[0].rstrip() if not show_comments else raw.rstrip()
            lines.append("\t" * depth + code.strip() if depth else code)
            token = stripped.split()[0]
            if "=" in stripped.split("#")[0] and len(stripped.split()) >= 2 and "=" in stripped.split()[1]:
                continue  # constant
            base = _field_base_type(token)
            if base in _BUILTINS:
                continue
            nested = base if "/" in base else f"{owner_pkg}/{base}"
            if nested == "Header":
                nested = "std_msgs/Header"
            npkg, nname = nested.split("/")[0], nested.split("/")[-1]
            emit(interface_file(f"{npkg}/msg/{nname}").read_text(), npkg, depth + 1,
                 comments == "all")

    emit(text, pkg, 0, comments != "none")
    while lines and not lines[-1].strip():
        lines.pop()
    return "\n".join(lines)
