"""QoS profile conversion between rclpy and rosbags (bag metadata ``offered_qos_profiles``)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

_NS_PER_S = 1_000_000_000


def _time_to_bag(duration: Duration) -> QosTime:
    ns = duration.nanoseconds
    return QosTime(ns // _NS_PER_S, ns % _NS_PER_S)


def qos_to_bag(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile as the rosbags ``Qos`` record stored in bag metadata."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_time_to_bag(profile.deadline),
        lifespan=_time_to_bag(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_time_to_bag(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def qos_from_bag(qos: Qos, depth: int | None = None) -> QoSProfile:
    """The rclpy QoS to republish a recorded topic with.

    Like rosbag2, only reliability, durability and history/depth are taken over: the graph
    reports deadline / lifespan / lease of a default publisher as "infinite" sentinels that are
    not valid as a publisher's request. Unknown policies become the system default.
    """

    def pick(enum_type: type, value: int) -> int:
        try:
            return int(enum_type(value))
        except ValueError:
            return int(enum_type(0))

    history = pick(HistoryPolicy, qos.history.value)
    if history in (int(HistoryPolicy.SYSTEM_DEFAULT), int(HistoryPolicy.UNKNOWN)):
        history = int(HistoryPolicy.KEEP_LAST)
    reliability = pick(ReliabilityPolicy, qos.reliability.value)
    if reliability == int(ReliabilityPolicy.UNKNOWN):
        reliability = int(ReliabilityPolicy.SYSTEM_DEFAULT)
    durability = pick(DurabilityPolicy, qos.durability.value)
    if durability == int(DurabilityPolicy.UNKNOWN):
        durability = int(DurabilityPolicy.SYSTEM_DEFAULT)
    return QoSProfile(
        history=HistoryPolicy(history),
        depth=max(1, qos.depth if depth is None else depth),
        reliability=ReliabilityPolicy(reliability),
        durability=DurabilityPolicy(durability),
    )
