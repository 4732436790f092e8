"""The data behind every dashboard panel, checked against the thesis' equations.

A synthetic bag of analytic signals (plotting.synthetic) is read back; every expected value
below is recomputed here independently (link kinematics for T and V, (4.4) and (4.8) written
out, the motor lines of 3.6), never taken from the code under test.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.plotting.dashboard import Dashboard, dashboard_data
from jimi_bringup.plotting.render import dashboard_figure, render_dashboard
from jimi_bringup.plotting.synthetic import Signals, write_synthetic_bag
from jimi_description.params import load_robot

ROBOT = load_robot('design')
G = ROBOT.plane_gravity


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Signals]:
    path = tmp_path_factory.mktemp('dash') / 'bag'
    return path, write_synthetic_bag(path, duration=1.5)


@pytest.fixture(scope='module')
def dash(bag: tuple[Path, Signals]) -> Dashboard:
    return dashboard_data(bag[0], 'design')


def _u(theta: np.ndarray) -> np.ndarray:
    """Unit vector along a link at thesis angle theta (x, z): CCW from vertical."""
    return np.stack([-np.sin(theta), np.cos(theta)], axis=-1)


def _du(theta: np.ndarray, rate: np.ndarray) -> np.ndarray:
    return np.stack([-np.cos(theta), -np.sin(theta)], axis=-1) * rate[:, None]


def independent_energies(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T and V from the link CoM kinematics of Fig 3.1 (no Pinocchio)."""
    th_s, th_t, th_b, xf, zf = q.T
    rs, rt, rb = qd[:, 0], qd[:, 1], qd[:, 2]
    foot = np.stack([xf, zf], axis=-1)
    foot_v = qd[:, 3:5]
    s, t, b = ROBOT.shank, ROBOT.thigh, ROBOT.body
    c_s = foot + s.a * _u(th_s)
    v_s = foot_v + s.a * _du(th_s, rs)
    knee = foot + s.length * _u(th_s)
    knee_v = foot_v + s.length * _du(th_s, rs)
    c_t = knee + t.a * _u(th_t)
    v_t = knee_v + t.a * _du(th_t, rt)
    hip = knee + t.length * _u(th_t)
    hip_v = knee_v + t.length * _du(th_t, rt)
    c_b = hip + b.a * _u(th_b)
    v_b = hip_v + b.a * _du(th_b, rb)
    kinetic = np.zeros(len(q))
    potential = np.zeros(len(q))
    for link, c, v, w in ((s, c_s, v_s, rs), (t, c_t, v_t, rt), (b, c_b, v_b, rb)):
        kinetic += 0.5 * link.mass * np.sum(v**2, axis=1) + 0.5 * link.inertia * w**2
        potential += link.mass * G * c[:, 1]
    return kinetic, potential


def spring_energy_48(theta_e: np.ndarray, name: str) -> np.ndarray:
    """(4.8): V_e = K_e/2 ((2 r (1 - cos th) + l_p)^2 - l_p^2)."""
    p = ROBOT.actuators[name]
    return 0.5 * p.K_e * ((2 * p.r * (1 - np.cos(theta_e)) + p.l_p) ** 2 - p.l_p**2)


def spring_torque_44(theta_e: np.ndarray, name: str) -> np.ndarray:
    """(4.4): tau_e = K_e 2 r sin th (2 r (1 - cos th) + l_p)."""
    p = ROBOT.actuators[name]
    return p.K_e * 2 * p.r * np.sin(theta_e) * (2 * p.r * (1 - np.cos(theta_e)) + p.l_p)


def test_layout_is_fig_3_8_four_columns_of_four(dash: Dashboard) -> None:
    cells = {(p.column, p.row) for p in dash.panels}
    assert cells == {(c, r) for c in range(4) for r in range(4)}
    assert [p.key for p in dash.panels if p.column == 3] == [
        'position_torque',
        'velocity_torque',
        'acceleration_torque',
        'deflection_torque',
    ]
    assert not [p.key for p in dash.panels if p.empty]
    assert dash.missing == []
    assert dash.sources['robot_state'] == 'robot_state'


def test_joint_and_com_motion_match_the_signals(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    angles = dash.panel('joint_angles')
    tr = angles.trace('theta_k')
    knee, _ = sig.joint('knee', tr.x)
    np.testing.assert_allclose(tr.y, knee, atol=1e-12)
    np.testing.assert_allclose(angles.trace('x_f').y, sig.foot_speed * tr.x, atol=1e-12)
    assert tr.x[0] == 0.0 and np.all(np.diff(tr.x) > 0)
    rates = dash.panel('joint_velocities')
    _, hip_rate = sig.joint('hip', rates.trace('omega_h').x)
    np.testing.assert_allclose(rates.trace('omega_h').y, hip_rate, atol=1e-12)
    momenta = dash.panel('com_momenta')
    np.testing.assert_allclose(momenta.trace('L_c').y, sig.l_c(momenta.trace('L_c').x))


def test_torque_panel_has_measured_commanded_estimated_and_grf(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    panel = dash.panel('joint_torques')
    assert {'F_fx', 'F_fz', 'tau_k', 'tau_h', 'tau_kn (cmd)', 'tau_hn (cmd)'} <= set(
        panel.labels()
    )
    meas = panel.trace('tau_k')
    theta_e = sig.theta_e('knee', meas.x)
    np.testing.assert_allclose(meas.y, spring_torque_44(theta_e, 'knee'), rtol=1e-9)
    # The command lists hip first: the knee trace must pick the knee entry by name.
    cmd = panel.trace('tau_kn (cmd)')
    np.testing.assert_allclose(cmd.y, sig.command('knee', cmd.x), atol=1e-9)
    est = panel.trace('tau_h (est)')
    np.testing.assert_allclose(est.y, spring_torque_44(sig.theta_e('hip', est.x), 'hip') + 1.0)
    # the observers' power flows are drawn beside ours
    assert set(dash.panel('joint_power').trace('P_k (est)').y) == {-4.0}
    assert set(dash.panel('rotor_spring_power').trace('P_he (est)').y) == {3.0}


def test_rotor_motion_sigma_and_com_torque(dash: Dashboard, bag: tuple[Path, Signals]) -> None:
    sig = bag[1]
    p = ROBOT.actuators['knee']
    vel = dash.panel('rotor_velocities').trace('omega_kr')
    _, rate_j = sig.joint('knee', vel.x)
    np.testing.assert_allclose(vel.y, p.G_er * (rate_j + sig.theta_e_rate('knee', vel.x)))
    sigma = dash.panel('sigma').trace('sigma')
    assert np.all((sigma.y >= 0.0) & (sigma.y <= np.pi))
    com = dash.panel('com_torque').trace('dL_c/dt')
    exact = sig.amp_lc * sig.w * np.cos(sig.w * com.x)
    # central differences at 200 Hz: error ~ (w dt)^2 / 6 of the amplitude inside
    np.testing.assert_allclose(com.y[1:-1], exact[1:-1], atol=2e-3 * sig.amp_lc * sig.w)


def test_link_energies_equal_independent_kinematics(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    energy = dash.panel('energies')
    t = energy.trace('T').x
    kinetic, potential = independent_energies(sig.q(t), sig.qdot(t))
    assert np.all(kinetic > 0.0)
    np.testing.assert_allclose(energy.trace('T').y, kinetic, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(energy.trace('V').y, potential, rtol=1e-9, atol=1e-9)
    # V and E are only shifted for display (the thesis' -60 J), never in the data.
    assert energy.trace('V').offset == energy.trace('E').offset <= 0.0


def test_spring_energy_is_4_8_and_total_energy_adds_up(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    energy = dash.panel('energies')
    t = energy.trace('T').x
    v_ke = energy.trace('V_ke').y
    inside = np.isfinite(v_ke)  # springs resampled onto the robot state's times
    assert inside.mean() > 0.95
    np.testing.assert_allclose(
        v_ke[inside], spring_energy_48(sig.theta_e('knee', t[inside]), 'knee'), rtol=1e-3
    )
    total = sum(energy.trace(k).y for k in ('T', 'V', 'V_ke', 'V_he'))
    np.testing.assert_allclose(energy.trace('E').y, total, rtol=1e-12)
    assert dash.stats['energy.E_min_J'] == pytest.approx(np.nanmin(total))


def test_power_split_rotor_equals_joint_plus_spring(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    for name, k in (('knee', 'k'), ('hip', 'h')):
        p = ROBOT.actuators[name]
        joint = dash.panel('joint_power')
        rotor = dash.panel('rotor_spring_power')
        t = joint.trace(f'P_{k}').x
        theta_e, rate_e = sig.theta_e(name, t), sig.theta_e_rate(name, t)
        _, rate_j = sig.joint(name, t)
        tau_e = spring_torque_44(theta_e, name)
        inner = slice(1, -1)  # central differences are first order at the ends
        scale = np.max(np.abs(tau_e * rate_e))
        np.testing.assert_allclose(
            rotor.trace(f'P_{k}e').y[inner], (tau_e * rate_e)[inner], atol=5e-3 * scale
        )
        np.testing.assert_allclose(
            joint.trace(f'P_{k}').y[inner], (tau_e * rate_j)[inner], atol=5e-3 * scale
        )
        np.testing.assert_allclose(
            rotor.trace(f'P_{k}r').y,
            joint.trace(f'P_{k}').y + rotor.trace(f'P_{k}e').y,
            atol=1e-9 * scale,
        )
        viscous = joint.trace(f'P_{k}v').y
        assert np.all(viscous >= 0.0)
        exact = p.b_j * rate_j**2
        np.testing.assert_allclose(viscous[inner], exact[inner], atol=1e-2 * np.max(exact))
        # The spring power integrates to the change of the stored energy (4.8).
        stored = spring_energy_48(theta_e, name)
        work = np.trapezoid(rotor.trace(f'P_{k}e').y, t)
        assert work == pytest.approx(stored[-1] - stored[0], abs=2e-3 * np.ptp(stored))


def test_diamonds_have_the_motor_line_vertices(dash: Dashboard) -> None:
    p = ROBOT.actuators['knee']
    V = p.supply_voltage
    vel = dash.panel('velocity_torque').trace('diamond k')
    stall = p.G_er * p.G_je * p.K_T * V / p.R_m
    no_load = V / p.K_T
    vertices = set(zip(vel.x.round(9), vel.y.round(9), strict=True))
    assert vertices == {
        (round(no_load, 9), 0.0),
        (0.0, round(stall, 9)),
        (round(-no_load, 9), 0.0),
        (0.0, round(-stall, 9)),
    }
    # The upper-right edge lies on tau_j = G_er K_T (V - K_T omega_r) / R_m.
    w = np.linspace(0.0, no_load, 7)
    edge = np.interp(w, [0.0, no_load], [stall, 0.0])
    np.testing.assert_allclose(edge, p.G_er * p.K_T * (V - p.K_T * w) / p.R_m)
    acc = dash.panel('acceleration_torque').trace('diamond k')
    tau_peak = p.K_T * min(V / p.R_m, p.max_current)
    assert np.max(acc.x) == pytest.approx(tau_peak / p.I_r)
    assert np.max(acc.y) == pytest.approx(p.G_er * p.G_je * tau_peak)
    # The fraction inside, recomputed from the plotted points.
    pts = dash.panel('velocity_torque').trace('tau_k')
    inside = np.abs(pts.x) / no_load + np.abs(pts.y) / stall <= 1.0
    assert dash.stats['knee.velocity_diamond_inside'] == pytest.approx(inside.mean())
    assert dash.stats['knee.bus_voltage_max_V'] == p.supply_voltage  # the synthetic bus
    assert dash.stats['knee.bus_over_limit_samples'] == 0.0
    assert 0.0 < inside.mean() < 1.0  # the synthetic rotor is fast enough to leave it


def test_deflection_torque_points_lie_on_the_spring_curve(dash: Dashboard) -> None:
    panel = dash.panel('deflection_torque')
    curve = panel.trace('(4.4) k')
    assert curve.style == 'outline'
    np.testing.assert_allclose(curve.y, spring_torque_44(curve.x, 'knee'))
    assert curve.x[0] == pytest.approx(-ROBOT.actuators['knee'].max_deflection)
    points = panel.trace('tau_ke')
    np.testing.assert_allclose(points.y, spring_torque_44(points.x, 'knee'), rtol=1e-9)


def test_position_torque_loops_pair_angle_with_commanded_torque(
    dash: Dashboard, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    loop = dash.panel('position_torque').trace('tau_hn (cmd)')
    t = dash.panel('rotor_angles').trace('theta_hr').x  # the actuator's time base
    hip, _ = sig.joint('hip', t)
    np.testing.assert_allclose(loop.x, hip, atol=1e-12)
    ok = np.isfinite(loop.y)
    assert ok.mean() > 0.95  # NaN only after the last command
    # linear interpolation of a 100 Hz sinusoid: error <= amp (w dt)^2 / 8
    bound = sig.amp_tau * (sig.w / 100.0) ** 2 / 8 + 1e-9
    assert np.max(np.abs(loop.y[ok] - sig.command('hip', t[ok]))) <= bound


def test_png_has_sixteen_axes(dash: Dashboard, tmp_path: Path) -> None:
    fig = dashboard_figure(dash)
    assert len(fig.axes) == 16
    out = render_dashboard(dash, tmp_path / 'dash.png')
    head = out.read_bytes()[:24]
    assert head[:8] == b'\x89PNG\r\n\x1a\n'
    width, height = int.from_bytes(head[16:20], 'big'), int.from_bytes(head[20:24], 'big')
    assert (width, height) == (2200, 1500)


def test_missing_sources_are_drawn_empty_and_listed(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=0.3, topics=['robot_state'])
    dash = dashboard_data(path)
    empty = dash.summary()['empty_panels']
    assert 'actuators/knee/state' in empty['rotor_angles']
    assert 'controller/status' in empty['sigma']
    assert 'joint_angles' not in empty and 'com_torque' not in empty
    assert {'actuators/hip/state', 'joint_torque_command', 'controller/status'} <= set(
        dash.missing
    )
    # The energy panel keeps T and V but cannot total E without the springs.
    energy = dash.panel('energies')
    assert 'E' not in energy.labels() and 'T' in energy.labels()
    assert energy.missing == ['actuators/knee/state', 'actuators/hip/state']
    assert dash.panel('joint_torques').missing[-1] == 'actuators/hip/estimate'
    fig = dashboard_figure(dash)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any(t.startswith('no data: actuators/knee/state') for t in texts)
    assert len(fig.axes) == 16


def test_ground_truth_is_preferred_and_the_estimate_drawn_beside(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=0.3, ground_truth=True)
    dash = dashboard_data(path)
    assert dash.sources['robot_state'] == 'simulator/ground_truth/robot_state'
    assert {'theta_k', 'theta_k (est)'} <= set(dash.panel('joint_angles').labels())


def test_supply_voltage_override_scales_the_diamond(bag: tuple[Path, Signals]) -> None:
    dash = dashboard_data(bag[0], ROBOT, supply_voltage=24.0)
    p = ROBOT.actuators['hip']
    diamond = dash.panel('velocity_torque').trace('diamond h')
    assert np.max(diamond.x) == pytest.approx(24.0 / p.K_T)
    with pytest.raises(ValueError, match=r'supply_voltage = -1\.0 V'):
        dashboard_data(bag[0], ROBOT, supply_voltage=-1.0)


def test_simulator_energies_and_contact_events_are_drawn(tmp_path: Path) -> None:
    store = workspace_typestore()
    source = Path(__file__).resolve().parents[2] / 'jimi_msgs' / 'msg'
    for name in ('SimEnergy', 'ContactEvent'):  # until jimi_msgs is rebuilt with them
        if f'jimi_msgs/msg/{name}' not in store.fielddefs:
            text = (source / f'{name}.msg').read_text()
            store.register(get_types_from_msg(text, f'jimi_msgs/msg/{name}'))
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=1.2, sim_truth=True, store=store)
    dash = dashboard_data(path)
    assert dash.sources['energy'] == 'simulator/ground_truth/energy'
    energy = dash.panel('energies')
    sim_t = energy.trace('T (sim)')
    np.testing.assert_allclose(sim_t.y, 10.0 + sim_t.x, atol=1e-9)
    assert energy.trace('E (sim, + motors)').offset == energy.trace('V (sim)').offset == -40.0
    assert dash.panel('joint_power').trace('P_k (sim)').y.tolist() == [-1.0] * len(sim_t.x)
    assert dash.stats['sim.energy_balance_drift_J'] == pytest.approx(1e-6 * sim_t.x[-1])
    # Ours against the simulator's: both on the same 200 Hz grid, so no interpolation error.
    ours = energy.trace('T').y + energy.trace('V').y
    assert np.array_equal(energy.trace('T').x, sim_t.x)
    expected = np.max(np.abs(ours - 60.0))  # the synthetic simulator says T + V = 60 J
    assert dash.stats['sim.link_energy_mismatch_J'] == pytest.approx(expected)
    springs = energy.trace('V_ke').y + energy.trace('V_he').y
    expected = np.nanmax(np.abs(springs - 2.0))
    assert dash.stats['sim.spring_energy_mismatch_J'] == pytest.approx(expected)
    assert dash.stats['sim.events.touchdown'] == dash.stats['sim.events.liftoff'] == 2.0
    assert dash.stats['sim.events.friction_violation'] == dash.stats['sim.events.other'] == 0.0
    sigma = dash.panel('sigma')
    np.testing.assert_allclose(sigma.trace('touchdown').x, [0.25, 0.75], atol=1e-9)
    np.testing.assert_allclose(sigma.trace('liftoff').x, [0.5, 1.0], atol=1e-9)


def test_namespace_is_detected_or_given(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=0.2, namespace='jimi')
    dash = dashboard_data(path)
    assert dash.sources['namespace'] == '/jimi' and dash.missing == []
    assert 'jimi/robot_state' in dash.messages
    root = dashboard_data(path, namespace='')  # told to look at the root: nothing there
    assert len(root.summary()['empty_panels']) == 16
    assert 'robot_state' in root.missing and 'actuators/knee/state' in root.missing


def test_commanded_torques_fall_back_to_the_controller_status(
    tmp_path: Path, bag: tuple[Path, Signals]
) -> None:
    sig = bag[1]
    path = tmp_path / 'bag'
    write_synthetic_bag(
        path, duration=0.3, topics=['robot_state', 'actuators/knee/state', 'controller/status']
    )
    dash = dashboard_data(path)
    assert dash.sources['command'] == 'controller/status'
    cmd = dash.panel('joint_torques').trace('tau_kn (cmd)')
    np.testing.assert_allclose(cmd.y, sig.command('knee', cmd.x), atol=1e-9)
    assert 'joint_torque_command' not in dash.panel('joint_torques').missing
    assert 'tau_kn (cmd)' in dash.panel('position_torque').labels()


def test_max_rate_decimates_but_keeps_every_contact_event(tmp_path: Path) -> None:
    store = workspace_typestore()
    source = Path(__file__).resolve().parents[2] / 'jimi_msgs' / 'msg'
    for name in ('SimEnergy', 'ContactEvent'):
        if f'jimi_msgs/msg/{name}' not in store.fielddefs:
            text = (source / f'{name}.msg').read_text()
            store.register(get_types_from_msg(text, f'jimi_msgs/msg/{name}'))
    path = tmp_path / 'bag'
    sig = write_synthetic_bag(path, duration=1.2, sim_truth=True, store=store)
    dash = dashboard_data(path, max_rate=50.0)
    knee = dash.panel('joint_angles').trace('theta_k')
    assert len(knee.x) == 60  # 200 Hz -> 50 Hz over 1.2 s
    np.testing.assert_allclose(np.diff(knee.x), 0.02, atol=1e-9)
    np.testing.assert_allclose(knee.y, sig.joint('knee', knee.x)[0], atol=1e-12)
    assert dash.decimated['robot_state'] == 240 - 60
    assert dash.decimated['actuators/knee/state'] == 480 - 60
    assert dash.decimated['simulator/ground_truth/contact_events'] == 0
    assert len(dash.panel('sigma').trace('touchdown').x) == 2
    with pytest.raises(ValueError, match=r'max_rate = 0\.0 Hz'):
        dashboard_data(path, max_rate=0.0)


def test_bus_voltage_above_the_board_limit_is_counted(bag: tuple[Path, Signals]) -> None:
    knee = replace(ROBOT.actuators['knee'], max_voltage=40.0)  # the synthetic bus is at 42 V
    robot = replace(ROBOT, actuators={**ROBOT.actuators, 'knee': knee})
    dash = dashboard_data(bag[0], robot)
    assert dash.stats['knee.bus_over_limit_samples'] == len(
        dash.panel('rotor_angles').trace('theta_kr').x
    )
    assert dash.stats['hip.bus_over_limit_samples'] == 0.0


def test_a_bag_of_another_message_version_is_refused_clearly(tmp_path: Path) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    old = 'std_msgs/Header header\nfloat64 knee_angle\n'  # an "older" RobotState
    store.register(get_types_from_msg(old, 'jimi_msgs/msg/RobotState'))
    path = tmp_path / 'bag'
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/robot_state', 'jimi_msgs/msg/RobotState', typestore=store)
    msg = store.types['jimi_msgs/msg/RobotState'](
        header=store.types['std_msgs/msg/Header'](
            stamp=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0), frame_id=''
        ),
        knee_angle=0.5,
    )
    writer.write(conn, 1, store.serialize_cdr(msg, 'jimi_msgs/msg/RobotState'))
    writer.close()
    with pytest.raises(ValueError, match=r"/robot_state .* lacks the field\(s\) \['foot_x'"):
        dashboard_data(path)
