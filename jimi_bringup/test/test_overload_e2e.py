"""Overload: two CPU hogs beside the real-time graph. The torque loops hold still or go safe
(never a voltage at its limits), and when the hogs stop the graph recovers without a restart,
to the share of voltage-mode commands it had before them (90 % on a machine that holds the
unloaded graph in real time; bench/ and docs/BENCHMARKS.md say how much this one does).

`jimi launch robot source:=sim_udp` on the wall clock, not armed: the controller publishes
its safe torque and each torque loop answers every board STATUS it handles (the driver's fast
path). A probe reads the knee's commands over DDS. Under the hogs the loops go safe for two
reasons (measured: ~6 % of the commands stay in voltage mode): the controller's torques grow
older than their timeout, and the loops handle their states below min_rate (the unit tests of
hyposea_torque test that rule alone).
"""

from collections.abc import Iterator
import os
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from test_launch_robot_e2e import private_ports, skip_unless_installed

from jimi_msgs.msg import ActuatorCommand  # type: ignore[attr-defined]

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
TIMEOUT = 90.0  # s
MODE_DISABLED, MODE_VOLTAGE = 0, 2
V_LIMIT = 0.95 * 42.0  # [V] the loop's voltage limit on the emulated 42 V bus
SETTLE = 3.0  # [s] from the first command: the unheld robot has fallen and lies still


class CommandProbe:
    """(receipt time [s], mode, setpoint) of every knee ActuatorCommand."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('overload_probe', context=self.context)
        self.commands: list[tuple[float, int, float]] = []
        self._lock = threading.Lock()
        self.node.create_subscription(
            ActuatorCommand, '/actuators/knee/command', self._on_command, qos_profile_sensor_data
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_command(self, msg: ActuatorCommand) -> None:
        with self._lock:
            self.commands.append((time.monotonic(), int(msg.mode), float(msg.setpoint)))

    def since(self, t0: float) -> list[tuple[float, int, float]]:
        with self._lock:
            return [c for c in self.commands if c[0] >= t0]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(ros_env: dict[str, str]) -> Iterator[CommandProbe]:
    p = CommandProbe()
    yield p
    p.close()


def _running(commands: list[tuple[float, int, float]]) -> float:
    """Share of the commands in voltage mode."""
    return sum(m == MODE_VOLTAGE for _, m, _ in commands) / max(len(commands), 1)


def _at_limit(commands: list[tuple[float, int, float]]) -> float:
    """Share of the commands at the voltage limit (a loop banging between its limits)."""
    return sum(m == MODE_VOLTAGE and abs(v) >= V_LIMIT - 1e-6 for _, m, v in commands) / max(
        len(commands), 1
    )


def _wait_running(probe: CommandProbe, deadline: float, share: float = 0.9) -> float:
    """Until 1 s of commands is at least `share` voltage mode; the time it got there."""
    while time.monotonic() < deadline:
        window = probe.since(time.monotonic() - 1.0)
        if len(window) > 200 and _running(window) >= share:
            return time.monotonic()
        time.sleep(0.25)
    raise AssertionError(
        f'the torque loop never ran {100 * share:.0f} % of a second in voltage mode: '
        f'{probe.since(time.monotonic() - 1.0)[-5:]}'
    )


def _baseline(probe: CommandProbe, deadline: float) -> float:
    """The best 1 s voltage-mode share before the hogs (90 % ends the wait at once).

    A machine too slow for the real-time graph even unloaded (the state rate below the torque
    loop's min_rate) keeps it mostly off already: the safety assertions hold all the same, and
    recovery is then to what the machine had before the hogs.
    """
    best = 0.0
    # Not armed and not held, the robot falls from standing as the emulator starts; a loop that
    # comes up during the fall may rightly run at its limits to keep its spring unloaded. The
    # windows are judged from SETTLE s after the first command on.
    while not (seen := probe.since(0.0)) and time.monotonic() < deadline:
        time.sleep(0.05)
    if seen:
        time.sleep(max(seen[0][0] + SETTLE - time.monotonic(), 0.0))
    while time.monotonic() < deadline:
        window = probe.since(time.monotonic() - 1.0)
        if len(window) > 200:
            best = max(best, _running(window))
            assert _at_limit(window) < 0.05, 'at the voltage limit before any hog'
            if best >= 0.9:
                break
        time.sleep(0.25)
    assert probe.since(time.monotonic() - 1.0), 'no torque loop command at all'
    return best


def test_two_cpu_hogs_make_the_torque_loop_hold_or_go_safe_and_it_recovers(
    ros_env: dict[str, str], probe: CommandProbe, tmp_path
) -> None:
    from test_launch_e2e import Launch

    skip_unless_installed('sim_udp')
    launch = Launch(ros_env, 'robot', 'source:=sim_udp', *private_ports(tmp_path))
    hogs: list[subprocess.Popen] = []
    try:
        container = launch.pid_of('jimi_robot')
        before = _baseline(probe, time.monotonic() + 30.0)
        hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
        t_hogs = time.monotonic()
        time.sleep(8.0)
        loaded = probe.since(t_hogs)
        for hog in hogs:
            hog.kill()
            hog.wait(timeout=10)
        t_free = time.monotonic()
        # Under the hogs: holding (small voltages) or off, never banging at the limits.
        assert loaded, 'no command at all under the hogs'
        assert _at_limit(loaded) < 0.05, (_at_limit(loaded), _running(loaded), len(loaded))
        os.kill(container, 0)  # the container lived through the hogs
        if before < 0.5:  # the safety assertions above held; recovery has nothing to return to
            pytest.skip(
                f'recovery not measurable here: unloaded, the torque loop ran only '
                f'{100 * before:.0f} % of a second in voltage mode (this machine does not hold '
                'the real-time graph; docs/BENCHMARKS.md)'
            )
        # After them: back to voltage mode by itself (as much as before the hogs), in the same
        # container process.
        back = _wait_running(probe, t_free + 20.0, share=min(0.9, 0.8 * before))
        assert _at_limit(probe.since(back)) < 0.05
        os.kill(container, 0)  # the same container process: nothing restarted it
        assert launch.text().count("started 'jimi_robot'") == 1, launch.text()
        print(
            f'before the hogs: {100 * before:.0f} % voltage mode; '
            f'under hogs: {len(loaded)} commands, {100 * _running(loaded):.0f} % voltage '
            f'mode, {100 * _at_limit(loaded):.1f} % at the limit; running again '
            f'{back - t_free:.1f} s after'
        )
    finally:
        for hog in hogs:
            hog.kill()
        launch.kill_all()
