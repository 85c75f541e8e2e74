"""ROS 2 on DDS without a ROS install: types, QoS, names and participants (extra [ros2]).

ROS 2 is DDS underneath.  Its conventions, which this module follows so that a
participant here is a peer of any ROS 2 node (``rmw_fastrtps``, ``rmw_cyclonedds``):

* a message type ``pkg/msg/Name`` is the DDS type ``pkg::msg::dds_::Name_``, in
  XCDR1 little endian; the types are made at run time from ``rosbags``' type store
  of the chosen distro (:func:`dds_type`), never written out by hand;
* a topic ``/map`` is the DDS topic ``rt/map``;
* QoS: the ROS default is RELIABLE + VOLATILE + KEEP_LAST 10 (:data:`DEFAULT`);
  ``/map`` and ``ros_discovery_info`` are RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1
  (:data:`LATCHED`); a reader of ``/odom`` or of sensor data is BEST_EFFORT
  (:data:`SENSOR`), which matches a publisher of either reliability;
* the domain is ``ROS_DOMAIN_ID`` (0 when unset).

Sequences of one-byte values (an ``OccupancyGrid``'s cells, an image's pixels) go
to and from the wire as one ``bytes`` block (wire-identical to CDR's
``sequence<int8>``), through numpy: Cyclone's Python serialiser would take them
element by element, seconds for a large map.

:data:`LOOPBACK_CONFIG` confines a participant to 127.0.0.1 (no multicast,
unicast discovery of local peers only): every test participant uses it, and so
does ``dpp ros2 --loopback``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from ..errors import InputError
from ..extras import load
from .messages import NUMPY_TYPES

DISTROS: tuple[str, ...] = ("humble", "jazzy", "kilted")
DEFAULT_DISTRO = "jazzy"

#: Cyclone DDS confined to loopback: one interface, no multicast, unicast discovery
#: of the participants on 127.0.0.1 (participant indices given out automatically).
LOOPBACK_CONFIG = (
    "<CycloneDDS><Domain Id='any'>"
    "<General><Interfaces><NetworkInterface address='127.0.0.1'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
    "</Domain></CycloneDDS>"
)

_NUMPY = NUMPY_TYPES
_ONE_BYTE = {name: t for name, t in NUMPY_TYPES.items() if np.dtype(t).itemsize == 1}


def _cyclone(module: str = "cyclonedds") -> Any:
    return load("ros2", "dpp ros2", module)


@cache
def typestore(distro: str = DEFAULT_DISTRO) -> Any:
    """``rosbags``' type store of a ROS 2 distro (:data:`DISTROS`)."""
    if distro not in DISTROS:
        raise InputError(f"unknown ROS 2 distro {distro!r}; known: {', '.join(DISTROS)}")
    typesys = load("ros2", "dpp ros2", "rosbags.typesys")
    return typesys.get_typestore(getattr(typesys.Stores, f"ROS2_{distro.upper()}"))


def dds_name(typename: str) -> str:
    """The DDS type name of a ROS 2 message: ``nav_msgs/msg/Path`` -> ``nav_msgs::msg::dds_::Path_``."""
    pkg, kind, name = typename.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


# -- the types -------------------------------------------------------------------------
@dataclass
class _Codec:
    """A generated DDS type with its two converters (rosbags message <-> DDS sample)."""

    cls: type[Any]
    to_dds: Callable[[Any], Any]
    from_dds: Callable[[Any], Any]


@dataclass
class _Types:
    distro: str
    codecs: dict[str, _Codec] = field(default_factory=dict)


@cache
def _types(distro: str) -> _Types:
    return _Types(distro)


def dds_type(typename: str, distro: str = DEFAULT_DISTRO) -> type[Any]:
    """The Cyclone DDS ``IdlStruct`` of ``typename`` in ``distro``, made from rosbags' definition."""
    return _codec(typename, distro).cls


def to_dds(message: Any, typename: str | None = None, distro: str = DEFAULT_DISTRO) -> Any:
    """The DDS sample of a rosbags message (a field it lacks gets its zero value)."""
    return _codec(typename or message.__msgtype__, distro).to_dds(message)


def from_dds(sample: Any, typename: str, distro: str = DEFAULT_DISTRO) -> Any:
    """The rosbags message of a DDS sample of ``typename``."""
    return _codec(typename, distro).from_dds(sample)


def _codec(typename: str, distro: str) -> _Codec:
    known = _types(distro)
    codec = known.codecs.get(typename)
    if codec is None:
        codec = known.codecs[typename] = _build(typename, distro)
    return codec


def _build(typename: str, distro: str) -> _Codec:
    """Make the ``IdlStruct`` of ``typename`` and its converters from the type store's fields."""
    idl = _cyclone("cyclonedds.idl")
    t = _cyclone("cyclonedds.idl.types")
    annotations = _cyclone("cyclonedds.idl.annotations")
    store = typestore(distro)
    if typename not in store.fielddefs:
        raise InputError(f"{typename} is not a message type of ROS 2 {distro}")
    _, fields = store.fielddefs[typename]
    rosbags_cls = store.types[typename]
    hints: dict[str, Any] = {}
    blocks: list[str] = []  # the unbounded sequences of one-byte values
    to_conv: list[tuple[str, Callable[[Any], Any], Any]] = []
    from_conv: list[tuple[str, Callable[[Any], Any]]] = []
    for name, desc in fields:
        hint, to_f, from_f, zero = _field(desc, distro, t)
        hints[name] = hint
        if kind_of(desc) == "block":
            blocks.append(name)
        to_conv.append((name, to_f, zero))
        from_conv.append((name, from_f))

    pkg, _, short = typename.split("/")
    cls = idl.make_idl_struct(f"{pkg}_{short}", dds_name(typename), hints)
    if blocks:
        _as_blocks(cls, blocks)
    cls = annotations.final(cls)

    def to_dds(msg: Any) -> Any:
        values = {}
        for name, conv, zero in to_conv:
            v = getattr(msg, name, None)
            values[name] = zero() if v is None else conv(v)
        return cls(**values)

    def from_dds(sample: Any) -> Any:
        return rosbags_cls(**{name: conv(getattr(sample, name)) for name, conv in from_conv})

    return _Codec(cls, to_dds, from_dds)


def kind_of(desc: tuple[Any, Any]) -> str:
    """``"block"`` for an unbounded sequence of one-byte values (sent as one block), else ``"other"``."""
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind != Nodetype.SEQUENCE:
        return "other"
    (sub_kind, sub_rest), count = rest
    return "block" if sub_kind == Nodetype.BASE and sub_rest[0] in _ONE_BYTE and not count else "other"


def _as_blocks(cls: type[Any], names: list[str]) -> None:
    """Serialise the fields ``names`` of ``cls`` as one block of bytes each.

    The type stays ``sequence<int8>`` (or ``uint8``, ...) for discovery; only the
    serialiser changes, to Cyclone's own machine for ``bytes`` fields: the same
    bytes on the wire (a 4-byte length, then the values), copied in one go
    instead of packed value by value.
    """
    machinery = _cyclone("cyclonedds.idl._machinery")
    cls.__idl__.populate()
    for machine in (cls.__idl__.v1_machine, cls.__idl__.v2_machine):
        if isinstance(machine, machinery.StructMachine):
            for name in names:
                machine.members_machines[name] = _block_machine()
    sized = _sized_buffer()

    def serialize(self: Any, buffer: Any = None, endianness: Any = None, use_version_2: Any = None) -> bytes:
        # a buffer of the sample's size from the start: no doubling, no copy of the block
        # at each growth (Cyclone's own starts at 512 bytes)
        if buffer is None:
            buffer = sized(4096 + sum(len(getattr(self, name)) for name in names))
        return cls.__idl__.serialize(  # type: ignore[no-any-return]
            self, buffer=buffer, endianness=endianness, use_version_2=use_version_2
        )

    cls.serialize = serialize


@cache
def _sized_buffer() -> type[Any]:
    """Cyclone's serialisation ``Buffer``, made at its final size and read out in one copy."""
    support = _cyclone("cyclonedds.idl._support")

    base: Any = support.Buffer

    class SizedBuffer(base):  # type: ignore[misc]
        def __init__(self, size: int) -> None:
            super().__init__(None)
            self._size = size  # zero_out(), which serialize() calls first, allocates it

        def asbytes(self) -> bytes:
            return bytes(memoryview(self._bytes)[: self._pos])

    return SizedBuffer


@cache
def _block_machine() -> Any:
    """Cyclone's ``BytesMachine`` without its copies of the block.

    It writes any buffer (a numpy array's memory, not a ``bytes`` copy of it),
    and reads the block as a view of the received sample's buffer: a 16 MB map
    is copied once less each way.
    """
    machinery = _cyclone("cyclonedds.idl._machinery")

    base: Any = machinery.BytesMachine

    class BlockMachine(base):  # type: ignore[misc]
        def deserialize(self, buffer: Any, *args: Any, **kwargs: Any) -> memoryview:
            buffer.align(4)
            n = buffer.read("I", 4)
            start = buffer.tell()
            buffer.seek(start + n)
            return memoryview(buffer._bytes)[start : start + n]

    return BlockMachine()


def _same(v: Any) -> Any:
    return v


def _field(desc: tuple[Any, Any], distro: str, t: Any) -> tuple[Any, Any, Any, Any]:
    """The type hint, both converters and the zero value of a field descriptor."""
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.BASE:
        base, bound = rest
        return (*_base(base, bound, t), _same, _same, lambda: _zero_base(base))
    if kind == Nodetype.NAME:
        sub = _codec(rest, distro)
        return sub.cls, sub.to_dds, sub.from_dds, sub.cls
    (sub_kind, sub_rest), count = rest
    if sub_kind == Nodetype.BASE and sub_rest[0] in _NUMPY:
        base = sub_rest[0]
        dtype = _NUMPY[base]
        elem = _base(base, 0, t)[0]
        as_bytes = (kind == Nodetype.SEQUENCE and not count) or base in ("uint8", "byte", "char")
        if base in _ONE_BYTE and as_bytes:  # one block of bytes on the wire, numpy on our side
            size = count if kind == Nodetype.ARRAY else 0
            hint = t.array[t.uint8, count] if kind == Nodetype.ARRAY else t.sequence[elem]

            def to_bytes(v: Any) -> bytes:
                return np.ascontiguousarray(v, dtype=dtype).tobytes()

            def to_block(v: Any) -> memoryview:
                # the array's own memory (one copy fewer): written out at once by write()
                flat: Any = np.ascontiguousarray(v, dtype=dtype).reshape(-1)
                return memoryview(flat).cast("B")

            def from_bytes(v: Any) -> np.ndarray:
                # a view of the received bytes, no copy
                return np.frombuffer(
                    v if isinstance(v, bytes | bytearray | memoryview) else bytes(v), dtype=dtype
                )

            to_wire = to_block if kind == Nodetype.SEQUENCE else to_bytes
            return hint, to_wire, from_bytes, lambda: bytes(size)
        hint = (
            t.array[elem, count]
            if kind == Nodetype.ARRAY
            else (t.sequence[elem, count] if count else t.sequence[elem])
        )
        zeros = count if kind == Nodetype.ARRAY else 0

        def to_list(v: Any) -> list[Any]:
            return np.asarray(v, dtype=dtype).tolist()  # type: ignore[no-any-return]

        def from_list(v: Any) -> np.ndarray:
            return np.asarray(v, dtype=dtype)

        return hint, to_list, from_list, lambda: [dtype(0).item()] * zeros
    # strings or messages, many
    elem_hint, elem_to, elem_from, elem_zero = _field((sub_kind, sub_rest), distro, t)
    hint = (
        t.array[elem_hint, count]
        if kind == Nodetype.ARRAY
        else (t.sequence[elem_hint, count] if count else t.sequence[elem_hint])
    )
    zeros = count if kind == Nodetype.ARRAY else 0
    return (
        hint,
        lambda v: [elem_to(x) for x in v],
        lambda v: [elem_from(x) for x in v],
        lambda: [elem_zero() for _ in range(zeros)],
    )


def _base(base: str, bound: int, t: Any) -> tuple[Any]:
    if base == "string":
        return (t.bounded_str[bound] if bound else str,)
    if base == "bool":
        return (bool,)
    kinds = {
        "int8": t.int8,
        "uint8": t.uint8,
        "byte": t.uint8,
        "char": t.uint8,
        "int16": t.int16,
        "uint16": t.uint16,
        "int32": t.int32,
        "uint32": t.uint32,
        "int64": t.int64,
        "uint64": t.uint64,
        "float32": t.float32,
        "float64": t.float64,
    }
    if base not in kinds:
        raise InputError(f"no DDS type for the ROS field type {base!r}")
    return (kinds[base],)


def _zero_base(base: str) -> Any:
    if base == "string":
        return ""
    if base == "bool":
        return False
    return 0.0 if base.startswith("float") else 0


def serialize(message: Any, distro: str = DEFAULT_DISTRO) -> bytes:
    """The bytes a DDS writer sends for a rosbags message (XCDR1 little endian, with its header)."""
    return bytes(to_dds(message, distro=distro).serialize())


def rosbags_serialize(message: Any, distro: str = DEFAULT_DISTRO) -> bytes:
    """rosbags' CDR bytes of a message: the reference the DDS bytes must equal."""
    return bytes(typestore(distro).serialize_cdr(message, message.__msgtype__))


def make(typename: str, distro: str = DEFAULT_DISTRO, **fields: Any) -> Any:
    """A rosbags message of ``typename`` in ``distro``; fields not given get their zero values."""
    store = typestore(distro)
    _, defs = store.fielddefs[typename]
    values: dict[str, Any] = {}
    for name, desc in defs:
        values[name] = fields.pop(name) if name in fields else _zero_message(desc, distro)
    if fields:
        raise TypeError(f"{typename} has no field {', '.join(fields)}")
    return store.types[typename](**values)


def _zero_message(desc: tuple[Any, Any], distro: str) -> Any:
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.BASE:
        return _zero_base(rest[0])
    if kind == Nodetype.NAME:
        return make(rest, distro)
    (sub_kind, sub_rest), count = rest
    size = count if kind == Nodetype.ARRAY else 0
    if sub_kind == Nodetype.BASE and sub_rest[0] in _NUMPY:
        return np.zeros(size, dtype=_NUMPY[sub_rest[0]])
    return [_zero_message((sub_kind, sub_rest), distro) for _ in range(size)]


# -- QoS ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class QosSpec:
    """A ROS 2 QoS profile: reliability, durability and history depth."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def qos(self) -> Any:
        """The Cyclone DDS ``Qos`` of this profile."""
        q = _cyclone("cyclonedds.qos")
        util = _cyclone("cyclonedds.util")
        policy = q.Policy
        return q.Qos(
            policy.Reliability.Reliable(max_blocking_time=util.duration(seconds=1))
            if self.reliable
            else policy.Reliability.BestEffort,
            policy.Durability.TransientLocal if self.transient_local else policy.Durability.Volatile,
            policy.History.KeepLast(self.depth),
            # XCDR1 only, as ROS 2's middlewares speak it (Fast DDS readers ask for it)
            policy.DataRepresentation(use_cdrv0_representation=True),
        )


DEFAULT = QosSpec()
LATCHED = QosSpec(transient_local=True, depth=1)
SENSOR = QosSpec(reliable=False, depth=10)


# -- names -------------------------------------------------------------------------------
_NAME = re.compile(r"^~?/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


def check_name(name: str, what: str = "topic name") -> str:
    """``name`` if it is a ROS 2 name (letters, digits, ``_``, ``/`` between tokens), else InputError."""
    if not _NAME.match(name):
        raise InputError(f"{what} {name!r} is not a ROS 2 name")
    return name


def namespace_of(ns: str) -> str:
    """A namespace in its full form: ``""`` or ``robot1`` -> ``/`` or ``/robot1``."""
    ns = ns.strip()
    if ns in ("", "/"):
        return "/"
    ns = "/" + ns.strip("/")
    check_name(ns, "namespace")
    return ns


def expand(name: str, namespace: str = "/", node: str = "") -> str:
    """The fully qualified name of ``name`` in ``namespace`` (``~`` is the node's private one)."""
    check_name(name)
    ns = namespace_of(namespace)
    if name.startswith("/"):
        return name
    if name.startswith("~"):
        base = (ns.rstrip("/") + "/" + node) if node else ns.rstrip("/")
        rest = name[1:].lstrip("/")
        return (base + "/" + rest) if rest else base
    return ns.rstrip("/") + "/" + name


def parse_remap(rule: str) -> tuple[str, str]:
    """``FROM:=TO`` -> ``(FROM, TO)``; InputError for anything else."""
    src, sep, dst = rule.partition(":=")
    if not sep or not src or not dst:
        raise InputError(f"a remapping is FROM:=TO, got {rule!r}")
    check_name(src)
    check_name(dst)
    return src, dst


def resolve(name: str, namespace: str = "/", remaps: Iterable[tuple[str, str]] = (), node: str = "") -> str:
    """A topic's fully qualified name after the namespace and the first remapping that matches it."""
    full = expand(name, namespace, node)
    for src, dst in remaps:
        if expand(src, namespace, node) == full:
            return expand(dst, namespace, node)
    return full


def domain_id(value: int | None = None) -> int:
    """The DDS domain: ``value``, else ``ROS_DOMAIN_ID``, else 0; InputError outside 0..232."""
    raw: Any = value if value is not None else os.environ.get("ROS_DOMAIN_ID", "").strip() or 0
    try:
        d = int(raw)
    except ValueError:
        raise InputError(f"ROS_DOMAIN_ID must be an integer 0..232, got {raw!r}") from None
    if not 0 <= d <= 232:
        raise InputError(f"the ROS domain id must be 0..232, got {d}")
    return d


__all__ = [
    "DEFAULT",
    "DEFAULT_DISTRO",
    "DISTROS",
    "LATCHED",
    "LOOPBACK_CONFIG",
    "SENSOR",
    "QosSpec",
    "check_name",
    "dds_name",
    "dds_type",
    "domain_id",
    "expand",
    "from_dds",
    "make",
    "namespace_of",
    "parse_remap",
    "resolve",
    "rosbags_serialize",
    "serialize",
    "to_dds",
    "typestore",
]
