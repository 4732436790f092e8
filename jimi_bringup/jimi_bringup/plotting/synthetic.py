"""A synthetic JIMI bag of known signals, for tests, benchmarks and trying the dashboard.

Every signal is an analytic function of time (sinusoids at ``freq`` Hz, amplitudes below), and
rates are their exact derivatives, so each derived quantity of the dashboard has a known
value: a test recomputes it independently from ``Signals``. Topics: ``robot_state``,
``actuators/{hip,knee}/state``, ``actuators/{hip,knee}/estimate``, ``joint_torque_command``
(names in the order hip, knee), ``controller/status`` (and optionally the simulator's
``simulator/ground_truth/robot_state``). The kinematics are consistent: the actuator joint
angles equal the robot's knee and hip angles, rotor angles follow (4.31).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_common.contact import Contact
from jimi_description.hyposea import spring_torque
from jimi_description.params import RobotParams, load_robot
from jimi_sim.physics.types import EventKind

STATUS_GROUND_TRUTH = 8  # jimi_msgs/RobotState: published by the simulator from ground truth

_NUMPY = {
    'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'int8': np.int8, 'uint8': np.uint8,
    'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32,
    'int64': np.int64, 'uint64': np.uint64, 'float32': np.float32, 'float64': np.float64,
}  # fmt: skip


def default_message(store: Typestore, msgtype: str, **values: Any) -> Any:
    """A rosbags message of ``msgtype`` with zero / empty defaults, ``values`` overriding."""
    kwargs: dict[str, Any] = {}
    fields: list[tuple[str, Any]] = list(store.fielddefs[msgtype][1])
    for name, (kind, rest) in fields:
        if name in values:
            kwargs[name] = values[name]
            continue
        kind_name = getattr(kind, 'name', str(kind))
        if kind_name == 'BASE':
            base = rest[0]
            kwargs[name] = '' if base == 'string' else (False if base == 'bool' else 0)
            if base in ('float32', 'float64'):
                kwargs[name] = 0.0
        elif kind_name == 'NAME':
            kwargs[name] = default_message(store, rest)
        else:
            (inner_kind, inner), size = rest
            inner_name = getattr(inner_kind, 'name', str(inner_kind))
            count = size if kind_name == 'ARRAY' else 0
            if inner_name == 'BASE' and inner[0] in _NUMPY:
                kwargs[name] = np.zeros(count, dtype=_NUMPY[inner[0]])
            elif inner_name == 'BASE':
                kwargs[name] = [''] * count
            else:
                kwargs[name] = [default_message(store, inner) for _ in range(count)]
    unknown = set(values) - set(kwargs)
    if unknown:
        raise KeyError(f'{msgtype} has no field(s) {sorted(unknown)}')
    return store.types[msgtype](**kwargs)


@dataclass(frozen=True)
class Signals:
    """The analytic signals of the synthetic bag (angles [rad], lengths [m], time [s])."""

    freq: float = 2.0  # [Hz]
    theta_s0: float = 0.35  # mean shank angle [rad]
    theta_t0: float = -0.45  # mean thigh angle [rad]
    amp_s: float = 0.20  # [rad]
    amp_t: float = 0.15  # [rad]
    amp_b: float = 0.10  # body angle amplitude [rad]
    foot_speed: float = 0.5  # foot x rate [m/s]
    foot_z0: float = 0.08  # [m]
    amp_fz: float = 0.05  # [m]
    amp_e: float = 0.6  # spring deflection amplitude [rad]
    amp_lc: float = 0.8  # CoM angular momentum amplitude [kg m^2/s]
    amp_tau: float = 30.0  # commanded torque amplitude [N m]

    @property
    def w(self) -> float:
        """Angular frequency [rad/s]."""
        return 2.0 * np.pi * self.freq

    def q(self, t: np.ndarray) -> np.ndarray:
        """(N, 5) thesis q = [theta_s, theta_t, theta_b, x_f, z_f]."""
        w = self.w
        return np.column_stack([
            self.theta_s0 + self.amp_s * np.sin(w * t),
            self.theta_t0 + self.amp_t * np.sin(w * t + 0.7),
            self.amp_b * np.sin(w * t + 1.3),
            self.foot_speed * t,
            self.foot_z0 + self.amp_fz * np.sin(w * t),
        ])  # fmt: skip

    def qdot(self, t: np.ndarray) -> np.ndarray:
        """(N, 5) exact time derivative of ``q``."""
        w = self.w
        return np.column_stack([
            self.amp_s * w * np.cos(w * t),
            self.amp_t * w * np.cos(w * t + 0.7),
            self.amp_b * w * np.cos(w * t + 1.3),
            np.full_like(t, self.foot_speed),
            self.amp_fz * w * np.cos(w * t),
        ])  # fmt: skip

    def theta_e(self, name: str, t: np.ndarray) -> np.ndarray:
        """Spring deflection of ``name`` [rad] (the hip lags the knee by 1 rad)."""
        return self.amp_e * np.sin(self.w * t + (0.0 if name == 'knee' else -1.0))

    def theta_e_rate(self, name: str, t: np.ndarray) -> np.ndarray:
        """Exact derivative of ``theta_e`` [rad/s]."""
        return self.amp_e * self.w * np.cos(self.w * t + (0.0 if name == 'knee' else -1.0))

    def joint(self, name: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angle and rate of ``name`` (knee = theta_s - theta_t, hip = theta_t - theta_b)."""
        q, qd = self.q(t), self.qdot(t)
        if name == 'knee':
            return q[:, 0] - q[:, 1], qd[:, 0] - qd[:, 1]
        return q[:, 1] - q[:, 2], qd[:, 1] - qd[:, 2]

    def l_c(self, t: np.ndarray) -> np.ndarray:
        """CoM angular momentum [kg m^2/s]."""
        return self.amp_lc * np.sin(self.w * t)

    def command(self, name: str, t: np.ndarray) -> np.ndarray:
        """Commanded joint torque [N m]."""
        return self.amp_tau * np.sin(self.w * t + (0.5 if name == 'knee' else 2.0))


def _stamp(store: Typestore, ns: int) -> Any:
    return store.types['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(store: Typestore, ns: int) -> Any:
    return store.types['std_msgs/msg/Header'](stamp=_stamp(store, ns), frame_id='world')


def write_synthetic_bag(
    path: str | Path,
    *,
    duration: float = 2.0,
    state_rate: float = 200.0,
    actuator_rate: float = 400.0,
    control_rate: float = 100.0,
    signals: Signals | None = None,
    robot: RobotParams | None = None,
    start_ns: int = 1_000_000_000_000,
    topics: Sequence[str] | None = None,
    ground_truth: bool = False,
    sim_truth: bool = False,
    store: Typestore | None = None,
    namespace: str = '',
) -> Signals:
    """Write the synthetic bag (MCAP) at ``path``; returns the signals used.

    ``topics``: write only these (relative names; default all). Sample k of a stream at rate f
    [Hz] has header stamp and log time ``start_ns + k / f`` (exact in ns). ``ground_truth``
    adds ``simulator/ground_truth/robot_state`` (same values); ``sim_truth`` adds the
    simulator's ``energy`` (kinetic = 10 + t, potential = 50 - t, spring = 2, total = their
    sum, balance = 1e-6 t [J], joint powers hip = 1, knee = -1 W at ``state_rate``) and
    ``contact_events`` (touch-down every 0.5 s from 0.25 s, lift-off every 0.5 s from 0.5 s);
    ``store`` must then know jimi_msgs/SimEnergy and ContactEvent (default: the workspace's).
    ``namespace``: prefix of every topic ('jimi' -> /jimi/robot_state).
    """
    sig = signals or Signals()
    params = robot or load_robot('design')
    store = store or workspace_typestore()
    wanted = set(topics) if topics is not None else None

    def times(rate: float) -> np.ndarray:
        return np.arange(round(duration * rate)) / rate

    def ns_of(t: float) -> int:
        return start_ns + round(t * 1e9)

    msgs: list[tuple[int, str, str, Any]] = []

    def add(topic: str, msgtype: str, t: float, **fields: Any) -> None:
        if wanted is None or topic in wanted:
            ns = ns_of(t)
            msg = default_message(store, msgtype, header=_header(store, ns), **fields)
            msgs.append((ns, topic, msgtype, msg))

    ts = times(state_rate)
    q, qd = sig.q(ts), sig.qdot(ts)
    knee, knee_rate = sig.joint('knee', ts)
    hip, hip_rate = sig.joint('hip', ts)
    lc = sig.l_c(ts)
    state_topics = ['robot_state']
    if ground_truth:
        state_topics.append('simulator/ground_truth/robot_state')
    for topic in state_topics:
        flags = STATUS_GROUND_TRUTH if 'ground_truth' in topic else 0
        for i, t in enumerate(ts):
            add(
                topic, 'jimi_msgs/msg/RobotState', t,
                theta_shank=q[i, 0], theta_thigh=q[i, 1], theta_body=q[i, 2],
                foot_x=q[i, 3], foot_z=q[i, 4],
                theta_shank_rate=qd[i, 0], theta_thigh_rate=qd[i, 1], theta_body_rate=qd[i, 2],
                foot_x_rate=qd[i, 3], foot_z_rate=qd[i, 4],
                knee_angle=knee[i], hip_angle=hip[i], knee_rate=knee_rate[i], hip_rate=hip_rate[i],
                total_mass=params.total_mass, p_cx=1.0 + 0.0 * t, p_cz=-2.0 * t, l_c=lc[i],
                grf_x=10.0 * np.sin(sig.w * t), grf_z=100.0 + 50.0 * np.cos(sig.w * t),
                contact=Contact.STANCE, status_flags=flags,
            )  # fmt: skip
    if sim_truth:
        for t in ts:
            add(
                'simulator/ground_truth/energy', 'jimi_msgs/msg/SimEnergy', t,
                kinetic=10.0 + t, potential=50.0 - t, spring=2.0, total=62.0, balance=1e-6 * t,
                power_joint_hip=1.0, power_joint_knee=-1.0,
            )  # fmt: skip
        for t in np.arange(0.25, duration, 0.25):
            kind = EventKind.TOUCHDOWN if round(t / 0.25) % 2 else EventKind.LIFTOFF
            add('simulator/ground_truth/contact_events', 'jimi_msgs/msg/ContactEvent', t,
                kind=int(kind), kind_name=kind.name)  # fmt: skip
    ta = times(actuator_rate)
    for board, name in enumerate(('hip', 'knee')):
        p = params.actuators[name]
        theta_j, rate_j = sig.joint(name, ta)
        theta_e, rate_e = sig.theta_e(name, ta), sig.theta_e_rate(name, ta)
        rotor = p.G_er * (p.G_je * theta_j + theta_e)
        rotor_rate = p.G_er * (p.G_je * rate_j + rate_e)
        tau_e = spring_torque(theta_e, p)
        for i, t in enumerate(ta):
            add(
                f'actuators/{name}/state', 'jimi_msgs/msg/ActuatorState', t,
                name=name, board_id=board + 1, sequence=i, board_time=t,
                rotor_angle=rotor[i], rotor_velocity=rotor_rate[i],
                spring_deflection=theta_e[i], joint_angle=theta_j[i], spring_torque=tau_e[i],
                bus_voltage=p.supply_voltage, mode=4, armed=True, calibrated=True,
            )  # fmt: skip
            if i % 4 == 0:
                add(
                    f'actuators/{name}/estimate', 'jimi_msgs/msg/HypoSeaEstimate', t,
                    name=name, joint_torque=p.G_je * tau_e[i] + 1.0,
                    power_spring=3.0, power_external=-4.0,
                )  # fmt: skip
    tc = times(control_rate)
    for t in tc:
        tt = np.array([t])
        add(
            'joint_torque_command', 'jimi_msgs/msg/JointTorqueCommand', t,
            name=['hip', 'knee'],
            torque=np.array([sig.command('hip', tt)[0], sig.command('knee', tt)[0]]),
        )  # fmt: skip
        add(
            'controller/status', 'jimi_msgs/msg/ControllerStatus', t,
            phase=int((t * sig.freq) % 1.0 < 0.5), sigma=float(np.pi * ((t * sig.freq) % 1.0)),
            knee_torque=sig.command('knee', tt)[0], hip_torque=sig.command('hip', tt)[0],
        )  # fmt: skip
    msgs.sort(key=lambda m: m[0])
    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        conns: dict[str, Any] = {}
        for ns, topic, msgtype, msg in msgs:
            if topic not in conns:
                name = '/'.join(p for p in (namespace.strip('/'), topic) if p)
                conns[topic] = writer.add_connection(f'/{name}', msgtype, typestore=store)
            writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))
    finally:
        writer.close()
    return sig
