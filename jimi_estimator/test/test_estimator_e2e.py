"""End to end: jimi_sim's simulator process -> our two estimator processes -> topics.

The simulator (topic-level swap, sim time on /clock) publishes actuators/*/state and
vicon/*/pose; hyposea_estimator and robot_state_estimator run as processes with
use_sim_time; this test compares their output with the simulator's ground truth.
"""

import math
from pathlib import Path
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

from jimi_msgs.msg import HypoSeaEstimate, RobotState  # type: ignore[attr-defined]

INSTALL = Path(__file__).resolve().parents[2] / 'install'
SIM = INSTALL / 'jimi_sim' / 'lib' / 'jimi_sim' / 'simulator'
HYPO = INSTALL / 'jimi_estimator' / 'lib' / 'jimi_estimator' / 'hyposea_estimator'
STATE = INSTALL / 'jimi_estimator' / 'lib' / 'jimi_estimator' / 'robot_state_estimator'
RELIABLE = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE)


def _start(exe: Path, env: dict, *params: str) -> subprocess.Popen:
    args = [a for p in params for a in ('-p', p)]
    return subprocess.Popen(
        [str(exe), '--ros-args', *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return proc.stdout.read() if proc.stdout else ''


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.skipif(
    not (SIM.exists() and HYPO.exists() and STATE.exists()),
    reason='workspace not built (make setup)',
)
def test_estimators_follow_the_simulator(ros_env):
    procs = [
        _start(
            SIM, ros_env, 'robot:=as_built', 'initial_state:=standing', 'real_time_factor:=0.5'
        ),
        _start(HYPO, ros_env, 'use_sim_time:=true'),
        _start(STATE, ros_env, 'use_sim_time:=true', 'rate:=200.0'),
    ]
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('estimator_e2e_client', context=context)
    ours, truth, knee = [], [], []
    node.create_subscription(RobotState, 'robot_state', ours.append, qos_profile_sensor_data)
    node.create_subscription(
        RobotState, 'simulator/ground_truth/robot_state', truth.append, RELIABLE
    )
    node.create_subscription(
        HypoSeaEstimate, 'actuators/knee/estimate', knee.append, qos_profile_sensor_data
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    logs = []
    try:
        end = time.monotonic() + 90.0
        while time.monotonic() < end and not (len(ours) > 50 and len(knee) > 200 and truth):
            executor.spin_once(timeout_sec=0.05)
            for p in procs:
                assert p.poll() is None, p.stdout.read() if p.stdout else ''
        assert len(ours) > 50 and len(knee) > 200 and truth, (len(ours), len(knee), len(truth))
    finally:
        for p in procs:
            logs.append(_stop(p))
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    # our state against the truth at (nearly) the same sim time
    t_truth = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in truth])
    checked = 0
    # the newest states may be newer than the newest truth received (its reliable stream can be
    # delivered later on a loaded machine), and a reader that falls behind the 1 kHz truth
    # gets it with gaps (keep-last history): the latest 30 states within the truth's span that
    # have a truth sample within 2 ms are compared (the collapse is over by then)
    span = [m for m in ours if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            <= t_truth.max() + 0.002]  # fmt: skip
    pairs = []
    for m in reversed(span):
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        k = int(np.argmin(np.abs(t_truth - t)))
        if abs(t_truth[k] - t) <= 0.002:
            pairs.append((m, truth[k]))
        if len(pairs) == 30:
            break
    for m, g in pairs:
        # the unpowered robot sags: joints move at up to a few rad/s, and the joint angles
        # are the newest encoder readings (quantized) at most one status period old
        assert m.knee_angle == pytest.approx(g.knee_angle, abs=0.03)
        assert m.hip_angle == pytest.approx(g.hip_angle, abs=0.03)
        # the estimator unwraps the body angle through +-pi, the simulator wraps it: mod 2 pi
        assert abs(math.remainder(m.theta_body - g.theta_body, 2 * math.pi)) < 0.02
        assert m.com_z == pytest.approx(g.com_z, abs=0.02)
        assert m.total_mass == pytest.approx(g.total_mass, rel=1e-6)
        checked += 1
    assert checked > 0, (
        f'no robot_state within 2 ms of a ground-truth sample ({len(span)} states in the span of '
        f'{len(truth)} truth samples, {t_truth.min():.3f}-{t_truth.max():.3f} s)'
    )
    last = knee[-1]
    assert np.isfinite(last.joint_torque) and last.samples_fused > 200
    assert last.samples_rejected == 0
