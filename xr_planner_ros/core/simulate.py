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
Lockstep closed-loop simulation of a plan, without ROS.

The same sequence the nodes run in lockstep mode: measure, observe, control,
integrate one period under the held effort. It works for every robot of the
seam (the PPR robot or a URDF chain): the plant and the controller exchange
joint states and active efforts; the errors are measured at the passive
axis and the link angle.
"""

from dataclasses import dataclass
import math

import numpy as np

from .controller import DFLController, Mode
from .plant import Plant
from .reference import SampledReference


@dataclass(frozen=True)
class ClosedLoopResult:
    """
    Outcome of a closed-loop simulation.

    Attributes
    ----------
    final_position_error_m, final_angle_error_rad : float
        Error of the passive axis and of the link angle at the end of the
        hold, against the goal.
    max_tracking_error_m, rms_tracking_error_m : float
        Position error of the passive axis against the reference while
        tracking.
    peak_force_n : float
        Largest commanded |effort| [N or N m].
    diverged : bool
        Whether the simulation blew up (the figures are then NaN).
    max_tracking_angle_rad : float
        Largest |link angle error| against the reference while tracking.
    fault_reason : str
        Why the controller faulted (e.g. a kinematic singularity); empty
        when it did not.

    """

    final_position_error_m: float
    final_angle_error_rad: float
    max_tracking_error_m: float
    rms_tracking_error_m: float
    peak_force_n: float
    diverged: bool = False
    max_tracking_angle_rad: float = float('nan')
    fault_reason: str = ''


def simulate_closed_loop(plan, plant_robot, settings, rate_hz=200.0, hold_s=2.0,
                         position_noise=0.0, velocity_noise=0.0, rng=None, substeps=2):
    """
    Track a plan in lockstep with a simulated plant.

    Parameters
    ----------
    plan : Plan
        A feasible plan (its robot is the controller's model).
    plant_robot : PPRRobot or ChainRobot
        The plant's own model (mismatch allowed, e.g.
        ``plan.robot.scaled(1.01)``).
    settings : ControllerSettings
        Controller gains and guards.
    rate_hz : float
        Control rate.
    hold_s : float
        Time simulated after the motion.
    position_noise, velocity_noise : float
        Measurement noise standard deviations.
    rng : numpy.random.Generator, optional
        Noise randomness (seeded by the caller).
    substeps : int
        RK4 sub-steps of the plant per period.

    Returns
    -------
    ClosedLoopResult
        Errors and peak force.

    """
    reference = SampledReference.from_table(plan.table())
    controller = DFLController(plan.robot, settings)
    controller.start(reference)
    start = plan.robot.joint_positions(plan.task.start.as_array())
    plant = Plant(plant_robot, start, substeps=substeps, position_noise=position_noise,
                  velocity_noise=velocity_noise, rng=rng)
    dt = 1.0 / rate_hz
    errors, angle_errors, peak = [], [], 0.0
    try:
        with np.errstate(all='raise'):
            for k in range(int(round((reference.duration + hold_s) * rate_hz))):
                measured = plant.measure()
                controller.observe(k * dt, measured.q, measured.qd, measured.forces)
                output = controller.step(k * dt, measured.q, measured.qd, dt)
                if output.mode is Mode.TRACKING:
                    errors.append(output.position_error_m)
                    angle_errors.append(abs(output.angle_error_rad))
                peak = max(peak, float(np.max(np.abs(output.forces))))
                plant.step(output.forces, dt)
    except (FloatingPointError, ValueError, np.linalg.LinAlgError):
        nan = float('nan')
        return ClosedLoopResult(nan, nan, nan, nan, nan, diverged=True)
    goal = plan.task.goal.as_array()
    goal[2] += 2.0 * math.pi * plan.result.turns
    final = plan.robot.to_axis(plant.q, plant.qd).q
    errors = np.array(errors) if errors else np.full(1, np.nan)
    return ClosedLoopResult(
        final_position_error_m=float(np.hypot(*(final[:2] - goal[:2]))),
        final_angle_error_rad=float(final[2] - goal[2]),
        max_tracking_error_m=float(errors.max()),
        rms_tracking_error_m=float(math.sqrt(np.mean(errors ** 2))), peak_force_n=peak,
        max_tracking_angle_rad=float(max(angle_errors, default=float('nan'))),
        fault_reason=controller.fault_reason)
