"""A board's STATUS to a `BoardSample` in SI: acceptance, stamping, conversion.

A STATUS is accepted only from its board's open session and only when it is new (link_stats
classifies the sequence number); then its raw counts become angles with the board's encoder
directions and calibration, the joint angle follows from the HypoSEA gearing (4.31) and the
spring torque from the spring law (4.4). The sample is stamped on the node clock, mapping the
board's sampling time through the link latency, or with the board time itself when the
boards run on the node clock (stamp_board_time).
"""

from __future__ import annotations

from collections.abc import Callable
import math
import time

from jimi_driver.board_link import BoardLink, BoardSample
from jimi_driver.link_stats import Arrival
from jimi_hardware import protocol as proto

TWO_PI = 2.0 * math.pi
CLOCK_PAIR_TOLERANCE = 5e-5  # node and monotonic clock read this close count as one instant [s]


def accept_status(link: BoardLink, st: proto.Status, received: float) -> bool:
    """Whether this STATUS is a new one of the board's session (else counted as dropped).

    Accepted: the link's stream bookkeeping (sequence, rate, silence) takes it.
    """
    if st.board_id != link.config.board_id:
        link.drops['board id mismatch'] += 1
        return False
    if not link.session_open or st.session_id != link.session_id:
        link.drops['foreign session'] += 1
        return False
    arrival = link.seq.classify(st.sequence)
    if not arrival.publish:
        link.drops[arrival.value] += 1
        return False
    if arrival is Arrival.RESTART:
        link.clock.reset()
    link.last_status = received
    link.rate.tick(received)
    link.silent = False
    return True


def clock_pair(clock: Callable[[], float]) -> tuple[float, float]:
    """(node clock, monotonic clock) at one instant [s].

    Read as a tight pair, again when a thread switch fell between the reads: the sample
    stamp maps monotonic time onto the node clock with them, and a pair read a GIL wait
    apart put stamps milliseconds back (the estimators then reject them).
    """
    for _ in range(3):
        before = time.monotonic()
        node_now = clock()
        after = time.monotonic()
        if after - before < CLOCK_PAIR_TOLERANCE:
            break
    return node_now, 0.5 * (before + after)


def convert_status(
    link: BoardLink,
    st: proto.Status,
    received: float,
    node_now: float,
    mono_now: float,
    stamp_board_time: bool,
) -> tuple[BoardSample, float, float]:
    """The SI sample, and the raw rotor / hypocycloid angles [rad] (directions applied).

    A board clock gone back (the board rebooted) invalidates the calibration and disarms.
    """
    cfg, act = link.config, link.actuator
    scale = TWO_PI / cfg.counts_per_rev
    rotor_raw = cfg.rotor_direction * st.rotor_count * scale
    hypo_raw = cfg.hypo_direction * st.hypo_count * scale
    board_time = st.board_time_us * 1e-6
    cal = link.calibration
    if cal is not None and board_time < cal.board_time:
        # The board clock went back: it rebooted since the calibration, whose encoder
        # zeros are gone with the incremental counts (8.4.4).
        link.calibration = None
        link.safety.arm(False, False)
        link.note_fault(proto.Fault.ENCODER, 'board rebooted: calibration invalid')
        cal = None
    if cal is not None:
        theta_e = hypo_raw - cal.spring_zero
        theta_r = rotor_raw + act.G_er * act.G_je * cal.joint_offset
        # (4.4) in scalar math: jimi_description.hyposea.spring_torque on a float costs
        # ~5 us of numpy overhead at 2 kHz; test_driver_core checks both agree.
        two_r = 2.0 * act.r
        tau_e = act.K_e * two_r * math.sin(theta_e) * (two_r * (1.0 - math.cos(theta_e)) + act.l_p)
    else:
        theta_e = hypo_raw
        theta_r = rotor_raw
        tau_e = math.nan
    theta_j = (theta_r / act.G_er - theta_e) / act.G_je  # (4.31)
    last = link.last
    velocity = math.nan
    if last is not None and board_time > last.board_time:
        velocity = (theta_j - last.joint_angle) / (board_time - last.board_time)
    if stamp_board_time:
        stamp = board_time
    else:
        host_sample = link.clock.host_time(board_time, received)
        # board sampling on the node clock; both clocks read at one instant (a monotonic
        # read after a wait for the GIL put stamps milliseconds back)
        stamp = node_now - (mono_now - host_sample)
    rotor_velocity = cfg.rotor_direction * st.rotor_velocity
    sample = BoardSample(
        name=cfg.name,
        board_id=cfg.board_id,
        sequence=st.sequence,
        board_time=board_time,
        stamp=stamp,
        rotor_angle=theta_r,
        rotor_velocity=rotor_velocity,
        spring_deflection=theta_e,
        joint_angle=theta_j,
        joint_velocity=velocity,
        spring_torque=tau_e,
        joint_torque=act.G_je * tau_e,
        motor_current=st.motor_current,
        bus_voltage=st.bus_voltage,
        applied_duty=st.applied_duty,
        applied_voltage=st.applied_duty * st.bus_voltage,
        mode=st.mode,
        armed=st.armed,
        calibrated=cal is not None,
        fault_flags=st.fault_flags,
        received=received,
    )
    return sample, rotor_raw, hypo_raw
