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
Declared parameters: one table with type, default, range and description.

The same table feeds the offline command (``--set NAME=VALUE``), the YAML
loader and the ROS nodes' ``ParameterDescriptor`` declarations, so a
parameter is described and validated in one place. Names are the dotted
names of the ROS parameter file (``robot.m1``, ``limits.force``...).
"""

from dataclasses import dataclass, fields, replace
import math

from .actuation import MAX_ACTUATION_LEAD_S, MAX_PREVIEW_STEPS


@dataclass(frozen=True)
class ParamSpec:
    """
    One declared parameter.

    Attributes
    ----------
    name : str
        Dotted name, as in the ROS parameter file.
    default : bool, int, float, str or list
        Default value; its type is the parameter's type.
    description : str
        What it is, with units.
    low, high : float, optional
        Inclusive range of a number (or of every element of a list).
    choices : tuple of str, optional
        Allowed values of a string.
    length : int, optional
        Required length of a list.
    read_only : bool
        Whether a change at run time makes no sense.

    """

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    choices: tuple = None
    length: int = None
    read_only: bool = False

    @property
    def kind(self):
        """Return the Python type of the value (``list`` for arrays)."""
        return type(self.default)

    def coerce(self, value):
        """Convert a YAML or command-line value to the declared type."""
        kind = self.kind
        if kind is bool:
            if isinstance(value, str):
                if value.lower() not in ('true', 'false'):
                    raise ValueError(f'{self.name} must be true or false, got {value!r}')
                return value.lower() == 'true'
            return bool(value)
        if kind is list:
            if isinstance(value, str):
                value = [v for v in value.strip('[]').split(',') if v.strip()]
            return [float(v) for v in value]
        return kind(value)

    def validate(self, value):
        """Return the coerced value, or raise ``ValueError`` saying what is wrong."""
        try:
            value = self.coerce(value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f'{self.name}: expected {self.kind.__name__}, got {value!r}') \
                from exc
        numbers = value if isinstance(value, list) else [value]
        if self.length is not None and len(numbers) != self.length:
            raise ValueError(f'{self.name}: expected {self.length} values, got {len(numbers)}')
        if self.choices is not None and value not in self.choices:
            raise ValueError(f'{self.name}: must be one of {", ".join(self.choices)}, '
                             f'got {value!r}')
        if isinstance(value, (int, float, list)) and not isinstance(value, bool):
            self._check_range(numbers)
        return value

    def _check_range(self, numbers):
        for number in numbers:
            if isinstance(number, float) and not math.isfinite(number):
                raise ValueError(f'{self.name}: must be finite, got {number}')
            if self.low is not None and number < self.low:
                raise ValueError(f'{self.name}: {number} is below the minimum {self.low}')
            if self.high is not None and number > self.high:
                raise ValueError(f'{self.name}: {number} is above the maximum {self.high}')


BIG = 1e9
# Linux's highest SCHED_FIFO priority (a thread_priority of 0: normal scheduling).
MAX_THREAD_PRIORITY = 99
# The loop nodes' SCHED_FIFO priority in wall time (ros2_control's controller manager: 50).
DEFAULT_THREAD_PRIORITY = 50

ROBOT_PARAMS = (
    ParamSpec('robot.m1', 2.0, 'mass of the x carriage [kg]', 1e-6, BIG, read_only=True),
    ParamSpec('robot.m2', 1.5, 'mass of the y carriage [kg]', 1e-6, BIG, read_only=True),
    ParamSpec('robot.m3', 1.0, 'mass of the passive link [kg]', 1e-6, BIG, read_only=True),
    ParamSpec('robot.l3', 1.0, 'length of the passive link [m]', 1e-6, BIG, read_only=True),
    ParamSpec('robot.d', 0.5, 'passive axis to link centre of mass [m]', 1e-6, BIG,
              read_only=True),
    ParamSpec('robot.I3', 1.0 / 12.0, 'link inertia about its centre of mass [kg m^2]',
              0.0, BIG, read_only=True),
    ParamSpec('robot.g0', 0.0, 'gravity component in the plane of motion [m/s^2]',
              -100.0, 100.0, read_only=True),
    ParamSpec('robot.urdf_file', '',
              'URDF of a planar chain with a passive last joint (absolute, or relative to '
              'the working directory or the package share); empty: the PPR of robot.m1..I3',
              read_only=True),
    ParamSpec('robot_description', '',
              'URDF text of the chain (the ROS convention); overrides robot.urdf_file',
              read_only=True),
    ParamSpec('robot.branch', 1,
              'inverse-kinematics branch of a chain: the sign of det J at the start '
              '(RRR: the sign of q2)', -1, 1, read_only=True),
)

BOUNDARY_PARAMS = (
    ParamSpec('boundary.xi_s', -0.1, 'CP acceleration along the link at start [m/s^2]',
              -BIG, BIG),
    ParamSpec('boundary.xi_g', -0.1, 'CP acceleration along the link at goal [m/s^2]',
              -BIG, BIG),
    ParamSpec('boundary.eta_s', 0.0, 'rate of xi at start [m/s^3]', -BIG, BIG),
    ParamSpec('boundary.eta_g', 0.0, 'rate of xi at goal [m/s^3]', -BIG, BIG),
)

LIMIT_PARAMS = (
    ParamSpec('limits.position_min', [-1.0, -1.0], 'lower joint range of x, y [m]',
              -BIG, BIG, length=2),
    ParamSpec('limits.position_max', [3.0, 3.0], 'upper joint range of x, y [m]',
              -BIG, BIG, length=2),
    ParamSpec('limits.velocity', 4.0, 'bound on |x\'|, |y\'| [m/s]', 1e-9, BIG),
    ParamSpec('limits.acceleration', 20.0, 'bound on |x\'\'|, |y\'\'| [m/s^2]', 1e-9, BIG),
    ParamSpec('limits.force', 60.0, 'bound on |f1|, |f2| [N]', 1e-9, BIG),
    ParamSpec('limits.rho_min', 0.001, 'lower bound on |rho|, the regularity index [m/s^2]',
              0.0, BIG),
    ParamSpec('limits.joint_acceleration', [20.0, 20.0],
              'URDF chain: bound on |q_a\'\'| of each active joint [m/s^2 or rad/s^2]',
              1e-9, BIG, length=2),
    ParamSpec('limits.singularity_min', 0.0,
              'URDF chain: lower bound on |det J| of the passive axis (m^2 RR, m PR/RP)',
              0.0, BIG),
)

PLANNER_PARAMS = (
    ParamSpec('task.start', [0.5, 1.0, 0.0], 'default start x [m], y [m], theta [rad]',
              -BIG, BIG, length=3),
    ParamSpec('task.goal', [1.5, 2.0, math.pi / 4.0], 'default goal x [m], y [m], theta [rad]',
              -BIG, BIG, length=3),
    ParamSpec('optimizer.mode', 'paper',
              'paper: T only, fixed xi, degree 7; fast: T, xi_s, xi_g and the path shape',
              choices=('paper', 'fast')),
    ParamSpec('optimizer.method', 'pso', 'minimum-time method of paper mode',
              choices=('pso', 'sqp', 'evolutionary', 'scan')),
    ParamSpec('optimizer.safety_margin', 0.0,
              'fraction of every limit a paper-mode plan keeps free', 0.0, 0.5),
    ParamSpec('optimizer.passive_winding', 'exact',
              'exact: theta ends at the goal angle; any: plus whole turns',
              choices=('exact', 'any')),
    ParamSpec('optimizer.T_min', 1.0, 'shortest motion time considered [s]', 1e-3, BIG),
    ParamSpec('optimizer.T_max', 60.0, 'longest motion time considered [s]', 1e-3, BIG),
    ParamSpec('optimizer.boundary_resolution', 1e-6,
              'resolution of the bisection onto a feasibility boundary [s]', 1e-12, 1.0),
    ParamSpec('optimizer.seed', 0, 'seed of the stochastic methods', 0, 2 ** 31 - 1),
    ParamSpec('optimizer.pso.particles', 24, 'swarm size', 2, 10000),
    ParamSpec('optimizer.pso.iterations', 40, 'maximum swarm iterations', 1, 100000),
    ParamSpec('optimizer.pso.inertia', 0.6, 'inertia weight', 0.0, 1.5),
    ParamSpec('optimizer.pso.cognitive', 1.5, 'acceleration towards the personal best',
              0.0, 4.0),
    ParamSpec('optimizer.pso.social', 1.5, 'acceleration towards the global best', 0.0, 4.0),
    ParamSpec('optimizer.pso.tolerance', 1e-4,
              'improvement of the best T below which an iteration stalls [s]', 0.0, BIG),
    ParamSpec('optimizer.pso.stall_iterations', 7, 'stalled iterations before stopping',
              1, 100000),
    ParamSpec('optimizer.scan.step', 0.02, 'grid step of the dense scan [s]', 1e-5, BIG),
    ParamSpec('optimizer.scan.resolution', 1e-6, 'boundary resolution of the scan [s]',
              1e-12, 1.0),
    ParamSpec('optimizer.sqp.T0', 30.0, 'SLSQP start [s]', 1e-3, BIG),
    ParamSpec('optimizer.sqp.max_iterations', 100, 'SLSQP iteration cap', 1, 100000),
    ParamSpec('optimizer.evolutionary.popsize', 15, 'population size multiplier', 1, 10000),
    ParamSpec('optimizer.evolutionary.max_iterations', 60, 'generation cap', 1, 100000),
    ParamSpec('optimizer.evolutionary.tolerance', 1e-6, 'relative convergence tolerance',
              0.0, 1.0),
    ParamSpec('optimizer.fast.shape_coefficients', 4,
              'free shape coefficients per flat output (0: T and xi only)', 0, 8),
    ParamSpec('optimizer.fast.shape_bound', 1.0, 'bound on every shape coefficient [m]',
              0.0, BIG),
    ParamSpec('optimizer.fast.xi_min', 0.02, 'smallest |xi_s|, |xi_g| [m/s^2]', 1e-9, BIG),
    ParamSpec('optimizer.fast.xi_max', 10.0, 'largest |xi_s|, |xi_g| [m/s^2]', 1e-9, BIG),
    ParamSpec('optimizer.fast.xi_sign', 'either', 'common sign of xi_s and xi_g',
              choices=('negative', 'positive', 'either')),
    ParamSpec('optimizer.fast.safety_margin', 0.03,
              'fraction of every limit a fast plan keeps free', 0.0, 0.5),
    ParamSpec('optimizer.fast.particles', 48, 'fast-mode swarm size', 2, 10000),
    ParamSpec('optimizer.fast.iterations', 150, 'fast-mode swarm iterations cap', 1, 100000),
    ParamSpec('optimizer.fast.stall_iterations', 30,
              'fast-mode stalled iterations before stopping', 1, 100000),
    ParamSpec('optimizer.fast.tolerance', 1e-4,
              'fast-mode improvement below which an iteration stalls [s]', 0.0, BIG),
    ParamSpec('optimizer.fast.polish_rounds', 200, 'compass-search polish rounds cap',
              0, 100000),
    ParamSpec('optimizer.fast.time_budget_s', 0.0,
              'wall time the fast-mode swarm and polish may take; then the best plan found '
              'is used (0: no limit; re-plans use replan.plan_budget_s) [s]', 0.0, 3600.0),
    ParamSpec('sampling.n_uniform', 200, 'evenly spaced check samples on [0, T]', 8, 100000),
    ParamSpec('sampling.n_local', 21,
              'extra check samples around each local minimum of |rho|', 0, 10000),
)

# Splicing new goals into a motion and recovering lost tracking (core/replanning.py).
REPLAN_PARAMS = (
    ParamSpec('replan.plan_time_s', 0.3,
              'planning time expected of a splice before any is measured (the lead never '
              'uses less; it follows the longest of the recent plans) [s]', 0.0, 600.0),
    ParamSpec('replan.plan_budget_s', 0.5,
              'fast-mode planning budget of a splice, a plan after a motion and a recovery '
              'from a moving robot (optimizer.fast.time_budget_s for them): each must be '
              'ready by its switch instant; the lead never uses less (0: no limit) [s]',
              0.0, 600.0),
    ParamSpec('replan.splice_margin_s', 0.2,
              'a splice switches this long after the plan is expected to be ready [s]',
              0.0, 600.0),
    ParamSpec('replan.tracking_error_m', 0.25,
              'position error from the reference that starts a recovery [m]', 0.0, BIG),
    ParamSpec('replan.tracking_error_rad', 0.5,
              'link angle error from the reference that starts a recovery [rad]', 0.0, BIG),
    ParamSpec('replan.goal_tolerance_m', 1e-3,
              'after the motion: further off the goal starts a recovery [m]', 0.0, BIG),
    ParamSpec('replan.goal_tolerance_rad', math.radians(0.1),
              'after the motion: a link angle further off the goal starts a recovery [rad]',
              0.0, BIG),
    ParamSpec('replan.settle_s', 1.5,
              'time after a motion\'s end before the goal check starts a recovery [s]',
              0.0, 3600.0),
    ParamSpec('replan.held_speed_m_s', 2e-3,
              'passive axis slower than this: the robot is held (its link may turn), and a '
              'recovery or a new goal starts from its state predicted at a switch instant '
              'ahead [m/s]', 0.0, BIG),
    ParamSpec('replan.max_recoveries', 3, 'recovery plans per goal (0: none)', 0, 1000),
    ParamSpec('replan.recovery_mode', 'fast',
              'planning mode of plans from a held robot, recoveries among them (paper mode\'s '
              'fixed boundary and shape cannot make the short corrections they are); a '
              'recovery from a moving robot is planned in optimizer.mode',
              choices=('paper', 'fast')),
    ParamSpec('replan.held_rho_min', 0.05,
              'least |rho| of a plan from a held robot (a correction): the law divides by '
              'rho, and a correction that passes near rho = 0 is tracked poorly in wall time; '
              'limits.rho_min where that is larger [m/s^2]', 0.0, BIG),
    ParamSpec('replan.held_lead_factor', 1.5,
              'the lead of a plan from a held robot is this many times the longest recent '
              'such plan, plus replan.splice_margin_s (they search to the end, and under '
              'load one takes longer than the last)', 1.0, 100.0),
    ParamSpec('replan.recovery_interval_s', 1.0,
              'least time from a recovery plan to the next recovery [s]', 0.0, 3600.0),
)

PLANNER_NODE_PARAMS = (
    ParamSpec('planner.start_delay_s', 0.5,
              'time between publishing a reference and its start [s]', 0.0, 60.0),
    ParamSpec('planner.state_timeout_s', 0.5,
              'joint_states older than this are stale [s]', 1e-3, 3600.0),
    ParamSpec('planner.rest_velocity_tol', 1e-3,
              'largest |joint velocity| that counts as at rest [m/s, rad/s]', 0.0, BIG),
    ParamSpec('planner.diagnostics_period_s', 1.0, 'period of /diagnostics [s]', 0.01, 3600.0,
              read_only=True),
    ParamSpec('planner.separate_process', True,
              'compute plans in a child process, off the node\'s GIL (false: on a thread)',
              read_only=True),
) + REPLAN_PARAMS


def thread_priority_spec(node):
    """Return the ``<node>.thread_priority`` parameter of a loop node."""
    return ParamSpec(f'{node}.thread_priority', DEFAULT_THREAD_PRIORITY,
                     'wall time: SCHED_FIFO priority of the node process\'s threads, as '
                     'ros2_control\'s thread_priority (0: normal scheduling; without the '
                     'privilege: normal scheduling and a warning)', 0, MAX_THREAD_PRIORITY,
                     read_only=True)


CONTROLLER_PARAMS = (
    ParamSpec('controller.rate_hz', 200.0, 'control rate [Hz]', 1.0, 5000.0, read_only=True),
    ParamSpec('controller.lockstep', False,
              'answer every joint_states message at once instead of running a timer',
              read_only=True),
    ParamSpec('controller.poles', [-1.0, -1.0, -1.0, -1.0],
              'closed-loop poles of the CP error dynamics [1/s]', -1000.0, -1e-6, length=4),
    ParamSpec('controller.pole_time_product', 10.0,
              'poles are sped up so that |slowest pole| x T >= this (0: never)', 0.0, 1e6),
    ParamSpec('controller.hold_kp', 25.0, 'hold stiffness after the motion [1/s^2]',
              1e-6, 1e6),
    ParamSpec('controller.hold_kd', 10.0, 'hold damping after the motion [1/s]', 1e-6, 1e6),
    ParamSpec('controller.rho_floor', 1e-4, 'smallest |rho| the law divides by [m/s^2]',
              1e-12, 10.0),
    ParamSpec('controller.force_limit', 0.0, 'force saturation [N]; 0 disables it',
              0.0, BIG),
    ParamSpec('controller.zoh_compensation', True,
              'hold the interval-average force of the predicted closed loop'),
    ParamSpec('controller.disturbance_gain', 1.0, 'disturbance observer gain; 0 disables it',
              0.0, 1.0),
    ParamSpec('controller.state_timeout_s', 0.1,
              'no new joint_states for this long send the controller to fault (in wall '
              'time, of the loop\'s own running time) [s]', 1e-4, 60.0),
    ParamSpec('controller.wall_state_timeout_s', 2.0,
              'no joint_states for this long on the steady clock send the controller to '
              'fault, also when simulated time has stopped [s]', 1e-3, 3600.0),
    ParamSpec('controller.recovery_ramp_s', 0.5,
              'after a fault, time over which the hold\'s effort rises from zero [s]',
              0.0, 60.0),
    ParamSpec('controller.rest_velocity_tol', 1e-3,
              'largest |joint velocity| that counts as at rest after a fault '
              '[m/s, rad/s]', 0.0, BIG),
    ParamSpec('controller.rest_time_s', 0.2,
              'time at rest after a fault before the controller is ready [s]', 0.0, 60.0),
    ParamSpec('controller.singularity_min', 1e-3,
              'smallest |det J| of the passive axis\' Jacobian the controller tracks at; '
              'below it the controller faults with zero effort [m^2 for two revolute '
              'active joints, m for one, 1 for none]', 0.0, BIG),
    ParamSpec('controller.start_tolerance_m', 0.01,
              'largest distance between robot and reference start [m]', 0.0, BIG),
    ParamSpec('controller.start_tolerance_rad', 0.02,
              'largest angle between robot and reference start [rad]', 0.0, BIG),
    ParamSpec('controller.start_rate_tolerance', 0.05,
              'largest difference of the robot\'s rates from the reference\'s start '
              '[m/s, rad/s]', 0.0, BIG),
    ParamSpec('controller.past_tolerance_s', 0.05,
              'how far in the past a reference may start [s]', 0.0, 60.0),
    ParamSpec('controller.diagnostics_period_s', 1.0, 'period of /diagnostics [s]', 0.01,
              3600.0, read_only=True),
    ParamSpec('controller.splice_tolerance', 1e-6,
              'largest difference of a spliced reference\'s start from the running one at '
              'the switch instant (x, y, theta, xi and their rates; SI units)', 0.0, BIG),
    ParamSpec('controller.actuation_lead_s', 0.02,
              'wall time: each command acts this long after its step\'s instant on the timer\'s '
              'grid (the plant follows the timed commands of controller/effort_trajectory); '
              '0: commands act '
              'on arrival and the controller predicts with the measured latency [s]',
              0.0, MAX_ACTUATION_LEAD_S, read_only=True),
    ParamSpec('controller.preview_steps', 8,
              'wall time, timed commands: periods of expected efforts each command carries '
              'beyond its own, which the plant applies if the next command is late', 0,
              MAX_PREVIEW_STEPS, read_only=True),
    ParamSpec('controller.measurement_rate_hz', 50.0,
              'rate of controller/compensator, the measured state and compensator the '
              'planner checks tracking on and re-plans from (at most one per control '
              'step) [Hz]', 1.0, 1000.0, read_only=True),
    ParamSpec('controller.replan_max_age_s', 2.0,
              'a re-plan from the measured state may start (its stamp: the measurement) up '
              'to this long in the past [s]', 0.0, 600.0),
    thread_priority_spec('controller'),
)

PLANT_PARAMS = (
    ParamSpec('plant.rate_hz', 200.0, 'integration and joint_states rate [Hz]', 1.0, 5000.0,
              read_only=True),
    ParamSpec('plant.lockstep', False,
              'advance one step per controller command (deterministic)', read_only=True),
    ParamSpec('plant.initial_state', [0.5, 1.0, 0.0], 'initial x [m], y [m], theta [rad]',
              -BIG, BIG, length=3, read_only=True),
    ParamSpec('plant.mass_scale', 1.0,
              'the plant\'s masses and inertia relative to robot.* (model mismatch)',
              1e-3, 1e3, read_only=True),
    ParamSpec('plant.substeps', 4, 'RK4 sub-steps per step', 1, 1000, read_only=True),
    ParamSpec('plant.position_noise', 0.0, 'position noise std [m, rad]', 0.0, 1.0,
              read_only=True),
    ParamSpec('plant.velocity_noise', 0.0, 'velocity noise std [m/s, rad/s]', 0.0, 10.0,
              read_only=True),
    ParamSpec('plant.noise_seed', 0, 'seed of the sensor noise', 0, 2 ** 31 - 1,
              read_only=True),
    ParamSpec('plant.command_timeout_s', 0.1, 'older commands mean zero force [s]',
              1e-4, 60.0),
    ParamSpec('plant.force_limit', 120.0, 'actuator saturation of the plant [N]', 1e-6, BIG,
              read_only=True),
    thread_priority_spec('plant'),
    ParamSpec('plant.max_step_s', 0.05, 'longest integration step after a stall [s]',
              1e-4, 10.0),
    ParamSpec('plant.end_stops', True,
              'stop x and y at limits.position_min/max as a real robot\'s end stops do',
              read_only=True),
    ParamSpec('plant.diagnostics_period_s', 1.0, 'period of /diagnostics [s]', 0.01, 3600.0,
              read_only=True),
)

# The frame of the positions x, y: the URDF's root link (urdf/ppr.urdf), which
# is also the root of robot_state_publisher's TF tree.
FRAME_PARAMS = (
    ParamSpec('frame_id', 'base_link',
              'frame of x, y: goals, reference, paths and markers (the URDF root link)',
              read_only=True),
)

VISUALIZER_PARAMS = (
    ParamSpec('visualizer.rate_hz', 20.0,
              'most robot_markers and executed paths per second of joint_states time [Hz]',
              0.1, 1000.0, read_only=True),
    ParamSpec('visualizer.executed_path_length', 2000,
              'poses kept in executed_path and executed_cp_path (0: not published)',
              0, 1000000, read_only=True),
)

SHARED_PARAMS = ROBOT_PARAMS + BOUNDARY_PARAMS + LIMIT_PARAMS + FRAME_PARAMS
ALL_PLANNER_PARAMS = SHARED_PARAMS + PLANNER_PARAMS
# What each node of the package declares, by node name.
NODE_PARAMS = {
    'planner': ALL_PLANNER_PARAMS + PLANNER_NODE_PARAMS,
    'controller': ROBOT_PARAMS + CONTROLLER_PARAMS,
    'plant': ROBOT_PARAMS + LIMIT_PARAMS + PLANT_PARAMS,
    'visualizer': ROBOT_PARAMS + FRAME_PARAMS + VISUALIZER_PARAMS,
}
EVERY_NODE_PARAMS = (ALL_PLANNER_PARAMS + PLANNER_NODE_PARAMS + CONTROLLER_PARAMS + PLANT_PARAMS
                     + VISUALIZER_PARAMS)
# Parameters every rclpy node declares itself, and the prefix of its QoS overrides.
ROS_NODE_PARAMETERS = ('use_sim_time', 'start_type_description_service')
ROS_PARAMETER_PREFIXES = ('qos_overrides.',)


def is_ros_parameter(name):
    """Whether ``name`` is a parameter rclpy itself declares on every node."""
    return name in ROS_NODE_PARAMETERS or name.startswith(ROS_PARAMETER_PREFIXES)


def spec_table(specs):
    """Return ``{name: spec}`` for a tuple of specs."""
    return {spec.name: spec for spec in specs}


def default_values(specs=ALL_PLANNER_PARAMS):
    """Return ``{name: default}`` of the specs, validated (the table's defaults)."""
    return {spec.name: spec.validate(spec.default) for spec in specs}


def values_under(values, prefix):
    """Sub-dict of flat values under a dotted prefix, without the prefix (one level only)."""
    return {k[len(prefix):]: val for k, val in values.items()
            if k.startswith(prefix) and '.' not in k[len(prefix):]}


class TableSection:
    """
    Mixin of a settings dataclass whose fields are one section of the table.

    The fields carry no defaults: :meth:`from_values` fills every one from
    the parameters named ``SECTION + field`` (a field missing from the
    values, or a value with no field, is a TypeError, so the dataclass and
    the table cannot drift apart).
    """

    SECTION = ''

    @classmethod
    def from_values(cls, values):
        """Typed snapshot of the section from validated flat values (see ``default_values``)."""
        return cls(**values_under(values, cls.SECTION))


class TableFields:
    """
    Mixin of a settings dataclass whose fields are some parameters of the table.

    ``PREFIX`` names them (``PREFIX + field``) and ``SPECS`` is the part of
    the table that holds them; the fields carry no defaults.
    """

    PREFIX = ''
    SPECS = ()

    @classmethod
    def from_values(cls, values):
        """Typed snapshot from validated flat values (``PREFIX + field`` each)."""
        return fields_from_values(cls, values, cls.PREFIX)

    @classmethod
    def defaults(cls, **overrides):
        """Return the parameter table's defaults, with ``overrides`` (tests, benches)."""
        return table_defaults(cls, cls.SPECS, **overrides)


def fields_from_values(cls, values, prefix):
    """
    Build dataclass ``cls`` from ``values[prefix + field]``, one entry per field.

    For settings whose fields are part of a table section (other parameters
    of the section are not fields); a missing entry is a KeyError naming it.
    """
    return cls(**{field.name: values[prefix + field.name] for field in fields(cls)})


def table_defaults(cls, specs, **overrides):
    """``cls.from_values`` of the table's defaults of ``specs``, with ``overrides``."""
    return replace(cls.from_values(default_values(specs)), **overrides)
