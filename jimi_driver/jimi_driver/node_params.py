"""Parameter declaration tables of the jimi_driver nodes (ParameterDescriptor per entry).

Each entry: name -> (default, description with unit, (low, high) range or None, read_only).
The cores validate the values again (`DriverSettings`, `ViconBridgeCore`), so a value set by
a YAML file that bypasses the descriptor's range is still refused with its allowed range.
"""

from __future__ import annotations

from jimi_common.params import Spec
from jimi_hardware.vicon_calibration import DEFAULT_MARKER_NAMES, Backboard
from jimi_hardware.vicon_frames import BACKBOARD_TILT

DRIVER_PARAMS: dict[str, Spec] = {
    'boards_file': ('', "boards YAML ('' = shipped config/boards.yaml)", None, True),
    'robot_description': ('as_built', 'jimi_description robot (name or YAML path)', None, True),
    'params_file': (
        '',
        "`jimi sysid` actuator YAML merged over robot_description's (spring torque; '' = none)",
        None,
        True,
    ),
    'calibration_file': (
        '~/.ros/jimi_calibration.yaml',
        'calibration YAML read at configure once the sessions are open, written by ~/calibrate',
        None,
        True,
    ),
    'host_address': ('0.0.0.0', 'IPv4 the driver binds', None, True),
    'host_port': (47000, 'UDP port the driver binds (0 = any)', (0, 65535), True),
    'discovery_address': (
        '255.255.255.255',
        'DISCOVER target for boards without address',
        None,
        True,
    ),
    'command_timeout': (0.05, 'command older than this -> zero duty [s]', (0.001, 5.0), False),
    'codec': (
        'jimi_v1',
        'board wire format, an entry point of jimi_hardware.board_codecs (docs/protocol.md)',
        None,
        True,
    ),
    'overvoltage_threshold': (
        46.0,
        "bus over-voltage trip (regeneration, 4.6.4), within the boards' 48 V rating [V]",
        (5.0, 48.0),
        True,
    ),
    'overvoltage_hysteresis': (2.0, 're-arm only below threshold - this [V]', (0.0, 20.0), True),
    'allow_uncalibrated': (False, 'allow arming boards without calibration', None, False),
    'limit_policy': ('zero', "over-limit setpoint: 'zero' (refuse) or 'clamp'", None, True),
    'silence_timeout': (0.05, 'no STATUS for this long -> FAULT_COMMS [s]', (0.001, 10.0), True),
    'resession_timeout': (
        1.0,
        'no STATUS for this long -> the session is re-opened [s]',
        (0.01, 60.0),
        True,
    ),
    'configure_timeout': (
        3.0,
        'time to discover and open all sessions [s]',
        (0.05, 120.0),
        True,
    ),
    'calibration_timeout': (30.0, 'max duration of ~/calibrate [s]', (0.1, 600.0), False),
    'diagnostics_period': (1.0, 'diagnostics publishing period [s]', (0.05, 60.0), True),
    'realtime_priority': (
        0,
        'SCHED_FIFO priority of the UDP I/O thread, 1..99 (0 = normal scheduling)',
        (0, 99),
        True,
    ),
    'autostart': (True, 'configure and activate at start (outputs stay disarmed)', None, True),
    'command_push': (
        False,
        'send each command to its board on arrival, not at the next STATUS (1 period less)',
        None,
        True,
    ),
    'stamp_board_time': (
        False,
        'the boards clock is the node clock (emulated boards on sim time): stamp with it',
        None,
        True,
    ),
}

VICON_PARAMS: dict[str, Spec] = {
    'source': ('tracker_udp', "'tracker_udp', 'simulator' or 'datastream'", None, True),
    'address': (
        '0.0.0.0',
        'UDP bind address (tracker_udp/simulator) or Vicon host (datastream)',
        None,
        True,
    ),
    'port': (51001, 'UDP port of the Tracker stream', (0, 65535), True),
    'bodies': (
        ['body', 'thigh', 'shank'],
        'published body names (vicon/<body>/pose)',
        None,
        True,
    ),
    'vicon_names': ([''], "Vicon object name per body ([''] = same as bodies)", None, True),
    'frame_id': ('world', 'frame of the published poses', None, True),
    'backboard_tilt': (
        BACKBOARD_TILT,
        'theta_B = pi/2 - acos(37/140) (7.2) [rad]',
        (-1.5, 1.5),
        True,
    ),
    'yaw': (0.0, 'backboard edge direction from Vicon x about z [rad]', (-3.1416, 3.1416), True),
    'origin': ([0.0, 0.0, 0.0], 'world origin in the Vicon frame [m]', None, True),
    'latency': (
        0.0,
        'capture-to-receipt latency when the source gives none [s]',
        (0.0, 1.0),
        False,
    ),
    'stamp_frame_period': (
        0.0,
        'emulated Vicon on sim time: stamp frame n (n - 1) x this [s] (0 = receipt - latency)',
        (0.0, 1.0),
        True,
    ),
    'stale_timeout': (
        0.05,
        'no pose for this long -> stale on diagnostics [s]',
        (0.001, 10.0),
        True,
    ),
    'publish_tf': (
        False,
        'also broadcast world -> vicon/<body> on /tf (needs tf2_msgs)',
        None,
        True,
    ),
    'diagnostics_period': (1.0, 'diagnostics publishing period [s]', (0.05, 60.0), True),
    'backboard_markers': (
        list(DEFAULT_MARKER_NAMES),
        'Vicon names of the backboard markers: bottom-left, bottom-right, top-left, top-right',
        None,
        True,
    ),
    'backboard_size': (
        [Backboard.width, Backboard.height],
        'marker spacing along the bottom edge and up the board [m] (7.2)',
        None,
        True,
    ),
    'backboard_bottom_left': (
        list(Backboard.bottom_left),
        'world position of the bottom-left marker [m] (x, y off the plane, z above the floor)',
        None,
        True,
    ),
    'calibration_file': (
        '',
        'frame/latency calibration YAML: read at start if it exists, written by '
        '~/calibrate_frame and jimi vicon latency --write',
        None,
        True,
    ),
}
