# Copyright 2026 xr_planner_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Dynamic feedback linearisation of the passive-link dynamics (paper Eq. 15-21).

The controller takes joint states of any robot of the seam
(:class:`~xr_planner_ros.core.model.ActiveChain`: the PPR robot or a URDF
chain) and commands one effort per active joint. The law below works in
the coordinates of the passive axis ``(x, y, theta)``: the measured joint
state is mapped to them (``robot.to_axis``), the law gives the axis
acceleration and, from the passive link's equation, ``theta''``; the
joint accelerations follow from ``q_a'' = J^-1 (p'' - Jdot q_a')`` and the
efforts from the chain's inverse dynamics (``robot.joint_accelerations``
and ``robot.active_efforts``). For the PPR robot every map is the
identity. Near a kinematic singularity (``|det J|`` below
``singularity_min``) the controller faults with zero effort instead of
inverting ``J``.

The compensator states ``(xi, eta)`` are integrated by the controller
(``xi' = eta``, ``eta' = sigma1``). With the flat outputs ``Y`` (CP
position) computed from the measured state and the compensator, the law

    v     = Y_d'''' + k3 e3 + k2 e2 + k1 e1 + k0 e0
    sigma = A^-1 (R(theta)^T v - b)

makes each CP coordinate a chain of four integrators, so the tracking error
obeys ``e'''' + k3 e''' + k2 e'' + k1 e' + k0 e = 0`` with the configured
poles. ``A`` is singular at ``rho = 0``: the division uses
``max(|rho|, rho_floor)``. After the reference ends the controller holds
the goal's active joint positions with a computed-torque PD law, the
passive joint free (the law above needs ``rho != 0``, which rest does not
allow).

Two additions make the sampled loop robust near the singularity, where a
force error of a fraction of a newton moves the CP acceleration by more
than ``|rho|``:

- *Zero-order-hold compensation*: the force held over ``[t, t + dt)`` is
  the interval average (Simpson) of the continuous-time law along the
  nominal closed loop, predicted with one RK4 step, and the compensator is
  advanced along the same prediction.
- *Disturbance observer*: between two consecutive measurements the plant
  held a known effort (it reports it as ``effort``). The nominal model
  predicts the active joint rates under that effort (joint space, RK4);
  the shortfall of the measured ones, times the reduced inertia ``B_a``
  (paper Eq. 8: effort per unit active joint acceleration with the passive
  joint free) over the interval, estimates the effort per active joint the
  model misses (mismatch); it is low-pass filtered (``disturbance_gain``)
  and added to the command. It needs no assumption on actuation latency.
- *Delay compensation*: a measurement older than the instant the new effort
  acts (the control instant plus the expected latency) is carried forward
  to it with the nominal model (joint space), under the efforts that were
  in effect meanwhile: each command from its own effect time, so a
  measurement older than one period is predicted through every command
  sent since.
- *Irregular periods*: the compensator ``(xi, eta)`` is advanced by one
  period at each step; a step that comes late (a timer delayed by a busy
  machine) or early first carries it over the difference with its own
  dynamics, so it stays on the time of the plant it drives.

Faults and recovery (:class:`Mode`): stale measurements or a diverged law
put the controller in ``FAULT`` (zero force). When fresh measurements
return it is ``RECOVERING``: it holds the position it finds with a PD law
on the active joints, its effort ramped up from zero, and reports
``READY`` once the robot has been at rest for a while; a new reference is
then accepted. The recovery hold is a spring-damper on the joints, with no
cancellation of the passive link's reaction, so the damper takes energy
from a link that still turns (the computed-torque hold after a motion
takes none, with ``g0 = 0``). It does so only slowly, at fourth order in
the link's rate: a link found turning is not brought to rest, and the
controller then stays ``RECOVERING``; it takes a plan from the held robot
(:func:`~xr_planner_ros.core.replanning.held_start`) that starts where the
robot is.
"""

import collections
from dataclasses import dataclass
import enum
import math

import numpy as np

from .actuation import EffortSchedule, PREDICTION_MAX_S, PreviewPoint, SCHEDULE_SIZE
from .integrate import rk4_step, simpson_average
from .parameter_table import CONTROLLER_PARAMS, TableFields
from .reference import (decoupling_terms, flat_from_compensated_state, flat_reference,
                        passive_acceleration, rotation)

# The observer trusts measurement intervals up to this long [s].
OBSERVER_MAX_INTERVAL_S = 0.05
# Sent commands the latency estimator keeps before forgetting stale ones.
MAX_PENDING_COMMANDS = 256
# Latency samples the estimate is the median of.
LATENCY_WINDOW = 64
# Largest difference, per component, of a spliced reference's start from the
# running reference at the switch instant (x, y, theta, xi and their rates).
SPLICE_TOLERANCE = 1e-6
# A step later or earlier than the previous one planned by more than this carries
# the compensator over the difference [s] (below it the schedules agree).
COMPENSATOR_TIME_TOL = 1e-9
# A step whose effort acts this close before its reference's end holds instead,
# and a preview point this close before the end gives way to the end's [s]
# (timed commands carry whole nanoseconds).
END_TIME_TOL = 1e-6


class Mode(enum.Enum):
    """
    Controller modes, as reported on ``/diagnostics``.

    ``IDLE -> TRACKING`` (:meth:`DFLController.start`) ``-> HOLDING`` (at the
    reference's end); any driving mode ``-> FAULT`` (stale states, a
    diverged law) ``-> RECOVERING`` (fresh states) ``-> READY`` (at rest);
    every mode but ``TRACKING`` and ``FAULT`` takes a new reference that
    starts where the robot is (``RECOVERING``: a plan from the held robot,
    whose link may still turn).
    """

    IDLE = 'idle'
    TRACKING = 'tracking'
    HOLDING = 'holding'
    FAULT = 'fault'
    RECOVERING = 'recovering'
    READY = 'ready'


# Modes in which the controller drives the robot: stale states are a fault.
DRIVING_MODES = frozenset({Mode.TRACKING, Mode.HOLDING, Mode.RECOVERING, Mode.READY})
# Modes a reference can be spliced into or adopted in: a motion or its hold.
SPLICE_MODES = frozenset({Mode.TRACKING, Mode.HOLDING})


def stale_reason(sim_age_s, wall_age_s, sim_timeout_s, wall_timeout_s):
    """
    Say why the latest joint_states are stale, or return ``''``.

    Parameters
    ----------
    sim_age_s : float
        Age of the latest state on the node's clock (simulated in lockstep).
    wall_age_s : float
        Time since it arrived on the steady (wall) clock; it runs on when
        simulated time stops.
    sim_timeout_s, wall_timeout_s : float
        The limits.

    Returns
    -------
    str
        The reason, with the age; empty when the state is fresh.

    """
    if sim_age_s > sim_timeout_s:
        return f'joint_states are stale ({sim_age_s:.3f} s old, limit {sim_timeout_s:g} s)'
    if wall_age_s > wall_timeout_s:
        return (f'no joint_states for {wall_age_s:.3f} s of wall-clock time (limit '
                f'{wall_timeout_s:g} s): the plant has stopped')
    return ''


@dataclass(frozen=True)
class ControllerSettings(TableFields):
    """
    Gains and guards of the controller.

    Attributes
    ----------
    poles : tuple of float
        Four closed-loop poles of the CP error dynamics [1/s], all negative.
    hold_kp, hold_kd : float
        PD gains of the hold after the motion [1/s^2], [1/s].
    rho_floor : float
        Smallest ``|rho|`` the law divides by [m/s^2].
    force_limit : float
        Saturation of each effort [N or N m]; 0 disables it.
    zoh_compensation : bool
        Hold the interval-average force of the predicted closed loop.
    disturbance_gain : float
        Gain of the disturbance observer in [0, 1]; 0 disables it.
    pole_time_product : float
        Short motions get faster poles: all poles are scaled so that the
        slowest times the motion time ``T`` is at least this (0: never).
        The tracking error then decays within the motion, so the link
        reaches the hold at rest.
    recovery_ramp_s : float
        Time over which the recovery hold's effort rises from zero [s].
    rest_velocity_tol : float
        Largest ``|joint velocity|`` that counts as at rest [m/s, rad/s].
    rest_time_s : float
        Time the robot must stay at rest before the controller is ready [s].
    singularity_min : float
        Smallest ``|det J|`` of the passive axis' Jacobian at which the
        controller tracks [m^2 for two revolute joints, m for one, 1 for
        none]; below it the controller faults (zero effort).

    """

    PREFIX = 'controller.'
    SPECS = CONTROLLER_PARAMS

    poles: tuple
    hold_kp: float
    hold_kd: float
    rho_floor: float
    force_limit: float
    zoh_compensation: bool
    disturbance_gain: float
    pole_time_product: float
    recovery_ramp_s: float
    rest_velocity_tol: float
    rest_time_s: float
    singularity_min: float

    def __post_init__(self):
        """Reject poles that are not stable or not four, and bad guards."""
        object.__setattr__(self, 'poles', tuple(self.poles))
        if len(self.poles) != 4 or any(not np.isfinite(p) or p >= 0.0 for p in self.poles):
            raise ValueError(f'controller poles must be four negative numbers, got {self.poles}')
        if self.rho_floor <= 0.0:
            raise ValueError('controller rho_floor must be positive')
        if self.hold_kp <= 0.0 or self.hold_kd <= 0.0:
            raise ValueError('controller hold gains must be positive')
        if not 0.0 <= self.disturbance_gain <= 1.0:
            raise ValueError('controller disturbance_gain must be in [0, 1]')
        if not (np.isfinite(self.pole_time_product) and self.pole_time_product >= 0.0):
            raise ValueError('controller pole_time_product must be >= 0')
        for name in ('recovery_ramp_s', 'rest_velocity_tol', 'rest_time_s', 'singularity_min'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f'controller {name} must be >= 0, got {value}')

    @property
    def gains(self):
        """``(k0, k1, k2, k3)`` of ``s^4 + k3 s^3 + k2 s^2 + k1 s + k0``."""
        return _characteristic_gains(self.poles)

    def poles_for(self, duration):
        """Return the poles used for a motion of ``duration`` seconds."""
        slowest = min(abs(p) for p in self.poles)
        scale = max(1.0, self.pole_time_product / (slowest * duration)) if duration > 0 else 1.0
        return tuple(scale * p for p in self.poles)

    def gains_for(self, duration):
        """Return the gains of :meth:`poles_for`."""
        return _characteristic_gains(self.poles_for(duration))


def _characteristic_gains(poles):
    """``(k0, k1, k2, k3)`` of the monic polynomial with the given roots."""
    coeffs = np.real(np.poly(poles))
    return coeffs[:0:-1]


@dataclass(frozen=True)
class ControlOutput:
    """
    One control step.

    Attributes
    ----------
    forces : numpy.ndarray
        Commanded effort per active joint (``robot.active_joint_names``
        order) [N or N m].
    mode : Mode
        Mode during the step.
    rho : float
        Regularity index of the compensator ``xi + g0 sin(theta)`` [m/s^2].
    position_error_m, angle_error_rad : float
        Tracking error of the passive axis ``(x, y)`` and of ``theta``
        against the reference.
    rho_limited : bool
        Whether ``|rho|`` was below the floor (the division was guarded).
    saturated : bool
        Whether a force hit the saturation.
    det : float
        ``det J`` at the measured state while tracking (NaN otherwise).
    preview : tuple of PreviewPoint
        While tracking, with ``preview_steps``: the efforts expected for the
        periods after this one (the law's trend over this period carried
        on), for a plant to apply if the next command comes late. A motion
        that ends within them ends the preview with the hold's effort at the
        goal, from the reference's last instant: a plan that ends with an
        acceleration (fast mode) stops exactly there.

    """

    forces: np.ndarray
    mode: Mode
    rho: float
    position_error_m: float
    angle_error_rad: float
    rho_limited: bool = False
    saturated: bool = False
    det: float = float('nan')
    preview: tuple = ()


class LatencyEstimator:
    """
    Estimate the delay between sending a command and the plant applying it.

    The plant reports, with each measurement, the effort it held since the
    previous measurement. The first measurement that reports a sent effort
    shows that it arrived at the previous measurement's time stamp: one
    sample. The estimate is the median of the recent samples, so that the
    long ones a stall gives do not move it (the loop is sensitive to a
    wrong latency: a command predicted to act a few milliseconds off its
    real instant makes a fast motion miss its reference).

    Parameters
    ----------
    window : int
        Samples the median is taken over.
    max_latency : float
        Samples above this are ignored [s].

    """

    def __init__(self, window=LATENCY_WINDOW, max_latency=0.05):
        self.max_latency = max_latency
        self.estimate = 0.0
        self._recent = collections.deque(maxlen=window)
        self._sent = {}
        self._previous_stamp = None

    @property
    def samples(self):
        """Return the number of samples the estimate is taken over."""
        return len(self._recent)

    def sent(self, t, forces):
        """Record a command sent at time ``t``; forget those too old to be echoed."""
        self._sent[tuple(float(f) for f in forces)] = t
        if len(self._sent) > MAX_PENDING_COMMANDS:
            self._sent = {k: v for k, v in self._sent.items() if t - v <= self.max_latency}

    def measured(self, stamp, applied):
        """Process a measurement taken at ``stamp`` reporting ``applied``."""
        sent_t = self._sent.pop(tuple(float(f) for f in applied), None)
        if sent_t is not None and self._previous_stamp is not None:
            sample = self._previous_stamp - sent_t
            if 0.0 <= sample <= self.max_latency:
                self._recent.append(sample)
                self.estimate = float(np.median(self._recent))
            self._sent = {k: v for k, v in self._sent.items() if v > sent_t}
        self._previous_stamp = stamp


@dataclass(frozen=True)
class Compensator:
    """
    The controller's compensator state (paper Eq. 16).

    Attributes
    ----------
    xi : float
        CP acceleration along the link [m/s^2].
    eta : float
        Its rate ``xi'`` [m/s^3].

    """

    xi: float
    eta: float

    def carried(self, dt_s):
        """Return the compensator ``dt_s`` later, to first order (``xi' = eta``)."""
        return Compensator(xi=self.xi + self.eta * dt_s, eta=self.eta)


@dataclass(frozen=True)
class _Splice:
    """A reference waiting for its switch instant (controller time)."""

    switch_t: float
    reference: object


@dataclass(frozen=True)
class _LawOutput:
    """Continuous-time law at one extended state."""

    derivative: np.ndarray
    forces: np.ndarray
    rho: float
    rho_limited: bool
    axis: np.ndarray
    det: float


class SingularityError(ArithmeticError):
    """The passive axis' Jacobian is (nearly) singular: ``J^-1`` is not taken."""

    def __init__(self, det, limit):
        super().__init__(f'kinematic singularity: |det J| = {abs(det):.3g} is below '
                         f'controller.singularity_min = {limit:g} (the active joints cannot '
                         'move the passive axis in every direction)')
        self.det = det


class DFLController:
    """
    Dynamic feedback linearisation controller with hold and fault modes.

    States are joint positions and rates in ``robot.joint_names`` order
    (passive joint last); efforts are one per active joint.

    Parameters
    ----------
    robot : PPRRobot or ChainRobot
        The controller's model of the robot (see
        :class:`~xr_planner_ros.core.model.ActiveChain`).
    settings : ControllerSettings
        Gains and guards.

    """

    def __init__(self, robot, settings):
        self.robot = robot
        self.link = robot.link
        self.active_count = robot.active_count
        self.settings = settings
        self.gains = settings.gains
        self.reference = None
        self.mode = Mode.IDLE
        self.xi = 0.0
        self.eta = 0.0
        self.correction = np.zeros(self.active_count)
        self.fault_reason = ''
        self.faults = 0
        self.hold_point = None
        self.goal_joints = None
        self._previous = None
        self._applied = np.zeros(self.active_count)
        self._recovery_start = None
        self._rest_since = None
        self._suspended = None
        self._time_offset = 0.0
        self._splices = []
        self._history = EffortSchedule(self.active_count, size=SCHEDULE_SIZE)
        self._compensator_t = None
        self._compensator_rate = 0.0

    @property
    def poles(self):
        """Poles in use: the configured ones, sped up for a short reference."""
        if self.reference is None:
            return self.settings.poles
        return self.settings.poles_for(self.reference.duration)

    def update_settings(self, settings):
        """Take new settings; the gains follow, for the reference being tracked."""
        self.settings = settings
        self.gains = (settings.gains_for(self.reference.duration) if self.reference is not None
                      else settings.gains)

    def start(self, reference):
        """
        Begin tracking a :class:`SampledReference` (time 0 is its start).

        The reference is in passive-axis coordinates ``(x, y, theta, xi)``;
        the hold after it aims at the joint positions of its final pose.
        Time 0 of :meth:`step` is the reference's start: the compensator
        starts there with the reference's ``(xi, eta)``, and the first step
        (which may come a little later, or earlier by up to its latency)
        carries it to the instant its effort acts.
        """
        first = reference.at(0.0)
        self.reference = reference
        self.gains = self.settings.gains_for(reference.duration)
        self.xi, self.eta = float(first.value[3]), float(first.rate[3])
        self.goal_joints = np.asarray(self.robot.joint_positions(
            reference.at(reference.duration).value[:3]), dtype=float)
        self.correction = np.zeros(self.active_count)
        self._previous = None
        self._suspended = None
        self._time_offset = 0.0
        self._splices = []
        self._compensator_t = 0.0
        self._compensator_rate = float(first.accel[3])
        # The caller's time starts again: what acted before holds until the first command.
        self._history = EffortSchedule(self.active_count, size=SCHEDULE_SIZE)
        self._history.add(-math.inf, self._applied)
        self.mode = Mode.TRACKING

    @property
    def reference_offset(self):
        """Return the time of the running reference's ``t = 0`` on :meth:`step`'s scale [s]."""
        return self._time_offset

    @property
    def compensator(self):
        """Return the compensator state ``(xi, eta)`` at the latest step."""
        return Compensator(xi=float(self.xi), eta=float(self.eta))

    def splice_refusal(self, reference, switch_t, now_t, tolerance=SPLICE_TOLERANCE):
        """
        Say why ``reference`` cannot be spliced in at ``switch_t``, or return ``''``.

        Parameters
        ----------
        reference : SampledReference
            The new reference; its ``t = 0`` is the switch instant.
        switch_t : float
            The switch instant, on the time scale of :meth:`step` [s].
        now_t : float
            The current time on that scale; the switch must be later.
        tolerance : float
            Largest difference of any of ``x, y, theta, xi`` and their rates
            between the new start and the reference that runs at the switch.

        """
        if self.mode not in SPLICE_MODES:
            return (f'the controller is {self.mode.value}: there is no motion to splice into '
                    '(a reference from rest starts on its own)')
        if not switch_t > now_t:
            return (f'its switch instant is {now_t - switch_t:.3f} s in the past: the plan '
                    'came too late')
        running, offset = self._reference_running_at(switch_t)
        old, new = running.at(switch_t - offset), reference.at(0.0)
        gap = float(max(np.max(np.abs(new.value - old.value)),
                        np.max(np.abs(new.rate - old.rate))))
        if not gap <= tolerance:
            return (f'its start is {gap:.3g} away from the running reference at the switch '
                    f'instant (tolerance {tolerance:g}): the switch would jump')
        return ''

    def splice(self, reference, switch_t, now_t, tolerance=SPLICE_TOLERANCE):
        """
        Switch to ``reference`` at ``switch_t`` with no jump; raise ``ValueError`` if refused.

        The switch happens in the first :meth:`step` at or after ``switch_t``;
        the compensator, the observer and the time scale of :meth:`step` go
        on. A splice replaces those waiting with a later switch instant.
        """
        refusal = self.splice_refusal(reference, switch_t, now_t, tolerance)
        if refusal:
            raise ValueError(refusal)
        self._splices = [s for s in self._splices if s.switch_t < switch_t] + \
            [_Splice(switch_t=float(switch_t), reference=reference)]

    def adopt(self, reference, start_t):
        """
        Track ``reference`` from now on, its ``t = 0`` at ``start_t`` (a re-plan).

        For a plan from the measured state: ``start_t`` (on the time scale of
        :meth:`step`, usually in the past: the measurement the plan started
        from) places the reference so that its start meets the state the
        robot had then. The compensator goes on; the error dynamics absorb
        what the robot moved while the plan was made.

        Raises
        ------
        ValueError
            If there is no motion or hold to replace.

        """
        if self.mode not in SPLICE_MODES:
            raise ValueError(f'the controller is {self.mode.value}: a re-plan needs a motion '
                             'or its hold to replace')
        self._splices = []
        self._switch(reference, float(start_t))

    def motion_ended_by(self, t):
        """Return whether the motion, with the splices waiting, has ended by time ``t``."""
        if self.reference is None:
            return True
        running, offset = self._reference_running_at(t)
        return t - offset >= running.duration

    def _reference_running_at(self, t):
        """Return the reference (with its time offset) that runs at time ``t``."""
        running, offset = self.reference, self._time_offset
        for waiting in self._splices:
            if waiting.switch_t <= t:
                running, offset = waiting.reference, waiting.switch_t
        return running, offset

    def _switch(self, reference, offset):
        """Make ``reference`` the running one, its ``t = 0`` at ``offset``."""
        self.reference = reference
        self._time_offset = offset
        self.gains = self.settings.gains_for(reference.duration)
        self.goal_joints = np.asarray(self.robot.joint_positions(
            reference.at(reference.duration).value[:3]), dtype=float)
        self.mode = Mode.TRACKING

    def _reference_time(self, t, measured_t, acting):
        """
        Make due splices; return ``t`` and ``measured_t`` on the running reference.

        A splice is due when the step's effort acts at or after its switch instant.
        """
        while self._splices and self._splices[0].switch_t <= acting and \
                self.mode in SPLICE_MODES:
            due = self._splices.pop(0)
            self._switch(due.reference, due.switch_t)
        offset = self._time_offset
        return t - offset, None if measured_t is None else measured_t - offset

    def start_refusal(self, start_t=None):
        """
        Say why a new reference cannot start now, or return ``''``.

        Parameters
        ----------
        start_t : float, optional
            Its start on the time scale of :meth:`step`: a motion that has
            ended by then (its last steps still to come) is no refusal.

        """
        if self.mode is Mode.TRACKING and (start_t is None or not self.motion_ended_by(start_t)):
            return 'a motion is in progress: a new reference would make the robot jump'
        if self.mode is Mode.FAULT:
            return f'the controller is in fault ({self.fault_reason})'
        return ''

    def fault(self, reason='fault', resumable=False):
        """
        Enter fault: zero force until fresh states return or a new reference starts.

        A ``resumable`` fault (states that stopped) keeps the mode and state
        it interrupted for :meth:`states_returned`; others (a diverged law)
        always end in recovery.
        """
        if self.mode is not Mode.FAULT:
            self._suspended = (self.mode, self._previous, self._applied) if resumable \
                else None
        if not (math.isfinite(self.xi) and math.isfinite(self.eta)):
            # A diverged law leaves no compensator state to continue from; the
            # next motion sets it, and who reads it (the planner) needs numbers.
            self.xi, self.eta = 0.0, 0.0
        self.mode = Mode.FAULT
        self.fault_reason = reason
        self.faults += 1
        self._previous = None
        self._applied = np.zeros(self.active_count)

    def states_stale(self, reason):
        """Stale measurements: fault if driving the robot; return whether it faulted."""
        if self.mode not in DRIVING_MODES:
            return False
        self.fault(reason, resumable=True)
        return True

    def states_returned(self, continuous=False):
        """
        Fresh measurements after a fault: recover (or resume); return whether it left fault.

        Parameters
        ----------
        continuous : bool
            The measurement continues the last one with no time lost: a
            lockstep plant that was only paused (its simulated time stopped
            with it, so the robot did not move). The controller then resumes
            the mode it had, with its state, as if there had been no fault.
            Otherwise it recovers: the next :meth:`step` takes the measured
            position as the hold point and the start of the effort ramp.

        """
        if self.mode is not Mode.FAULT:
            return False
        if continuous and self._suspended is not None:
            self.mode, self._previous, self._applied = self._suspended
            self._suspended = None
            return True
        self._suspended = None
        self.mode = Mode.RECOVERING
        self.hold_point = None
        self._recovery_start = None
        self._rest_since = None
        return True

    def observe(self, measured_t, q, qd, applied=None, max_interval=OBSERVER_MAX_INTERVAL_S):
        """
        Update the disturbance observer with one measurement.

        Parameters
        ----------
        measured_t : float
            Time of the measurement, on the scale of :meth:`step`'s ``t``.
        q, qd : numpy.ndarray
            Measured joint positions and rates (``robot.joint_names`` order).
        applied : numpy.ndarray, optional
            Efforts the plant held since the previous measurement (its
            reported effort). Without it (timed actuation: several efforts
            may have acted in between), the efforts sent, each from its
            effect time.
        max_interval : float
            Longest interval from the previous measurement the estimate uses
            [s]: over a longer one (a measurement dropped in between) the
            reported effort need not be the only one that acted.

        Notes
        -----
        The estimate is in joint space: the nominal model predicts the
        active joint rates from the previous measurement under the held
        effort; the shortfall of the measured rates, times the reduced
        inertia ``B_a(q)`` (effort per unit active joint acceleration with
        the passive joint free) over the interval, is the effort per active
        joint the model misses.

        """
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        previous, self._previous = self._previous, (float(measured_t), q, qd)
        gain = self.settings.disturbance_gain
        if self.mode is not Mode.TRACKING or gain == 0.0 or previous is None:
            return
        interval = measured_t - previous[0]
        if not 0.0 < interval <= min(max_interval, OBSERVER_MAX_INTERVAL_S):
            return
        n = self.active_count
        if applied is None:
            _, predicted_rate = self._predict_through(previous[1], previous[2], previous[0],
                                                      float(measured_t))
        else:
            _, predicted_rate = self._predict(previous[1], previous[2],
                                              np.asarray(applied, float)[:n], interval)
        shortfall = predicted_rate[:n] - qd[:n]
        estimate = self.robot.reduced_inertia(q, qd) @ shortfall / interval
        if np.all(np.isfinite(estimate)):
            self.correction = (1.0 - gain) * self.correction + gain * estimate

    def step(self, t, q, qd, dt, measured_t=None, latency=0.0, preview_steps=0):
        """
        Compute the forces for ``[t, t + dt)`` and advance the compensator.

        Parameters
        ----------
        t : float
            Time since :meth:`start` [s] (a splice or a re-plan keeps this
            scale: the controller counts its reference's time itself).
        q, qd : numpy.ndarray
            Measured joint positions and rates (``robot.joint_names`` order;
            ``(x, y, theta)`` for the PPR robot).
        dt : float
            Control period [s], positive.
        measured_t : float, optional
            Time of the measurement on the same scale as ``t`` (default
            ``t``); an older measurement is carried forward with the nominal
            model under the force being applied.
        latency : float
            Expected delay until the new force acts [s]: the law is
            evaluated at ``t + latency``, where the force will take effect.
        preview_steps : int
            Periods of :attr:`ControlOutput.preview` while tracking.

        Returns
        -------
        ControlOutput
            Efforts and status. Near a kinematic singularity the controller
            faults (:attr:`fault_reason` says why) and the efforts are zero.

        """
        if not dt > 0.0:
            raise ValueError(f'control period must be positive, got {dt}')
        lead = max(float(latency), 0.0)
        measured = float(t) if measured_t is None else float(measured_t)
        output = self._step(t, q, qd, dt, measured_t, lead, measured, preview_steps)
        effect = float(t) + lead
        self._history.add(effect, output.forces)
        for point in output.preview:
            self._history.add(effect + point.offset_s, point.efforts)
        return output

    def _step(self, t, q, qd, dt, measured_t, lead, measured, preview_steps):
        """:meth:`step` after its checks; ``measured`` is the measurement time on its scale."""
        acting = float(t) + lead
        t, measured_t = self._reference_time(t, measured_t, acting)
        if self.mode in (Mode.RECOVERING, Mode.READY):
            output = self._recover(float(t), np.asarray(q, float), np.asarray(qd, float))
            self._applied = output.forces
            return output
        if self.mode in (Mode.IDLE, Mode.FAULT) or self.reference is None:
            return self._idle_output()
        if t + lead >= self.reference.duration - (END_TIME_TOL if lead > 0.0 else 0.0):
            self.mode = Mode.HOLDING
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        if 0.0 < acting - measured <= PREDICTION_MAX_S:
            q, qd = self._predict_through(q, qd, measured, acting)
        if self.mode is Mode.HOLDING:
            output = self._hold(q, qd)
            self._compensator_t = None
        else:
            self._catch_up_compensator(acting)
            interval = self._interval(t + lead, dt, preview_steps)
            try:
                output = self._track(t + lead, q, qd, dt, interval, preview_steps)
            except SingularityError as error:
                self.fault(str(error))
                return self._idle_output()
            self._compensator_t = acting + interval
        self._applied = output.forces
        return output

    def _idle_output(self):
        """Zero effort, no law: idle or in fault."""
        nan = float('nan')
        return ControlOutput(forces=np.zeros(self.active_count), mode=self.mode, rho=nan,
                             position_error_m=nan, angle_error_rad=nan)

    def _ends_within_preview(self, t, dt, preview_steps):
        """Whether the reference ends before the last preview point of a step at ``t``."""
        return preview_steps > 0 and not self._splices and \
            self.reference.duration - t < (preview_steps + 1) * dt

    def _interval(self, t, dt, preview_steps):
        """
        Length of the interval a tracking step at ``t`` averages over [s].

        A period, or less when the motion ends within the preview: the
        step's effort acts until the end, the hold's from then on.
        """
        if self._ends_within_preview(t, dt, preview_steps):
            return min(dt, self.reference.duration - t)
        return dt

    def _track(self, t, q, qd, dt, interval, preview_steps=0):
        """
        One sampled step of the linearising law, with ZOH and mismatch compensation.

        The preview carries the law's change over the period (its effort at
        the end of the interval less that at the start) on, period by period,
        up to the end of the motion. ``interval`` is :meth:`_interval`'s.
        """
        state = np.concatenate([q, qd, [self.xi, self.eta]])
        first = self._law(t, state)
        if self.settings.zoh_compensation:
            forces, predicted, last = self._interval_average(t, state, first, interval)
        else:
            forces, last = first.forces, first
            predicted = state + interval * first.derivative
            predicted[6] = self.xi + self.eta * interval + \
                0.5 * first.derivative[7] * interval * interval
        self._compensator_rate = float(last.derivative[7])
        self.xi, self.eta = float(predicted[6]), float(predicted[7])
        preview = self._preview(t, dt, preview_steps, forces, last.forces - first.forces)
        forces, saturated = self._saturate(forces + self.correction)
        desired = self.reference.at(t).value
        axis = first.axis
        return ControlOutput(
            forces=forces, mode=Mode.TRACKING, rho=first.rho,
            position_error_m=float(np.hypot(*(desired[:2] - axis[:2]))),
            angle_error_rad=float(desired[2] - axis[2]), rho_limited=first.rho_limited,
            saturated=saturated, det=first.det, preview=preview)

    def _preview(self, t, dt, preview_steps, forces, trend):
        """
        Preview points of a tracking step at ``t``: the trend, then the end of the motion.

        Within the motion, point ``k`` is ``k`` periods on; a motion that
        ends within the preview ends it with the hold's effort at the goal.
        """
        remaining = self.reference.duration - t
        ends = self._ends_within_preview(t, dt, preview_steps)
        points = [PreviewPoint(offset_s=k * dt,
                               efforts=self._saturate(forces + self.correction + k * trend)[0])
                  for k in range(1, preview_steps + 1)
                  if not ends or k * dt < remaining - END_TIME_TOL]
        if ends:
            points.append(PreviewPoint(offset_s=remaining, efforts=self._end_efforts()))
        return tuple(points)

    def _end_efforts(self):
        """Return the hold's effort at the goal, at rest: what acts from the motion's end."""
        return self._hold(self.goal_joints, np.zeros_like(self.goal_joints)).forces

    def _interval_average(self, t, state, first, dt):
        """Simpson average of the law's effort along an RK4 prediction; its end stage."""
        step = rk4_step(self._law, state, dt, t=t, first=first,
                        derivative=_law_derivative)
        return simpson_average([k.forces for k in step.stages]), step.state, step.stages[-1]

    def _predict_through(self, q, qd, start, end):
        """
        Nominal joint state at ``end`` from one measured at ``start``, under the sent efforts.

        Each remembered command acts from its effect time; before the first
        one, nothing was commanded (zero effort).
        """
        for segment in self._history.segments(start, end):
            q, qd = self._predict(q, qd, segment.efforts, segment.duration)
        return q, qd

    def _catch_up_compensator(self, t):
        """Carry the compensator from the time it was advanced to, to ``t`` (a late step)."""
        if self._compensator_t is None:
            return
        gap = t - self._compensator_t
        if COMPENSATOR_TIME_TOL < abs(gap) <= PREDICTION_MAX_S:
            rate = self._compensator_rate
            self.xi += self.eta * gap + 0.5 * rate * gap * gap
            self.eta += rate * gap

    def _predict(self, q, qd, force, lag):
        """Nominal joint state ``lag`` seconds later under a constant effort (one RK4 step)."""
        n = len(q)

        def rate(_, x):
            return np.concatenate([x[n:], self.robot.forward_dynamics(x[:n], x[n:], force)])

        state = rk4_step(rate, np.concatenate([q, qd]), lag).state
        return state[:n], state[n:]

    def _law(self, t, state):
        """
        Continuous-time closed loop (nominal model) at an extended joint state.

        ``state`` is ``(q, q', xi, eta)`` with joint positions and rates;
        the law works on their passive-axis state and returns joint rates.

        Raises
        ------
        SingularityError
            When ``|det J|`` is below ``singularity_min``.

        """
        q_joint, qd_joint, xi, eta = state[:3], state[3:6], state[6], state[7]
        axis = self.robot.to_axis(q_joint, qd_joint)
        det = float(axis.det)
        if not abs(det) >= self.settings.singularity_min:
            raise SingularityError(det, self.settings.singularity_min)
        q, qd = axis.q, axis.qd
        desired = self.reference.at(t)
        flat_d = flat_reference(self.link, desired)
        error = flat_d[:4] - flat_from_compensated_state(self.link, q, qd, xi, eta)
        k0, k1, k2, k3 = self.gains
        v = flat_d[4] + k3 * error[3] + k2 * error[2] + k1 * error[1] + k0 * error[0]
        theta, theta_d = q[2], qd[2]
        A, b = decoupling_terms(self.link, theta, theta_d, xi, eta)
        rho = -A[1, 1] * self.link.K
        limited = abs(rho) < self.settings.rho_floor
        if limited:
            branch = rho if rho != 0.0 else desired.value[3]
            A[1, 1] = -np.copysign(self.settings.rho_floor, branch) / self.link.K
        sigma = np.linalg.solve(A, rotation(theta).T @ v - b)
        accel = rotation(theta) @ np.array([xi + self.link.K * theta_d ** 2, sigma[1]])
        theta_dd = passive_acceleration(self.link, theta, accel)
        qdd = self.robot.joint_accelerations(q_joint, qd_joint,
                                             np.array([accel[0], accel[1], theta_dd]))
        derivative = np.concatenate([qd_joint, qdd, [eta, sigma[0]]])
        return _LawOutput(derivative=derivative,
                          forces=self.robot.active_efforts(q_joint, qd_joint, qdd),
                          rho=float(rho), rho_limited=bool(limited), axis=q, det=det)

    def _hold(self, q, qd):
        """Computed-torque PD hold of the active joints at the goal's joint positions."""
        goal = self.reference.at(self.reference.duration).value
        s = self.settings
        n = self.active_count
        accel = s.hold_kp * self._joint_error(self.goal_joints[:n], q) - s.hold_kd * qd[:n]
        forces, saturated = self._saturate(self.robot.free_passive_efforts(q, qd, accel))
        axis = self.robot.to_axis(q, qd).q
        rho = float(self.xi + self.link.g0 * np.sin(axis[2]))
        return ControlOutput(
            forces=forces, mode=Mode.HOLDING, rho=rho,
            position_error_m=float(np.hypot(*(goal[:2] - axis[:2]))),
            angle_error_rad=float(goal[2] - axis[2]), saturated=saturated)

    def _joint_error(self, target, q):
        """Active joint error ``target - q``; a revolute joint's is taken within a half turn."""
        error = target - q[:self.active_count]
        for index, revolute in enumerate(self.robot.active_revolute):
            if revolute:
                error[index] = np.remainder(error[index] + np.pi, 2.0 * np.pi) - np.pi
        return error

    def _recover(self, t, q, qd):
        """
        Recovery hold: a ramped PD spring-damper on the active joints at the hold point.

        The gains are the hold's, per unit of each joint's own inertia
        (the mass matrix's diagonal); the carriages' weight is carried. The
        controller is ready once the ramp is complete and every joint
        velocity has stayed within ``rest_velocity_tol`` for ``rest_time_s``.
        """
        s = self.settings
        n = self.active_count
        if self.hold_point is None:
            self.hold_point = q[:n].copy()
            self._recovery_start = t
        elapsed = t - self._recovery_start
        ramp = min(max(elapsed / s.recovery_ramp_s, 0.0), 1.0) if s.recovery_ramp_s > 0.0 \
            else 1.0
        inertia = np.diag(self.robot.joint_mass_matrix(q))[:n]
        accel = s.hold_kp * self._joint_error(self.hold_point, q) - s.hold_kd * qd[:n]
        forces, saturated = self._saturate(
            ramp * (self.robot.static_efforts(q) + inertia * accel))
        if self.mode is Mode.RECOVERING:
            self._check_rest(t, ramp, qd)
        zero = np.zeros_like(q)
        held = self.robot.to_axis(np.concatenate([self.hold_point, q[n:]]), zero).q
        return ControlOutput(
            forces=forces, mode=self.mode, rho=float('nan'),
            position_error_m=float(np.hypot(*(held[:2] - self.robot.to_axis(q, zero).q[:2]))),
            angle_error_rad=float('nan'), saturated=saturated)

    def _check_rest(self, t, ramp, qd):
        """Recovering: become ready after ``rest_time_s`` at rest with the full effort."""
        s = self.settings
        if ramp < 1.0 or float(np.max(np.abs(qd))) > s.rest_velocity_tol:
            self._rest_since = None
            return
        if self._rest_since is None:
            self._rest_since = t
        if t - self._rest_since >= s.rest_time_s:
            self.mode = Mode.READY

    def _saturate(self, forces):
        """Clip to the force limit, if one is set."""
        limit = self.settings.force_limit
        if limit > 0.0 and np.any(np.abs(forces) > limit):
            return np.clip(forces, -limit, limit), True
        return forces, False


def _law_derivative(law):
    """Return the state derivative of a law output (for the RK4 step)."""
    return law.derivative
