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
integrate one period under the held force.
"""

from dataclasses import dataclass
import math

import numpy as np

from .controller import DFLController, Mode
from .plant import PPRPlant
from .reference import SampledReference


@dataclass(frozen=True)
class ClosedLoopResult:
    """
    Outcome of a closed-loop simulation.

    Attributes
    ----------
    final_position_error_m, final_angle_error_rad : float
        Error at the end of the hold, against the goal.
    max_tracking_error_m, rms_tracking_error_m : float
        Position error against the reference while tracking.
    peak_force_n : float
        Largest commanded |force|.
    diverged : bool
        Whether the simulation blew up (the figures are then NaN).

    """

    final_position_error_m: float
    final_angle_error_rad: float
    max_tracking_error_m: float
    rms_tracking_error_m: float
    peak_force_n: float
    diverged: bool = False


def simulate_closed_loop(plan, plant_robot, settings, rate_hz=200.0, hold_s=2.0,
                         position_noise=0.0, velocity_noise=0.0, rng=None, substeps=2):
    """
    Track a plan in lockstep with a simulated plant.

    Parameters
    ----------
    plan : Plan
        A feasible plan (its robot is the controller's model).
    plant_robot : PPRRobot
        The plant's own model (mismatch allowed).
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
    plant = PPRPlant(plant_robot, plan.task.start.as_array(), substeps=substeps,
                     position_noise=position_noise, velocity_noise=velocity_noise, rng=rng)
    dt = 1.0 / rate_hz
    errors, peak = [], 0.0
    try:
        with np.errstate(all='raise'):
            for k in range(int(round((reference.duration + hold_s) * rate_hz))):
                measured = plant.measure()
                controller.observe(k * dt, measured.q, measured.qd, measured.forces)
                output = controller.step(k * dt, measured.q, measured.qd, dt)
                if output.mode is Mode.TRACKING:
                    errors.append(output.position_error_m)
                peak = max(peak, float(np.max(np.abs(output.forces))))
                plant.step(output.forces, dt)
    except (FloatingPointError, ValueError, np.linalg.LinAlgError):
        nan = float('nan')
        return ClosedLoopResult(nan, nan, nan, nan, nan, diverged=True)
    goal = plan.task.goal.as_array()
    goal[2] += 2.0 * math.pi * plan.result.turns
    errors = np.array(errors)
    return ClosedLoopResult(
        final_position_error_m=float(np.hypot(*(plant.q[:2] - goal[:2]))),
        final_angle_error_rad=float(plant.q[2] - goal[2]),
        max_tracking_error_m=float(errors.max()),
        rms_tracking_error_m=float(math.sqrt(np.mean(errors ** 2))), peak_force_n=peak)
