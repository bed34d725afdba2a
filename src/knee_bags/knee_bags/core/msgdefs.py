"""Message definitions as rosbag2 stores them: schema text and type hashes.

Data form
---------
A schema is the UTF-8 text rosbag2 (Jazzy) writes into an MCAP ``Schema``
record with encoding ``ros2msg``: the ``.msg`` file of the top-level type,
followed for every (transitively) nested type by::

    \\n================================================================================\\nMSG: pkg/Type\\n<text of pkg/msg/Type.msg>

Nested types are visited depth first, each type's dependencies in sorted
order, every type once.

Definitions are read from the installed ``share/<pkg>/msg/<Type>.msg`` files
of the ament prefixes (``AMENT_PREFIX_PATH``; the running interpreter's prefix
is searched too when it carries an ament resource index, as in a wheel-based
ROS install). Extra source directories laid out as ``<dir>/<pkg>/msg/*.msg``
can be given, so unbuilt interface packages (a workspace's ``src``) work.
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Iterable, Sequence

SEPARATOR = '=' * 80
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
    'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})
_ARRAY_SUFFIX = re.compile(r'\[[^\]]*\]$')
_BOUNDED_STRING = re.compile(r'^(w?string)<=\d+$')
_MSG_HEADER = re.compile(r'^MSG: (\S+)$', re.MULTILINE)


class MessageDefinitionError(LookupError):
    """A message type's definition could not be found or parsed."""


def split_type_name(type_name: str) -> tuple[str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, Type)``.

    Parameters
    ----------
    type_name : str
        ROS 2 interface name.

    Returns
    -------
    tuple of str
        Package and message name.

    Raises
    ------
    MessageDefinitionError
        If the name has neither form.
    """
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(
        f'message type {type_name!r} is not of the form pkg/msg/Type')


def full_type_name(type_name: str) -> str:
    """Return the ``pkg/msg/Type`` form of a message type name."""
    pkg, name = split_type_name(type_name)
    return f'{pkg}/msg/{name}'


def ament_prefixes() -> list[Path]:
    """Ament install prefixes to search, in priority order.

    Returns
    -------
    list of pathlib.Path
        ``AMENT_PREFIX_PATH`` entries, then ``sys.prefix`` if it holds an
        ament resource index and is not already listed.
    """
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    own = Path(sys.prefix)
    if (own / 'share' / 'ament_index' / 'resource_index' / 'packages').is_dir() \
            and own not in prefixes:
        prefixes.append(own)
    return prefixes


def field_dependencies(msg_text: str, package: str) -> list[str]:
    """Nested message types a ``.msg`` text refers to.

    Parameters
    ----------
    msg_text : str
        Contents of a ``.msg`` file.
    package : str
        Package the file belongs to (resolves unqualified type names).

    Returns
    -------
    list of str
        Sorted unique ``pkg/Type`` names (constants and primitives excluded).
    """
    deps = set()
    for raw_line in msg_text.splitlines():
        line = raw_line.strip()
        if not line or line.startswith('#'):
            continue
        type_token = line.split()[0]
        base = _ARRAY_SUFFIX.sub('', type_token)
        if base in PRIMITIVE_TYPES or _BOUNDED_STRING.match(base):
            continue
        if '/' in base:
            pkg, name = split_type_name(base)
        elif base == 'Header':
            pkg, name = 'std_msgs', 'Header'
        else:
            pkg, name = package, base
        deps.add(f'{pkg}/{name}')
    return sorted(deps)


def first_field_type(msg_text: str, package: str) -> str | None:
    """Type of the first field (not constant) of a ``.msg`` text, ``pkg/Type`` or primitive.

    Returns ``None`` for a message without fields.
    """
    for raw_line in msg_text.splitlines():
        line = raw_line.split('#', 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) >= 2 and '=' in line.split(None, 1)[1].split()[0]:
            continue  # a constant: TYPE NAME=VALUE
        deps = field_dependencies(line, package)
        return deps[0] if deps else parts[0]
    return None


class MessageDefinitions:
    """Finds ``.msg`` files and builds rosbag2 schema texts and type hashes.

    Parameters
    ----------
    source_dirs : sequence of path-like, optional
        Directories laid out as ``<dir>/<pkg>/msg/<Type>.msg`` searched before
        the ament prefixes (for interface packages that are not built yet).
    prefixes : sequence of path-like, optional
        Ament prefixes; default :func:`ament_prefixes`.
    """

    def __init__(self, source_dirs: Sequence[os.PathLike | str] = (),
                 prefixes: Sequence[os.PathLike | str] | None = None) -> None:
        self._source_dirs = [Path(d) for d in source_dirs]
        self._prefixes = [Path(p) for p in (ament_prefixes() if prefixes is None else prefixes)]
        self._text_cache: dict[str, tuple[str, Path]] = {}

    def _candidates(self, pkg: str, name: str) -> Iterable[Path]:
        for directory in self._source_dirs:
            yield directory / pkg / 'msg' / f'{name}.msg'
        for prefix in self._prefixes:
            yield prefix / 'share' / pkg / 'msg' / f'{name}.msg'

    def msg_file(self, type_name: str) -> Path:
        """Path of the ``.msg`` file of a type.

        Raises
        ------
        MessageDefinitionError
            Naming the type and the places searched when no file exists.
        """
        return self._load(type_name)[1]

    def _load(self, type_name: str) -> tuple[str, Path]:
        pkg, name = split_type_name(type_name)
        key = f'{pkg}/{name}'
        if key not in self._text_cache:
            tried = []
            for path in self._candidates(pkg, name):
                tried.append(str(path))
                if path.is_file():
                    self._text_cache[key] = (path.read_text(encoding='utf-8'), path)
                    break
            else:
                raise MessageDefinitionError(
                    f'no definition for message type {type_name!r}; searched: '
                    + (', '.join(tried) if tried else
                       'nothing (AMENT_PREFIX_PATH is empty and no source dirs given)'))
        return self._text_cache[key]

    def msg_text(self, type_name: str) -> str:
        """Contents of a type's ``.msg`` file."""
        return self._load(type_name)[0]

    def schema_text(self, type_name: str) -> str:
        """Full concatenated definition in rosbag2's ``ros2msg`` schema format.

        Parameters
        ----------
        type_name : str
            ``pkg/msg/Type``.

        Returns
        -------
        str
            Top-level text, then one ``MSG:`` section per nested type.
        """
        pkg, name = split_type_name(type_name)
        top = f'{pkg}/{name}'
        parts = [self.msg_text(top)]
        seen = {top}

        def visit(current: str) -> None:
            current_pkg, _ = split_type_name(current)
            for dep in field_dependencies(self.msg_text(current), current_pkg):
                if dep in seen:
                    continue
                seen.add(dep)
                parts.append(f'\n{SEPARATOR}\nMSG: {dep}\n{self.msg_text(dep)}')
                visit(dep)

        visit(top)
        return ''.join(parts)

    def type_hash(self, type_name: str) -> str:
        """REP-2011 type description hash (``RIHS01_...``), or ``''``.

        Read from the ``<Type>.json`` that rosidl installs beside a ``.msg``
        identical to the definition in use; an unbuilt (or since edited)
        source definition has none.
        """
        text = self.msg_text(type_name)
        pkg, name = split_type_name(type_name)
        # the json of any installed copy whose .msg is identical to the one in use
        path = next((c.with_suffix('.json') for c in self._candidates(pkg, name)
                     if c.with_suffix('.json').is_file() and c.is_file()
                     and c.read_text(encoding='utf-8') == text), None)
        if path is None:
            return ''
        try:
            data = json.loads(path.read_text(encoding='utf-8'))
        except json.JSONDecodeError as exc:
            raise MessageDefinitionError(f'{path}: not valid JSON ({exc})') from exc
        wanted = full_type_name(type_name)
        for entry in data.get('type_hashes', []):
            if entry.get('type_name') == wanted:
                return str(entry.get('hash_string', ''))
        return ''


def split_schema_text(schema_text: str, type_name: str) -> dict[str, str]:
    """Split a concatenated schema into one ``.msg`` text per type.

    Parameters
    ----------
    schema_text : str
        rosbag2 ``ros2msg`` schema.
    type_name : str
        Name of the top-level type.

    Returns
    -------
    dict
        ``pkg/msg/Type`` -> ``.msg`` text, top-level type first.
    """
    sections = schema_text.split(f'\n{SEPARATOR}\n')
    out = {full_type_name(type_name): sections[0]}
    for section in sections[1:]:
        head, _, body = section.partition('\n')
        match = _MSG_HEADER.match(head)
        if match is None:
            raise MessageDefinitionError(
                f'schema of {type_name!r}: section header {head!r} is not "MSG: pkg/Type"')
        out[full_type_name(match.group(1))] = body
    return out
