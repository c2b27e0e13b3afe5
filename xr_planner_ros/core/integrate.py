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
The classical fourth-order Runge-Kutta step, used wherever the loop integrates.

The plant (:mod:`.plant`), the controller's predictions
(:mod:`.controller`) and the closed-loop simulation integrate with this one
step, so that they agree to round-off on the same model.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RK4Step:
    """
    One Runge-Kutta step.

    Attributes
    ----------
    state : numpy.ndarray
        The state at the end of the step.
    stages : tuple
        What the rate function returned at the four stages, in order.

    """

    state: np.ndarray
    stages: tuple


def _same(rate_value):
    """Return the rate value itself: the rate function returns a derivative."""
    return rate_value


def rk4_step(rate, state, h, t=0.0, first=None, derivative=_same):
    """
    Advance ``state`` by ``h`` with one classical RK4 step.

    Parameters
    ----------
    rate : callable
        ``rate(t, state)``; returns the derivative, or an object from which
        ``derivative`` extracts it (e.g. a control law with its outputs).
    state : numpy.ndarray
        State at ``t``.
    h : float
        Step [s].
    t : float
        Time at the start of the step [s].
    first : object, optional
        ``rate(t, state)`` when the caller already has it.
    derivative : callable
        Maps a rate value to the derivative array.

    Returns
    -------
    RK4Step
        The new state and the four stage values.

    """
    k1 = rate(t, state) if first is None else first
    d1 = derivative(k1)
    k2 = rate(t + 0.5 * h, state + 0.5 * h * d1)
    d2 = derivative(k2)
    k3 = rate(t + 0.5 * h, state + 0.5 * h * d2)
    d3 = derivative(k3)
    k4 = rate(t + h, state + h * d3)
    d4 = derivative(k4)
    new = state + (h / 6.0) * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    return RK4Step(state=new, stages=(k1, k2, k3, k4))


def simpson_average(values):
    """Average of a quantity over an RK4 step from its four stage values."""
    v1, v2, v3, v4 = values
    return (v1 + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
