"""Read-outs of a simulator state: energies, powers, actuator truth, the robot's state.

Functions of the plant and a state vector (layout.py), so that they read the state without
changing it (the derivative they evaluate leaves only the plant's `joint_tau` behind).
"""

from __future__ import annotations

import math

import pinocchio as pin

from jimi_common.contact import Contact
from jimi_description.hyposea import spring_energy
from jimi_description.model import model_to_thesis, thesis_velocity_map
from jimi_sim.physics.hybrid import HybridAutomaton
from jimi_sim.physics.layout import IACT, IBUS, IQ, IV, IW_CONTACT, IW_DISS, IW_EXT, IW_IN
from jimi_sim.physics.plant import PlantDynamics
from jimi_sim.physics.types import (
    ActuatorTruth,
    ContactMode,
    Energies,
    FloatArray,
    Powers,
    RobotStateData,
)


def energies(
    plant: PlantDynamics, x: FloatArray, mode: ContactMode, automaton: HybridAutomaton
) -> Energies:
    """Stored energies at x and the integrated work/dissipation since reset [J]."""
    q, v = x[IQ], x[IV]
    ke = plant.kinetic(q, v)
    com = pin.centerOfMass(plant.model, plant.data, q)
    pe = plant.mass * plant.g * float(com[2])
    spring = inductor = rotor = 0.0
    for k, a in enumerate(plant.acts):
        base = IACT[k]
        th_e = x[base + 1] / a.G_er - a.G_je * q[3 + k]
        spring += float(spring_energy(th_e, a))
        inductor += 0.5 * a.L_m * x[base] ** 2
        rotor += 0.5 * a.I_r * x[base + 2] ** 2
    ground = 0.0
    if mode == ContactMode.SOFT:
        xf, zf, *_ = plant.foot(x)
        ax, az = plant.anchor
        ground = 0.5 * plant.kgp * ((xf - ax) ** 2 + (zf - az) ** 2)
    return Energies(
        kinetic=ke,
        potential=pe,
        spring=spring,
        inductor=inductor,
        rotor_kinetic=rotor,
        ground=ground,
        work_in=float(x[IW_IN]),
        dissipated=float(x[IW_DISS]),
        contact_work=float(x[IW_CONTACT]),
        external_work=float(x[IW_EXT]) + automaton.impulse_work,
        impact_loss=automaton.impact_loss,
    )


def powers(plant: PlantDynamics, x: FloatArray, mode: ContactMode) -> Powers:
    """Instantaneous powers [W] at x with the held input."""
    xd, _, _ = plant.deriv(x, mode)
    v = x[IV]
    return Powers(
        input=float(xd[IW_IN]),
        dissipation=float(xd[IW_DISS]),
        contact=float(xd[IW_CONTACT]),
        external=float(xd[IW_EXT]),
        joint_hip=float(plant.joint_tau[0] * v[3]),
        joint_knee=float(plant.joint_tau[1] * v[4]),
    )


def actuator_truth(
    plant: PlantDynamics, x: FloatArray, k: int, name: str, torque: float
) -> ActuatorTruth:
    """Exact state of actuator k (`name`) with joint torque `torque` [N m].

    Ideal actuators: the joint's values and zero electrics.
    """
    th_j, w_j = float(x[3 + k]), float(x[8 + k])
    vbus = float(x[IBUS])
    if not plant.hyposea:
        return ActuatorTruth(name, 0.0, 0.0, 0.0, 0.0, 0.0, th_j, w_j, torque, 0.0, 0.0, vbus)
    a = plant.acts[k]
    base = IACT[k]
    th_e = x[base + 1] / a.G_er - a.G_je * th_j
    cmd = plant.u[k]
    v_a = cmd * vbus if plant.duty_input else cmd
    v_a = max(-vbus, min(vbus, v_a))
    tau_ee = a.K_e * 2 * a.r * math.sin(th_e) * (2 * a.r * (1 - math.cos(th_e)) + a.l_p)
    return ActuatorTruth(
        name,
        float(x[base]),
        float(x[base + 1]),
        float(x[base + 2]),
        float(th_e),
        float(tau_ee),
        th_j,
        w_j,
        torque,
        float(v_a),
        float(v_a / vbus) if vbus > 0 else 0.0,
        vbus,
    )


def robot_state(
    plant: PlantDynamics, x: FloatArray, in_contact: bool, grf: tuple[float, float]
) -> RobotStateData:
    """Ground truth at x in the fields of jimi_msgs/RobotState (grf: world [N])."""
    robot = plant.robot
    q, v = x[IQ], x[IV]
    th = model_to_thesis(q, robot)
    thd = thesis_velocity_map(robot, q) @ v
    model, data = plant.model, plant.data
    pin.centerOfMass(model, data, q, v)
    com, vcom = data.com[0], data.vcom[0]
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    l_c = -float(hg.angular[1])  # thesis CCW = about world -y
    dx, dz = th[3] - com[0], th[4] - com[2]
    ddx, ddz = thd[3] - vcom[0], thd[4] - vcom[2]
    r2 = dx * dx + dz * dz
    r = math.sqrt(r2)
    mass = plant.mass
    return RobotStateData(
        theta_shank=float(th[0]),
        theta_thigh=float(th[1]),
        theta_body=float(th[2]),
        foot_x=float(th[3]),
        foot_z=float(th[4]),
        theta_shank_rate=float(thd[0]),
        theta_thigh_rate=float(thd[1]),
        theta_body_rate=float(thd[2]),
        foot_x_rate=float(thd[3]),
        foot_z_rate=float(thd[4]),
        knee_angle=float(q[4]),
        hip_angle=float(q[3]),
        knee_rate=float(v[4]),
        hip_rate=float(v[3]),
        total_mass=mass,
        com_x=float(com[0]),
        com_z=float(com[2]),
        com_x_rate=float(vcom[0]),
        com_z_rate=float(vcom[2]),
        p_cx=mass * float(vcom[0]),
        p_cz=mass * float(vcom[2]),
        l_c=l_c,
        leg_angle=math.atan2(dx, -dz),
        leg_length=r,
        leg_angle_rate=(-dz * ddx + dx * ddz) / r2,
        leg_length_rate=(dx * ddx + dz * ddz) / r,
        contact=Contact.STANCE if in_contact else Contact.FLIGHT,
        grf_x=grf[0],
        grf_z=grf[1],
    )
