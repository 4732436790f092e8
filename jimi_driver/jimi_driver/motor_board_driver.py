"""motor_board_driver: lifecycle node around `DriverCore` (docs/driver.md).

configure: load boards/robot/calibration YAML, open the sessions; activate: publish;
deactivate: disarm + zero duty; cleanup: SESSION_END and release the socket.
Publishes actuators/<name>/state, joint_states, diagnostics; takes actuators/<name>/command,
estop; services ~/arm (std_srvs/SetBool), ~/calibrate (jimi_msgs/Calibrate),
~/check_directions (jimi_msgs/CheckDirections).
"""

from __future__ import annotations

from functools import partial
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from jimi_common import intra_process as ipc
from jimi_common import io_loop, qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import make_executor, run_node, spin_executor
from jimi_common.params import declare
from jimi_description.params import load_robot
from jimi_driver import conversions as conv
from jimi_driver.driver_core import BoardSample, DriverCore, settings_from_parameters
from jimi_driver.errors import HardwareError
from jimi_driver.node_params import DRIVER_PARAMS
from jimi_hardware.board_config import load_boards, load_calibrations, save_calibrations
from jimi_hardware.safety import CommandRequest
from jimi_msgs.msg import ActuatorCommand, ActuatorState  # type: ignore[attr-defined]
from jimi_msgs.srv import Calibrate, CheckDirections  # type: ignore[attr-defined]


class MotorBoardDriver(LifecycleNode):
    """The node: parameters, publishers and services around the core."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('motor_board_driver', **kwargs)
        self.p = declare(self, DRIVER_PARAMS)
        self.core: DriverCore | None = None
        self._entities: list[tuple[Any, Any]] = []  # (destroy function, entity)
        self._io_node: Any = None
        self._estop: tuple[Any, Any, threading.Event, threading.Thread] | None = None
        self._fresh: dict[str, BoardSample] = {}
        if self.p['autostart'] and self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def now(self) -> float:
        """Node clock [s] (use_sim_time aware)."""
        return now_seconds(self)

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        """Load the YAMLs, open the sessions, create the ROS interfaces."""
        p = self.p
        try:
            boards = load_boards(p['boards_file'])
            core = DriverCore(
                boards,
                load_robot(p['robot_description']),
                settings_from_parameters(p),
                clock=self.now,
                on_sample=self._on_sample,
                io_loop=io_loop.loop_for(self.context),  # composed: the container's loop
            )
            core.open()
            # Read once the boards answer: an emulator writes the calibration of its emulated
            # encoders before its boards come up (jimi_sim board_emulator, calibration_file).
            try:
                core.install_calibrations(load_calibrations(p['calibration_file']))
            except HardwareError:
                core.close()
                raise
        except (HardwareError, ValueError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._state_msgs = {n: ActuatorState() for n in boards}
        self._joint_msg = JointState()
        self._state_pubs = {
            n: ipc.create_publisher(self, ActuatorState, topics.actuator_state(n), qos.SENSOR)
            for n in boards
        }
        self._joints_pub = ipc.create_publisher(self, JointState, topics.JOINT_STATES, qos.SENSOR)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        composed = ipc.bus_for(self.context) is not None
        push = core.settings.command_push
        self._cmd_subs = {}
        self._latest_commands: dict[str, ActuatorCommand] = {}
        if not push and not composed:
            # Commands are taken by the I/O thread right before each decision (latest wins),
            # from a helper node no executor spins: no executor wake-up per 1 kHz command.
            self._io_node = rclpy.create_node(
                f'{self.get_name()}_io', namespace=self.get_namespace(), context=self.context,
                start_parameter_services=False,
            )  # fmt: skip
            self._cmd_subs = {
                n: self._io_node.create_subscription(
                    ActuatorCommand, topics.actuator_command(n), lambda _msg: None, qos.COMMAND
                )
                for n in boards
            }
        if not push:
            core.command_source = self._take_command
        # command_push: each command goes to its board from this callback; composed
        # (intra-process) without push, it is kept for the next decision.
        command_subs = [
            ipc.create_subscription(
                self,
                ActuatorCommand,
                topics.actuator_command(n),
                partial(self._push if push else self._keep, n),
                qos.COMMAND,
            )
            for n in boards
            if push or composed
        ]
        self._entities = [
            *((partial(ipc.destroy_publisher, self), p) for p in self._state_pubs.values()),
            *((partial(ipc.destroy_subscription, self), sub) for sub in command_subs),
            (partial(ipc.destroy_publisher, self), self._joints_pub),
            (self.destroy_publisher, self._diag_pub),
            (self.destroy_service, self.create_service(SetBool, '~/arm', self._on_arm)),
            (self.destroy_service,
             self.create_service(Calibrate, '~/calibrate', self._on_calibrate)),
            (self.destroy_service,
             self.create_service(CheckDirections, '~/check_directions', self._on_check)),
            (self.destroy_timer,
             self.create_timer(p['diagnostics_period'], self._publish_diagnostics)),
        ]  # fmt: skip
        self.core = core
        self._start_estop()
        self.get_logger().info(f'sessions open with {list(boards)} from {core.address}')
        return TransitionCallbackReturn.SUCCESS

    def _start_estop(self) -> None:
        """Subscribe the e-stop on a node and thread of its own.

        It acts even while a service callback (a calibration, seconds long) holds the main
        executor.
        """
        node = rclpy.create_node(
            f'{self.get_name()}_estop', namespace=self.get_namespace(), context=self.context,
            start_parameter_services=False,
        )  # fmt: skip
        node.create_subscription(Bool, topics.ESTOP, self._on_estop, qos.LATCHED)
        executor = make_executor('single', context=self.context)
        executor.add_node(node)
        stop = threading.Event()
        thread = threading.Thread(
            target=spin_executor, args=(executor, self.context, stop), name='estop', daemon=True
        )
        thread.start()
        self._estop = (node, executor, stop, thread)

    def _stop_estop(self) -> None:
        if self._estop is None:
            return
        node, executor, stop, thread = self._estop
        stop.set()
        thread.join(timeout=2.0)
        executor.shutdown()
        node.destroy_node()
        self._estop = None

    def destroy_node(self) -> None:
        """End the board sessions (zero duty, SESSION_END), then stop the e-stop thread.

        The thread goes before the node: a thread still spinning at exit aborts the process.
        """
        if self.core is not None:
            self.core.close()
            self.core = None
        self._stop_estop()
        super().destroy_node()

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        """Start publishing (boards stay disarmed until ~/arm)."""
        if self.core is not None:
            self.core.activate()
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        """Stop publishing; disarm and send zero duty to every board."""
        if self.core is not None:
            self.core.deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """End the sessions and release every ROS interface."""
        if self.core is not None:
            self.core.close()
            self.core = None
        for destroy, entity in self._entities:
            destroy(entity)
        self._entities = []
        if self._io_node is not None:
            self._io_node.destroy_node()
            self._io_node = None
        self._stop_estop()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        """Same as cleanup."""
        return self.on_cleanup(state)

    # -- callbacks ---------------------------------------------------------------------------

    def _on_sample(self, sample: BoardSample) -> None:  # I/O thread; messages are reused
        msg = conv.fill_actuator_state(self._state_msgs[sample.name], sample)
        self._state_pubs[sample.name].publish(msg)
        self._fresh[sample.name] = sample
        if len(self._fresh) == len(self._state_pubs):
            ordered = [self._fresh[n] for n in self._state_pubs]
            self._joints_pub.publish(conv.fill_joint_state(self._joint_msg, ordered))
            self._fresh = {}

    def _take_command(self, name: str, now: float) -> CommandRequest | None:  # I/O thread
        sub = self._cmd_subs.get(name)
        if sub is None:  # composed: the newest command handed over in-process
            latest = self._latest_commands.pop(name, None)
        else:
            latest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, False)) is not None:
                    latest = taken[0]
        return None if latest is None else conv.command_request(latest, now, time.monotonic())

    def _keep(self, name: str, msg: ActuatorCommand) -> None:
        self._latest_commands[name] = msg

    def _push(self, name: str, msg: ActuatorCommand) -> None:
        if self.core is not None:
            now = self.now()
            self.core.push_command(name, conv.command_request(msg, now, time.monotonic()), now)

    def _on_estop(self, msg: Bool) -> None:
        if self.core is not None:
            self.core.set_estop(bool(msg.data))
            self.get_logger().warn(f'e-stop {"ACTIVE" if msg.data else "released"}')

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = (
            self.core.arm(bool(request.data)) if self.core else (False, 'not configured')
        )
        return response

    def _on_calibrate(self, request: Calibrate.Request, response: Calibrate.Response) -> Any:
        """Run the routine, holding this node's executor until it ends (calibration_timeout).

        Synchronous: the EventsExecutor the node spins on cannot run an async service (it
        handed the coroutine to send_response: TypeError, and the spin thread died; the old
        MultiThreadedExecutor test rig hid it). The e-stop stays live meanwhile on its own
        node and thread (on_configure).
        """
        core = self.core
        if core is None:
            response.success, response.message = False, 'not configured'
            return response
        try:
            outcome: Any = core.calibrate(list(request.actuators), self.p['calibration_timeout'])
        except HardwareError as exc:
            outcome = exc
        if isinstance(outcome, HardwareError):
            response.success, response.message = False, str(outcome)
            return response
        names, results = outcome
        if request.write_file:
            response.calibration_file = str(save_calibrations(self.p['calibration_file'], results))
        response.success, response.message = True, f'calibrated {names}'
        response.spring_zero_offsets = [results[n].spring_zero for n in names]
        response.joint_offsets = [results[n].joint_offset for n in names]
        return response

    def _on_check(
        self, request: CheckDirections.Request, response: CheckDirections.Response
    ) -> Any:
        """Run the encoder direction check, synchronously like ~/calibrate."""
        if self.core is None:
            response.success, response.message = False, 'not configured'
            return response
        try:
            reports = self.core.check_directions(list(request.actuators), 10.0)
        except HardwareError as exc:
            response.success, response.message = False, str(exc)
            return response

        def code(value: bool | None) -> int:
            return -1 if value is None else int(value)

        response.checked = list(reports)
        response.rotor_ok = [code(r.rotor_ok) for r in reports.values()]
        response.hypo_ok = [code(r.hypo_ok) for r in reports.values()]
        response.success = all(r.ok for r in reports.values())
        response.message = '\n'.join(f'{n}: {r.message}' for n, r in reports.items())
        return response

    def _publish_diagnostics(self) -> None:
        if self.core is not None:
            self._diag_pub.publish(
                conv.diagnostics(self.get_name(), self.core.reports(), self.now())
            )


def main(args: list[str] | None = None) -> int:
    """Run the driver (single-threaded executor; the UDP path has its own I/O thread)."""
    return run_node(MotorBoardDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
