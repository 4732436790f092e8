"""The nodes' warm-ups load every compiled kernel their 1 kHz path calls before it runs.

A kernel loaded at its first call stalls that call 10-350 ms: after arming, in real time, a
lost stance. Checked in a fresh interpreter (kernels are process-wide: in the test process
another test may have loaded them already).
"""

import json
import subprocess
import sys

PROBE = r"""
import json
from jimi_control import warm_up as control
from jimi_control.gains import PARAMETERS, ControlGains
from jimi_description.params import load_robot
from jimi_estimator import warm_up as estimator
from jimi_control import stance_qp
from jimi_description import planar
from jimi_estimator import hyposea_ekf, momentum_kernels, online_id

kernels = {
    'planar.evaluate': planar.evaluate,
    'planar.leg_ik': planar.leg_ik,
    'stance_qp._fill_values': stance_qp._fill_values,
    'momentum_kernels.kinematics': momentum_kernels.kinematics,
    'momentum_kernels.predict': momentum_kernels.predict,
    'momentum_kernels.update': momentum_kernels.update,
    'momentum_kernels.stance_update': momentum_kernels.stance_update,
    'momentum_kernels.base_velocity': momentum_kernels.base_velocity,
    'hyposea_ekf._predict_update': hyposea_ekf._predict_update,
    'hyposea_ekf._outputs': hyposea_ekf._outputs,
    'online_id._tracker_update': online_id._tracker_update,
}
before = {name: len(k.signatures) for name, k in kernels.items()}
robot = load_robot('design')
gains = ControlGains.from_dict({n: s.default for n, s in PARAMETERS.items()})
control.controller(robot, gains)
estimator.robot_state(robot)
estimator.hyposea(robot.actuators['knee'])
after = {name: len(k.signatures) for name, k in kernels.items()}
print(json.dumps({'before': before, 'after': after}))
"""


def test_each_kernel_of_the_1khz_path_is_loaded_by_the_warm_ups():
    out = subprocess.run(
        [sys.executable, '-c', PROBE], capture_output=True, text=True, timeout=300, check=True
    )
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert not any(counts['before'].values())  # a fresh process: nothing loaded yet
    unloaded = [name for name, n in counts['after'].items() if n == 0]
    assert unloaded == []
