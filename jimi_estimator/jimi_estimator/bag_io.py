"""Reading and writing ActuatorState bags with rosbags (no DDS, no ROS install needed).

jimi_msgs types are registered from their .msg text (rosbags.typesys.get_types_from_msg): the
source tree's jimi_msgs/msg, or share/jimi_msgs/msg of the ament index when installed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from jimi_estimator.errors import BagError

FloatArray = NDArray[np.float64]
ACTUATOR_STATE = 'jimi_msgs/msg/ActuatorState'
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / 'jimi_msgs' / 'msg'


def msg_dir() -> Path:
    """Folder holding the jimi_msgs .msg files (source tree first, then the ament index)."""
    if _SOURCE_MSG_DIR.is_dir():
        return _SOURCE_MSG_DIR
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / 'jimi_msgs' / 'msg'
        if candidate.is_dir():
            return candidate
    raise BagError('jimi_msgs .msg files not found (source tree or AMENT_PREFIX_PATH)')


def typestore() -> Typestore:
    """The Jazzy type store plus every jimi_msgs message."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for path in sorted(msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'jimi_msgs/msg/{path.stem}'))
    store.register(types)
    return store


@dataclass
class ActuatorRecord:
    """All ActuatorState samples of one actuator, in stamp order (SI units)."""

    name: str
    t: FloatArray  # header stamp [s]
    rotor_angle: FloatArray  # [rad]
    rotor_velocity: FloatArray  # [rad/s] (NaN if not reported)
    spring_deflection: FloatArray  # [rad]
    motor_current: FloatArray  # [A]
    applied_voltage: FloatArray  # [V]
    sequence: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.t.size)


_FIELDS = (
    'rotor_angle',
    'rotor_velocity',
    'spring_deflection',
    'motor_current',
    'applied_voltage',
)


@contextmanager
def open_bag(bag: Path | str) -> Iterator[AnyReader]:
    """An AnyReader on a bag folder or file, with the workspace's message types.

    A missing, unreadable or corrupt bag (a truncated MCAP: the recorder killed mid-write) is
    a BagError naming the bag, also when the reading inside the block fails.
    """
    path = Path(bag)
    if not path.exists():
        raise BagError(f'bag not found: {path}')
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            yield reader
    except (OSError, ValueError, KeyError) as exc:
        raise BagError(f'{path}: cannot read: {exc}') from None
    except AnyReaderError as exc:
        raise BagError(f'{path}: cannot read (corrupt or truncated bag?): {exc}') from None


def read_actuator_states(
    bag: Path | str,
    actuator: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, ActuatorRecord]:
    """Read every `actuators/<name>/state` topic (or only `actuator`) of a bag folder/file."""
    path = Path(bag)
    rows: dict[str, list[tuple[float, ...]]] = {}
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if c.msgtype == ACTUATOR_STATE]
        if actuator is not None:
            conns = [c for c in conns if c.topic.rstrip('/').split('/')[-2] == actuator]
        if not conns:
            topics = sorted({c.topic for c in reader.connections})
            raise BagError(
                f'{path}: no {ACTUATOR_STATE} topic'
                + (f' for actuator {actuator!r}' if actuator else '')
                + f'; topics: {topics}'
            )
        total = sum(c.msgcount for c in conns)
        for k, (conn, _stamp, raw) in enumerate(reader.messages(connections=conns)):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            name = msg.name or conn.topic.rstrip('/').split('/')[-2]
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            rows.setdefault(name, []).append(
                (stamp, *(float(getattr(msg, f)) for f in _FIELDS), float(msg.sequence))
            )
            if progress is not None and k % 2000 == 0:
                progress(k, total)
    out = {}
    for name, values in rows.items():
        a = np.array(values, dtype=float)
        a = a[np.argsort(a[:, 0], kind='stable')]
        out[name] = ActuatorRecord(
            name=name,
            t=a[:, 0],
            rotor_angle=a[:, 1],
            rotor_velocity=a[:, 2],
            spring_deflection=a[:, 3],
            motor_current=a[:, 4],
            applied_voltage=a[:, 5],
            sequence=a[:, 6].astype(np.int64),
        )
    return out


@dataclass(frozen=True)
class StateSample:
    """One ActuatorState to write (SI units; the other message fields get neutral values)."""

    t: float
    sequence: int
    rotor_angle: float
    spring_deflection: float
    joint_angle: float
    spring_torque: float
    motor_current: float
    bus_voltage: float
    applied_duty: float
    board_id: int = 0


@dataclass(frozen=True)
class PlanarPose:
    """One Vicon body pose to write: the link's CoM frame in the sagittal plane."""

    t: float  # capture time [s]
    x: float  # [m], world
    z: float  # [m], world
    theta: float  # link angle, thesis CCW positive (a rotation about -y) [rad]


def _stamp(t: float) -> tuple[int, int]:
    sec = int(np.floor(t))
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return sec, nsec


def write_actuator_bag(
    bag: Path | str,
    streams: dict[str, Iterable[StateSample]],
    poses: dict[str, Iterable[PlanarPose]] | None = None,
) -> int:
    """Write `actuators/<name>/state` streams into a new MCAP bag; returns messages written.

    poses: `vicon/<body>/pose` streams (geometry_msgs/PoseStamped) to write too.
    """
    path = Path(bag)
    if path.exists():
        raise BagError(f'{path} exists; refusing to overwrite')
    store = typestore()
    cls = store.types[ACTUATOR_STATE]
    header_cls = store.types['std_msgs/msg/Header']
    time_cls = store.types['builtin_interfaces/msg/Time']
    count = 0
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for name, samples in streams.items():
            conn = writer.add_connection(
                f'/actuators/{name}/state', ACTUATOR_STATE, typestore=store
            )
            for s in samples:
                sec, nsec = _stamp(s.t)
                msg = cls(
                    header=header_cls(stamp=time_cls(sec=sec, nanosec=nsec), frame_id=''),
                    name=name,
                    board_id=s.board_id,
                    sequence=s.sequence,
                    board_time=s.t,
                    rotor_angle=s.rotor_angle,
                    rotor_velocity=float('nan'),
                    spring_deflection=s.spring_deflection,
                    joint_angle=s.joint_angle,
                    spring_torque=s.spring_torque,
                    motor_current=s.motor_current,
                    bus_voltage=s.bus_voltage,
                    applied_duty=s.applied_duty,
                    applied_voltage=s.applied_duty * s.bus_voltage,
                    mode=0,
                    armed=True,
                    calibrated=True,
                    fault_flags=0,
                )
                writer.write(
                    conn, sec * 1_000_000_000 + nsec, store.serialize_cdr(msg, cls.__msgtype__)
                )
                count += 1
        count += _write_poses(writer, store, poses or {})
    return count


def _write_poses(writer: Writer, store: Typestore, poses: dict[str, Iterable[PlanarPose]]) -> int:
    """The Vicon streams of write_actuator_bag."""
    t = store.types
    pose_cls, header_cls, time_cls = (
        t['geometry_msgs/msg/PoseStamped'],
        t['std_msgs/msg/Header'],
        t['builtin_interfaces/msg/Time'],
    )
    point_cls, quat_cls, p_cls = (
        t['geometry_msgs/msg/Point'],
        t['geometry_msgs/msg/Quaternion'],
        t['geometry_msgs/msg/Pose'],
    )
    count = 0
    for body, samples in poses.items():
        conn = writer.add_connection(f'/vicon/{body}/pose', pose_cls.__msgtype__, typestore=store)
        for s in samples:
            sec, nsec = _stamp(s.t)
            half = -0.5 * s.theta  # a rotation of theta about -y
            msg = pose_cls(
                header=header_cls(stamp=time_cls(sec=sec, nanosec=nsec), frame_id='world'),
                pose=p_cls(
                    position=point_cls(x=s.x, y=0.0, z=s.z),
                    orientation=quat_cls(x=0.0, y=math.sin(half), z=0.0, w=math.cos(half)),
                ),
            )
            writer.write(
                conn, sec * 1_000_000_000 + nsec, store.serialize_cdr(msg, pose_cls.__msgtype__)
            )
            count += 1
    return count
