"""Bags in rosbag2's MCAP layout: writing, reading, recovery and ``info``.

Layout
------
A bag is a directory ``<dir>/`` holding ``metadata.yaml`` (rosbag2 bagfile
information, format version 9 as written by Jazzy) and ``<dir name>_0.mcap``.
The MCAP file has profile ``ros2``; one schema per type (encoding
``ros2msg``, the concatenated definition of :mod:`knee_bags.core.msgdefs`),
one channel per topic (message encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``), and chunked messages whose
``log_time`` is whatever clock the producer stamped with (simulation time
for kneesim runs), in ns.

Self-description
----------------
Run provenance (:class:`RunProvenance`) is written as an MCAP metadata
record ``kneesim.run`` (flat string map), a record ``kneesim.mesh_sha256``
and one attachment per resolved configuration file
(``kneesim/config/<name>.yaml``), all before the first message, so even a
bag cut short by a crash carries them.

Crash safety
------------
Messages are buffered in an in-memory chunk; a chunk goes to the file when it
holds more than ``chunk_size_bytes`` or spans more than
``chunk_duration_ns`` of log time, or on :meth:`BagWriter.flush`. A process
killed with SIGKILL therefore loses at most the chunk in progress;
:func:`recover_bag` rewrites every complete chunk into a valid bag.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import struct
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .cdr import TypeRegistry
from .msgdefs import MessageDefinitions, full_type_name

METADATA_FILE = 'metadata.yaml'
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
PROFILE = 'ros2'
LIBRARY = 'knee_bags 0.1.0'
RUN_RECORD = 'kneesim.run'
MESH_RECORD = 'kneesim.mesh_sha256'
CONFIG_ATTACHMENT_PREFIX = 'kneesim/config/'
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


class BagError(RuntimeError):
    """A bag is missing, malformed, or used inconsistently; names the path."""


# --------------------------------------------------------------------------- QoS


@dataclass(frozen=True)
class QosProfile:
    """Offered QoS of a topic's publisher, as rosbag2 stores it.

    Enumerations are rosbag2's lower-case names (``keep_last``,
    ``reliable``, ``best_effort``, ``volatile``, ``transient_local``,
    ``automatic``, ``unknown`` ...). Durations are ``(sec, nsec)``;
    ``None`` means infinite.
    """

    history: str = 'unknown'
    depth: int = 0
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] | None = None
    lifespan: tuple[int, int] | None = None
    liveliness: str = 'automatic'
    liveliness_lease_duration: tuple[int, int] | None = None
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Mapping in metadata.yaml version 9 form."""
        def dur(value: tuple[int, int] | None) -> dict[str, int]:
            if value is None:
                return dict(INFINITE_DURATION)
            return {'sec': int(value[0]), 'nsec': int(value[1])}

        return {
            'history': self.history,
            'depth': int(self.depth),
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': dur(self.deadline),
            'lifespan': dur(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': dur(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> 'QosProfile':
        """Inverse of :meth:`to_dict` (integer enums of older bags accepted)."""
        int_names = {
            'history': {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'},
            'reliability': {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                            4: 'best_available'},
            'durability': {0: 'system_default', 1: 'transient_local', 2: 'volatile',
                           3: 'unknown', 4: 'best_available'},
            'liveliness': {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic',
                           4: 'unknown', 5: 'best_available'},
        }

        def name(key: str) -> str:
            value = data.get(key, 'unknown')
            if isinstance(value, int):
                return int_names[key].get(value, 'unknown')
            return str(value).lower()

        def dur(key: str) -> tuple[int, int] | None:
            value = data.get(key) or INFINITE_DURATION
            pair = (int(value['sec']), int(value['nsec']))
            return None if pair == (INFINITE_DURATION['sec'], INFINITE_DURATION['nsec']) else pair

        return cls(history=name('history'), depth=int(data.get('depth', 0)),
                   reliability=name('reliability'), durability=name('durability'),
                   deadline=dur('deadline'), lifespan=dur('lifespan'),
                   liveliness=name('liveliness'),
                   liveliness_lease_duration=dur('liveliness_lease_duration'),
                   avoid_ros_namespace_conventions=bool(
                       data.get('avoid_ros_namespace_conventions', False)))


DEFAULT_QOS = QosProfile()
LATCHED_QOS = QosProfile(history='keep_last', depth=1, durability='transient_local')


def _dump_qos_list(profiles: Sequence[QosProfile]) -> str:
    return yaml.safe_dump([p.to_dict() for p in profiles], default_flow_style=False,
                          sort_keys=False).strip() if profiles else ''


# --------------------------------------------------------------------------- provenance


@dataclass(frozen=True)
class RunProvenance:
    """What a run needs to be re-run: configs, seed, mesh hashes, revision.

    Parameters
    ----------
    run_id : str
        Unique name of the run.
    activity : str
        Activity name (``deep_knee_bend``, ``gait``, ...).
    seed : int or None
        Seed of the run's random number generator.
    software_revision : str
        Version control revision of the software that produced the run.
    configs : mapping of str to str
        Resolved configuration files by name (``specimen``, ``rig``,
        ``activity`` ...), YAML text.
    mesh_sha256 : mapping of str to str
        SHA-256 hex digest of every mesh file the run used, by path.
    extra : mapping of str to str
        Further string facts (source of an imported experiment, ...).
    """

    run_id: str
    activity: str
    seed: int | None
    software_revision: str
    configs: Mapping[str, str] = field(default_factory=dict)
    mesh_sha256: Mapping[str, str] = field(default_factory=dict)
    extra: Mapping[str, str] = field(default_factory=dict)

    def record(self) -> dict[str, str]:
        """Flat string map stored in the ``kneesim.run`` metadata record."""
        out = {str(k): str(v) for k, v in self.extra.items()}
        out.update({
            'run_id': self.run_id,
            'activity': self.activity,
            'seed': '' if self.seed is None else str(int(self.seed)),
            'software_revision': self.software_revision,
            'configs': ','.join(sorted(self.configs)),
        })
        return out

    @classmethod
    def from_records(cls, run: Mapping[str, str], meshes: Mapping[str, str],
                     configs: Mapping[str, str]) -> 'RunProvenance':
        """Rebuild from the records and attachments :meth:`record` produced."""
        fixed = {'run_id', 'activity', 'seed', 'software_revision', 'configs'}
        seed_text = run.get('seed', '')
        return cls(run_id=run.get('run_id', ''), activity=run.get('activity', ''),
                   seed=int(seed_text) if seed_text else None,
                   software_revision=run.get('software_revision', ''),
                   configs=dict(configs), mesh_sha256=dict(meshes),
                   extra={k: v for k, v in run.items() if k not in fixed})


# --------------------------------------------------------------------------- writer


@dataclass
class _TopicState:
    name: str
    type_name: str
    channel_id: int
    qos: tuple[QosProfile, ...]
    type_hash: str
    count: int = 0
    sequence: int = 0


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type_name: str
    message_count: int
    serialization_format: str = 'cdr'
    qos: tuple[QosProfile, ...] = ()
    type_hash: str = ''


@dataclass(frozen=True)
class BagSummary:
    """Counts and time span of a bag (what ``ros2 bag info`` shows).

    ``start_ns``/``end_ns`` are the first/last ``log_time``, ns.
    """

    path: Path
    files: tuple[str, ...]
    storage_id: str
    ros_distro: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    size_bytes: int
    custom_data: Mapping[str, str] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        """Last minus first log time, ns (0 for an empty bag)."""
        return max(0, self.end_ns - self.start_ns)


_COMPRESSION = {'none': CompressionType.NONE, '': CompressionType.NONE,
                'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}


def _mcap_name(bag_dir: Path) -> str:
    return f'{bag_dir.name}_0.mcap'


class BagWriter:
    """Write one rosbag2-layout MCAP bag.

    Parameters
    ----------
    path : path-like
        Bag directory to create. It must not exist unless ``overwrite``.
    chunk_size_bytes : int
        Uncompressed chunk size at which a chunk is written out; the most a
        crash can lose.
    chunk_duration_ns : int or None
        Also write the chunk out once it spans this much log time, ns.
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression.
    registry : TypeRegistry, optional
        Type source (shared with a reader to copy bags).
    definitions : MessageDefinitions, optional
        Where to find ``.msg`` files for :meth:`add_topic` without a schema.
    sanitize : bool
        Re-encode raw payloads canonically (see :mod:`knee_bags.core.cdr`).
    custom_data : mapping of str to str, optional
        Written to ``custom_data`` of metadata.yaml.
    overwrite : bool
        Replace an existing directory.

    Raises
    ------
    BagError
        If ``path`` exists and ``overwrite`` is false, or a parameter is bad.
    """

    def __init__(self, path: os.PathLike | str, *, chunk_size_bytes: int = 256 * 1024,
                 chunk_duration_ns: int | None = None, compression: str = 'zstd',
                 registry: TypeRegistry | None = None,
                 definitions: MessageDefinitions | None = None, sanitize: bool = True,
                 custom_data: Mapping[str, str] | None = None, overwrite: bool = False) -> None:
        self.path = Path(path)
        if compression not in _COMPRESSION:
            raise BagError(f'compression {compression!r} is not one of zstd, lz4, none')
        if chunk_size_bytes <= 0:
            raise BagError(f'chunk_size_bytes must be positive, got {chunk_size_bytes}')
        if chunk_duration_ns is not None and chunk_duration_ns <= 0:
            raise BagError(f'chunk_duration_ns must be positive, got {chunk_duration_ns}')
        if self.path.exists():
            if not overwrite:
                raise BagError(f'{self.path}: output bag directory already exists')
            shutil.rmtree(self.path)
        self.path.mkdir(parents=True)
        self.registry = registry if registry is not None else TypeRegistry(definitions)
        self.sanitize = sanitize
        self.custom_data = dict(custom_data or {})
        self._chunk_duration_ns = chunk_duration_ns
        self._chunk_start_ns: int | None = None
        self._file_name = _mcap_name(self.path)
        self._file = open(self.path / self._file_name, 'wb')  # noqa: SIM115 (closed in close())
        self._mcap = Writer(self._file, chunk_size=chunk_size_bytes,
                            compression=_COMPRESSION[compression])
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        self._file.flush()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _TopicState] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False
        self._summary: BagSummary | None = None

    # -- context manager
    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def mcap_path(self) -> Path:
        """Path of the MCAP file being written."""
        return self.path / self._file_name

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics added so far, with their message counts."""
        return {t.name: TopicInfo(t.name, t.type_name, t.count, 'cdr', t.qos, t.type_hash)
                for t in self._topics.values()}

    def add_topic(self, topic: str, type_name: str, *,
                  qos: Sequence[QosProfile] = (DEFAULT_QOS,),
                  schema_text: str | None = None, type_hash: str | None = None) -> None:
        """Declare a topic (idempotent for the same type).

        Parameters
        ----------
        topic : str
            Absolute topic name.
        type_name : str
            ``pkg/msg/Type``.
        qos : sequence of QosProfile
            Offered QoS of the publishers, stored for replay.
        schema_text : str, optional
            Concatenated definition; default: built from installed ``.msg``.
        type_hash : str, optional
            ``RIHS01_...``; default: from the installed type description.

        Raises
        ------
        BagError
            If the topic exists with another type, or the name is not absolute.
        """
        self._check_open()
        name = full_type_name(type_name)
        if not topic.startswith('/'):
            raise BagError(f'{self.path}: topic {topic!r} is not absolute (must start with /)')
        if topic in self._topics:
            if self._topics[topic].type_name != name:
                raise BagError(f'{self.path}: topic {topic} already has type '
                               f'{self._topics[topic].type_name}, not {name}')
            return
        if schema_text is None:
            schema_text = self.registry.ensure(name)
        else:
            self.registry.add_schema(name, schema_text)
        if type_hash is None:
            try:
                type_hash = self.registry.definitions.type_hash(name)
            except LookupError:
                type_hash = ''
        if name not in self._schemas:
            self._schemas[name] = self._mcap.register_schema(
                name=name, encoding='ros2msg', data=schema_text.encode('utf-8'))
        channel_id = self._mcap.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[name],
            metadata={'offered_qos_profiles': _dump_qos_list(list(qos)),
                      'topic_type_hash': type_hash})
        self._topics[topic] = _TopicState(topic, name, channel_id, tuple(qos), type_hash)

    def write(self, topic: str, log_time_ns: int, cdr: bytes, *,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        log_time_ns : int
            Receive/log time, ns (simulation time for kneesim runs).
        cdr : bytes
            CDR payload with its 4-byte encapsulation header.
        publish_time_ns : int, optional
            Publication time, ns; default ``log_time_ns``.
        """
        self._check_open()
        state = self._topics.get(topic)
        if state is None:
            raise BagError(f'{self.path}: topic {topic!r} was not added (add_topic first)')
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise BagError(f'{self.path}: negative log time {log_time_ns} on {topic}')
        data = self.registry.sanitize(cdr, state.type_name) if self.sanitize else bytes(cdr)
        if (self._chunk_duration_ns is not None and self._chunk_start_ns is not None
                and log_time_ns - self._chunk_start_ns > self._chunk_duration_ns):
            self.flush()
        self._mcap.add_message(channel_id=state.channel_id, log_time=log_time_ns, data=data,
                               publish_time=log_time_ns if publish_time_ns is None
                               else int(publish_time_ns), sequence=state.sequence)
        state.sequence = (state.sequence + 1) & 0xFFFFFFFF
        state.count += 1
        if self._chunk_start_ns is None:
            self._chunk_start_ns = log_time_ns
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns,
                                                                          log_time_ns)
        self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
        # The mcap writer writes a finished chunk into our buffered file; push it to the OS
        # now so that a SIGKILL cannot lose it.
        self._file.flush()

    def write_message(self, topic: str, log_time_ns: int, message: Any, *,
                      type_name: str | None = None) -> None:
        """Append a rosbags message object (adds the topic on first use)."""
        name = full_type_name(type_name or message.__msgtype__)
        if topic not in self._topics:
            self.add_topic(topic, name)
        payload = self.registry.serialize(message, name)
        saved, self.sanitize = self.sanitize, False
        try:
            self.write(topic, log_time_ns, payload)
        finally:
            self.sanitize = saved

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record (string map) now."""
        self._check_open()
        self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        self._file.flush()

    def add_attachment(self, name: str, data: bytes, media_type: str, *,
                       log_time_ns: int = 0) -> None:
        """Write an MCAP attachment now."""
        self._check_open()
        self._mcap.add_attachment(create_time=0, log_time=int(log_time_ns), name=name,
                                  media_type=media_type, data=bytes(data))
        self._file.flush()

    def write_provenance(self, provenance: RunProvenance) -> None:
        """Write run provenance records and config attachments (call first)."""
        self.add_metadata(RUN_RECORD, provenance.record())
        self.add_metadata(MESH_RECORD, dict(provenance.mesh_sha256))
        for name, text in sorted(provenance.configs.items()):
            self.add_attachment(f'{CONFIG_ATTACHMENT_PREFIX}{name}.yaml', text.encode('utf-8'),
                                'application/yaml')
        self.custom_data.update({f'kneesim.{k}': v for k, v in provenance.record().items()
                                 if k in ('run_id', 'activity', 'seed', 'software_revision')})

    def flush(self) -> None:
        """Write the chunk in progress to the file (readable after a crash)."""
        self._check_open()
        self._mcap.flush()
        self._file.flush()
        self._chunk_start_ns = None

    def close(self) -> BagSummary:
        """Finish the MCAP (summary, indexes) and write metadata.yaml.

        Returns
        -------
        BagSummary
            Counts and span of the finished bag. Idempotent.
        """
        if self._closed:
            assert self._summary is not None
            return self._summary
        meta = self._bagfile_information()
        self._mcap.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(meta, sort_keys=False)})
        self._mcap.finish()
        self._file.close()
        meta['files'][0]['path'] = self._file_name
        write_metadata_yaml(self.path, meta)
        self._closed = True
        self._summary = summarize_bag(self.path)
        return self._summary

    def _bagfile_information(self) -> dict[str, Any]:
        start = self._start_ns or 0
        end = self._end_ns or 0
        return build_bagfile_information(
            file_name=self._file_name, start_ns=start, end_ns=end,
            topics=list(self.topics.values()), custom_data=self.custom_data)

    def _check_open(self) -> None:
        if getattr(self, '_closed', False):
            raise BagError(f'{self.path}: bag writer is closed')


def build_bagfile_information(*, file_name: str, start_ns: int, end_ns: int,
                              topics: Sequence[TopicInfo],
                              custom_data: Mapping[str, str] | None) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping (version 9, one file).

    Parameters
    ----------
    file_name : str
        MCAP file name relative to the bag directory.
    start_ns, end_ns : int
        First and last log time, ns.
    topics : sequence of TopicInfo
        Topics with message counts.
    custom_data : mapping, optional
        User key/values (``None`` when empty, like rosbag2).
    """
    count = sum(t.message_count for t in topics)
    duration = max(0, end_ns - start_ns)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_ID,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start_ns},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name,
                'type': t.type_name,
                'serialization_format': t.serialization_format,
                'offered_qos_profiles': [q.to_dict() for q in t.qos],
                'type_description_hash': t.type_hash,
            }, 'message_count': t.message_count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name,
                   'starting_time': {'nanoseconds_since_epoch': start_ns},
                   'duration': {'nanoseconds': duration},
                   'message_count': count}],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }


def write_metadata_yaml(bag_dir: Path, info: Mapping[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temp file then rename)."""
    target = Path(bag_dir) / METADATA_FILE
    tmp = target.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': dict(info)},
                                  sort_keys=False, default_flow_style=False), encoding='utf-8')
    tmp.replace(target)
    return target


def read_metadata_yaml(bag_dir: os.PathLike | str) -> dict[str, Any]:
    """Parse a bag's ``metadata.yaml``.

    Raises
    ------
    BagError
        If missing or not rosbag2 bagfile information.
    """
    path = Path(bag_dir) / METADATA_FILE
    if not path.is_file():
        raise BagError(f'{path}: no metadata.yaml (a crashed recording? try recover)')
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as exc:
        raise BagError(f'{path}: not valid YAML ({exc})') from exc
    if not isinstance(data, dict) or 'rosbag2_bagfile_information' not in data:
        raise BagError(f'{path}: no rosbag2_bagfile_information mapping')
    return data['rosbag2_bagfile_information']


# --------------------------------------------------------------------------- reader


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: topic, type, log time (ns) and CDR bytes."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    publish_time_ns: int = 0


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'{path}: no such bag (directory or .mcap file)')
    meta_path = path / METADATA_FILE
    if meta_path.is_file():
        info = read_metadata_yaml(path)
        if info.get('storage_identifier') != STORAGE_ID:
            raise BagError(f'{meta_path}: storage_identifier is '
                           f'{info.get("storage_identifier")!r}, not {STORAGE_ID!r}')
        files = [path / p for p in info.get('relative_file_paths', [])]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f'{meta_path}: listed file(s) missing: {", ".join(missing)}')
        return files
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: no metadata.yaml and no .mcap file')
    return files


class BagReader:
    """Read a rosbag2 MCAP bag (directory or single ``.mcap`` file).

    Parameters
    ----------
    path : path-like
        Bag directory (with metadata.yaml) or ``.mcap`` file.
    registry : TypeRegistry, optional
        Shared type registry; the bag's schemas are added to it.

    Raises
    ------
    BagError
        If the bag is missing, not MCAP/ros2, or has no summary (unfinished).
    """

    def __init__(self, path: os.PathLike | str, *, registry: TypeRegistry | None = None) -> None:
        self.path = Path(path)
        self.files = _mcap_files(self.path)
        self.registry = registry if registry is not None else TypeRegistry()
        self._channels: dict[str, tuple[Channel, Schema]] = {}
        self._counts: Counter[str] = Counter()
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._metadata: dict[str, dict[str, str]] = {}
        self._attachments: list[Attachment] = []
        for file in self.files:
            self._scan(file)

    def _scan(self, file: Path) -> None:
        with open(file, 'rb') as stream:
            try:
                reader = make_reader(stream)
                header = reader.get_header()
                summary = reader.get_summary()
            except (McapError, ValueError, EOFError, struct.error) as exc:
                raise BagError(f'{file}: not a readable MCAP file ({exc}); try recover') from exc
            if header.profile != PROFILE:
                raise BagError(f'{file}: MCAP profile is {header.profile!r}, not {PROFILE!r}')
            if summary is None or summary.statistics is None:
                raise BagError(f'{file}: MCAP has no summary (recording did not finish); '
                               'run recover on it')
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is None or schema.encoding != 'ros2msg':
                    raise BagError(f'{file}: channel {channel.topic} has no ros2msg schema')
                if channel.message_encoding != 'cdr':
                    raise BagError(f'{file}: channel {channel.topic} encoding is '
                                   f'{channel.message_encoding!r}, not cdr')
                self._channels[channel.topic] = (channel, schema)
                self.registry.add_schema(schema.name, schema.data.decode('utf-8'))
            stats = summary.statistics
            for channel_id, count in stats.channel_message_counts.items():
                self._counts[summary.channels[channel_id].topic] += count
            if stats.message_count:
                self._start_ns = stats.message_start_time if self._start_ns is None else min(
                    self._start_ns, stats.message_start_time)
                self._end_ns = stats.message_end_time if self._end_ns is None else max(
                    self._end_ns, stats.message_end_time)
            for record in reader.iter_metadata():
                self._metadata[record.name] = dict(record.metadata)
            self._attachments.extend(reader.iter_attachments())

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics by name (type, count, offered QoS, type hash)."""
        out = {}
        for topic, (channel, schema) in sorted(self._channels.items()):
            qos_text = channel.metadata.get('offered_qos_profiles', '')
            loaded = yaml.safe_load(qos_text) if qos_text else []
            qos = tuple(QosProfile.from_dict(q) for q in (loaded or []))
            out[topic] = TopicInfo(topic, schema.name, self._counts[topic], 'cdr', qos,
                                   channel.metadata.get('topic_type_hash', ''))
        return out

    @property
    def start_ns(self) -> int:
        """First log time, ns (0 if empty)."""
        return self._start_ns or 0

    @property
    def end_ns(self) -> int:
        """Last log time, ns (0 if empty)."""
        return self._end_ns or 0

    @property
    def message_count(self) -> int:
        """Number of messages in the bag."""
        return sum(self._counts.values())

    def metadata(self, name: str) -> dict[str, str]:
        """An MCAP metadata record by name (empty if absent)."""
        return dict(self._metadata.get(name, {}))

    @property
    def metadata_names(self) -> list[str]:
        """Names of all MCAP metadata records."""
        return sorted(self._metadata)

    def attachments(self) -> dict[str, bytes]:
        """Attachment data by name."""
        return {a.name: bytes(a.data) for a in self._attachments}

    def provenance(self) -> RunProvenance | None:
        """The run provenance, or ``None`` for a bag without it."""
        if RUN_RECORD not in self._metadata:
            return None
        configs = {name[len(CONFIG_ATTACHMENT_PREFIX):-len('.yaml')]: data.decode('utf-8')
                   for name, data in self.attachments().items()
                   if name.startswith(CONFIG_ATTACHMENT_PREFIX) and name.endswith('.yaml')}
        return RunProvenance.from_records(self._metadata[RUN_RECORD],
                                          self._metadata.get(MESH_RECORD, {}), configs)

    def messages(self, topics: Sequence[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[RawMessage]:
        """Messages in log-time order.

        Parameters
        ----------
        topics : sequence of str, optional
            Only these topics (unknown names are an error).
        start_ns, end_ns : int, optional
            Half-open log-time window ``[start_ns, end_ns)``, ns.
        """
        if topics is not None:
            unknown = sorted(set(topics) - set(self._channels))
            if unknown:
                raise BagError(f'{self.path}: no topic(s) {", ".join(unknown)} in bag '
                               f'(has {", ".join(sorted(self._channels))})')
        for file in self.files:
            with open(file, 'rb') as stream:
                reader = make_reader(stream)
                for schema, channel, message in reader.iter_messages(
                        topics=list(topics) if topics is not None else None,
                        start_time=start_ns, end_time=end_ns, log_time_order=True):
                    yield RawMessage(channel.topic, schema.name, message.log_time,
                                     bytes(message.data), message.publish_time)

    def decoded(self, topics: Sequence[str] | None = None, **window: int | None
                ) -> Iterator[tuple[RawMessage, Any]]:
        """Messages with their decoded rosbags objects."""
        for raw in self.messages(topics, **window):
            yield raw, self.registry.deserialize(raw.data, raw.type_name)

    def summary(self) -> BagSummary:
        """Counts, span and topics of the bag."""
        custom: Mapping[str, str] = {}
        distro = ROS_DISTRO
        if self.path.is_dir() and (self.path / METADATA_FILE).is_file():
            info = read_metadata_yaml(self.path)
            custom = info.get('custom_data') or {}
            distro = info.get('ros_distro', distro)
        size = sum(f.stat().st_size for f in self.files)
        return BagSummary(self.path, tuple(f.name for f in self.files), STORAGE_ID, distro,
                          self.start_ns, self.end_ns, self.message_count,
                          tuple(self.topics.values()), size, dict(custom))


def summarize_bag(path: os.PathLike | str) -> BagSummary:
    """:meth:`BagReader.summary` of a bag path."""
    return BagReader(path).summary()


# --------------------------------------------------------------------------- info


def _human_size(size: int) -> str:
    value = float(size)
    for unit in ('B', 'KiB', 'MiB', 'GiB', 'TiB'):
        if value < 1024.0 or unit == 'TiB':
            return f'{value:.1f} {unit}' if unit != 'B' else f'{int(value)} B'
        value /= 1024.0
    raise AssertionError('unreachable')


def _format_stamp(ns: int) -> str:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    local = time.localtime(sec)
    text = time.strftime('%b %d %Y %H:%M:%S', local)
    month, day, rest = text.split(' ', 2)
    return f'{month} {int(day):2d} {rest}.{nsec:09d} ({sec}.{nsec:09d})'


def format_info(summary: BagSummary) -> str:
    """Text like ``ros2 bag info`` (Jazzy) prints.

    Parameters
    ----------
    summary : BagSummary
        From :func:`summarize_bag`.
    """
    pad = 19
    lines = ['']
    lines.append('Files:'.ljust(pad) + summary.files[0])
    lines.extend(' ' * pad + f for f in summary.files[1:])
    sec, nsec = divmod(summary.duration_ns, 1_000_000_000)
    lines.append('Bag size:'.ljust(pad) + _human_size(summary.size_bytes))
    lines.append('Storage id:'.ljust(pad) + summary.storage_id)
    lines.append('ROS Distro:'.ljust(pad) + summary.ros_distro)
    lines.append('Duration:'.ljust(pad) + f'{sec}.{nsec:09d}s')
    lines.append('Start:'.ljust(pad) + _format_stamp(summary.start_ns))
    lines.append('End:'.ljust(pad) + _format_stamp(summary.end_ns))
    lines.append('Messages:'.ljust(pad) + str(summary.message_count))
    topics = list(summary.topics)
    if not topics:
        lines.append('Topic information: ')
    width_name = max((len(t.name) for t in topics), default=0)
    width_type = max((len(t.type_name) for t in topics), default=0)
    width_count = max((len(str(t.message_count)) for t in topics), default=0)
    for index, t in enumerate(topics):
        head = 'Topic information: ' if index == 0 else ' ' * pad
        lines.append(f'{head}Topic: {t.name.ljust(width_name)} | '
                     f'Type: {t.type_name.ljust(width_type)} | '
                     f'Count: {str(t.message_count).ljust(width_count)} | '
                     f'Serialization Format: {t.serialization_format}')
    lines.append('Service:'.ljust(pad) + '0')
    lines.append('Service information: ')
    if summary.custom_data:
        lines.append('Custom data:'.ljust(pad) + ', '.join(
            f'{k}: {v}' for k, v in sorted(summary.custom_data.items())))
    return '\n'.join(lines) + '\n'


# --------------------------------------------------------------------------- recovery


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover_bag` salvaged.

    Attributes
    ----------
    source : Path
        The damaged MCAP file (renamed to ``*.corrupt`` when recovering in
        place).
    output : Path
        The recovered bag directory.
    messages : int
        Messages rewritten.
    topic_counts : dict
        Messages per topic.
    bytes_read, bytes_total : int
        Bytes of the damaged file that parsed, and its size.
    complete : bool
        True if the source was a finished MCAP (nothing was lost).
    stop_reason : str
        Why reading stopped (empty when complete).
    start_ns, end_ns : int
        First and last recovered log time, ns.
    """

    source: Path
    output: Path
    messages: int
    topic_counts: dict[str, int]
    bytes_read: int
    bytes_total: int
    complete: bool
    stop_reason: str
    start_ns: int
    end_ns: int


def _salvage(file: Path) -> tuple[list[Any], int, bool, str]:
    """Records of an MCAP file up to the first incomplete or damaged one.

    Returns the records, the byte offset after the last good record, whether
    the whole file parsed, and why reading stopped.
    """
    records: list[Any] = []
    complete = False
    reason = ''
    good_until = 0
    with open(file, 'rb') as handle:
        reader = StreamReader(handle, validate_crcs=True, emit_chunks=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    # parse the chunk's inner records fully before accepting any of them
                    records.extend(_chunk_records(record))
                else:
                    records.append(record)
                good_until = handle.tell()
            complete = True
        except (McapError, ValueError, EOFError, OSError, KeyError, struct.error) as exc:
            reason = (f'unreadable record after byte {good_until}: {type(exc).__name__}'
                      + (f' ({exc})' if str(exc) else ''))
    return records, good_until, complete, reason


def _chunk_records(chunk: Chunk) -> list[Any]:
    """All records inside a chunk (an incomplete one is an error)."""
    data = _chunk_bytes(chunk)
    stream = io.BytesIO(data)
    out: list[Any] = []
    try:
        out.extend(StreamReader(stream, skip_magic=True).records)
    except EndOfFile:
        # the stream reader signals the end of a magic-less stream this way
        if stream.tell() != len(data):
            raise
    return out


def _chunk_bytes(chunk: Chunk) -> bytes:
    import zlib

    if chunk.compression == 'zstd':
        import zstandard
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == 'lz4':
        import lz4.frame
        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == '':
        data = bytes(chunk.data)
    else:
        raise ValueError(f'unsupported chunk compression {chunk.compression!r}')
    if len(data) != chunk.uncompressed_size:
        raise ValueError('chunk size mismatch')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('chunk CRC mismatch')
    return data


def recover_bag(path: os.PathLike | str, *, output: os.PathLike | str | None = None,
                chunk_size_bytes: int = 1024 * 1024) -> RecoveryReport:
    """Rewrite every readable message of a damaged bag into a valid bag.

    Parameters
    ----------
    path : path-like
        Bag directory (with or without metadata.yaml) or ``.mcap`` file of
        a recording that was killed or cut short.
    output : path-like, optional
        New bag directory (must not exist). Default: recover in place — the damaged file is
        renamed ``<name>.corrupt`` and the recovered bag takes its name and
        directory.
    chunk_size_bytes : int
        Chunk size of the rewritten file.

    Returns
    -------
    RecoveryReport
        Counts of what was salvaged and why reading stopped.

    Raises
    ------
    BagError
        If there is no MCAP file, or not even its header is readable.
    """
    src_path = Path(path)
    if src_path.is_dir():
        files = sorted(src_path.glob('*.mcap'))
        if not files:
            raise BagError(f'{src_path}: no .mcap file to recover')
        source = files[0]
        bag_dir = src_path
    elif src_path.is_file():
        source = src_path
        bag_dir = src_path.parent
    else:
        raise BagError(f'{src_path}: no such bag')
    if output is not None and Path(output).exists():
        raise BagError(f'{output}: output bag directory already exists')
    total = source.stat().st_size
    records, good_until, complete, reason = _salvage(source)
    if not records:
        raise BagError(f'{source}: not even the MCAP header is readable ({reason})')

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in records:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record

    if output is None:
        damaged = source.with_name(source.name + '.corrupt')
        source.replace(damaged)
        target_dir = bag_dir
        tmp_dir = bag_dir.with_name(bag_dir.name + '.recovering')
        if tmp_dir.exists():
            shutil.rmtree(tmp_dir)
    else:
        damaged = source
        target_dir = Path(output)
        tmp_dir = target_dir

    registry = TypeRegistry()
    writer = BagWriter(tmp_dir, chunk_size_bytes=chunk_size_bytes, registry=registry,
                       sanitize=False)
    counts: Counter[str] = Counter()
    start = end = None
    for record in records:
        if isinstance(record, Metadata):
            if record.name != 'rosbag2':
                writer.add_metadata(record.name, record.metadata)
        elif isinstance(record, Attachment):
            writer.add_attachment(record.name, record.data, record.media_type,
                                  log_time_ns=record.log_time)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            schema = schemas.get(channel.schema_id) if channel else None
            if channel is None or schema is None:
                continue
            if channel.topic not in writer.topics:
                qos_text = channel.metadata.get('offered_qos_profiles', '')
                qos = [QosProfile.from_dict(q) for q in (yaml.safe_load(qos_text) or [])] \
                    if qos_text else [DEFAULT_QOS]
                writer.add_topic(channel.topic, schema.name, qos=qos,
                                 schema_text=schema.data.decode('utf-8'),
                                 type_hash=channel.metadata.get('topic_type_hash', ''))
            writer.write(channel.topic, record.log_time, record.data,
                         publish_time_ns=record.publish_time)
            counts[channel.topic] += 1
            start = record.log_time if start is None else min(start, record.log_time)
            end = record.log_time if end is None else max(end, record.log_time)
    old_meta = {}
    if (bag_dir / METADATA_FILE).is_file():
        try:
            old_meta = read_metadata_yaml(bag_dir)
        except BagError:
            old_meta = {}
    if old_meta.get('custom_data'):
        writer.custom_data.update(old_meta['custom_data'])
    writer.close()

    if output is None:
        final_name = _mcap_name(target_dir)
        (tmp_dir / _mcap_name(tmp_dir)).replace(target_dir / final_name)
        info = read_metadata_yaml(tmp_dir)
        info['relative_file_paths'] = [final_name]
        info['files'][0]['path'] = final_name
        write_metadata_yaml(target_dir, info)
        shutil.rmtree(tmp_dir)
    return RecoveryReport(source=damaged, output=target_dir, messages=sum(counts.values()),
                          topic_counts=dict(counts), bytes_read=good_until, bytes_total=total,
                          complete=complete, stop_reason=reason, start_ns=start or 0,
                          end_ns=end or 0)


def copy_provenance(reader: BagReader, writer: BagWriter) -> None:
    """Copy all non-rosbag2 metadata records and attachments between bags."""
    for name in reader.metadata_names:
        if name != 'rosbag2':
            writer.add_metadata(name, reader.metadata(name))
    for attachment in reader._attachments:
        writer.add_attachment(attachment.name, attachment.data, attachment.media_type,
                              log_time_ns=attachment.log_time)


def dump_json(data: Any) -> str:
    """Stable JSON text (sorted keys) for attachments."""
    return json.dumps(data, sort_keys=True, indent=2)
