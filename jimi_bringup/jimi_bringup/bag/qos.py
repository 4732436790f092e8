"""QoS profile conversion between rclpy and rosbags (bag metadata ``offered_qos_profiles``)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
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


def _time_from_bag(value: QosTime) -> Duration:
    return Duration(nanoseconds=value.sec * _NS_PER_S + value.nsec)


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
    """The rclpy QoS to publish a recorded topic with (unknown policies -> system default)."""

    def pick(enum_type: type, value: int) -> int:
        try:
            return int(enum_type(value))
        except ValueError:
            return int(enum_type(0))

    history = pick(HistoryPolicy, qos.history.value)
    if history == int(HistoryPolicy.SYSTEM_DEFAULT):
        history = int(HistoryPolicy.KEEP_LAST)
    return QoSProfile(
        history=HistoryPolicy(history),
        depth=max(1, qos.depth if depth is None else depth),
        reliability=ReliabilityPolicy(pick(ReliabilityPolicy, qos.reliability.value)),
        durability=DurabilityPolicy(pick(DurabilityPolicy, qos.durability.value)),
        deadline=_time_from_bag(qos.deadline),
        lifespan=_time_from_bag(qos.lifespan),
        liveliness=LivelinessPolicy(pick(LivelinessPolicy, qos.liveliness.value)),
        liveliness_lease_duration=_time_from_bag(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )
