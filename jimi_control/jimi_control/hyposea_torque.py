"""HypoSEA torque controller (thesis 4.5, eq 4.25-4.29) as a pure core.

From a desired joint torque tau_jd [N m] and the measured/estimated actuator state to a motor
voltage or PWM duty:

    theta_ed = tau_ee^-1(tau_jd / G_je)                         inverse of (4.4), SpringTable
    theta_rd = G_er (G_je theta_j + theta_ed)                   (4.25)
    tau_md   = K_P (theta_ed - theta_e) + K_D (thetadot_ed - thetadot_e)
               + tau_jd / (G_je G_er)                            (4.26)
               (derivative 'measurement': K_D (0 - thetadot_e), no setpoint kick)
    i_md     = tau_md / K_T, |i_md| <= i_max                     (4.27)
    v_md     = R_m i_md + L_m di_md/dt + K_T thetadot_r
               + K_i (i_md - i_m)                                (4.28)
    duty     = v_md / v_bus, |duty| <= duty_max                  (4.29)

Sign conventions are the suite's (jimi_description.hyposea: theta_j = (theta_r / G_er -
theta_e) / G_je, the spring torque pushes the joint positive for theta_e > 0). The printed
(4.25) has a leading minus and (4.26) a minus on the damping term: with these conventions they
would drive the deflection away from its target; (4.28) prints K_T theta_r where the back-EMF is
K_T thetadot_r. The PD acts on the elastic deflection (what makes the torque); its gains are in
rotor torque per elastic radian. L_m di/dt uses the derivative of the desired current (the
measured one is too noisy to differentiate), low-passed with `rate_filter`; K_i is an optional
current-error term.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from jimi_control.errors import ControlParameterError
from jimi_description.hyposea import SpringTable
from jimi_description.params import HypoSeaParams

MODE_DISABLED, MODE_DUTY, MODE_VOLTAGE, MODE_JOINT_TORQUE = 0, 1, 2, 4  # ActuatorCommand MODE_*
MAX_SAMPLE_GAP = 5e-3  # L_m di/dt restarts after a longer gap between samples [s]
RATE_AVERAGING = 0.02  # time constant of the handled-sample rate estimate [s]


@dataclass(frozen=True)
class TorqueGains:
    """Gains and limits of one torque loop."""

    K_P: float = 20.0  # rotor torque per elastic deflection error [N m/rad]
    K_D: float = 0.3  # rotor torque per elastic rate error [N m s/rad]
    K_i: float = 0.0  # voltage per current error [V/A]
    max_current: float = 0.0  # |i_md| [A]; 0 = the actuator's max_current
    max_duty: float = 0.95  # |duty| limit [-]
    output: str = 'voltage'  # 'voltage', 'duty', or 'joint_torque' (the board's own loop)
    # K_D on d/dt(theta_ed - theta_e) ('error', 4.26: a setpoint that moves every sample) or
    # on -d/dt theta_e alone ('measurement': a setpoint that steps, slower than the samples)
    derivative: str = 'error'
    rate_filter: float = 2e-3  # time constant of the numerical derivatives [s]
    timeout: float = 0.02  # desired torque or measurement older than this -> disabled [s]
    # Samples handled less often than this (their stamps' mean interval, ~20 ms average) ->
    # disabled until they come at 4/3 of it again: a voltage loop run on a third of the
    # samples of a 1 kHz plant is a limit cycle at +-max voltage, not a torque source [Hz]
    min_rate: float = 500.0

    def __post_init__(self) -> None:
        """Validate; errors name the gain, the value and the range."""
        ranges = {
            'K_P': (0.0, 1000.0),
            'K_D': (0.0, 100.0),
            'K_i': (0.0, 1000.0),
            'max_current': (0.0, 500.0),
            'max_duty': (0.0, 1.0),
            'rate_filter': (0.0, 1.0),
            'timeout': (1e-4, 10.0),
            'min_rate': (0.0, 1e5),
        }
        for name, (lo, hi) in ranges.items():
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and lo <= value <= hi):
                raise ControlParameterError(
                    f'{name} = {value!r} is outside the allowed range [{lo}, {hi}]'
                ) from None
        if self.derivative not in ('error', 'measurement'):
            raise ControlParameterError(
                f'derivative = {self.derivative!r}; allowed: error, measurement'
            ) from None
        if self.output not in ('voltage', 'duty', 'joint_torque'):
            raise ControlParameterError(
                f'output = {self.output!r}; allowed: voltage, duty, joint_torque'
            ) from None


@dataclass(frozen=True)
class ActuatorMeasurement:
    """What the loop needs of one actuator (ActuatorState, optionally refined by an estimate)."""

    stamp: float  # [s] node clock
    joint_angle: float  # theta_j [rad]
    spring_deflection: float  # theta_e [rad]
    rotor_velocity: float  # thetadot_r [rad/s]; NaN -> differentiated from the rotor angle
    rotor_angle: float  # theta_r [rad]
    motor_current: float  # i_m [A]
    bus_voltage: float  # v_B [V]
    deflection_rate: float = math.nan  # thetadot_e [rad/s] from an estimator; NaN -> numeric


@dataclass
class TorqueCommand:
    """One output of the loop (all intermediate quantities, for logging and tests)."""

    mode: int  # MODE_*
    setpoint: float  # [V] (MODE_VOLTAGE) or [-] (MODE_DUTY); 0 when disabled
    theta_ed: float = 0.0  # [rad]
    theta_rd: float = 0.0  # [rad]
    tau_md: float = 0.0  # [N m] rotor side
    i_md: float = 0.0  # [A]
    v_md: float = 0.0  # [V]
    duty: float = 0.0  # [-]
    limited: bool = False  # a current, voltage or duty limit clamped the command
    reason: str = ''  # why the output is disabled, if it is


class _RateFilter:
    """Backward difference with a first-order low-pass, robust to irregular sampling."""

    def __init__(self, tau: float):
        self.tau = tau
        self.t: float | None = None
        self.x = 0.0
        self.rate = 0.0

    def update(self, t: float, x: float) -> float:
        if self.t is None or t <= self.t:
            if self.t is None:
                self.t, self.x = t, x
            return self.rate
        dt = t - self.t
        raw = (x - self.x) / dt
        alpha = dt / (self.tau + dt)
        self.rate += alpha * (raw - self.rate)
        self.t, self.x = t, x
        return self.rate


class HypoSeaTorqueController:
    """The torque loop of one HypoSEA actuator."""

    def __init__(self, params: HypoSeaParams, gains: TorqueGains | None = None):
        """Tabulate the spring inverse once (thesis: a look-up table for speed)."""
        self.p = params
        self.gains = gains or TorqueGains()
        self.table = SpringTable(params)
        self._ed_rate = _RateFilter(self.gains.rate_filter)
        self._e_rate = _RateFilter(self.gains.rate_filter)
        self._r_rate = _RateFilter(self.gains.rate_filter)
        self._di_rate = _RateFilter(self.gains.rate_filter)  # d i_md / dt [A/s]
        self.rejected = 0  # measurements refused (non-finite, bad bus voltage)
        self.limited = 0  # commands clamped by a limit
        self.too_slow = 0  # samples answered with the safe output: handled too rarely
        self._last_stamp: float | None = None
        self._rate = 0.0  # estimated rate of the handled samples [Hz]
        self._slow = False

    @property
    def current_limit(self) -> float:
        """|i_md| limit [A]."""
        g = self.gains.max_current
        return min(g, self.p.max_current) if g > 0.0 else self.p.max_current

    @property
    def torque_range(self) -> tuple[float, float]:
        """Joint torques the spring can hold in its usable deflection [N m]."""
        return self.p.G_je * self.table.torque_min, self.p.G_je * self.table.torque_max

    def disabled(self, reason: str) -> TorqueCommand:
        """The safe output."""
        self._di_rate = _RateFilter(self.gains.rate_filter)
        return TorqueCommand(mode=MODE_DISABLED, setpoint=0.0, reason=reason)

    def _handled_too_rarely(self, stamp: float) -> bool:
        """Estimate the rate of the samples this loop answers; trip below min_rate.

        The estimate counts samples under an exponential window of RATE_AVERAGING (each adds
        1 / RATE_AVERAGING, decaying with the time between them): its mean is the sample
        rate. (A mean of the intervals weighted by their length would be biased towards the
        long ones: with 20 % of a 1 kHz stream lost, 1.5 ms instead of 1.25 ms, and tripping.)
        Back on above 4/3 of min_rate.
        """
        g, last = self.gains, self._last_stamp
        self._last_stamp = stamp
        if g.min_rate <= 0.0:
            return False
        if last is None or not 0.0 < stamp - last <= g.timeout:
            self._rate = 2.0 * g.min_rate  # a (re)start: judged on what comes next
            return self._slow
        self._rate = self._rate * math.exp(-(stamp - last) / RATE_AVERAGING) + 1.0 / RATE_AVERAGING
        if self._rate < g.min_rate:
            self._slow = True
        elif self._rate > 4.0 / 3.0 * g.min_rate:
            self._slow = False
        return self._slow

    def step(
        self, t: float, tau_jd: float, meas: ActuatorMeasurement, tau_stamp: float | None = None
    ) -> TorqueCommand:
        """One loop step at node time t [s] for the desired joint torque tau_jd [N m].

        `t` decides staleness (state or command older than the timeout: disabled); the
        derivatives use the measurement's stamp, the time the board sampled it.
        """
        p, g = self.p, self.gains
        values = (
            tau_jd,
            meas.joint_angle,
            meas.spring_deflection,
            meas.rotor_angle,
            meas.motor_current,
            meas.bus_voltage,
        )
        if not all(math.isfinite(v) for v in values):
            self.rejected += 1
            return self.disabled('non-finite torque command or measurement')
        if t - meas.stamp > g.timeout:
            return self.disabled(f'actuator state {t - meas.stamp:.4f} s old')
        if tau_stamp is not None and t - tau_stamp > g.timeout:
            return self.disabled(f'joint torque command {t - tau_stamp:.4f} s old')
        if meas.bus_voltage < 1.0:
            self.rejected += 1
            return self.disabled(f'bus voltage {meas.bus_voltage:.2f} V < 1 V')
        if g.output == 'joint_torque':  # pass-through to a board / simulator torque loop
            # The loop is closed on the board, at its own rate: a setpoint that comes less
            # often is late, not unstable, so min_rate does not apply here.
            lo, hi = self.torque_range
            clipped = min(max(tau_jd, lo), hi)
            if clipped != tau_jd:
                self.limited += 1
            return TorqueCommand(MODE_JOINT_TORQUE, clipped, limited=clipped != tau_jd)
        if self._handled_too_rarely(meas.stamp):
            self.too_slow += 1
            return self.disabled(
                f'actuator states handled at {self._rate:.0f} Hz < min_rate {g.min_rate:g} Hz'
            )
        theta_ed = float(self.table.deflection(tau_jd / p.G_je))
        theta_rd = p.G_er * (p.G_je * meas.joint_angle + theta_ed)  # (4.25)
        # Derivatives run on the sample's time, not on when this step runs: two samples taken
        # 1 ms apart but handled 50 us apart (a host that caught up) would make L_m di/dt
        # twenty times too large and the voltage bang between its limits.
        ts = meas.stamp
        # A setpoint held for several samples, then stepped (a controller slower than the
        # samples, or irregular: composed in real time it runs between the torque loops),
        # differenced per sample is a spike (0.06 rad in 1 ms: 60 rad/s) that K_D turns into a
        # saturated voltage: 'measurement' damps the deflection's own rate only.
        ed_rate = self._ed_rate.update(ts, theta_ed) if g.derivative == 'error' else 0.0
        if math.isfinite(meas.deflection_rate):
            e_rate = meas.deflection_rate
        else:
            e_rate = self._e_rate.update(ts, meas.spring_deflection)
        r_rate = meas.rotor_velocity
        if not math.isfinite(r_rate):
            r_rate = self._r_rate.update(ts, meas.rotor_angle)
        tau_md = (
            g.K_P * (theta_ed - meas.spring_deflection)
            + g.K_D * (ed_rate - e_rate)
            + tau_jd / (p.G_je * p.G_er)
        )  # (4.26)
        i_lim = self.current_limit
        i_md = tau_md / p.K_T  # (4.27)
        limited = abs(i_md) > i_lim
        i_md = max(min(i_md, i_lim), -i_lim)
        # L_m di/dt amplifies the desired current's sample-to-sample noise by L_m / dt (2.8 V
        # per A at 1 kHz): low-passed like the other derivatives, restarted after a gap
        last = self._di_rate.t
        if last is not None and not 0.0 < ts - last <= MAX_SAMPLE_GAP:
            self._di_rate = _RateFilter(g.rate_filter)
        di = self._di_rate.update(ts, i_md)
        v_md = (
            p.R_m * i_md + p.L_m * di + p.K_T * r_rate + g.K_i * (i_md - meas.motor_current)
        )  # (4.28)
        v_lim = min(p.max_voltage, meas.bus_voltage) * g.max_duty
        if abs(v_md) > v_lim:
            limited = True
            v_md = max(min(v_md, v_lim), -v_lim)
        duty = v_md / meas.bus_voltage  # (4.29)
        if limited:
            self.limited += 1
        mode = MODE_VOLTAGE if g.output == 'voltage' else MODE_DUTY
        return TorqueCommand(
            mode=mode,
            setpoint=v_md if mode == MODE_VOLTAGE else duty,
            theta_ed=theta_ed,
            theta_rd=theta_rd,
            tau_md=tau_md,
            i_md=i_md,
            v_md=v_md,
            duty=duty,
            limited=limited,
        )
