"""The data behind the dashboard: the thesis' Fig 3.8 (section 3.6) from a bag (pure, no rclpy).

Four columns of four panels, as in the thesis:

1. joint and CoM motion: joint angles (theta_k, theta_h, theta_b, foot x/z), joint and foot
   velocities, joint torques and GRFs, CoM momenta (p_cx, p_cz, L_c);
2. rotor motion: rotor angles, rotor velocities, controller phase sigma, CoM torque dL_c/dt;
3. energy and power: HypoSEA deflections, energies T, V, V_ke, V_he, E, joint and viscous
   powers, rotor and spring powers;
4. torque relationships: position-torque loops, velocity-torque and acceleration-torque with
   the motor feasibility diamonds, deflection-torque with the spring curve (4.4).

Sources are the topics of the graph contract (CONTRIBUTING.md). The robot state comes from
``simulator/ground_truth/robot_state`` when the bag has it (the truth), else ``robot_state``
(the estimate; when both are there the estimated joint angles are drawn beside the truth).
A panel whose source is absent has no data traces and names the topic in ``missing``; the
renderer draws it empty with 'no data: <topic>'. Derived quantities: ``physics``.
"""

from __future__ import annotations

from pathlib import Path

from jimi_bringup.plotting.bagread import TimeSource, open_bag
from jimi_bringup.plotting.dashboard_columns import PanelBuilder
from jimi_bringup.plotting.dashboard_sources import (
    OPTIONAL_FIELDS,
    TOPIC_COMMAND,
    TOPIC_SIM_EVENTS,
    requests,
    robot_namespace,
)
from jimi_bringup.plotting.panels import Dashboard
from jimi_description.params import RobotParams, load_robot


def dashboard_data(
    bag: str | Path,
    robot: str | Path | RobotParams = 'design',
    *,
    namespace: str | None = None,
    time_source: TimeSource = 'header',
    supply_voltage: float | None = None,
    progress: bool | None = None,
    max_rate: float | None = None,
) -> Dashboard:
    """Read the bag and compute the data of every panel.

    ``robot``: a shipped description name ('design', 'as_built'), a YAML path or RobotParams
    (masses for the energies, HypoSEA parameters for powers, diamonds and the spring curve).
    ``namespace``: prefix of the robot's topics in the bag ('' = root, None = detect it from
    the topics, see ``_namespace``). ``supply_voltage`` [V]:
    the diamonds' V (default: each actuator's ``supply_voltage``). ``max_rate`` [Hz]: read at
    most that many messages per second of each topic (faster on long bags; contact events
    are always read whole); the panels then hold the decimated data.
    """
    params = robot if isinstance(robot, RobotParams) else load_robot(robot)
    if supply_voltage is not None and not supply_voltage > 0.0:
        raise ValueError(f'supply_voltage = {supply_voltage} V: must be > 0')
    with open_bag(bag) as opened:
        ns = robot_namespace(namespace, opened.topics)
        wanted = requests(ns)
        present = {t: r for t, r in wanted.items() if t in opened.topics}
        optional = {f'{ns}/{t}' for t in OPTIONAL_FIELDS}
        for topic in list(present):
            if topic == f'{ns}/{TOPIC_COMMAND}':
                continue  # columns by joint name, not fields
            have = set(opened.numeric_fields(topic))
            if topic in optional:  # read the fields this version of the message has
                present[topic] = {k: e for k, e in present[topic].items() if k in have}
            elif lacking := sorted(set(present[topic]) - have):
                raise ValueError(
                    f'{topic} ({opened.topics[topic].msgtype}) in {bag} lacks the field(s) '
                    f'{lacking}: recorded with another version of jimi_msgs?'
                )
        tables = opened.read(
            present,
            time_source=time_source,
            progress=progress,
            max_rate=max_rate,
            keep_all=[f'{ns}/{TOPIC_SIM_EVENTS}'],
        )
    builder = PanelBuilder(tables, params, ns, supply_voltage)
    panels = (
        builder.column_motion()
        + builder.column_rotor()
        + builder.column_energy()
        + builder.column_torque()
    )
    for p in panels:
        p.missing = [f'{ns}/{m}'.lstrip('/') for m in dict.fromkeys(p.missing)]
    absent = sorted({m for p in panels for m in p.missing})
    if ns:
        builder.sources['namespace'] = ns
    return Dashboard(
        bag=str(bag),
        robot=params.name,
        panels=panels,
        sources=builder.sources,
        missing=absent,
        messages={t.lstrip('/'): len(tab) for t, tab in tables.items()},
        undecodable={t.lstrip('/'): tab.undecodable for t, tab in tables.items()},
        decimated={t.lstrip('/'): tab.decimated for t, tab in tables.items()},
        time_source={t.lstrip('/'): tab.time_source for t, tab in tables.items()},
        stats=builder.stats,
    )
