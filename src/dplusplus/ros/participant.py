"""A ROS 2 node's DDS side: one participant, its topics by ROS name, and its entry in the graph.

:class:`Participant` holds a Cyclone DDS participant on the ROS domain, makes
readers and writers by ROS topic name (the namespace and the remappings
applied, ``rt/`` put before it) with the message's generated type
(:mod:`.dds`), and publishes ``ros_discovery_info`` (the node's name and its
endpoints' GIDs) so that ``ros2 node list`` on the same domain shows it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from ..errors import InputError
from . import dds

_domains: dict[int, Any] = {}  # the Domain objects made here, one per id (Cyclone allows one)
_lock = threading.Lock()
_GID_TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"
_DISCOVERY_TOPIC = "ros_discovery_info"


def _configure(domain: int, loopback: bool) -> None:
    """Give the domain the loopback configuration before its first participant."""
    if not loopback:
        return
    with _lock:
        if domain in _domains:
            return
        cyclone = dds._cyclone("cyclonedds.domain")
        _domains[domain] = cyclone.Domain(domain, dds.LOOPBACK_CONFIG)


class Writer:
    """A DDS writer of one ROS topic: :meth:`write` takes rosbags messages."""

    def __init__(self, owner: Participant, name: str, typename: str, entity: Any) -> None:
        self.owner, self.name, self.typename, self.entity = owner, name, typename, entity

    def write(self, message: Any) -> None:
        """Publish a rosbags ``message`` on the topic, converted to its DDS type for the participant's distro."""
        self.entity.write(dds.to_dds(message, self.typename, self.owner.distro))

    def matched(self) -> int:
        """How many readers this writer is matched with."""
        return int(self.entity.get_publication_matched_status().current_count)


class Reader:
    """A DDS reader of one ROS topic: :meth:`take` gives rosbags messages."""

    def __init__(self, owner: Participant, name: str, typename: str, entity: Any) -> None:
        self.owner, self.name, self.typename, self.entity = owner, name, typename, entity
        self._invalid = owner.invalid_type

    def take(self, most: int = 64) -> list[Any]:
        """The messages received since the last take, oldest first.

        The samples a writer's leaving gives (no data, only the news that the
        instance has no writers) are skipped.
        """
        samples = self.entity.take(N=most)
        return [
            dds.from_dds(s, self.typename, self.owner.distro)
            for s in samples
            if not isinstance(s, self._invalid)
        ]

    def matched(self) -> int:
        """How many writers this reader is matched with."""
        return int(self.entity.get_subscription_matched_status().current_count)


class Participant:
    """One ROS 2 node on DDS.

    Parameters
    ----------
    name : str
        The node's name (``ros2 node list`` shows ``namespace/name``).
    namespace : str
        The node's namespace; relative topic names are resolved in it.
    domain : int, optional
        The DDS domain; default ``ROS_DOMAIN_ID``, else 0.
    loopback : bool
        Confine the participant to 127.0.0.1 (:data:`~.dds.LOOPBACK_CONFIG`); else
        Cyclone's defaults, as ROS 2's own discovery (multicast on the network).
    distro : str
        Whose message definitions (:data:`~.dds.DISTROS`).
    remaps : iterable of (FROM, TO)
        Topic remappings, as ``-r FROM:=TO`` gives them.
    """

    def __init__(
        self,
        name: str = "dpp",
        namespace: str = "/",
        *,
        domain: int | None = None,
        loopback: bool = False,
        distro: str = dds.DEFAULT_DISTRO,
        remaps: Iterable[tuple[str, str]] = (),
    ) -> None:
        dds.check_name(name, "node name")
        if "/" in name:
            raise InputError(f"node name {name!r} may not hold '/'")
        dds.typestore(distro)  # an unknown distro is refused before anything opens
        self.name, self.namespace, self.distro = name, dds.namespace_of(namespace), distro
        self.remaps = list(remaps)
        self.domain_id = dds.domain_id(domain)
        self.loopback = loopback
        _configure(self.domain_id, loopback)
        domain_mod = dds._cyclone("cyclonedds.domain")
        pub, sub = dds._cyclone("cyclonedds.pub"), dds._cyclone("cyclonedds.sub")
        self.invalid_type: type[Any] = dds._cyclone("cyclonedds.internal").InvalidSample
        self._topic_mod = dds._cyclone("cyclonedds.topic")
        self.dp = domain_mod.DomainParticipant(self.domain_id)
        self._pub, self._sub = pub.Publisher(self.dp), sub.Subscriber(self.dp)
        self._writer_cls, self._reader_cls = pub.DataWriter, sub.DataReader
        self._topics: dict[str, Any] = {}
        self.writers: list[Writer] = []
        self.readers: list[Reader] = []
        self._info: Writer | None = None
        self._info = self._make_writer(_DISCOVERY_TOPIC, _DISCOVERY_TOPIC, _GID_TYPE, dds.LATCHED)
        self.closed = False

    # -- names and endpoints --------------------------------------------------------------
    def resolve(self, name: str) -> str:
        """The fully qualified ROS name of topic ``name`` (namespace, then remappings)."""
        return dds.resolve(name, self.namespace, self.remaps, self.name)

    def _topic(self, dds_topic: str, typename: str) -> Any:
        key = f"{dds_topic}|{typename}"
        topic = self._topics.get(key)
        if topic is None:
            cls = dds.dds_type(typename, self.distro)
            topic = self._topics[key] = self._topic_mod.Topic(self.dp, dds_topic, cls)
        return topic

    def _make_writer(self, name: str, dds_topic: str, typename: str, qos: dds.QosSpec) -> Writer:
        entity = self._writer_cls(self._pub, self._topic(dds_topic, typename), qos=qos.qos())
        writer = Writer(self, name, typename, entity)
        if dds_topic != _DISCOVERY_TOPIC:
            self.writers.append(writer)
        return writer

    def writer(self, name: str, typename: str, qos: dds.QosSpec = dds.DEFAULT) -> Writer:
        """A writer of ROS topic ``name`` (resolved by :meth:`resolve`) carrying ``typename``."""
        full = self.resolve(name)
        writer = self._make_writer(full, "rt" + full, typename, qos)
        self.announce()
        return writer

    def reader(self, name: str, typename: str, qos: dds.QosSpec = dds.DEFAULT) -> Reader:
        """A reader of ROS topic ``name`` (resolved by :meth:`resolve`) carrying ``typename``."""
        full = self.resolve(name)
        entity = self._reader_cls(self._sub, self._topic("rt" + full, typename), qos=qos.qos())
        reader = Reader(self, full, typename, entity)
        self.readers.append(reader)
        self.announce()
        return reader

    # -- the ROS graph --------------------------------------------------------------------
    @staticmethod
    def _gid(guid: Any, size: int) -> Any:
        raw = guid.bytes[:size]
        return raw + bytes(size - len(raw))

    def announce(self) -> None:
        """Publish ``ros_discovery_info``: this node and the GIDs of its readers and writers."""
        if self._info is None:
            return
        store = dds.typestore(self.distro)
        _, fields = store.fielddefs["rmw_dds_common/msg/Gid"]
        size = int(fields[0][1][1][1])

        def gid(entity: Any) -> Any:
            import numpy as np

            return dds.make(
                "rmw_dds_common/msg/Gid",
                self.distro,
                data=np.frombuffer(self._gid(entity.guid, size), dtype=np.uint8),
            )

        node = dds.make(
            "rmw_dds_common/msg/NodeEntitiesInfo",
            self.distro,
            node_namespace=self.namespace,
            node_name=self.name,
            reader_gid_seq=[gid(r.entity) for r in self.readers],
            writer_gid_seq=[gid(w.entity) for w in self.writers],
        )
        info = dds.make(_GID_TYPE, self.distro, gid=gid(self.dp), node_entities_info_seq=[node])
        self._info.write(info)

    def close(self) -> None:
        """Leave the domain (the participant and every endpoint of it)."""
        if self.closed:
            return
        self.closed = True
        # Cyclone's Python objects stay in a registry of live entities until deleted, so
        # the endpoints are deleted here, children first, for peers to see them leave.
        entities = [r.entity for r in self.readers] + [w.entity for w in self.writers]
        if self._info is not None:
            entities.append(self._info.entity)
        entities += [*self._topics.values(), self._pub, self._sub, self.dp]
        self.readers.clear()
        self.writers.clear()
        self._info = None
        self._topics.clear()
        for entity in entities:
            entity.__del__()

    def __enter__(self) -> Participant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def wait_for(
    condition: Callable[[], Any], timeout: float = 10.0, every: Callable[[], None] | None = None
) -> Any:
    """Poll ``condition`` until it gives a true value (returned) or ``timeout`` seconds pass (None).

    ``every`` runs between polls (a node's cycle, a repeated message).
    """
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > end:
            return None
        if every is not None:
            every()
        time.sleep(0.01)  # a poll, not a wait for a fixed time


__all__ = ["Participant", "Reader", "Writer", "wait_for"]
