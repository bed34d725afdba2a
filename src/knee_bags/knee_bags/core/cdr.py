"""CDR (de)serialization through a rosbags typestore fed from schema texts.

Why a sanitizer
---------------
Fast-CDR, behind ``rclpy.serialization.serialize_message`` and every rmw
publisher, sizes its buffer for the worst-case alignment of elements an empty
sequence does not have, and leaves those trailing bytes (and alignment
padding) uninitialized. Strict readers (rosbags) reject a buffer longer than
its content. :meth:`TypeRegistry.sanitize` decodes the payload (ignoring
trailing bytes) and re-encodes it on rosbags' deterministic path, so every
byte written to a bag is defined and the same message always gives the same
bytes.
"""

from __future__ import annotations

import struct
from typing import Any

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.base import TypesysError

from .msgdefs import MessageDefinitions, first_field_type, full_type_name, split_schema_text

__all__ = ['CdrError', 'TypeRegistry', 'SerdeError']


class CdrError(ValueError):
    """A payload could not be decoded as the named type."""


def header_stamp_ns(cdr: bytes | memoryview) -> int:
    """``header.stamp`` (ns) of a CDR payload whose first field is a std_msgs/Header.

    Parameters
    ----------
    cdr : bytes
        Payload with encapsulation header; ``builtin_interfaces/Time`` is the
        first 8 bytes of the body (int32 sec, uint32 nanosec).

    Raises
    ------
    CdrError
        If the payload is too short or not plain CDR.
    """
    view = memoryview(cdr)
    if len(view) < 12 or bytes(view[:2]) not in (b'\x00\x00', b'\x00\x01'):
        raise CdrError('payload too short or not plain CDR for a header stamp')
    order = '<' if view[1] else '>'
    sec, nanosec = struct.unpack_from(f'{order}iI', view, 4)
    return sec * 1_000_000_000 + nanosec


class TypeRegistry:
    """Message classes and CDR codecs for the types of one or more bags.

    Parameters
    ----------
    definitions : MessageDefinitions, optional
        Where to find ``.msg`` files for types registered by name only
        (:meth:`ensure`). Types registered from a bag's schema text never need
        it.
    """

    def __init__(self, definitions: MessageDefinitions | None = None) -> None:
        self.store = get_typestore(Stores.EMPTY)
        self._definitions = definitions
        self._schemas: dict[str, str] = {}

    @property
    def definitions(self) -> MessageDefinitions:
        """The definition source (created on first use)."""
        if self._definitions is None:
            self._definitions = MessageDefinitions()
        return self._definitions

    def add_schema(self, type_name: str, schema_text: str) -> None:
        """Register a type and its nested types from a ``ros2msg`` schema.

        Parameters
        ----------
        type_name : str
            ``pkg/msg/Type`` of the top-level type.
        schema_text : str
            Concatenated definition (see :mod:`knee_bags.core.msgdefs`).

        Raises
        ------
        CdrError
            If the text does not parse or contradicts a registered type.
        """
        name = full_type_name(type_name)
        if self._schemas.get(name) == schema_text:
            return
        try:
            types = get_types_from_msg(schema_text, name)
            self.store.register(types)
        except TypesysError as exc:
            raise CdrError(f'schema of {name!r} does not parse or conflicts: {exc}') from exc
        self._schemas[name] = schema_text

    def ensure(self, type_name: str) -> str:
        """Register a type from the installed definitions; return its schema.

        Raises
        ------
        knee_bags.core.msgdefs.MessageDefinitionError
            If no ``.msg`` file is found.
        """
        name = full_type_name(type_name)
        if name not in self._schemas:
            self.add_schema(name, self.definitions.schema_text(name))
        return self._schemas[name]

    def has_header(self, type_name: str) -> bool:
        """Whether a registered type's first field is a ``std_msgs/Header``."""
        name = full_type_name(type_name)
        pkg = name.split('/')[0]
        text = split_schema_text(self._schemas[name], name)[name]
        return first_field_type(text, pkg) == 'std_msgs/Header'

    def schema(self, type_name: str) -> str:
        """Schema text a type was registered with."""
        return self._schemas[full_type_name(type_name)]

    def message_class(self, type_name: str) -> type:
        """Dataclass of a registered type (``pkg/msg/Type``)."""
        return self.store.types[full_type_name(type_name)]

    def field_names(self, type_name: str) -> list[str]:
        """Field names of a registered type, in definition order."""
        import dataclasses

        return [f.name for f in dataclasses.fields(self.message_class(type_name))
                if f.name != '__msgtype__']

    def new(self, type_name: str, **fields: Any) -> Any:
        """Build a message of a registered type from field values.

        Missing fields are an error (rosbags classes have no defaults), which
        names the field.
        """
        cls = self.message_class(type_name)
        try:
            return cls(**fields)
        except TypeError as exc:
            raise CdrError(f'{type_name}: {exc}') from exc

    def deserialize(self, cdr: bytes | memoryview, type_name: str) -> Any:
        """Decode a CDR payload strictly (trailing garbage is an error)."""
        try:
            return self.store.deserialize_cdr(cdr, full_type_name(type_name))
        except SerdeError as exc:
            raise CdrError(f'{type_name}: {exc}') from exc

    def serialize(self, message: Any, type_name: str | None = None) -> bytes:
        """Encode a rosbags message object as little-endian CDR."""
        name = full_type_name(type_name or message.__msgtype__)
        return bytes(self.store.serialize_cdr(message, name))

    def decode_lenient(self, cdr: bytes | memoryview, type_name: str) -> Any:
        """Decode a payload, ignoring bytes after the message's content.

        Raises
        ------
        CdrError
            If the header is not plain CDR or the content is truncated.
        """
        name = full_type_name(type_name)
        view = memoryview(cdr)
        if len(view) < 4 or bytes(view[:2]) not in (b'\x00\x00', b'\x00\x01'):
            raise CdrError(f'{name}: payload is not plain CDR (encapsulation header)')
        msgdef = self.store.get_msgdef(name)
        func = msgdef.deserialize_cdr_le if view[1] else msgdef.deserialize_cdr_be
        try:
            message, _ = func(view[4:], 0, msgdef.cls, self.store)
        except (struct.error, ValueError, UnicodeDecodeError, IndexError) as exc:
            raise CdrError(f'{name}: payload does not decode ({exc})') from exc
        return message

    def sanitize(self, cdr: bytes | memoryview, type_name: str) -> bytes:
        """Canonical little-endian CDR of a payload (defined padding, no tail).

        Parameters
        ----------
        cdr : bytes
            Serialized message, possibly from Fast-CDR with undefined bytes.
        type_name : str
            Its type (must be registered).

        Returns
        -------
        bytes
            Payload that :meth:`deserialize` accepts and that is identical for
            identical messages.
        """
        return self.serialize(self.decode_lenient(cdr, type_name), type_name)
