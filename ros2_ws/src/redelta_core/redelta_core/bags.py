# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 bags without ROS: writing, reading, validation and recovery (rosbags library, no rclpy).

The recorder and replay nodes are thin adapters around this module; it works on raw CDR bytes
and never deserialises a message.

Layout on disk
--------------
- A plain bag is a rosbag2 directory: ``<bag>/<name>.mcap`` (or ``.db3``) plus
  ``<bag>/metadata.yaml`` (rosbag2 format version 9), exactly what ``ros2 bag record`` writes and
  ``ros2 bag play`` / ``ros2 bag info`` read.
- A split recording (``split_size`` or ``split_duration`` set) is a folder of complete rosbag2
  bags, one per split: ``<bag>/<name>_0/``, ``<bag>/<name>_1/`` ... each with its own storage
  file and metadata.yaml.  :class:`BagReader` plays the parts in order as one bag;
  ``ros2 bag play`` takes them as ``-i <bag>/<name>_0 -i <bag>/<name>_1 ...``.

Durability: :meth:`BagWriter.flush` pushes what was written so far to the file (MCAP: closes the
pending chunk and flushes the file; sqlite3: commits).  A writer that is killed leaves a bag
without metadata.yaml (MCAP: also without summary and footer) whose flushed part is intact;
:func:`redelta_core.bag_recovery.reindex` (``python -m redelta_core.bags reindex <bag>``)
rebuilds a complete bag from it.

Times are integer nanoseconds (receive time on the recording node's clock).
"""

import argparse
import os
import shutil
import sqlite3
import struct
import sys
from bisect import bisect_left
from collections import namedtuple
from fractions import Fraction
from pathlib import Path

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
ROSBAG2_VERSION = 9
# Type hash written when neither the caller nor the typestore knows the type (rosbag2 only
# compares hashes when both sides have one).
UNKNOWN_TYPE_HASH = 'RIHS01_' + '0' * 64
MCAP_MAGIC = b'\x89MCAP0\r\n'

BagMessage = namedtuple('BagMessage', 'topic msgtype timestamp data')
BagMessage.__doc__ = """One stored message: topic name, type name ('pkg/msg/Type'), receive time
(int ns) and raw CDR bytes."""

TopicInfo = namedtuple('TopicInfo', 'name msgtype count qos type_hash')
TopicInfo.__doc__ = """A topic of a bag: name, type, number of messages, offered QoS profiles
(list of rosbags ``Qos``) and type description hash."""

_TYPESTORE = None


class BagError(RuntimeError):
    """A bag cannot be written or read.  The message names the path and the problem."""

    def __init__(self, path, problem):
        self.path = str(path)
        self.problem = str(problem)
        super().__init__(f'{self.path}: {self.problem}')


def typestore():
    """The rosbags typestore of ROS 2 Jazzy (message definitions and hashes of standard types)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def make_qos(history=1, depth=10, reliability=1, durability=2, deadline_ns=None,
             lifespan_ns=None, liveliness=1, liveliness_lease_ns=None,
             avoid_ros_namespace_conventions=False):
    """A rosbags ``Qos`` from rmw enum values (the numbering rclpy's QoS policies use).

    history 1 keep_last / 2 keep_all; reliability 1 reliable / 2 best_effort; durability
    1 transient_local / 2 volatile; liveliness 1 automatic.  Durations in ns; None = infinite
    (rosbag2 stores infinity as 2147483647 s 4294967295 ns).
    """
    def qtime(ns):
        if ns is None or ns >= 2**63 - 1 or ns < 0:
            return QosTime(2147483647, 4294967295)
        return QosTime(int(ns // 1_000_000_000), int(ns % 1_000_000_000))
    return Qos(QosHistory(int(history)), int(depth), QosReliability(int(reliability)),
               QosDurability(int(durability)), qtime(deadline_ns), qtime(lifespan_ns),
               QosLiveliness(int(liveliness)), qtime(liveliness_lease_ns),
               bool(avoid_ros_namespace_conventions))


def _message_definition(msgtype, type_hash):
    """(msgdef text, rihs01 hash) for a type: from the Jazzy typestore when it knows the type,
    otherwise an empty definition and the given hash (or the unknown-hash placeholder).
    """
    store = typestore()
    if msgtype in store.fielddefs:
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        return msgdef, type_hash or store.hash_rihs01(msgtype)
    return '', type_hash or UNKNOWN_TYPE_HASH


def _check_new_path(path):
    """Raise BagError unless ``path`` can be created as a new directory (nothing is created)."""
    if path.exists() or path.is_symlink():
        raise BagError(path, 'output exists already; refusing to overwrite (choose a new path)')
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise BagError(path, f'cannot create the bag: {parent} is not a directory')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise BagError(path, f'cannot create the bag: {parent} is not writable')


class BagWriter:
    """Write a rosbag2 bag (MCAP by default, sqlite3 on request) from raw CDR messages.

    ``split_size`` (bytes of message data, 0 = off) and ``split_duration`` (ns, 0 = off) start a
    new part when reached; then ``path`` is a folder of parts (see module docstring).  Nothing is
    created until :meth:`open`; if opening fails, nothing is left behind.

    Usage::

        with BagWriter('out/bag') as bag:
            handle = bag.add_topic('/delta/joint_states', 'sensor_msgs/msg/JointState', [qos])
            bag.write(handle, t_ns, cdr_bytes)
    """

    def __init__(self, path, storage='mcap', split_size=0, split_duration=0):
        self.path = Path(path)
        if storage not in STORAGES:
            raise BagError(self.path, f'unknown storage {storage!r}; expected one of '
                                      f'{sorted(STORAGES)}')
        if split_size < 0 or split_duration < 0:
            raise BagError(self.path, 'split_size and split_duration must be >= 0')
        self.storage = storage
        self.split_size = int(split_size)
        self.split_duration = int(split_duration)
        self.split = bool(self.split_size or self.split_duration)
        self.topics = []          # [(topic, msgtype, qos list, type hash)], index = handle
        self.counts = []          # messages written per handle (all parts)
        self.parts = []           # paths of the parts written so far (plain bag: [path])
        self._writer = None
        self._connections = []    # rosbags Connection per handle, current part
        self._part_bytes = 0
        self._part_start = None
        self._dirty = False

    # -- lifecycle ----------------------------------------------------------------------------
    def open(self):
        """Create the bag (the first part when splitting).  Raises BagError, creating nothing,
        when the path exists or cannot be written.
        """
        _check_new_path(self.path)
        try:
            if self.split:
                self.path.mkdir(parents=True)
            self._open_part()
        except BaseException as exc:
            self.abort()
            if isinstance(exc, BagError):
                raise
            if isinstance(exc, (OSError, WriterError)):
                raise BagError(self.path, f'cannot create the bag: {exc}') from exc
            raise
        return self

    def _open_part(self):
        part = (self.path / f'{self.path.name}_{len(self.parts)}') if self.split else self.path
        writer = Writer(part, version=ROSBAG2_VERSION, storage_plugin=STORAGES[self.storage])
        self.parts.append(part)
        writer.open()
        self._writer = writer
        self._connections = [self._add_connection(*spec) for spec in self.topics]
        self._part_bytes = 0
        self._part_start = None

    def _add_connection(self, topic, msgtype, qos, type_hash):
        msgdef, rihs01 = _message_definition(msgtype, type_hash)
        return self._writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=rihs01,
                                           serialization_format='cdr',
                                           offered_qos_profiles=list(qos))

    def close(self):
        """Finish the bag: write the MCAP summary/footer (or commit sqlite3) and metadata.yaml."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except (OSError, WriterError) as exc:
                raise BagError(self.path, f'cannot finish the bag: {exc}') from exc

    def abort(self):
        """Give up: close files and remove everything this writer created."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.abort()
            except Exception:   # the storage may be half-open; removal below is what matters
                pass
        if self.path.exists() and self.parts:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self):
        return self.open()

    def __exit__(self, exc_type, exc, tb):
        self.close()   # also on an error: keep what was recorded, as a complete bag
        return False

    # -- writing ------------------------------------------------------------------------------
    def add_topic(self, topic, msgtype, qos=(), type_hash=None):
        """Register a topic; returns the handle for :meth:`write`.  ``qos``: the offered QoS
        profiles of its publishers (rosbags ``Qos``, see :func:`make_qos`).
        """
        if self._writer is None:
            raise BagError(self.path, 'bag is not open')
        if any(t[0] == topic for t in self.topics):
            raise BagError(self.path, f'topic {topic} added twice')
        spec = (topic, msgtype, tuple(qos), type_hash or None)
        try:
            connection = self._add_connection(*spec)
        except WriterError as exc:
            raise BagError(self.path, f'topic {topic} ({msgtype}): {exc}') from exc
        self.topics.append(spec)
        self.counts.append(0)
        self._connections.append(connection)
        return len(self.topics) - 1

    def write(self, handle, timestamp, data):
        """Store one raw CDR message of topic ``handle`` received at ``timestamp`` (int ns)."""
        timestamp = int(timestamp)
        if self.split and self._part_start is not None and (
                (self.split_size and self._part_bytes >= self.split_size)
                or (self.split_duration
                    and timestamp - self._part_start >= self.split_duration)):
            self.close()
            self._open_part()
        if self._part_start is None:
            self._part_start = timestamp
        self._writer.write(self._connections[handle], timestamp, data)
        self.counts[handle] += 1
        self._part_bytes += len(data)
        self._dirty = True

    def flush(self):
        """Make everything written so far survive a crash of this process.

        Uses the storage objects of rosbags 0.11 (pinned): MCAP closes the pending chunk (a
        complete, self-contained record) and flushes the file; sqlite3 commits.
        """
        if self._writer is None or not self._dirty:
            return
        storage = self._writer.storage
        if hasattr(storage, 'close_chunk'):
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
        elif hasattr(storage, 'conn'):
            storage.conn.commit()
        self._dirty = False

    @property
    def message_count(self):
        return sum(self.counts)


# ---------------------------------------------------------------------------------------------
# reading
def _storage_files(path):
    return sorted([*path.glob('*.mcap'), *path.glob('*.db3')])


def _split_parts(path):
    """Parts ``<name>_<k>`` of a split recording, ordered by k (empty if not a split bag)."""
    parts = []
    for child in path.iterdir():
        prefix, _, index = child.name.rpartition('_')
        if child.is_dir() and prefix == path.name and index.isdigit():
            parts.append((int(index), child))
    return [p for _, p in sorted(parts)]


def bag_parts(path):
    """The rosbag2 directories that make up the bag at ``path`` (one, or the split parts).

    Raises BagError naming the path when it is missing, not a bag, or was not closed.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(path, 'no such bag (path does not exist)')
    if path.is_file():
        raise BagError(path, 'expected a rosbag2 bag directory (with metadata.yaml), got a file')
    if (path / 'metadata.yaml').exists():
        return [path]
    parts = _split_parts(path)
    if parts:
        return parts
    if _storage_files(path):
        raise BagError(path, 'bag was not closed (no metadata.yaml: the recorder was killed or '
                             f'crashed); recover it with `python -m redelta_core.bags reindex '
                             f'{path}`')
    raise BagError(path, 'not a rosbag2 bag (no metadata.yaml and no .mcap/.db3 file)')


class BagReader:
    """Read a rosbag2 bag (plain or split; MCAP or sqlite3; from this project or
    ``ros2 bag record``).  Opening validates the metadata and storage; every problem is a
    BagError naming the file and the problem.

    ``topics``: the bag's topics (dict name -> TopicInfo); ``start_time`` / ``end_time``: first
    and last message time (ns); ``messages(topics, start)`` yields BagMessage in time order.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.parts = bag_parts(self.path)
        self.topics = {}
        self.start_time = None
        self.end_time = None
        self.message_count = 0
        self.storage = None
        for part in self.parts:
            self._scan_part(part)

    def _open(self, part):
        try:
            reader = Reader(part)
            reader.open()
            return reader
        except Exception as exc:
            raise BagError(part, _describe_read_error(part, exc)) from exc

    def _scan_part(self, part):
        reader = self._open(part)
        try:
            storage = _storage_identifier(part)
            if self.storage is not None and storage != self.storage:
                raise BagError(part, f'storage {storage} differs from the other parts')
            self.storage = storage
            for name, info in reader.topics.items():
                if info.msgtype is None:
                    raise BagError(part, f'topic {name} has several message types')
                qos = [q for c in info.connections for q in c.ext.offered_qos_profiles]
                digest = info.connections[0].digest if info.connections else ''
                old = self.topics.get(name)
                if old is not None and old.msgtype != info.msgtype:
                    raise BagError(part, f'topic {name} changes type between parts')
                count = (old.count if old else 0) + info.msgcount
                self.topics[name] = TopicInfo(name, info.msgtype, count, old.qos if old else qos,
                                              old.type_hash if old else digest)
            if reader.message_count:
                start, end = reader.start_time, reader.end_time - 1
                self.start_time = start if self.start_time is None else min(self.start_time,
                                                                            start)
                self.end_time = end if self.end_time is None else max(self.end_time, end)
            self.message_count += reader.message_count
        finally:
            reader.close()

    def check_topics(self, wanted):
        """Raise BagError naming the bag and the topics of ``wanted`` it does not contain."""
        missing = [t for t in wanted if t not in self.topics]
        if missing:
            raise BagError(self.path, f'bag has no topic {", ".join(missing)} (it has: '
                                      f'{", ".join(sorted(self.topics)) or "none"})')

    def messages(self, topics=None, start=None):
        """BagMessage in receive-time order over all parts; ``topics``: names to keep (None =
        all); ``start``: skip messages before this time (ns).  A damaged storage raises
        BagError naming the file.
        """
        if topics is not None:
            self.check_topics(topics)
        for part in self.parts:
            reader = self._open(part)
            try:
                connections = [c for c in reader.connections
                               if topics is None or c.topic in topics]
                if not connections:
                    continue
                try:
                    for connection, timestamp, data in reader.messages(connections, start=start):
                        yield BagMessage(connection.topic, connection.msgtype, timestamp, data)
                except Exception as exc:
                    raise BagError(part, f'damaged storage: {exc}') from exc
            finally:
                reader.close()

    def validate(self):
        """Read every message once; returns the count.  Raises BagError on damage or when the
        count disagrees with metadata.yaml.
        """
        count = sum(1 for _ in self.messages())
        if count != self.message_count:
            raise BagError(self.path, f'metadata.yaml promises {self.message_count} messages, '
                                      f'the storage holds {count} (truncated?)')
        return count


def _storage_identifier(part):
    import yaml
    try:
        meta = yaml.safe_load((part / 'metadata.yaml').read_text())
        return meta['rosbag2_bagfile_information']['storage_identifier']
    except Exception as exc:
        raise BagError(part / 'metadata.yaml', f'unreadable metadata: {exc}') from exc


def _describe_read_error(part, exc):
    text = str(exc) or type(exc).__name__
    lowered = text.lower()
    hint = ''
    if 'magic' in lowered or 'truncated' in lowered or 'footer' in lowered:
        hint = ('; the storage file is truncated or damaged (if the recorder was killed, '
                f'`python -m redelta_core.bags reindex {part}` recovers it up to the cut)')
    if isinstance(exc, (ReaderError, FileNotFoundError, KeyError, ValueError, TypeError,
                        struct.error, sqlite3.DatabaseError, OSError, UnicodeDecodeError)):
        return f'cannot read bag: {text}{hint}'
    return f'cannot read bag ({type(exc).__name__}): {text}{hint}'


# ---------------------------------------------------------------------------------------------
# replay schedule
def playback_schedule(timestamps, bag_start, rate=1.0, start_offset=0):
    """Release times of messages on the playback time line (ns after playback starts).

    A message received at ``t`` (ns, bag time) is due at ``(t - (bag_start + start_offset)) /
    rate``; messages before ``bag_start + start_offset`` are not played (None).  Rounded up to
    the next integer ns so that a clock reading exactly the scaled time releases it.

    Returns a list of int or None, one per timestamp.
    """
    if not rate > 0:
        raise ValueError(f'rate must be > 0, got {rate}')
    origin = int(bag_start) + int(start_offset)
    # Exact integer arithmetic on the binary value of ``rate``: ceil(rel * den / num).
    num, den = Fraction(rate).as_integer_ratio()
    return [None if (rel := int(t) - origin) < 0 else -((-rel * den) // num)
            for t in timestamps]


def released_until(due, elapsed):
    """Number of messages (``due`` sorted ascending) released once ``elapsed`` ns of playback
    time have passed: all with due <= elapsed.
    """
    return bisect_left(due, elapsed + 1)


# ---------------------------------------------------------------------------------------------
def main(argv=None):
    """``python -m redelta_core.bags info|validate|reindex <bag>``."""
    parser = argparse.ArgumentParser(prog='python -m redelta_core.bags',
                                     description='Inspect, validate and recover rosbag2 bags.')
    parser.add_argument('command', choices=['info', 'validate', 'reindex'])
    parser.add_argument('bag')
    args = parser.parse_args(argv)
    try:
        if args.command == 'reindex':
            from .bag_recovery import reindex
            results = reindex(args.bag)
            if not results:
                print(f'{args.bag}: complete already (metadata.yaml present), nothing to do')
            for part, count, cut in results:
                print(f'{part}: recovered {count} messages'
                      + (' (file was cut off; the incomplete tail was dropped)' if cut else ''))
            return 0
        reader = BagReader(args.bag)
        if args.command == 'validate':
            reader.validate()
        duration = 0 if reader.start_time is None else reader.end_time - reader.start_time
        print(f'bag:      {reader.path} ({len(reader.parts)} part(s), {reader.storage})')
        print(f'messages: {reader.message_count}, duration {duration / 1e9:.6f} s')
        for info in reader.topics.values():
            print(f'  {info.name}  {info.msgtype}  {info.count}')
        return 0
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
