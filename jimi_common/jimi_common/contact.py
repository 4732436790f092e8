"""The foot-contact state every package reports and reads (jimi_msgs/RobotState.contact)."""

from __future__ import annotations

from enum import IntEnum


class Contact(IntEnum):
    """Foot contact, with the values of RobotState.CONTACT_* (a test keeps them equal)."""

    UNKNOWN = 0  # no evidence yet (or the estimator cannot tell)
    FLIGHT = 1
    STANCE = 2
