"""vicon_bridge: Vicon poses -> vicon/<body>/pose (PoseStamped, frame `world`), docs/driver.md.

A reader thread takes frames from the configured source (Tracker UDP stream, DataStream SDK,
or the simulator's Tracker stream), maps them into the robot's sagittal frame with the
backboard tilt (7.2) and publishes the visible configured bodies, stamped with capture time.
Occluded bodies are not published; stale/occluded/unknown counts go to `diagnostics`.

The frame (tilt, yaw, origin) and the latency come from the parameters, or from
`calibration_file` when it exists; `~/calibrate_frame` (std_srvs/Trigger) fits the frame to
the backboard markers' recent positions (jimi_hardware.vicon_calibration), uses it at once and
writes it to `calibration_file` when one is set.
"""

from __future__ import annotations

import threading
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_srvs.srv import Trigger

from jimi_common import intra_process as ipc
from jimi_common import io_loop, qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_driver import conversions as conv
from jimi_driver.errors import DriverError, HardwareError
from jimi_driver.node_params import VICON_PARAMS
from jimi_driver.vicon_core import (
    BodyPose,
    PoseSource,
    ViconBridgeCore,
    make_source,
    parse_bodies,
)
from jimi_hardware.vicon_calibration import (
    Backboard,
    CalibrationError,
    load_calibration,
    save_calibration,
)
from jimi_hardware.vicon_frames import ViconToWorld


class ViconBridge(Node):
    """Parameters, publishers and the reader thread around `ViconBridgeCore`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('vicon_bridge', **kwargs)
        p = declare(self, VICON_PARAMS)
        names = [n for n in p['vicon_names'] if n]
        bodies = parse_bodies(list(p['bodies']), names)
        transform = ViconToWorld(p['backboard_tilt'], p['yaw'], tuple(p['origin']))
        latency = p['latency']
        self.calibration_file = p['calibration_file']
        stored = load_calibration(self.calibration_file) if self.calibration_file else None
        if stored is not None:
            transform = stored.transform or transform
            latency = stored.latency if stored.latency is not None else latency
            self.get_logger().info(
                f'{stored.path}: frame {"calibrated" if stored.transform else "from parameters"}'
                f', latency {latency} s {"calibrated" if stored.latency is not None else ""}'
                ' (the file overrides the parameters)'
            )
        size, bottom_left = list(p['backboard_size']), list(p['backboard_bottom_left'])
        if len(size) != 2 or len(bottom_left) != 3:
            raise ValueError(
                f'backboard_size = {size} (expected [width, height] m), backboard_bottom_left'
                f' = {bottom_left} (expected [x, y, z] m)'
            )
        self.backboard = Backboard(
            size[0], size[1], (bottom_left[0], bottom_left[1], bottom_left[2])
        )
        self.core = ViconBridgeCore(
            bodies,
            transform,
            latency=latency,
            stale_timeout=p['stale_timeout'],
            frame_period=p['stamp_frame_period'],
            markers=[n for n in p['backboard_markers'] if n],
        )
        self.frame_id = p['frame_id']
        self.source: PoseSource = make_source(p['source'], p['address'], p['port'])
        self.source.open()  # SourceUnavailableError names what is missing
        self.pubs = {
            b: ipc.create_publisher(self, PoseStamped, topics.vicon_pose(b), qos.SENSOR)
            for b in bodies
        }
        # one message per body, refilled: in-process readers use it in their callback
        self._msgs = {b: PoseStamped() for b in bodies}
        self.tf_pub = self._make_tf_publisher() if p['publish_tf'] else None
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_timer(p['diagnostics_period'], self._publish_diagnostics)
        self.create_service(Trigger, '~/calibrate_frame', self._on_calibrate_frame)
        self._stop = threading.Event()
        self._loop = io_loop.loop_for(self.context)
        sock = getattr(self.source, 'sock', None)
        if self._loop is not None and sock is not None:  # composed: the container's I/O loop
            sock.setblocking(False)
            self._loop.add_reader(sock, self._read_ready)
            self._thread: threading.Thread | None = None
        else:
            self._thread = threading.Thread(
                target=self._read_loop, name='vicon-reader', daemon=True
            )
            self._thread.start()
        self.get_logger().info(f'{p["source"]} source open; publishing {list(bodies)}')

    def now(self) -> float:
        """Node clock [s]."""
        return now_seconds(self)

    def _make_tf_publisher(self) -> Any:
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            raise DriverError(
                'publish_tf is true but tf2_msgs is not installed; set publish_tf:=false'
            ) from None
        return self.create_publisher(TFMessage, topics.TF, 100)

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            frame = self.source.read(timeout=0.1)
            if frame is None:
                continue
            for pose in self.core.process(frame, self.now()):
                self._publish(pose)

    def _read_ready(self) -> None:
        frame = self.source.read_ready()  # type: ignore[attr-defined]
        if frame is not None:
            for pose in self.core.process(frame, self.now()):
                self._publish(pose)

    def _publish(self, pose: BodyPose) -> None:
        msg = conv.pose_stamped(pose, self.frame_id, self._msgs[pose.body])
        self.pubs[pose.body].publish(msg)
        if self.tf_pub is not None:
            self.tf_pub.publish(conv.tf_message(msg, f'vicon/{pose.body}'))

    def _on_calibrate_frame(
        self, _req: Trigger.Request, res: Trigger.Response
    ) -> Trigger.Response:
        try:
            fit = self.core.calibrate_frame(self.backboard)
        except CalibrationError as exc:
            res.success, res.message = False, str(exc)
            self.get_logger().error(f'frame calibration refused: {exc}')
            return res
        res.success, res.message = True, fit.summary()
        if self.calibration_file:
            written = save_calibration(self.calibration_file, transform=fit.transform)
            res.message += f'; written to {written}'
        self.get_logger().info(f'frame calibrated: {res.message}')
        return res

    def _publish_diagnostics(self) -> None:
        reports = self.core.reports(self.now(), self.source.decode_errors)
        self.diag_pub.publish(conv.vicon_diagnostics(self.get_name(), reports, self.now()))

    def destroy_node(self) -> None:
        """Stop the reader thread and close the source."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        sock = getattr(self.source, 'sock', None)
        if self._loop is not None and sock is not None:
            self._loop.remove_reader(sock)
        self.source.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the bridge."""
    return run_node(ViconBridge, args, refuse=(HardwareError, ValueError), name='vicon_bridge')


if __name__ == '__main__':
    raise SystemExit(main())
