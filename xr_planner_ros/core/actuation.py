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
Timed actuation: efforts that act from a stated instant, and a starved-loop watchdog.

In wall time the controller does not know when a bare command reaches the
plant: the transport and the scheduling of two processes on a busy machine
vary from one to tens of milliseconds, and a control law that predicts the
robot to the instant its effort acts is sensitive to that instant. So in
wall time each command also states its *effect time*: the control instant
plus a fixed actuation lead (``controller.actuation_lead_s``), longer than
the usual transport. The plant holds each effort from its effect time to
the next one's, so both ends of the loop share one timeline; the
controller predicts the robot through the efforts it sent, exactly.

:class:`EffortSchedule` is that timeline, on both sides: the plant follows
it, the controller predicts with it. A command that arrives after its
effect time acts from its arrival (the plant counts it as late).

:class:`StarvationWatchdog` tells a dead state stream from the
controller's own stall: after a pause of the whole process the state
waiting in its queue is older than any timeout, through no fault of the
plant, so only the time the loop ran without a new state counts.
"""

import collections
from dataclasses import dataclass
import math

import numpy as np

from .units import NS_PER_S

# Topic of the timed commands (trajectory_msgs/JointTrajectory, one point:
# the efforts and, in the header stamp, the instant they act from), relative
# to the controller's namespace.
TIMED_COMMAND_TOPIC = 'controller/effort_trajectory'
# Measurements are carried forward, and the compensator over a gap between
# steps, by at most this long [s] (older states are a fault in the nodes).
PREDICTION_MAX_S = 0.1
# Longest actuation lead (controller.actuation_lead_s) [s]: a state carried to
# the instant its effort acts must stay within PREDICTION_MAX_S, age included.
MAX_ACTUATION_LEAD_S = 0.5 * PREDICTION_MAX_S
# Largest number of preview points a timed command may carry (controller.preview_steps).
MAX_PREVIEW_STEPS = 40
# A motion starts with the step whose effort (on the grid) would act less
# than this long (at least a period) before the motion's start; its effort
# acts at the start exactly. A step that comes this much late still starts
# the motion on time [s].
START_AHEAD_S = 0.03
# Entries a schedule keeps: a command with its longest preview and the end
# of its motion, several times over.
SCHEDULE_SIZE = 4 * (MAX_PREVIEW_STEPS + 2)


@dataclass(frozen=True)
class Segment:
    """An interval ``[start, end)`` over which one effort acts."""

    start: float
    end: float
    efforts: np.ndarray

    @property
    def duration(self):
        """Return the length of the interval [s]."""
        return self.end - self.start


@dataclass(frozen=True)
class PreviewPoint:
    """
    One more effort of a timed command, acting ``offset_s`` after the command's own.

    Attributes
    ----------
    offset_s : float
        Time from the command's effect instant to this effort's [s], positive.
    efforts : numpy.ndarray
        One effort per active joint.

    """

    offset_s: float
    efforts: np.ndarray


class EffortSchedule:
    """
    Efforts in effect over time: each from its effect time to the next one's.

    Parameters
    ----------
    active_count : int
        Efforts per entry (one per active joint).
    size : int
        Entries kept (the oldest are forgotten).
    hold_s : float
        After the last entry's effect time (a command's last preview point),
        its effort holds this long; then the effort is zero (the plant's
        command timeout). Infinite by default.

    """

    def __init__(self, active_count, size=SCHEDULE_SIZE, hold_s=math.inf):
        self.zero = np.zeros(active_count)
        self.hold_s = hold_s
        self._entries = collections.deque(maxlen=size)

    def __len__(self):
        """Return the number of entries kept."""
        return len(self._entries)

    @property
    def last_time(self):
        """Return the effect time of the latest entry (None when empty)."""
        return self._entries[-1][0] if self._entries else None

    def add(self, t, efforts):
        """
        Make ``efforts`` act from time ``t``.

        Entries at or after ``t`` are superseded and dropped (a new command
        replaces those not yet in effect).
        """
        while self._entries and self._entries[-1][0] >= t:
            self._entries.pop()
        self._entries.append((float(t), np.asarray(efforts, float)))

    def in_effect(self, t):
        """Return the effort acting at time ``t`` (zero before the first entry)."""
        current = self.zero
        for index, (start, efforts) in enumerate(self._entries):
            if start > t:
                break
            current = efforts
            if index == len(self._entries) - 1 and t >= start + self.hold_s:
                current = self.zero
        return current

    def segments(self, start, end, before=None):
        """
        Split ``[start, end)`` into intervals of constant effort.

        Parameters
        ----------
        start, end : float
            The interval [s].
        before : numpy.ndarray, optional
            The effort before the first entry kept (default zero).

        Returns
        -------
        list of Segment
            In time order, covering the interval; empty if ``end <= start``.

        """
        if not end > start:
            return []
        current = self.zero if before is None else np.asarray(before, float)
        changes = []
        for t, efforts in self._entries:
            if t <= start:
                current = efforts
            elif t < end:
                changes.append((t, efforts))
            else:
                break
        if self._entries:
            release = self._entries[-1][0] + self.hold_s
            if release <= start:
                current = self.zero
            elif release < end:
                changes.append((release, self.zero))
        segments = []
        for t, efforts in changes:
            if t > start:
                segments.append(Segment(start, t, current))
            start, current = max(start, t), efforts
        segments.append(Segment(start, end, current))
        return segments

    def forget_before(self, t):
        """Drop the entries that ended before ``t`` (the one in effect at ``t`` stays)."""
        while len(self._entries) > 1 and self._entries[1][0] <= t:
            self._entries.popleft()


class StarvationWatchdog:
    """
    Time the control loop ran without a new state, its own stalls not counted.

    Each control step adds its interval since the previous one, at most
    ``step_s`` (a step that comes late was stalled itself, and could not
    have received anything); a new state resets the count.

    Parameters
    ----------
    step_s : float
        The control period [s].

    """

    def __init__(self, step_s):
        self.step_s = step_s
        self.starved_s = 0.0
        self._last_step = None

    def state_received(self):
        """Reset the count: a new state arrived."""
        self.starved_s = 0.0

    def stepped(self, t):
        """Count a control step at time ``t`` [s]; return the starved time [s]."""
        if self._last_step is not None:
            self.starved_s += min(max(t - self._last_step, 0.0), self.step_s)
        self._last_step = t
        return self.starved_s


class EffectGrid:
    """
    Effect instants of timed commands on the grid of the control timer.

    The law averages each effort over one period (zero-order hold), so the
    efforts must act over equal periods. A timer callback comes a little
    late, by a varying amount, and an effort acting at its call time plus
    the lead would act over unequal periods. Instead each step's effort acts
    one lead after the step's *nominal* instant (the timer's grid point at
    or before the call): the plant holds efforts over equal periods whatever
    the delays. A callback late by a period or more has the next grid point
    (the preview of the step before covered the one it missed); the step
    after it, whose point is taken, has none (:meth:`effect_ns` returns
    None) and sends nothing. A motion's first command, sent a little ahead
    to act at the motion's start exactly, takes the grid points before it
    (:meth:`take`).

    Parameters
    ----------
    origin_ns : int
        An instant of the timer's grid (its start) [ns].
    period_ns : int
        The control period [ns], positive.

    """

    def __init__(self, origin_ns, period_ns):
        if not period_ns > 0:
            raise ValueError(f'the control period must be positive, got {period_ns} ns')
        self.origin_ns = int(origin_ns)
        self.period_ns = int(period_ns)
        self.last_ns = None

    def effect_ns(self, now_ns, lead_ns):
        """
        Return the effect instant of a step called at ``now_ns``, or None if it is taken.

        It is the step's nominal instant plus ``lead_ns`` or, when the lead
        is shorter than the delay, the first such grid instant not passed.
        Instants taken further ahead than a prediction reaches are
        forgotten (the clock went back).
        """
        now_ns = int(now_ns)
        nominal = self.origin_ns + (now_ns - self.origin_ns) // self.period_ns * self.period_ns
        effect = nominal + int(lead_ns)
        if effect < now_ns:
            effect += -(-(now_ns - effect) // self.period_ns) * self.period_ns
        taken = self.last_ns is not None and effect <= self.last_ns
        if taken and self.last_ns - effect <= PREDICTION_MAX_S * NS_PER_S:
            return None
        self.last_ns = effect
        return effect

    def take(self, until_ns):
        """Mark the grid instants up to ``until_ns`` taken: a command acts from then."""
        until_ns = int(until_ns)
        self.last_ns = until_ns if self.last_ns is None else max(self.last_ns, until_ns)
