"""QoS events of a subscription, polled instead of waited for.

The recorder spins on rclpy's EventsExecutor, which never delivers QoS events; and on the
SingleThreadedExecutor each event handler is one more entity in every wait set (with the
default incompatible-type handler, three per recorded topic: most of the recorder's CPU was
rclpy rebuilding its wait set). The middleware keeps the statuses itself, cumulative, so
taking them on a timer loses nothing: each take returns the change since the last one.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


class PolledSubscriptionEvents:
    """Message-lost and incompatible-QoS counts of one subscription, taken on demand."""

    def __init__(self, subscription: Any) -> None:
        """Open the two event handles on `subscription` (an rclpy Subscription)."""
        handle = subscription.handle
        with handle:
            self._lost = _rclpy.EventHandle(
                handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST
            )
            self._incompatible = _rclpy.EventHandle(
                handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS
            )

    def take(self) -> tuple[int, int, int]:
        """Counts since the last take: (messages lost, incompatible publishers, policy kind).

        The policy kind is the last incompatible QoS policy (rmw_qos_policy_kind_t).
        """
        with self._lost:
            lost = self._lost.take_event()
        with self._incompatible:
            incompatible = self._incompatible.take_event()
        return (
            int(lost.total_count_change),
            int(incompatible.total_count_change),
            int(incompatible.last_policy_kind),
        )

    def destroy(self) -> None:
        """Release the handles (before the subscription goes)."""
        self._lost.destroy_when_not_in_use()
        self._incompatible.destroy_when_not_in_use()
