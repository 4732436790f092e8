"""motor_board_driver: lifecycle node around `DriverCore` (docs/driver.md).

configure: load boards/robot/calibration YAML, open the sessions; activate: publish;
deactivate: disarm + zero duty; cleanup: SESSION_END and release the socket.
Publishes actuators/<name>/state, joint_states (state_output.py), diagnostics; takes
actuators/<name>/command (command_intake.py), estop (estop_listener.py); services ~/arm
(std_srvs/SetBool), ~/calibrate (jimi_msgs/Calibrate), ~/check_directions
(jimi_msgs/CheckDirections) in driver_services.py.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn
from std_msgs.msg import Bool

from jimi_common import intra_process as ipc
from jimi_common import io_loop, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_description.params import load_robot
from jimi_driver import conversions as conv
from jimi_driver.command_intake import CommandIntake
from jimi_driver.driver_core import DriverCore, open_core, settings_from_parameters
from jimi_driver.driver_services import DriverServices
from jimi_driver.errors import HardwareError
from jimi_driver.estop_listener import EstopListener
from jimi_driver.node_params import DRIVER_PARAMS
from jimi_driver.state_output import StateOutput
from jimi_hardware.board_config import load_boards


class MotorBoardDriver(LifecycleNode):
    """The node: parameters, publishers and services around the core."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('motor_board_driver', **kwargs)
        self.p = declare(self, DRIVER_PARAMS)
        self.core: DriverCore | None = None
        self._entities: list[tuple[Any, Any]] = []  # (destroy function, entity)
        self._states: StateOutput  # from configure on (the core publishes no sample before)
        self._commands: CommandIntake | None = None
        self._estop: EstopListener | None = None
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
            core = open_core(
                boards,
                load_robot(p['robot_description'], p['params_file']),
                settings_from_parameters(p),
                p['calibration_file'],
                clock=self.now,
                on_sample=lambda sample: self._states.publish(sample),  # I/O thread
                io_loop=io_loop.loop_for(self.context),  # composed: the container's loop
            )
        except (HardwareError, ValueError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._states = StateOutput(self, list(boards))
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        push = core.settings.command_push
        self._commands = CommandIntake(self, list(boards), push, lambda: self.core, self.now)
        if not push:
            core.command_source = self._commands.take
        services = DriverServices(
            self,
            lambda: self.core,
            p['calibration_timeout'],
            p['calibration_file'],
            p['boards_file'],
        )
        self._entities = [
            *((partial(ipc.destroy_publisher, self), pub) for pub in self._states.publishers),
            *((partial(ipc.destroy_subscription, self), s) for s in self._commands.subscriptions),
            (self.destroy_publisher, self._diag_pub),
            *((self.destroy_service, service) for service in services.services),
            (self.destroy_timer,
             self.create_timer(p['diagnostics_period'], self._publish_diagnostics)),
        ]  # fmt: skip
        self.core = core
        self._estop = EstopListener(self, self._on_estop)
        self.get_logger().info(f'sessions open with {list(boards)} from {core.address}')
        return TransitionCallbackReturn.SUCCESS

    def _stop_estop(self) -> None:
        if self._estop is not None:
            self._estop.stop()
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
        if self._commands is not None:
            self._commands.close()
            self._commands = None
        self._stop_estop()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        """Same as cleanup."""
        return self.on_cleanup(state)

    # -- callbacks ---------------------------------------------------------------------------

    def _on_estop(self, msg: Bool) -> None:
        if self.core is not None:
            self.core.set_estop(bool(msg.data))
            self.get_logger().warn(f'e-stop {"ACTIVE" if msg.data else "released"}')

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
