"""motor_board_driver node in a private context against emulated boards (topics, services)."""

from collections.abc import Iterator
from pathlib import Path
import socket
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
import rclpy
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool
import yaml

from jimi_common.executor import make_executor, spin_executor
from jimi_driver.motor_board_driver import MotorBoardDriver
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import default_path, load_boards, load_calibrations
from jimi_hardware.board_emulator_core import DcMotorPhysics, EmulatedBoard
from jimi_msgs.msg import ActuatorCommand, ActuatorState  # type: ignore[attr-defined]
from jimi_msgs.srv import Calibrate, CheckDirections, SweepLimits  # type: ignore[attr-defined]

CONFIG = default_path('boards_sim.yaml')


def wait_for(predicate, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


class NodeRig:
    def __init__(self, tmp_path: Path, overrides: dict | None = None) -> None:
        self.physics = {
            'hip': DcMotorPhysics(joint_stop=-2.5, stop_side=-1, hypo_zero=0.05),
            'knee': DcMotorPhysics(joint_stop=2.8, stop_side=1, hypo_zero=-0.03),
        }
        self.boards = {
            'hip': EmulatedBoard(1, physics=self.physics['hip']).start(),
            'knee': EmulatedBoard(2, physics=self.physics['knee']).start(),
        }
        raw = yaml.safe_load(CONFIG.read_text())
        for name, board in self.boards.items():
            raw['boards'][name]['port'] = board.address[1]
        boards_file = tmp_path / 'boards.yaml'
        boards_file.write_text(yaml.safe_dump(raw))
        self.calibration_file = tmp_path / 'calibration.yaml'
        params = {
            'boards_file': str(boards_file),
            'host_address': '127.0.0.1',
            'host_port': 0,
            'calibration_file': str(self.calibration_file),
            'diagnostics_period': 0.2,
            'resession_timeout': 5.0,  # a loaded 2-core machine can stall a process for > 1 s
            **(overrides or {}),
        }
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = MotorBoardDriver(
            context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        self.probe = rclpy.create_node('probe', context=self.context)
        self.states: list[ActuatorState] = []
        self.joints: list[JointState] = []
        self.diags: list[DiagnosticArray] = []
        self.probe.create_subscription(
            ActuatorState, 'actuators/hip/state', self.states.append, qos_profile_sensor_data
        )
        self.probe.create_subscription(
            JointState, 'joint_states', self.joints.append, qos_profile_sensor_data
        )
        self.probe.create_subscription(DiagnosticArray, 'diagnostics', self.diags.append, 10)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.estop = self.probe.create_publisher(Bool, 'estop', latched)
        self.command = self.probe.create_publisher(
            ActuatorCommand, 'actuators/hip/command', qos_profile_sensor_data
        )
        self.arm = self.probe.create_client(SetBool, 'motor_board_driver/arm')
        self.calibrate = self.probe.create_client(Calibrate, 'motor_board_driver/calibrate')
        # The suite's executor (the node's own in production). A MultiThreadedExecutor here
        # spent so much of the GIL on 2 kHz of probe messages that the emulated boards' threads
        # starved on this 2-core VM (40 STATUS/s instead of 1000).
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.stop = threading.Event()
        self.thread = threading.Thread(
            target=spin_executor, args=(self.executor, self.context, self.stop), daemon=True
        )
        self.thread.start()

    def call(self, client, request, timeout: float = 60.0):
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        assert wait_for(future.done, timeout)
        return future.result()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        if self.node.core is not None:
            self.node.core.close()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5.0)
        for board in self.boards.values():
            board.stop()


@pytest.fixture
def node_rig(ros_domain_id: int, tmp_path: Path) -> Iterator[NodeRig]:
    rig = NodeRig(tmp_path, {'allow_uncalibrated': False})
    yield rig
    rig.close()


def test_publishes_state_joint_states_and_diagnostics(node_rig: NodeRig):
    assert wait_for(lambda: len(node_rig.states) > 200 and len(node_rig.joints) > 100)
    assert wait_for(lambda: len(node_rig.diags) >= 2)
    state = node_rig.states[-1]
    assert state.name == 'hip' and state.board_id == 1 and not state.calibrated
    assert state.fault_flags & ActuatorState.FAULT_DISARMED
    joints = node_rig.joints[-1]
    assert list(joints.name) == ['hip', 'knee'] and len(joints.position) == 2
    names = {s.name for s in node_rig.diags[-1].status}
    assert names == {'motor_board_driver: hip', 'motor_board_driver: knee',
                     'motor_board_driver: socket'}  # fmt: skip

    def hip_status():
        return next(s for s in node_rig.diags[-1].status if s.name.endswith('hip'))

    values = {kv.key: kv.value for kv in hip_status().values}
    for key in ('rate_hz', 'loss_percent', 'sequence_gaps', 'duplicates', 'reordered',
                'crc_failures', 'latency_p99_us', 'last_fault'):  # fmt: skip
        assert key in values
    # uncalibrated + disarmed + streaming: a warning (a stall of this loaded machine can make
    # one report say 'silent' for a moment, so wait for the steady state)
    assert wait_for(
        lambda: hip_status().level == DiagnosticStatus.WARN and 'disarmed' in hip_status().message
    )


def test_uncalibrated_refuses_to_arm_then_calibrate_writes_yaml_and_arms(node_rig: NodeRig):
    response = node_rig.call(node_rig.arm, SetBool.Request(data=True))
    assert not response.success and 'not calibrated' in response.message
    request = Calibrate.Request(actuators=[], write_file=True)
    response = node_rig.call(node_rig.calibrate, request)
    assert response.success, response.message
    assert response.calibration_file == str(node_rig.calibration_file)
    saved = load_calibrations(node_rig.calibration_file)
    assert saved['hip'].spring_zero == pytest.approx(0.05, abs=1e-3)
    assert list(response.spring_zero_offsets) == pytest.approx([0.05, -0.03], abs=1e-3)
    assert wait_for(lambda: node_rig.states[-1].calibrated)
    # the joint swings back from its stop after the routine: compare once it has settled
    assert wait_for(
        lambda: abs(node_rig.states[-1].joint_angle - node_rig.physics['hip'].joint_angle) < 5e-3
    )
    response = node_rig.call(node_rig.arm, SetBool.Request(data=True))
    assert response.success, response.message


def test_estop_during_calibration_fails_it_while_the_service_holds_the_executor(
    node_rig: NodeRig,
):
    """~/calibrate blocks the driver's executor (the EventsExecutor runs no async service);
    the e-stop, on its own node and thread, must still stop the routine."""
    future = node_rig.calibrate.call_async(Calibrate.Request(actuators=[], write_file=False))
    core = node_rig.node.core
    assert core is not None
    assert wait_for(lambda: any(link.routine is not None for link in core.links.values()))
    node_rig.estop.publish(Bool(data=True))
    assert wait_for(future.done, 30.0)
    response = future.result()
    assert not response.success and 'e-stop during calibration' in response.message
    assert all(link.safety.estop for link in core.links.values())
    assert not node_rig.calibration_file.exists()


def test_commands_drive_the_board_and_estop_topic_stops_it(ros_domain_id: int, tmp_path: Path):
    rig = NodeRig(tmp_path, {'allow_uncalibrated': True, 'command_timeout': 1.0})
    try:
        assert rig.call(rig.arm, SetBool.Request(data=True)).success
        board = rig.boards['hip']

        def duty_commands() -> int:
            return sum(r.packet.mode == proto.Mode.DUTY for r in board.received(proto.Command))

        msg = ActuatorCommand(name='hip', mode=ActuatorCommand.MODE_DUTY, setpoint=0.1)
        assert wait_for(lambda: rig.command.publish(msg) or duty_commands() > 20)
        rig.estop.publish(Bool(data=True))
        assert wait_for(
            lambda: rig.node.core is not None and rig.node.core.links['hip'].safety.estop
        )
        seq = rig.node.core.links['hip'].command_sequence
        rig.command.publish(msg)
        time.sleep(0.2)
        later = [r.packet for r in board.received(proto.Command) if r.packet.sequence > seq]
        assert later and all(c.mode == proto.Mode.DISABLED for c in later)
        assert rig.states[-1].fault_flags & ActuatorState.FAULT_ESTOP
        assert not rig.call(rig.arm, SetBool.Request(data=True)).success
    finally:
        rig.close()


def test_lifecycle_deactivate_makes_safe_and_cleanup_ends_sessions(node_rig: NodeRig):
    node = node_rig.node
    assert wait_for(lambda: len(node_rig.states) > 10)
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    count = len(node_rig.states)
    time.sleep(0.2)
    assert len(node_rig.states) <= count + 5  # publishing stopped (in-flight ones only)
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node.core is None
    assert wait_for(lambda: not node_rig.boards['hip'].session_open)
    assert node_rig.boards['hip'].received(proto.SessionEnd)


def test_configure_fails_cleanly_when_boards_do_not_answer(ros_domain_id: int, tmp_path: Path):
    raw = yaml.safe_load(CONFIG.read_text())
    for name in ('hip', 'knee'):  # ports nobody listens on (47011/47012 may be a simulator's)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(('127.0.0.1', 0))
            raw['boards'][name]['port'] = probe.getsockname()[1]
    boards_file = tmp_path / 'silent.yaml'
    boards_file.write_text(yaml.safe_dump(raw))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = MotorBoardDriver(
            context=context,
            parameter_overrides=[
                Parameter('boards_file', value=str(boards_file)),
                Parameter('host_port', value=0),
                Parameter('host_address', value='127.0.0.1'),
                Parameter('configure_timeout', value=0.3),
            ],
        )
        assert node.core is None  # autostart tried, configure failed, node still alive
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_bad_parameter_is_refused_with_its_range(ros_domain_id: int, tmp_path: Path):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = MotorBoardDriver(
            context=context,
            parameter_overrides=[
                Parameter('autostart', value=False),
                Parameter('limit_policy', value='ignore'),
            ],
        )
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_use_sim_time_stamps_follow_clock(ros_domain_id: int, tmp_path: Path):
    from rosgraph_msgs.msg import Clock

    rig = NodeRig(tmp_path, {'use_sim_time': True, 'allow_uncalibrated': True})
    try:
        clock = rig.probe.create_publisher(Clock, '/clock', 10)
        sim = Clock()
        sim.clock.sec = 1000

        def sim_stamped() -> bool:
            clock.publish(sim)
            return bool(rig.states) and rig.states[-1].header.stamp.sec >= 999

        assert wait_for(sim_stamped)
        stamp = rig.states[-1].header.stamp
        assert 999 <= stamp.sec <= 1000  # sampling time on the sim clock, not wall time
    finally:
        rig.close()


def test_check_directions_service_reports_each_board_and_refuses_while_armed(
    ros_domain_id: int, tmp_path: Path
):
    """The emulated joints here are free (no spring load): the rotor encoders are confirmed,
    the spring check cannot decide, and the service says so instead of passing."""
    rig = NodeRig(tmp_path, {'allow_uncalibrated': True})
    try:
        client = rig.probe.create_client(CheckDirections, 'motor_board_driver/check_directions')
        response = rig.call(client, CheckDirections.Request(actuators=[]))
        assert list(response.checked) == list(rig.boards)
        assert list(response.rotor_ok) == [1] * len(rig.boards)
        assert list(response.hypo_ok) == [-1] * len(rig.boards)
        assert not response.success and 'hypo_direction not checked' in response.message
        assert rig.call(rig.arm, SetBool.Request(data=True)).success
        refused = rig.call(client, CheckDirections.Request(actuators=['hip']))
        assert not refused.success and 'refused, disarm first' in refused.message
    finally:
        rig.close()


def test_bring_up_dry_run_from_power_on_to_armed_against_emulated_boards(node_rig: NodeRig):
    """docs/HARDWARE.md steps 1-3, 5 and 6 in order, on emulated boards whose joints each have
    two stops: discovery, the direction check, calibration, the limit sweep writing the range
    into the boards file, a reconfigure that loads it (the calibration file keeps the zeros),
    and arming. (Step 4, the Vicon frame: test_sim_process.py; its latency and the first hop:
    test_demo_graph.py.)"""
    node = node_rig.node
    node_rig.physics['hip'].other_stop = 1.2  # the hip's upper stop [rad]
    node_rig.physics['knee'].other_stop = -0.4  # the knee's lower stop [rad]
    # 1. discovery: a session with every board of the boards file
    assert wait_for(lambda: all(b.session_open for b in node_rig.boards.values()))
    # 2. directions: the rotor encoders count with their motors (the free joints' springs do
    # not load: that check says it cannot decide, as the docs say)
    check = node_rig.probe.create_client(CheckDirections, 'motor_board_driver/check_directions')
    directions = node_rig.call(check, CheckDirections.Request(actuators=[]))
    assert list(directions.rotor_ok) == [1, 1], directions.message
    # 5 before 3 is refused: the stops are read as calibrated joint angles
    sweep = node_rig.probe.create_client(SweepLimits, 'motor_board_driver/sweep_limits')
    refused = node_rig.call(sweep, SweepLimits.Request(actuators=[], write_file=True))
    assert not refused.success and 'not calibrated' in refused.message
    # 3. calibration, written to the calibration file
    calibrated = node_rig.call(
        node_rig.calibrate, Calibrate.Request(actuators=[], write_file=True)
    )
    assert calibrated.success, calibrated.message
    # 5. the sweep: both stops of each joint, the range inside them written to boards_file
    request = SweepLimits.Request(actuators=[], margin=0.1, write_file=True)
    response = node_rig.call(sweep, request, timeout=90.0)
    assert response.success, response.message
    assert list(response.swept) == ['hip', 'knee']
    assert list(response.stop_min) == pytest.approx([-2.5, -0.4], abs=5e-3)
    assert list(response.stop_max) == pytest.approx([1.2, 2.8], abs=5e-3)
    assert list(response.reference_error) == pytest.approx([0.0, 0.0], abs=5e-3)
    assert 'written to' in response.message
    boards = load_boards(response.boards_file)
    assert (boards['hip'].joint_min, boards['hip'].joint_max) == pytest.approx(
        (-2.4, 1.1), abs=5e-3
    )
    assert (boards['knee'].joint_min, boards['knee'].joint_max) == pytest.approx(
        (-0.3, 2.7), abs=5e-3
    )
    # the next configure uses the swept range, and the written calibration
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    core = node.core
    assert core is not None
    assert core.links['knee'].config.joint_min == pytest.approx(-0.3, abs=5e-3)
    assert wait_for(lambda: all(link.session_open for link in core.links.values()))
    assert all(link.calibrated for link in core.links.values())
    # 6. arming (the first hop: test_demo_graph.py)
    armed = node_rig.call(node_rig.arm, SetBool.Request(data=True))
    assert armed.success, armed.message
