"""ROS 2 message types without a ROS install: the ``rosbags`` typestore.

The ``record`` extra brings ``rosbags`` (message classes, CDR
serialisation, the ``.msg`` definitions that go into a recording's schemas)
and ``mcap`` (the file format).  Both are imported on first use; without them
:func:`typestore` raises a :class:`~dplusplus.extras.MissingExtraError` naming the
extra, which the command line prints on one line (exit 2).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from ..extras import load

#: The numpy type of each ROS 2 primitive that rosbags keeps in a numpy array.
NUMPY_TYPES = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
    "byte": np.uint8,
    "char": np.uint8,
}


def require(module: str) -> Any:
    """Import ``module`` (``rosbags``, ``mcap``, ...); a MissingExtraError naming the extra if absent."""
    return load("record", "a recording", module)


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The ROS 2 Humble message types (the oldest supported ROS 2; later ones read them)."""
    typesys = require("rosbags.typesys")
    return typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def msgdef(typename: str) -> str:
    """The ``.msg`` text of ``typename`` with its dependencies, as rosbag2 writes a schema."""
    text, _ = typestore().generate_msgdef(typename, ros_version=2)
    return str(text)


def make(typename: str, **fields: Any) -> Any:
    """A message of ``typename`` (``nav_msgs/msg/Path``); fields not given get their zero values."""
    store = typestore()
    _, defs = store.fielddefs[typename]
    values: dict[str, Any] = {}
    for name, desc in defs:
        values[name] = fields.pop(name) if name in fields else _zero(desc)
    if fields:
        raise TypeError(f"{typename} has no field {', '.join(fields)}")
    return store.types[typename](**values)


def _zero(desc: tuple[Any, Any]) -> Any:
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.BASE:
        base = rest[0]
        return (
            ""
            if base == "string"
            else (False if base == "bool" else (0.0 if base.startswith("float") else 0))
        )
    if kind == Nodetype.NAME:
        return make(rest)
    sub, count = rest
    if sub[0] == Nodetype.BASE and sub[1][0] in NUMPY_TYPES:
        return np.zeros(count if kind == Nodetype.ARRAY else 0, dtype=NUMPY_TYPES[sub[1][0]])
    if kind == Nodetype.ARRAY:
        return [_zero(sub) for _ in range(count)]
    return []


def serialize(message: Any) -> bytes:
    """CDR bytes of a message, as a rosbag2 MCAP stores them."""
    return bytes(typestore().serialize_cdr(message, message.__msgtype__))


def deserialize(data: bytes | memoryview, typename: str) -> Any:
    """A message from its CDR bytes."""
    return typestore().deserialize_cdr(bytes(data), typename)


__all__ = ["NUMPY_TYPES", "deserialize", "make", "msgdef", "require", "serialize", "typestore"]
