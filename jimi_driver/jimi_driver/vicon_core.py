"""Vicon bridge without ROS: pose sources and body bookkeeping.

The Vicon -> robot frame map (the tilted backboard, thesis 7.2) is jimi_hardware.vicon_frames.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
import math
import socket
from typing import Any, Protocol

import numpy as np

from jimi_driver.board_link import DiagnosticLevel
from jimi_driver.errors import ConfigError, DecodeError, SourceUnavailableError
from jimi_driver.link_stats import RateMeter
from jimi_driver.udp_queue import take_queued
from jimi_hardware.vicon_calibration import (
    MARKERS,
    Backboard,
    CalibrationError,
    FrameFit,
    fit_frame,
)
from jimi_hardware.vicon_frames import (
    FloatArray,
    ViconToWorld,
    quaternion_xyzw,
)
from jimi_hardware.vicon_stream import DEFAULT_PORT, ViconItem, decode_frame


@dataclass(frozen=True)
class BodyPose:
    """A body pose ready to publish."""

    body: str  # configured body name ('body', 'thigh', 'shank')
    stamp: float  # capture time on the node clock [s] (receipt - latency)
    position: FloatArray  # [m], world
    rotation: FloatArray  # world_R_body
    frame_number: int

    @property
    def quaternion_xyzw(self) -> tuple[float, float, float, float]:
        """Orientation as a unit quaternion (x, y, z, w)."""
        return quaternion_xyzw(self.rotation)

    @property
    def pitch(self) -> float:
        """Rotation about world +y [rad] (= -theta of the thesis' CCW link angle)."""
        R = self.rotation
        return math.atan2(R[0, 2], R[2, 2])


MAX_DRAIN = 512  # datagrams taken in one read: ~1 s of a 500 Hz Vicon
MARKER_WINDOW = 500  # backboard marker positions kept per marker: 1 s at 500 Hz
MIN_MARKER_FRAMES = 50  # a frame calibration averages at least this many per marker


@dataclass(frozen=True)
class SourceFrame:
    """One frame from any pose source."""

    frame_number: int
    items: tuple[ViconItem, ...]
    latency: float | None  # [s] reported by the source (DataStream SDK); None = unknown
    superseded: int = 0  # older frames that were queued with it and skipped (reader behind)


class PoseSource(Protocol):
    """A Vicon pose source (Tracker UDP stream, DataStream SDK, simulator)."""

    decode_errors: Counter[str]

    def open(self) -> None:
        """Connect / bind; raise SourceUnavailableError if impossible."""
        ...

    def read(self, timeout: float) -> SourceFrame | None:
        """The next frame, or None after timeout [s]."""
        ...

    def close(self) -> None:
        """Release the connection."""
        ...


class TrackerUdpSource:
    """Vicon Tracker's UDP object stream (also what the simulator's Vicon emulator sends)."""

    def __init__(self, address: str = '0.0.0.0', port: int = DEFAULT_PORT) -> None:
        """Listen on address:port (UDP)."""
        if not 0 <= port <= 65535:
            raise ConfigError(f'port = {port} is out of range: allowed [0, 65535]')
        self.address, self.port = address, port
        self.decode_errors: Counter[str] = Counter()
        self.sock: socket.socket | None = None

    def open(self) -> None:
        """Bind the socket."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.address, self.port))
        except OSError as exc:
            sock.close()
            raise SourceUnavailableError(
                f'Tracker UDP source: cannot bind {self.address}:{self.port}: {exc.strerror}'
            ) from None
        self.sock = sock

    @property
    def bound_port(self) -> int:
        """The UDP port actually bound (useful with port 0)."""
        if self.sock is None:
            raise SourceUnavailableError('Tracker UDP source is not open')
        return int(self.sock.getsockname()[1])

    def read(self, timeout: float) -> SourceFrame | None:
        """The newest decodable frame (see `_newest`), or None after timeout [s]."""
        if self.sock is None:
            raise SourceUnavailableError('Tracker UDP source is not open')
        self.sock.settimeout(timeout)
        try:
            data = self.sock.recv(65535)
        except TimeoutError:
            return None
        return self._newest(data)

    def read_ready(self) -> SourceFrame | None:
        """The newest frame once a select() said one is there (a shared I/O loop)."""
        if self.sock is None:
            raise SourceUnavailableError('Tracker UDP source is not open')
        try:
            data = self.sock.recv(65535, socket.MSG_DONTWAIT)
        except (BlockingIOError, InterruptedError):
            return None
        return self._newest(data)

    def _newest(self, data: bytes) -> SourceFrame | None:
        """Of `data` and the datagrams queued behind it, the newest that decodes.

        A reader that fell behind (a host stall: the Vicon sends 500 frames a second) must not
        work through the queue: each frame would be stamped at its late receipt, the pose
        hundreds of milliseconds old, and the socket would stay full. The older frames are
        counted on the frame (`superseded`), not lost. Undecodable ones are counted by reason.
        """
        assert self.sock is not None
        queued = [d for d, _, _ in take_queued(self.sock, (data, None, 0.0), MAX_DRAIN, 65535)]
        for newer, datagram in enumerate(reversed(queued)):
            frame = self._decode(datagram)
            if frame is not None:
                older = len(queued) - 1 - newer
                return replace(frame, superseded=older) if older else frame
        return None

    def _decode(self, data: bytes) -> SourceFrame | None:
        try:
            frame = decode_frame(data)
        except DecodeError as err:
            self.decode_errors[err.reason] += 1
            return None
        return SourceFrame(frame.frame_number, frame.items, None)

    def close(self) -> None:
        """Close the socket."""
        if self.sock is not None:
            self.sock.close()
            self.sock = None


class DataStreamSdkSource:
    """The Vicon DataStream SDK through the optional `pyvicon-datastream` package."""

    def __init__(self, host: str) -> None:
        """host: 'ip' or 'ip:801' of the Vicon PC."""
        self.host = host
        self.decode_errors: Counter[str] = Counter()
        self._client: Any = None
        self._pv: Any = None

    def open(self) -> None:
        """Connect in server-push mode; SourceUnavailableError if the package is missing."""
        try:
            import pyvicon_datastream as pv  # optional dependency
        except ImportError:
            raise SourceUnavailableError(
                "source 'datastream' needs the optional package pyvicon-datastream "
                '(pip install pyvicon-datastream); use source tracker_udp otherwise'
            ) from None
        client = pv.PyVicon()
        if client.connect(self.host) != pv.Result.Success:
            raise SourceUnavailableError(f'DataStream SDK: cannot connect to {self.host}')
        client.enable_segment_data()
        client.set_stream_mode(pv.StreamMode.ServerPush)
        self._client, self._pv = client, pv

    def read(self, timeout: float) -> SourceFrame | None:
        """Next frame (the SDK blocks in get_frame; timeout is the SDK's own)."""
        client, pv = self._client, self._pv
        if client is None:
            raise SourceUnavailableError('DataStream SDK source is not open')
        if client.get_frame() != pv.Result.Success:
            self.decode_errors['get_frame failed'] += 1
            return None
        items = []
        for index in range(client.get_subject_count()):
            name = client.get_subject_name(index)
            segment = client.get_subject_root_segment_name(name)
            translation = client.get_segment_global_translation(name, segment)
            rotation = client.get_segment_global_rotation_euler_xyz(name, segment)
            if translation is None or rotation is None:  # occluded
                items.append(ViconItem(name, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
                continue
            items.append(ViconItem(name, tuple(translation[:3]), tuple(rotation[:3])))
        return SourceFrame(
            int(client.get_frame_number()), tuple(items), float(client.get_latency_total())
        )

    def close(self) -> None:
        """Disconnect."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None


def make_source(kind: str, address: str, port: int) -> PoseSource:
    """'tracker_udp' | 'simulator' (Tracker UDP from jimi_sim) | 'datastream' (SDK)."""
    if kind in ('tracker_udp', 'simulator'):
        return TrackerUdpSource(address, port)
    if kind == 'datastream':
        return DataStreamSdkSource(address if ':' in address else f'{address}:801')
    raise ConfigError(f"source = {kind!r}: allowed 'tracker_udp', 'simulator', 'datastream'")


@dataclass
class BodyStats:
    """Bookkeeping of one configured body."""

    published: int = 0
    occluded: int = 0
    last_seen: float = -math.inf  # node clock [s]
    rate: RateMeter = field(default_factory=RateMeter)
    out_of_plane: float = math.nan  # |y_world| of the last pose [m]: checks the tilt


@dataclass(frozen=True)
class ViconReport:
    """Diagnostics of the bridge (one per body + one for the stream)."""

    name: str
    level: DiagnosticLevel
    message: str
    values: dict[str, str]


class ViconBridgeCore:
    """Turns source frames into world-frame body poses; counts everything it drops."""

    def __init__(
        self,
        bodies: dict[str, str],
        transform: ViconToWorld,
        latency: float = 0.0,
        stale_timeout: float = 0.05,
        frame_period: float = 0.0,
        markers: Sequence[str] = (),
    ) -> None:
        """bodies: published body name -> Vicon object name; latency [s] when unknown.

        markers: Vicon names of the backboard markers in jimi_hardware.vicon_calibration.MARKERS
        order ((): none); their latest positions are kept for `calibrate_frame`.

        frame_period [s] > 0: the Vicon's frame counter runs on the node clock (an emulated
        Vicon on sim time, frame 1 captured at 0 s): frame n is stamped (n - 1) frame_period,
        its exact capture time, instead of receipt minus latency.
        """
        if not bodies:
            raise ConfigError('bodies: at least one body must be configured')
        if not 0.0 <= latency <= 1.0:
            raise ConfigError(f'latency = {latency} s is out of range: allowed [0, 1]')
        if not 1e-3 <= stale_timeout <= 10.0:
            raise ConfigError(
                f'stale_timeout = {stale_timeout} s is out of range: allowed [0.001, 10]'
            )
        if not 0.0 <= frame_period <= 1.0:
            raise ConfigError(f'frame_period = {frame_period} s is out of range: allowed [0, 1]')
        self.frame_period = frame_period
        self.by_vicon_name = {vicon: body for body, vicon in bodies.items()}
        self.transform = transform
        self.latency = latency
        self.stale_timeout = stale_timeout
        self.stats = {body: BodyStats() for body in bodies}
        self.unknown: Counter[str] = Counter()
        self.frames = 0
        self.frame_gaps = 0
        self.frames_lost = 0
        self.out_of_order = 0
        self.superseded = 0  # frames skipped for a newer one queued behind them
        self._last_frame: int | None = None
        if markers and len(markers) != len(MARKERS):
            raise ConfigError(
                f'backboard_markers = {list(markers)}: give {len(MARKERS)} names, '
                f'{list(MARKERS)} in this order'
            )
        clash = set(markers) & set(self.by_vicon_name)
        if clash:
            raise ConfigError(f'backboard_markers {sorted(clash)} are also bodies')
        self.marker_roles = dict(zip(markers, MARKERS, strict=True)) if markers else {}
        self.marker_window: dict[str, deque[tuple[float, float, float]]] = {
            role: deque(maxlen=MARKER_WINDOW) for role in MARKERS
        }

    def process(self, frame: SourceFrame, received: float) -> list[BodyPose]:
        """Poses of the visible configured bodies in one frame (received: node clock [s])."""
        if self._last_frame is not None:
            delta = ((frame.frame_number - self._last_frame + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)
            if delta <= 0:
                self.out_of_order += 1
                return []  # an old or repeated frame would make the pose go back in time
            missing = delta - 1 - frame.superseded  # skipped by the reader: not lost
            if missing > 0:
                self.frame_gaps += 1
                self.frames_lost += missing
        self._last_frame = frame.frame_number
        self.frames += 1
        self.superseded += frame.superseded
        if self.frame_period > 0.0:
            stamp = (frame.frame_number - 1) * self.frame_period
        else:
            latency = frame.latency if frame.latency is not None else self.latency
            stamp = received - latency
        poses = []
        for item in frame.items:
            body = self.by_vicon_name.get(item.name)
            if body is None:
                role = self.marker_roles.get(item.name)
                if role is None:
                    self.unknown[item.name] += 1
                elif not item.occluded:
                    self.marker_window[role].append(item.translation_mm)
                continue
            stats = self.stats[body]
            if item.occluded:
                stats.occluded += 1
                continue
            position, rotation = self.transform.apply(item)
            stats.published += 1
            stats.last_seen = received
            stats.rate.tick(received)
            stats.out_of_plane = abs(float(position[1]))
            poses.append(BodyPose(body, stamp, position, rotation, frame.frame_number))
        return poses

    def calibrate_frame(self, board: Backboard) -> FrameFit:
        """Fit the frame to the mean of the markers' recent positions and use it from now on.

        CalibrationError (nothing changed) when a marker is missing or the fit is refused.
        """
        if not self.marker_roles:
            raise CalibrationError('no backboard_markers configured')
        means = {}
        for name, role in self.marker_roles.items():
            window = list(self.marker_window[role])  # the reader thread appends
            if len(window) < MIN_MARKER_FRAMES:
                raise CalibrationError(
                    f'backboard marker {name!r} ({role}) seen in {len(window)} recent frames '
                    f'(needs {MIN_MARKER_FRAMES}): is it an object of the Tracker stream, and '
                    'visible?'
                )
            means[role] = np.mean(np.asarray(window), axis=0) * 1e-3
        fit = fit_frame(means, board)
        self.transform = fit.transform
        return fit

    def reports(self, now: float, decode_errors: Counter[str]) -> list[ViconReport]:
        """One report per body (stale / occluded / rate) and one for the stream."""
        out = []
        for body, s in self.stats.items():
            age = now - s.last_seen
            if s.published == 0:
                level, message = DiagnosticLevel.ERROR, 'never seen'
            elif age > self.stale_timeout:
                level, message = DiagnosticLevel.WARN, f'stale: last pose {age:.3f} s ago'
            else:
                level, message = DiagnosticLevel.OK, 'tracking'
            out.append(
                ViconReport(
                    body,
                    level,
                    message,
                    {
                        'rate_hz': f'{s.rate.rate(now):.1f}',
                        'published': str(s.published),
                        'occluded_frames': str(s.occluded),
                        'age_s': f'{age:.4f}' if math.isfinite(age) else 'inf',
                        'out_of_plane_m': f'{s.out_of_plane:.4f}',
                    },
                )
            )
        all_stale = all(r.level != DiagnosticLevel.OK for r in out)
        values = {
            'frames': str(self.frames),
            'frame_gaps': str(self.frame_gaps),
            'frames_lost': str(self.frames_lost),
            'out_of_order': str(self.out_of_order),
            'frames_superseded (reader behind)': str(self.superseded),
            'unknown_bodies': str(sum(dict(self.unknown).values())),
            'backboard_tilt_rad': f'{self.transform.tilt:.6f}',
            'yaw_rad': f'{self.transform.yaw:.6f}',
            'origin_m': ' '.join(f'{v:.5f}' for v in self.transform.origin),
            'latency_s': f'{self.latency:.5f}',
            'backboard_markers_seen': ' '.join(
                str(len(self.marker_window[r])) for r in self.marker_roles.values()
            ),
        }
        unknown, errors = dict(self.unknown), dict(decode_errors)  # the reader thread writes
        values.update({f'unknown body {k}': str(v) for k, v in sorted(unknown.items())})
        values.update({f'decode error {k}': str(v) for k, v in sorted(errors.items())})
        out.append(
            ViconReport(
                'stream',
                DiagnosticLevel.ERROR if all_stale else DiagnosticLevel.OK,
                'no body visible (state must come from joints)' if all_stale else 'ok',
                values,
            )
        )
        return out


def parse_bodies(names: Sequence[str], vicon_names: Sequence[str]) -> dict[str, str]:
    """Body -> Vicon object name; vicon_names empty = same names. Refuses mismatched lists."""
    if vicon_names and len(vicon_names) != len(names):
        raise ConfigError(
            f'vicon_names has {len(vicon_names)} entries, bodies {len(names)}: must match'
        )
    if len(set(names)) != len(names):
        raise ConfigError(f'bodies = {list(names)}: names must be unique')
    return dict(zip(names, vicon_names or names, strict=True))
