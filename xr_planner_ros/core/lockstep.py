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
Lockstep: the deterministic handshake of the controller and the simulated plant.

In lockstep the plant publishes a state and waits; the controller answers
each state with one command, and each command steps the plant by one
period, after which it publishes the next state. Simulated time (the
plant's ``/clock``) starts at :data:`SIM_START_NS`, so a run is the same on
a loaded machine.

- Plant side (:class:`PlantLockstep`): until the first command arrives the
  plant repeats its first state every :data:`HANDSHAKE_PERIOD_S` (the
  controller may not have subscribed yet).
- Controller side (:class:`ControllerLockstep`): each state is answered
  once. A repeat of the last answered state soon after the answer crossed
  it on the way and is ignored (answering twice would step the plant
  twice); a repeat :data:`ANSWER_LOST_S` after the answer means it was
  lost, and it is sent again. A stamp that goes back means the plant
  restarted: counting starts again.
- :func:`lockstep_parameters` are the parameters that put a node in
  lockstep; the launch file and ``xr-demo`` write them with
  :func:`write_node_overrides`.
"""

import enum
import os
from pathlib import Path
import tempfile

import yaml

from .units import NS_PER_S

# Simulated time starts at 1 s: some ROS tools treat time 0 as "no clock yet".
SIM_START_NS = NS_PER_S
# The plant repeats its first state this often until a command answers it [s].
HANDSHAKE_PERIOD_S = 0.2
# A repeated state this long after the answer means the answer was lost [s]
# (well above HANDSHAKE_PERIOD_S, so a repeat that crossed it is not resent).
ANSWER_LOST_S = 1.0
# A state at most this many periods after the last answered one continues
# the simulation with no time lost.
NEXT_STEP_PERIODS = 1.5
# Simulated time runs faster than real time in lockstep: the planner starts a
# reference this long after publishing it [s], so that the (large) message
# reaches the controller before its start also on a loaded machine.
LOCKSTEP_START_DELAY_S = 3.0
# The nodes that take part in a lockstep run.
LOCKSTEP_NODES = ('plant', 'controller', 'planner')


class Answer(enum.Enum):
    """What the controller does with a lockstep state."""

    STEP = 'step'
    """A new state: run one control step and send its command."""
    RESEND = 'resend'
    """The answer to this state was lost: send the same command again."""
    IGNORE = 'ignore'
    """A repeat that crossed the answer on the way: send nothing."""


class ControllerLockstep:
    """
    The controller's side of the handshake: answer each state exactly once.

    Parameters
    ----------
    period_s : float
        Control period, the plant's step [s].
    answer_lost_s : float
        Steady time after an answer when a repeat of the same state means
        the answer was lost [s].
    next_step_periods : float
        A state at most this many periods after the last answered one
        continues the simulation (see :meth:`continues`).

    Attributes
    ----------
    last_stamp_ns : int or None
        Stamp of the last state answered; None before the first one and
        after the plant restarted.
    last_answer_ns : int
        Steady time of the last answer sent [ns].

    """

    def __init__(self, period_s, answer_lost_s=ANSWER_LOST_S,
                 next_step_periods=NEXT_STEP_PERIODS):
        self.period_s = float(period_s)
        self.answer_lost_s = float(answer_lost_s)
        self.next_step_periods = float(next_step_periods)
        self.last_stamp_ns = None
        self.last_answer_ns = 0

    def continues(self, stamp_ns):
        """
        Whether a state is the step after the last one answered (no time lost).

        A plant that was only paused, or a controller that was starved,
        comes back with the next step: simulated time stood still and the
        robot did not move.
        """
        if self.last_stamp_ns is None:
            return False
        step_s = (stamp_ns - self.last_stamp_ns) / NS_PER_S
        return 0.0 < step_s <= self.next_step_periods * self.period_s

    def receive(self, stamp_ns, now_ns, can_resend):
        """
        Decide how to answer the state stamped ``stamp_ns``, received at steady ``now_ns``.

        Parameters
        ----------
        stamp_ns : int
            The state's stamp (simulated time) [ns].
        now_ns : int
            Steady time of its arrival [ns].
        can_resend : bool
            Whether there is an answer to send again.

        Returns
        -------
        Answer
            :attr:`Answer.STEP` records the state as answered at ``now_ns``;
            :attr:`Answer.RESEND` records the resend at ``now_ns``.

        """
        if self.last_stamp_ns is not None and stamp_ns < self.last_stamp_ns:
            self.last_stamp_ns = None
        if self.last_stamp_ns is not None and stamp_ns == self.last_stamp_ns:
            lost = (now_ns - self.last_answer_ns) / NS_PER_S > self.answer_lost_s
            if lost and can_resend:
                self.last_answer_ns = now_ns
                return Answer.RESEND
            return Answer.IGNORE
        self.last_stamp_ns = stamp_ns
        self.last_answer_ns = now_ns
        return Answer.STEP


class PlantLockstep:
    """
    The plant's side of the handshake: one step per command, first state repeated.

    Attributes
    ----------
    commands : int
        Commands received so far.

    """

    def __init__(self):
        self.commands = 0

    @property
    def handshaking(self):
        """Whether no command came yet (the first state is repeated)."""
        return self.commands == 0

    def commanded(self):
        """Count one command (in lockstep each steps the plant by one period)."""
        self.commands += 1


def lockstep_parameters(node_name, lockstep):
    """
    Parameters that put one node of :data:`LOCKSTEP_NODES` in (or out of) lockstep.

    Simulated time for all; the plant and controller in lockstep mode; the
    planner, in lockstep, with :data:`LOCKSTEP_START_DELAY_S`.
    """
    values = {'use_sim_time': bool(lockstep)}
    if node_name in ('plant', 'controller'):
        values[f'{node_name}.lockstep'] = bool(lockstep)
    elif lockstep:
        values['planner.start_delay_s'] = LOCKSTEP_START_DELAY_S
    return values


def node_override_document(values_by_node):
    """
    ROS parameter document with one ``/**/<node>`` section per node.

    A configuration file's node sections take precedence over plain
    parameters, so overrides use the same section names in a later file.
    """
    return {f'/**/{name}': {'ros__parameters': dict(values)}
            for name, values in values_by_node.items()}


def write_node_overrides(path, values_by_node):
    """Write :func:`node_override_document` of ``values_by_node`` to ``path``; return it."""
    path = Path(path)
    path.write_text(yaml.safe_dump(node_override_document(values_by_node)), encoding='utf-8')
    return path


def shared_node_overrides(values_by_node, label, directory=None):
    """
    Write node overrides to one file per ``label`` and user; return its path.

    For overrides that depend only on ``label`` (e.g. the timing mode), so
    every run can use the same file and none is left behind. The file is
    replaced atomically: concurrent runs read a whole file.

    Parameters
    ----------
    values_by_node : dict
        ``{node name: {parameter: value}}``.
    label : str
        Names the file with the user id, e.g. ``lockstep``.
    directory : path, optional
        Where the file goes (default: the system's temporary directory).

    """
    directory = Path(tempfile.gettempdir() if directory is None else directory)
    path = directory / f'xr_planner_overrides_{label}_{os.getuid()}.yaml'
    handle, scratch = tempfile.mkstemp(prefix=f'.{path.name}.', dir=directory)
    os.close(handle)
    try:
        write_node_overrides(scratch, values_by_node)
        os.replace(scratch, path)
    except BaseException:
        Path(scratch).unlink(missing_ok=True)
        raise
    return path
