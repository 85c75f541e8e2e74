"""Write ROS 2-style DDS IDL for ROS messages from rosbags' type store.

The IDL follows ROS 2's ``rosidl_generator_dds_idl``: a message ``pkg/msg/Name`` becomes
``module pkg { module msg { module dds_ { struct Name_ {...}; }; }; };``, so that an IDL
compiler (eProsima's fastddsgen) registers the type as ``pkg::msg::dds_::Name_``, the name
ROS 2's middleware gives it on the wire. Base types map as that generator maps them
(``int8`` and ``uint8`` are ``octet``). Members keep the message's field names (IDL's
leading ``_`` escapes one that is an IDL keyword): fastddsgen, unlike rosidl, rejects a member
``transform_`` next to a type ``Transform_`` (IDL names are case-insensitive), and names do
not travel on the wire. Constants do not travel
on the wire and are left out. The messages named and every message they use are written,
each before its first use, into one file.

    python scripts/ros2_idl.py [--distro jazzy|humble|...] OUT.idl [pkg/msg/Name ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

#: The messages the Fast DDS test peer (tests/ros2_peer) publishes or subscribes.
PEER_MESSAGES = (
    "std_msgs/msg/Header",
    "builtin_interfaces/msg/Time",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/TransformStamped",
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/MapMetaData",
    "nav_msgs/msg/Path",
    "nav_msgs/msg/Odometry",
    "tf2_msgs/msg/TFMessage",
    "visualization_msgs/msg/Marker",
    "visualization_msgs/msg/MarkerArray",
    "sensor_msgs/msg/LaserScan",
    "rosgraph_msgs/msg/Clock",
)

#: rosidl_generator_dds_idl's MSG_TYPE_TO_IDL.
BASE_TYPES = {
    "bool": "boolean",
    "byte": "octet",
    "char": "char",
    "int8": "octet",
    "uint8": "octet",
    "int16": "short",
    "uint16": "unsigned short",
    "int32": "long",
    "uint32": "unsigned long",
    "int64": "long long",
    "uint64": "unsigned long long",
    "float32": "float",
    "float64": "double",
}

DISTROS = {s.value.removeprefix("ros2_"): s for s in Stores if s.value.startswith("ros2_")}


def dds_name(msgtype: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the registered DDS type name)."""
    *modules, name = msgtype.split("/")
    return "::".join([*modules, "dds_", name + "_"])


def _element(desc: tuple[Any, Any]) -> str:
    """The IDL type of a base or named (non-array) field description."""
    kind, arg = desc
    if kind == Nodetype.NAME:
        return dds_name(arg)
    base, bound = arg
    if base == "string":
        return f"string<{bound}>" if bound else "string"
    if base == "wstring":
        return f"wstring<{bound}>" if bound else "wstring"
    return BASE_TYPES[base]


#: IDL 4 keywords that a ROS field name could be; such a member is written ``_name``.
_KEYWORDS = (
    "abstract any alias attribute bitfield bitmask bitset boolean case char component connector "
    "const consumes context custom default double emits enum eventtype exception factory false "
    "finder fixed float getraises home import in inout interface local long manages map mirrorport "
    "module multiple native object octet oneway out port porttype primarykey private provides "
    "public publishes raises readonly sequence setraises short string struct supports switch "
    "true truncatable typedef typeid typename typeprefix union unsigned uses valuebase valuetype "
    "void wchar wstring int8 uint8 int16 int32 int64 uint16 uint32 uint64"
)
IDL_KEYWORDS = frozenset(_KEYWORDS.split())


def _member(field: str, desc: tuple[Any, Any]) -> str:
    name = f"_{field}" if field.lower() in IDL_KEYWORDS else field
    kind, arg = desc
    if kind == Nodetype.ARRAY:
        inner, size = arg
        return f"{_element(inner)} {name}[{size}];"
    if kind == Nodetype.SEQUENCE:
        inner, bound = arg
        bound_txt = f", {bound}" if bound else ""
        return f"sequence<{_element(inner)}{bound_txt}> {name};"
    return f"{_element(desc)} {name};"


def _uses(desc: tuple[Any, Any]) -> list[str]:
    kind, arg = desc
    if kind == Nodetype.NAME:
        return [arg]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _uses(arg[0])
    return []


def ordered(fielddefs: dict[str, Any], names: list[str]) -> list[str]:
    """The messages and those they use, each after the ones it uses."""
    done: list[str] = []

    def visit(name: str) -> None:
        if name in done:
            return
        for _, desc in fielddefs[name][1]:
            for used in _uses(desc):
                visit(used)
        done.append(name)

    for name in names:
        visit(name)
    return done


def idl(distro: str, names: list[str]) -> str:
    """The IDL text for the messages (and their dependencies) of the distro's type store."""
    fielddefs = get_typestore(DISTROS[distro]).fielddefs
    unknown = [n for n in names if n not in fielddefs]
    if unknown:
        msg = f"not in the {distro} type store: {', '.join(unknown)}"
        raise KeyError(msg)
    out = [f"// ROS 2 {distro} messages from rosbags' type store (scripts/ros2_idl.py)."]
    for name in ordered(fielddefs, names):
        *modules, short = name.split("/")
        members = [_member(fname, desc) for fname, desc in fielddefs[name][1]]
        if not members:  # as rosidl: an empty message still needs one member
            members = ["octet structure_needs_at_least_one_member;"]
        body = "\n".join(f"  {m}" for m in members)
        opening = " ".join(f"module {m} {{" for m in [*modules, "dds_"])
        closing = " ".join("};" for _ in [*modules, "dds_"])
        out.append(f"{opening}\nstruct {short}_ {{\n{body}\n}};\n{closing}")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the IDL file; exit 2 on an unknown distro or message."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distro", default="jazzy", help="ROS 2 distribution (default jazzy)")
    parser.add_argument("out", type=Path, help="the IDL file to write (rewritten only if it changes)")
    parser.add_argument("messages", nargs="*", help="pkg/msg/Name ... (default: the test peer's)")
    args = parser.parse_args(argv)
    if args.distro not in DISTROS:
        print(f"error: distro is one of {', '.join(sorted(DISTROS))}, not {args.distro!r}", file=sys.stderr)
        return 2
    try:
        text = idl(args.distro, args.messages or list(PEER_MESSAGES))
    except KeyError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    # Unchanged text keeps the file's time, so the build does not run fastddsgen again.
    if not args.out.exists() or args.out.read_text(encoding="utf-8") != text:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
