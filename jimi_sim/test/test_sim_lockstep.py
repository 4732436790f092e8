"""Lockstep: the gate's contract (pure) and the simulator node waiting for the graph's answers."""

import math
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

from jimi_sim.lockstep import LockstepGate


def test_gate_runs_free_until_an_actuator_has_answered_once():
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=False)
    gate.published(wall=0.0, sim_t=0.001, sequences={'hip': 1, 'knee': 1})
    assert gate.ready(0.0)  # nobody answered yet: a graph still starting is not waited for
    assert gate.counters.timeouts == 0


def test_gate_waits_for_the_first_torque_command_when_following_it():
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=True)
    gate.published(wall=0.0, sim_t=0.001, sequences={'hip': 1, 'knee': 1})
    assert not gate.ready(0.05)  # the robot is not released before the controller runs
    assert gate.waiting_for() == ['joint_torque_command']
    gate.on_torque_command(0.001)
    assert gate.ready(0.06) and gate.counters.timeouts == 0


def test_gate_waits_for_every_answered_actuator_and_the_torque_command():
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=True)
    gate.on_command('hip', 1)
    gate.on_command('knee', 1)
    gate.on_torque_command(0.001)
    gate.published(wall=1.0, sim_t=0.005, sequences={'hip': 5, 'knee': 5})
    assert not gate.ready(1.0001)
    assert gate.waiting_for() == ['hip', 'knee', 'joint_torque_command']
    gate.on_command('hip', 5)
    gate.on_command('knee', 4)  # an answer to an older status does not count
    assert not gate.ready(1.0002)
    gate.on_command('knee', 5)
    assert gate.waiting_for() == ['joint_torque_command']  # stamp 1 ms < 5 - 2 ms
    gate.on_torque_command(0.003)  # lag 2 ms: allowed
    assert gate.ready(1.0003)
    assert gate.counters.steps == 1 and gate.counters.timeouts == 0
    assert gate.counters.wait_max == pytest.approx(3e-4)


def test_gate_times_out_counts_it_and_goes_ahead():
    gate = LockstepGate(max_lag=0.002, timeout=0.05, follow_torque_command=False)
    gate.on_command('knee', 1)
    gate.published(wall=2.0, sim_t=0.002, sequences={'knee': 2})
    assert not gate.ready(2.049)
    assert gate.ready(2.051)
    assert gate.counters.timeouts == 1 and gate.counters.steps == 1


def test_gate_ignores_commands_that_answer_no_status_and_forgets_on_reset():
    gate = LockstepGate(max_lag=0.002, timeout=0.05, follow_torque_command=False)
    gate.on_command('knee', 0)  # a hand-written command names no status
    gate.published(wall=0.0, sim_t=0.001, sequences={'knee': 1})
    assert gate.ready(0.0)
    gate.on_command('knee', 1)
    gate.published(wall=0.0, sim_t=0.002, sequences={'knee': 2})
    assert not gate.ready(0.0)
    gate.reset()
    assert gate.ready(0.0) and gate.waiting_for() == []


@pytest.mark.parametrize('state_lag', [0.004, 0.007])
def test_gate_follows_the_robot_state_from_the_first_step_within_its_lag(state_lag):
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=False,
                        follow_robot_state=True, state_max_lag=state_lag)  # fmt: skip
    gate.published(wall=0.0, sim_t=0.010, sequences={})
    assert not gate.ready(0.01) and gate.waiting_for() == ['robot_state']
    gate.on_robot_state(0.010 - state_lag - 0.0005)  # 0.5 ms more than allowed
    assert not gate.ready(0.02)
    gate.on_robot_state(0.010 - state_lag + 0.0001)  # just inside
    assert gate.ready(0.03)


def test_the_first_robot_state_is_waited_for_only_from_its_earliest_stamp():
    # Vicon latency: the estimator's first state cannot be stamped before first_state_at.
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=False,
                        follow_robot_state=True, state_max_lag=0.004,
                        first_state_at=0.012)  # fmt: skip
    t = 0.0
    while t < 0.016 - 1e-9:  # up to first_state_at + the 4 ms lag: no wait, no timeout
        t += 0.001
        gate.published(wall=0.0, sim_t=t, sequences={})
        assert gate.ready(0.0), t
    gate.published(wall=0.0, sim_t=0.017, sequences={})
    assert not gate.ready(0.05) and gate.waiting_for() == ['robot_state']
    gate.on_robot_state(0.013)
    assert gate.ready(0.06) and gate.counters.timeouts == 0
    with pytest.raises(ValueError, match='first_state_at'):
        LockstepGate(0.002, 0.1, False, True, first_state_at=-1.0)


def test_a_state_estimator_gone_silent_is_dropped_after_one_timeout_and_followed_when_back():
    # The estimator is killed: one wait times out, then sim time runs on without it (so the
    # controller sees its state go stale); its respawned successor is followed again.
    gate = LockstepGate(max_lag=0.002, timeout=0.1, follow_torque_command=True,
                        follow_robot_state=True, state_max_lag=0.004)  # fmt: skip
    gate.on_command('hip', 1)
    gate.on_torque_command(0.001)
    gate.on_robot_state(0.001)
    gate.published(wall=0.0, sim_t=0.002, sequences={'hip': 2})
    gate.on_command('hip', 2)
    gate.on_torque_command(0.002)
    t, wall = 0.002, 0.0
    while t < 0.006:  # the state may lag 4 ms: waited for only from here
        assert gate.ready(wall)
        t += 0.001
        gate.published(wall, t, {})
        gate.on_torque_command(t)
    assert gate.waiting_for() == ['robot_state']
    assert not gate.ready(wall + 0.099)
    assert gate.ready(wall + 0.101)
    assert gate.counters.timeouts == 1 and gate.counters.dropouts == 1
    assert gate.dropped() == ['robot_state'] == gate.last_dropped
    for _ in range(50):  # 50 ms of sim time without any state: not one wait
        t += 0.001
        gate.published(wall + 0.2, t, {})
        gate.on_torque_command(t)
        assert gate.ready(wall + 0.2)
    assert gate.counters.timeouts == 1
    gate.on_robot_state(t)  # the respawned estimator
    assert gate.dropped() == []
    gate.published(wall + 0.3, t + 0.010, {})
    gate.on_torque_command(t + 0.010)
    assert not gate.ready(wall + 0.3) and gate.waiting_for() == ['robot_state']


def test_a_silent_controller_is_dropped_but_a_starting_graph_is_held():
    gate = LockstepGate(max_lag=0.002, timeout=0.05, follow_torque_command=True)
    gate.published(wall=0.0, sim_t=0.001, sequences={})
    assert gate.ready(0.06) and gate.counters.timeouts == 1  # no controller yet: timed out,
    assert gate.counters.dropouts == 0  # but never heard, so still held for
    gate.published(wall=0.06, sim_t=0.002, sequences={})
    assert not gate.ready(0.07) and gate.waiting_for() == ['joint_torque_command']
    gate.on_torque_command(0.002)
    gate.published(wall=0.08, sim_t=0.005, sequences={})
    assert gate.ready(0.14) and gate.last_dropped == ['joint_torque_command']
    gate.published(wall=0.14, sim_t=0.006, sequences={})
    assert gate.ready(0.14)  # not waited for
    gate.on_torque_command(0.006)  # heard again: followed from the next step
    gate.published(wall=0.15, sim_t=0.009, sequences={})
    assert not gate.ready(0.15) and gate.waiting_for() == ['joint_torque_command']


@pytest.mark.parametrize(
    ('lag', 'timeout', 'state_lag', 'name'),
    [
        (0.0, 0.1, 0.004, 'lockstep_max_lag'),
        (0.002, math.nan, 0.004, 'lockstep_timeout'),
        (0.002, -1.0, 0.004, 'lockstep_timeout'),
        (0.002, 0.1, math.inf, 'lockstep_state_max_lag'),
    ],
)
def test_gate_refuses_bad_times_naming_them(lag, timeout, state_lag, name):
    with pytest.raises(ValueError, match=name):
        LockstepGate(
            max_lag=lag, timeout=timeout, follow_torque_command=True, state_max_lag=state_lag
        )


class Responder:
    """Answers the simulator's actuator states like the torque controller (status_sequence)."""

    def __init__(self, node, answer_every: int) -> None:
        from jimi_msgs.msg import ActuatorCommand, ActuatorState

        self.answer_every = answer_every  # answer one status in N (others: the sim times out)
        self.answered = 0
        self.pubs = {}
        for name in ('hip', 'knee'):
            self.pubs[name] = node.create_publisher(
                ActuatorCommand, f'actuators/{name}/command', qos_profile_sensor_data
            )
            node.create_subscription(
                ActuatorState,
                f'actuators/{name}/state',
                lambda msg, n=name: self._on_state(n, msg),
                qos_profile_sensor_data,
            )
        self._command = ActuatorCommand

    def _on_state(self, name, msg) -> None:
        if msg.sequence % self.answer_every:
            return
        out = self._command(name=name, mode=0, status_sequence=msg.sequence)
        self.pubs[name].publish(out)
        self.answered += 1


def _run(ros_domain_id, answer_every: int, seconds: float, timeout: float = 0.02):
    pytest.importorskip('jimi_msgs.msg')
    from diagnostic_msgs.msg import DiagnosticArray

    from jimi_sim.simulator_node import SimulatorNode

    context = Context()
    rclpy.init(context=context)
    sim = SimulatorNode(
        context=context,
        parameter_overrides=[
            Parameter('real_time_factor', value=0.0),  # unpaced: only the gate holds it back
            Parameter('lockstep', value=True),
            Parameter('lockstep_timeout', value=timeout),
            Parameter('lockstep_follow_torque_command', value=False),
            Parameter('lockstep_follow_robot_state', value=False),
            Parameter('status_loss', value=0.0),
        ],
    )
    client = rclpy.create_node('lockstep_test_client', context=context)
    responder = Responder(client, answer_every)
    diagnostics = []
    reliable = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE)
    client.create_subscription(DiagnosticArray, 'diagnostics', diagnostics.append, reliable)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sim)
    executor.add_node(client)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    time.sleep(seconds)
    steps, answered = sim.runner.counters.steps, responder.answered
    counters = sim.gate.counters
    executor.shutdown(timeout_sec=5.0)
    thread.join(timeout=5.0)
    sim.destroy_node()
    client.destroy_node()
    rclpy.try_shutdown(context=context)
    values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values} if diagnostics else {}
    return steps, answered, counters, values


def test_node_in_lockstep_steps_only_as_fast_as_it_is_answered(ros_domain_id):
    # Every status answered: stepping is paced by the answers, none times out in steady state.
    # (0.2 s timeout: on a loaded 2-core machine one DDS answer can take over 20 ms; CI saw 3.)
    steps, answered, counters, values = _run(
        ros_domain_id, answer_every=1, seconds=3.0, timeout=0.2
    )
    assert steps > 200, 'the lockstep loop barely ran'
    assert answered >= 2 * (steps - 60)  # two actuators answer (nearly) every step
    assert counters.timeouts <= 2  # at most around discovery
    assert int(values['lockstep_steps']) > 0 and 'lockstep_timeouts' in values


def test_node_in_lockstep_times_out_on_unanswered_steps_and_says_so(ros_domain_id):
    # One status in 4 answered: 3 of 4 steps wait the 20 ms timeout, so at most ~1/0.015 steps/s.
    steps, _, counters, _ = _run(ros_domain_id, answer_every=4, seconds=3.0)
    assert counters.timeouts >= steps // 2 - 5
    assert steps < 3.0 / 0.015 + 50  # an unpaced simulator would take thousands of steps
