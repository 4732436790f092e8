"""The lockstep gate: when may the simulator take its next step (pure, no ROS).

In lockstep the simulator waits, after publishing the outputs of a step, until the graph has
answered them: every actuator whose status it published has received an ActuatorCommand that
names that status (`status_sequence`), and, when followed, the centroidal controller's latest
joint_torque_command is no older than `max_lag` in sim time. Only then does it step again, so
the closed loop over DDS is the same on a fast or a loaded machine: the simulation slows down
instead of the controllers falling behind. A publisher is waited for only once it has answered
at least once (a graph still starting runs free); the joint_torque_command, when followed, is
waited for from the first step (so the robot is never released before the controller runs).
No wait lasts longer than `timeout` of wall time (counted, then the step goes ahead). The
robot_state and the joint_torque_command, once heard, are taken for gone (a killed process)
when a wait for them times out: they are no longer waited for until heard again (counted as
a dropout). Without that, a dead state estimator would hold sim time still, so the controller
could never see its state go stale, and its respawned successor would find the world exactly
as it was left. (Only a whole `timeout` of silence drops them: they are followed by stamp, so
a lossy publisher still answers with its next message. An actuator's answers are per status:
each unanswered one keeps costing its timeout, the throttle a lossy torque node gets.)
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

TORQUE = 'joint_torque_command'
STATE = 'robot_state'


@dataclass
class LockstepCounters:
    """What the gate reports on diagnostics."""

    steps: int = 0  # steps released by the gate
    timeouts: int = 0  # waits that ran into `timeout` (the graph did not answer in time)
    wait_total: float = 0.0  # wall time spent waiting [s]
    wait_max: float = 0.0  # longest wait [s]
    dropouts: int = 0  # torque command / robot state not waited for after a timeout (until heard)


class LockstepGate:
    """Tracks what the last published step is waiting for; times in seconds."""

    def __init__(
        self,
        max_lag: float,
        timeout: float,
        follow_torque_command: bool,
        follow_robot_state: bool = False,
        state_max_lag: float = 0.002,
        first_state_at: float = 0.0,
    ) -> None:
        """max_lag, state_max_lag [s] sim time, timeout [s] wall time; positive and finite.

        follow_robot_state: also wait, from the first step, for a robot_state (the state
        estimator's) no older than state_max_lag (it publishes at 500 Hz: 2 ms apart).
        first_state_at [s] sim time: the earliest stamp the first robot_state can have (the
        estimator needs the first Vicon frame, which arrives a Vicon latency late); until
        then plus state_max_lag no state is waited for. Without it every step up to the
        first state ran into `timeout` (11 steps, 11 s of wall time, at each demo start).
        """
        limits = (
            ('lockstep_max_lag', max_lag),
            ('lockstep_timeout', timeout),
            ('lockstep_state_max_lag', state_max_lag),
        )
        for name, value in limits:
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} = {value}: must be a positive finite time [s]')
        if not (math.isfinite(first_state_at) and first_state_at >= 0.0):
            raise ValueError(f'first_state_at = {first_state_at}: must be a finite time >= 0 [s]')
        self.first_state_at = first_state_at
        self.max_lag = max_lag
        self.timeout = timeout
        self.follow_torque_command = follow_torque_command
        self.follow_robot_state = follow_robot_state
        self.state_max_lag = state_max_lag
        self._state_stamp = -math.inf  # latest robot_state stamp [s], sim time
        self.counters = LockstepCounters()
        self._answered: set[str] = set()  # actuators whose commands have named a status
        self._expected: dict[str, int] = {}  # actuator -> status sequence still unanswered
        self._torque_stamp = -math.inf  # latest joint_torque_command stamp [s], sim time
        self._sim_t = 0.0  # sim time of the last published step [s]
        self._since: float | None = None  # wall time the wait began [s]; None = not waiting
        self._dropped: set[str] = set()  # gone after a timeout: not waited for until heard
        self.last_dropped: list[str] = []  # what the last timeout stopped waiting for

    def published(self, wall: float, sim_t: float, sequences: dict[str, int]) -> None:
        """The step ending at sim_t [s] was published with these actuator status sequences."""
        self._sim_t = sim_t
        self._expected = {n: s for n, s in sequences.items() if n in self._answered}
        self._since = wall

    def on_command(self, name: str, status_sequence: int) -> None:
        """An ActuatorCommand for `name` arrived, answering status `status_sequence`."""
        if status_sequence <= 0:
            return  # not an answer to a status (a hand-written command, say)
        self._answered.add(name)
        if self._expected.get(name) == status_sequence:
            del self._expected[name]

    def on_torque_command(self, stamp: float) -> None:
        """A joint_torque_command stamped `stamp` [s] (sim time) arrived."""
        self._torque_stamp = max(self._torque_stamp, stamp)
        self._dropped.discard(TORQUE)

    def on_robot_state(self, stamp: float) -> None:
        """A robot_state stamped `stamp` [s] (sim time) arrived."""
        self._state_stamp = max(self._state_stamp, stamp)
        self._dropped.discard(STATE)

    def dropped(self) -> list[str]:
        """Publishers not waited for since they let a wait time out (for diagnostics)."""
        return sorted(self._dropped)

    def _state_late(self) -> bool:
        newest = self._state_stamp if math.isfinite(self._state_stamp) else self.first_state_at
        late = newest < self._sim_t - self.state_max_lag - 1e-9
        return self.follow_robot_state and STATE not in self._dropped and late

    def waiting_for(self) -> list[str]:
        """What the gate still waits for (names, for diagnostics and errors)."""
        missing = sorted(self._expected)
        if self._torque_late():
            missing.append(TORQUE)
        if self._state_late():
            missing.append(STATE)
        return missing

    def _torque_late(self) -> bool:
        late = self._torque_stamp < self._sim_t - self.max_lag - 1e-9
        return self.follow_torque_command and TORQUE not in self._dropped and late

    def ready(self, wall: float) -> bool:
        """True if the next step may be taken at wall time `wall` [s] (and account for it)."""
        if self._since is None:
            return True
        waited = wall - self._since
        if self._expected or self._torque_late() or self._state_late():
            if waited < self.timeout:
                return False
            self.counters.timeouts += 1
            self._drop_the_silent()
        self.counters.steps += 1
        self.counters.wait_total += waited
        self.counters.wait_max = max(self.counters.wait_max, waited)
        self._since = None
        return True

    def _drop_the_silent(self) -> None:
        """After a timeout: stop waiting for the torque command or robot state gone silent.

        Only once heard: a graph still starting keeps holding the robot.
        """
        gone: list[str] = []
        if self._torque_late() and math.isfinite(self._torque_stamp):
            gone.append(TORQUE)
            self._dropped.add(TORQUE)
        if self._state_late() and math.isfinite(self._state_stamp):
            gone.append(STATE)
            self._dropped.add(STATE)
        self.counters.dropouts += len(gone)
        self.last_dropped = gone

    def diagnostic_values(self) -> dict[str, str]:
        """The gate's counters and waits, as diagnostics key-values (times in seconds)."""
        c = self.counters
        return {
            'lockstep_steps': str(c.steps),
            'lockstep_timeouts': str(c.timeouts),
            'lockstep_wait_mean_s': f'{c.wait_total / max(c.steps, 1):.6f}',
            'lockstep_wait_max_s': f'{c.wait_max:.6f}',
            'lockstep_waiting_for': ','.join(self.waiting_for()),
            'lockstep_dropouts': str(c.dropouts),
            'lockstep_not_followed': ','.join(self.dropped()),
        }

    def reset(self) -> None:
        """Forget what was heard (a simulation reset restarts sim time)."""
        self._answered.clear()
        self._expected.clear()
        self._dropped.clear()
        self._torque_stamp = -math.inf
        self._state_stamp = -math.inf
        self._since = None


def gate_from_parameters(p: dict[str, Any], ground_truth_state: bool = False) -> LockstepGate:
    """The gate of a node's lockstep_* parameters (jimi_sim.settings.PARAMETERS).

    ground_truth_state: the node publishes robot_state itself, so none is waited for.
    """
    # the estimator's first state needs the first Vicon frame: one frame period plus one
    # latency after the start at the latest
    first_state = 1.0 / p['vicon_rate'] + p['vicon_latency_max'] if p['sensors'] else 0.0
    return LockstepGate(
        p['lockstep_max_lag'],
        p['lockstep_timeout'],
        bool(p['lockstep_follow_torque_command']),
        bool(p['lockstep_follow_robot_state']) and not ground_truth_state,
        p['lockstep_state_max_lag'],
        first_state,
    )
