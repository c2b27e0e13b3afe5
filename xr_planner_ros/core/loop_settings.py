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
Typed settings of the nodes (planner, controller, plant), and the robot they run.

Each snapshot is built from the validated flat parameter values (the table
:data:`~xr_planner_ros.core.parameter_table.NODE_PARAMS` holds the defaults, ranges
and descriptions); a node keeps one snapshot and rebuilds it when a
parameter changes. :func:`configured_robot` is the robot of a
configuration: the URDF chain of ``robot_description`` or
``robot.urdf_file``, else the PPR robot of ``robot.m1..I3``.
"""

from dataclasses import dataclass
import math

from .parameter_files import controller_settings, planner_config, PlannerConfig, robot_parameters
from .controller import ControllerSettings
from .model import PPRRobot
from .replanning import ReplanSettings
from .robots.configured import configured_chain


def configured_robot(values, search_dirs=None):
    """
    Return the planning robot a configuration names.

    Parameters
    ----------
    values : dict
        Validated flat parameter values (``robot.*``, ``robot_description``).
    search_dirs : iterable of path, optional
        Where a relative ``robot.urdf_file`` is looked up after the working
        directory (default: the package share).

    Returns
    -------
    PPRRobot or ChainRobot
        The URDF chain, or the PPR robot when no URDF is given.

    """
    if search_dirs is None:
        from ..resources import share_directory
        search_dirs = (share_directory(),)
    chain = configured_chain(values, search_dirs)
    return PPRRobot(robot_parameters(values)) if chain is None else chain


@dataclass(frozen=True)
class PlannerNodeSettings:
    """
    Everything the planner node reads from its parameters.

    Attributes
    ----------
    config : PlannerConfig
        Robot, task, limits and search settings of the core planner.
    replan : ReplanSettings
        Splicing and recovery settings (``replan.*``).
    frame_id : str
        Frame of published paths.
    start_delay_s : float
        Time between publishing a reference and its start [s].
    state_timeout_s : float
        ``joint_states`` older than this are stale [s].
    rest_velocity_tol : float
        Largest joint speed that counts as at rest [m/s, rad/s].
    diagnostics_period_s : float
        Period of ``/diagnostics`` [s].
    separate_process : bool
        Plans run in a child process (false: on a thread).

    """

    config: PlannerConfig
    replan: ReplanSettings
    frame_id: str
    start_delay_s: float
    state_timeout_s: float
    rest_velocity_tol: float
    diagnostics_period_s: float
    separate_process: bool

    @classmethod
    def from_values(cls, values, search_dirs=None):
        """
        Build the snapshot from validated flat parameter values.

        Raises
        ------
        ValueError
            For a combination the core refuses (e.g. ``T_min >= T_max``).

        """
        v = values
        return cls(config=planner_config(v, search_dirs), replan=ReplanSettings.from_values(v),
                   frame_id=v['frame_id'], start_delay_s=v['planner.start_delay_s'],
                   state_timeout_s=v['planner.state_timeout_s'],
                   rest_velocity_tol=v['planner.rest_velocity_tol'],
                   diagnostics_period_s=v['planner.diagnostics_period_s'],
                   separate_process=v['planner.separate_process'])


@dataclass(frozen=True)
class ControllerNodeSettings:
    """
    Everything the controller node reads from its parameters.

    Attributes
    ----------
    law : ControllerSettings
        Gains and guards of the control law.
    rate_hz : float
        Control rate [Hz].
    lockstep : bool
        Answer every ``joint_states`` message instead of running a timer.
    state_timeout_s, wall_state_timeout_s : float
        Watchdogs on the node clock and on the steady clock [s].
    start_tolerance_m, start_tolerance_rad : float
        Largest distance and angle between robot and reference start.
    start_rate_tolerance : float
        Largest difference of the robot's rates from the reference start's.
    past_tolerance_s : float
        How far in the past a reference may start [s].
    diagnostics_period_s : float
        Period of ``/diagnostics`` [s].
    splice_tolerance : float
        Largest difference of a spliced start from the running reference.
    replan_max_age_s : float
        How far in the past a re-plan from the measured state may start [s].
    actuation_lead_s : float
        Wall time: the time from a control instant to its effort acting;
        zero for commands that act on arrival [s].
    preview_steps : int
        Timed commands: expected efforts each carries beyond its own.
    measurement_rate_hz : float
        Rate of the measurement (state and compensator) sent to the planner [Hz].
    thread_priority : int
        ``SCHED_FIFO`` priority of the node's threads (0: normal scheduling).

    """

    law: ControllerSettings
    rate_hz: float
    lockstep: bool
    state_timeout_s: float
    wall_state_timeout_s: float
    start_tolerance_m: float
    start_tolerance_rad: float
    start_rate_tolerance: float
    past_tolerance_s: float
    diagnostics_period_s: float
    splice_tolerance: float
    replan_max_age_s: float
    actuation_lead_s: float
    preview_steps: int
    measurement_rate_hz: float
    thread_priority: int

    @property
    def period_s(self):
        """Control period [s]."""
        return 1.0 / self.rate_hz

    @property
    def timed_actuation(self):
        """Whether commands state their effect time (wall time with a lead)."""
        return not self.lockstep and self.actuation_lead_s > 0.0

    @classmethod
    def from_values(cls, values):
        """Build the snapshot from validated flat parameter values."""
        v = values
        return cls(law=controller_settings(v), rate_hz=v['controller.rate_hz'],
                   lockstep=v['controller.lockstep'],
                   state_timeout_s=v['controller.state_timeout_s'],
                   wall_state_timeout_s=v['controller.wall_state_timeout_s'],
                   start_tolerance_m=v['controller.start_tolerance_m'],
                   start_tolerance_rad=v['controller.start_tolerance_rad'],
                   start_rate_tolerance=v['controller.start_rate_tolerance'],
                   past_tolerance_s=v['controller.past_tolerance_s'],
                   diagnostics_period_s=v['controller.diagnostics_period_s'],
                   splice_tolerance=v['controller.splice_tolerance'],
                   replan_max_age_s=v['controller.replan_max_age_s'],
                   actuation_lead_s=v['controller.actuation_lead_s'],
                   preview_steps=v['controller.preview_steps'],
                   measurement_rate_hz=v['controller.measurement_rate_hz'],
                   thread_priority=v['controller.thread_priority'])


def joint_units(robot):
    """Units of the active joints' positions (``m`` prismatic, ``rad`` revolute)."""
    return tuple('rad' if revolute else 'm' for revolute in robot.active_revolute)


def end_stops(robot, values):
    """
    End stops ``(position_min, position_max)`` of the active joints.

    With ``plant.end_stops`` a chain's come from its URDF ``<limit>``
    (``robot.active_limits()``), the PPR robot's from ``limits.position_min``
    and ``limits.position_max``; without, the joints are unbounded.
    """
    count = robot.active_count
    if not values['plant.end_stops']:
        return (-math.inf,) * count, (math.inf,) * count
    if isinstance(robot, PPRRobot):
        return tuple(values['limits.position_min']), tuple(values['limits.position_max'])
    limits = robot.active_limits()
    return tuple(limits.lower), tuple(limits.upper)


def plant_robot(robot, values):
    """Return the plant's own model: ``robot``, every link's mass times ``plant.mass_scale``."""
    return robot.scaled(values['plant.mass_scale'])


@dataclass(frozen=True)
class PlantNodeSettings:
    """
    Everything the plant node reads from its parameters.

    Attributes
    ----------
    rate_hz : float
        Integration and ``joint_states`` rate [Hz].
    lockstep : bool
        Advance one step per controller command.
    initial_state : tuple
        Initial joint positions (URDF order, the passive joint last).
    substeps : int
        RK4 sub-steps per step.
    position_noise, velocity_noise : float
        Measurement noise standard deviations.
    noise_seed : int
        Seed of the noise.
    force_limit : float
        Actuator saturation [N or N m].
    end_stops : bool
        Whether the active joints stop at their ranges.
    command_timeout_s : float
        Older commands mean zero effort [s].
    max_step_s : float
        Longest integration step after a stall [s].
    diagnostics_period_s : float
        Period of ``/diagnostics`` [s].
    thread_priority : int
        ``SCHED_FIFO`` priority of the node's threads (0: normal scheduling).

    """

    rate_hz: float
    lockstep: bool
    initial_state: tuple
    substeps: int
    position_noise: float
    velocity_noise: float
    noise_seed: int
    force_limit: float
    end_stops: bool
    command_timeout_s: float
    max_step_s: float
    diagnostics_period_s: float
    thread_priority: int

    @classmethod
    def from_values(cls, values):
        """Build the snapshot from validated flat parameter values."""
        v = values
        return cls(rate_hz=v['plant.rate_hz'], lockstep=v['plant.lockstep'],
                   initial_state=tuple(v['plant.initial_state']),
                   substeps=v['plant.substeps'], position_noise=v['plant.position_noise'],
                   velocity_noise=v['plant.velocity_noise'], noise_seed=v['plant.noise_seed'],
                   force_limit=v['plant.force_limit'], end_stops=v['plant.end_stops'],
                   command_timeout_s=v['plant.command_timeout_s'],
                   max_step_s=v['plant.max_step_s'],
                   diagnostics_period_s=v['plant.diagnostics_period_s'],
                   thread_priority=v['plant.thread_priority'])


@dataclass(frozen=True)
class VisualizerNodeSettings:
    """
    Everything the visualizer node reads from its parameters.

    Attributes
    ----------
    rate_hz : float
        Most markers and executed paths per second of ``joint_states`` time [Hz].
    executed_path_length : int
        Poses kept in the executed paths (0: none published).
    frame_id : str
        Frame of states and references that name none.

    """

    rate_hz: float
    executed_path_length: int
    frame_id: str

    @classmethod
    def from_values(cls, values):
        """Build the snapshot from validated flat parameter values."""
        return cls(rate_hz=values['visualizer.rate_hz'],
                   executed_path_length=values['visualizer.executed_path_length'],
                   frame_id=values['frame_id'])
