"""`arm_robot` (robot.launch.yaml arm:=true): arms the boards, the controller, then un-pauses."""

from collections.abc import Iterator
import subprocess
import sys
import threading

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import SetBool

pytestmark = pytest.mark.e2e


class FakeServices:
    """centroidal_controller/arm and simulator/pause in /jimi, recording the requests."""

    def __init__(self, arm_ok: bool = True, driver: bool = True) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fake', namespace='/jimi', context=self.context)
        self.calls: list[tuple[str, bool]] = []
        self.arm_ok = arm_ok
        self.node.create_service(SetBool, 'centroidal_controller/arm', self._arm)
        self.node.create_service(SetBool, 'simulator/pause', self._pause)
        if driver:
            self.node.create_service(SetBool, 'motor_board_driver/arm', self._arm_driver)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _arm(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.calls.append(('arm', req.data))
        res.success, res.message = self.arm_ok, 'armed' if self.arm_ok else 'fallen'
        return res

    def _arm_driver(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.calls.append(('arm_driver', req.data))
        res.success, res.message = True, 'hip: armed; knee: armed'
        return res

    def _pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.calls.append(('pause', req.data))
        res.success, res.message = True, 'running'
        return res

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def services(ros_env: dict[str, str], request: pytest.FixtureRequest) -> Iterator[FakeServices]:
    arm_ok, driver = getattr(request, 'param', (True, True))
    fake = FakeServices(arm_ok=arm_ok, driver=driver)
    yield fake
    fake.close()


def arm_robot(env: dict[str, str], *params: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, '-m', 'jimi_bringup.launching.arm_robot', '--ros-args',
           '-r', '__ns:=/jimi', *[a for p in params for a in ('-p', p)]]  # fmt: skip
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)


def test_arms_then_unpauses(ros_env: dict[str, str], services: FakeServices) -> None:
    result = arm_robot(ros_env, 'unpause_simulator:=true', 'timeout:=60.0')
    assert result.returncode == 0, result.stderr
    assert services.calls == [('arm', True), ('pause', False)]  # in this order


def test_the_boards_are_armed_before_the_controller_and_the_robot_runs_right_after(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    # an armed controller on a frozen robot would run its phases on a state that does not move
    result = arm_robot(ros_env, 'unpause_simulator:=true', 'arm_driver:=true', 'timeout:=60.0')
    assert result.returncode == 0, result.stderr
    assert services.calls == [('arm_driver', True), ('arm', True), ('pause', False)]


@pytest.mark.parametrize('services', [(True, False)], indirect=True)
def test_a_missing_service_means_no_call_at_all(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    result = arm_robot(ros_env, 'unpause_simulator:=true', 'arm_driver:=true', 'timeout:=2.0')
    assert result.returncode == 1
    assert 'motor_board_driver/arm not available within 2 s' in result.stderr
    assert services.calls == []  # not the controller armed on boards that stay disarmed


def test_without_unpause_only_arms(ros_env: dict[str, str], services: FakeServices) -> None:
    assert arm_robot(ros_env, 'timeout:=60.0').returncode == 0
    assert services.calls == [('arm', True)]


@pytest.mark.parametrize('services', [(False, True)], indirect=True)
def test_refused_arming_exits_1_and_leaves_the_simulator_paused(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    result = arm_robot(ros_env, 'unpause_simulator:=true', 'timeout:=60.0')
    assert result.returncode == 1
    assert 'refused: fallen' in result.stderr
    assert services.calls == [('arm', True)]


def test_missing_service_times_out_with_the_reason(ros_env: dict[str, str]) -> None:
    result = arm_robot(ros_env, 'timeout:=1.0')
    assert result.returncode == 1
    assert 'not available within 1 s' in result.stderr


def test_waits_for_the_ready_topics_and_names_the_missing_one(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    result = arm_robot(
        ros_env, 'unpause_simulator:=true', 'timeout:=1.0', "ready_topics:=['nobody_here']"
    )
    assert result.returncode == 1
    assert "not up within 1 s: ['nobody_here']" in result.stderr
    assert services.calls == []  # neither armed nor un-paused


def test_ready_topics_with_a_publisher_let_it_go_on(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    from std_msgs.msg import Bool

    node = services.node
    node.create_publisher(Bool, '/jimi/ready_probe', 1)  # composed readers are not DDS readers
    result = arm_robot(
        ros_env, 'unpause_simulator:=true', 'timeout:=30.0', "ready_topics:=['ready_probe']"
    )
    assert result.returncode == 0, result.stderr
    assert services.calls == [('arm', True), ('pause', False)]


def test_with_a_recorder_node_waits_until_that_node_reads_the_topics(
    ros_env: dict[str, str], services: FakeServices
) -> None:
    from std_msgs.msg import Bool

    node = services.node
    node.create_publisher(Bool, '/jimi/ready_probe', 1)
    node.create_subscription(Bool, '/jimi/ready_probe', lambda _m: None, 1)  # not the recorder
    result = arm_robot(
        ros_env,
        'unpause_simulator:=true',
        'timeout:=1.0',
        "ready_topics:=['ready_probe']",
        'recorder_node:=jimi_bag_recorder',
    )
    assert result.returncode == 1
    assert 'not up within 1 s: ["reader \'jimi_bag_recorder\'"]' in result.stderr
    assert services.calls == []
