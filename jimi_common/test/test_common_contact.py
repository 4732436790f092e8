"""The Contact enum and the message constants it stands for agree."""

from jimi_common.contact import Contact
from jimi_msgs.msg import RobotState


def test_contact_values_are_the_robot_state_message_constants():
    assert {c.name: int(c) for c in Contact} == {
        'UNKNOWN': RobotState.CONTACT_UNKNOWN,
        'FLIGHT': RobotState.CONTACT_FLIGHT,
        'STANCE': RobotState.CONTACT_STANCE,
    }
