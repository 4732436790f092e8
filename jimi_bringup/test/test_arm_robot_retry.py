"""arm_robot's calls: an idempotent one (the simulator's pause) is sent again when its reply
is lost; a call that must not be repeated (arm) is not, and says it got no reply."""

import pytest
import rclpy
from rclpy.task import Future
from std_srvs.srv import SetBool

from jimi_bringup.launching import arm_robot


class LosingClient:
    """A SetBool client whose first `lost` replies never arrive."""

    srv_name = '/board_emulator/pause'

    def __init__(self, lost: int) -> None:
        self.lost = lost
        self.requests: list[bool] = []

    def call_async(self, request: SetBool.Request) -> Future:
        self.requests.append(bool(request.data))
        future = Future()
        if len(self.requests) > self.lost:
            future.set_result(SetBool.Response(success=True, message='running'))
        return future


@pytest.fixture
def node():
    # arm_robot spins on rclpy's global executor: the default context, as in its main()
    rclpy.init()
    n = rclpy.create_node('arm_robot_test')
    yield n
    n.destroy_node()
    rclpy.try_shutdown()


def test_an_idempotent_call_is_sent_again_after_a_lost_reply(node, monkeypatch):
    monkeypatch.setattr(arm_robot, 'RETRY_EVERY', 0.1)
    client = LosingClient(lost=2)
    assert arm_robot.call(node, client, False, timeout=5.0, idempotent=True) is None
    assert client.requests == [False, False, False]


def test_a_call_that_must_not_repeat_is_sent_once_and_reports_no_reply(node, monkeypatch):
    monkeypatch.setattr(arm_robot, 'RETRY_EVERY', 0.1)
    client = LosingClient(lost=1)
    problem = arm_robot.call(node, client, True, timeout=0.5)
    assert problem == '/board_emulator/pause: no reply within 0.5 s'
    assert client.requests == [True]
    # an idempotent call that never gets a reply gives up at its timeout, saying so
    silent = LosingClient(lost=100)
    problem = arm_robot.call(node, silent, False, timeout=0.5, idempotent=True)
    assert problem == '/board_emulator/pause: no reply within 0.5 s'
    assert 3 <= len(silent.requests) <= 7
