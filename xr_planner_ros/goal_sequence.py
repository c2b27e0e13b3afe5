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
``xr-demo`` with several goals: each sent mid-motion of the previous one.

The demo sends the first goal as usual. Each next goal is sent once the
motion in progress (the latest ``reference``) has run ``switch_fraction`` of
its duration, or at once if that instant has passed (the previous goal
brought no new motion). The demo then waits for the planner's answer to it:

* a ``planner/replan_events`` status (``splice``, ``splice_refused``) naming
  that goal (see docs/replanning.md for the contract);
* a new ``reference`` ending at that goal;
* a refusal or failure in the planner's log (``/rosout``): a planner that
  plans only from rest refuses a goal that arrives mid-motion;

or for :data:`ANSWER_TIMEOUT_S`. After the last goal it waits until the
latest reference has ended and the settling time has passed. Each goal's
outcome is resolved from what was seen; the ``replan_events`` of the run
(also recoveries) are counted.
"""

from dataclasses import asdict, dataclass
from enum import Enum
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Pose2D
import numpy as np
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .core.replanning import GoalStatus, REPLAN_EVENTS_TOPIC, ReplanEvent as ReplanEventName
from .core.units import NS_PER_S
from .nodes.conversions import axis_samples
from .nodes.planner import PlannerState

ROSOUT_TOPIC = '/rosout'
PLANNER_NODE = 'planner'
EVENT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
ANSWER_TIMEOUT_S = 60.0
DEFAULT_SWITCH_FRACTION = 0.5
GOAL_MATCH_TOL = 1e-6
GOAL_KEYS = ('goal_x', 'goal_y', 'goal_theta')
# Planner log lines that answer a goal with no plan (see nodes/planner.py).
REFUSAL_PREFIXES = ('refused:', 'failed:')


class GoalOutcome(Enum):
    """What became of one goal of a sequence."""

    PLANNED = 'planned'             # a reference to it arrived (no splice event seen)
    SPLICED = 'spliced'             # planner reported a splice to it
    SPLICE_REFUSED = 'splice refused'
    REFUSED = 'refused'             # planner refused or failed it (log), no plan
    NO_ANSWER = 'no answer'


@dataclass(frozen=True)
class ReplanEvent:
    """One ``planner/replan_events`` status as received."""

    name: str
    level: int
    message: str
    stamp_ns: int
    goal: tuple


@dataclass(frozen=True)
class PlannerLogLine:
    """One ``/rosout`` line of the planner, with its wall receive time."""

    received_s: float
    message: str


@dataclass
class GoalRecord:
    """One goal of a sequence and its outcome."""

    goal: tuple
    sent_wall_s: float = math.nan
    outcome: str = GoalOutcome.NO_ANSWER.value
    reason: str = ''
    T: float = math.nan


def check_switch_fraction(value):
    """
    Return ``value`` if it is a usable switch fraction.

    Raises
    ------
    ValueError
        Not a number strictly between 0 and 1.

    """
    fraction = float(value)
    if not 0.0 < fraction < 1.0:
        raise ValueError(f'--switch-fraction must be strictly between 0 and 1, got {value!r}')
    return fraction


def _status_value(values, key, convert):
    try:
        return convert(values[key])
    except (KeyError, ValueError):
        return None


class ReplanWatch:
    """
    Subscriptions of the demo monitor to the planner's replanning events and log.

    Parameters
    ----------
    node : rclpy.node.Node
        The monitor node (in the nodes' namespace).

    """

    def __init__(self, node):
        self.node = node
        self.events = []
        self.log = []
        namespace = node.get_namespace().strip('/')
        self.planner_logger = '.'.join(part for part in (namespace.replace('/', '.'),
                                                         PLANNER_NODE) if part)
        node.create_subscription(DiagnosticStatus, REPLAN_EVENTS_TOPIC, self._on_event,
                                 EVENT_QOS)
        node.create_subscription(Log, ROSOUT_TOPIC, self._on_log, EVENT_QOS)

    def _on_event(self, msg):
        values = {kv.key: kv.value for kv in msg.values}
        goal = tuple(_status_value(values, key, float) for key in GOAL_KEYS)
        level = msg.level if isinstance(msg.level, int) else int.from_bytes(msg.level, 'little')
        self.events.append(ReplanEvent(name=msg.name, level=level, message=msg.message,
                                       stamp_ns=_status_value(values, 'stamp_ns', int) or 0,
                                       goal=goal))

    def _on_log(self, msg):
        if msg.name == self.planner_logger:
            self.log.append(PlannerLogLine(time.monotonic(), msg.msg))

    def counts(self):
        """Count the events of each contract name (all four keys present)."""
        counts = {name.value: 0 for name in ReplanEventName}
        for event in self.events:
            if event.name in counts:
                counts[event.name] += 1
        return counts

    def summary(self):
        """JSON-ready figures: counts and the events themselves."""
        return {'replan_counts': self.counts(),
                'replan_events': [asdict(event) for event in self.events]}


def same_goal(a, b, tol=GOAL_MATCH_TOL):
    """Whether two ``(x, y, theta)`` goals are the same (theta modulo a turn)."""
    if a is None or b is None or any(v is None for v in (*a, *b)):
        return False
    dtheta = math.remainder(float(a[2]) - float(b[2]), 2.0 * math.pi)
    return abs(a[0] - b[0]) <= tol and abs(a[1] - b[1]) <= tol and abs(dtheta) <= tol


def reference_goal(received):
    """Return the final ``(x, y, theta)`` of a received reference."""
    end = received.reference.at(received.reference.duration).value
    return tuple(float(v) for v in end[:3])


def planner_busy(monitor):
    """Whether the planner's latest /diagnostics status says it is planning (a recovery, say)."""
    return (monitor.planner_status or {}).get('state') == PlannerState.PLANNING.value


def planner_done(monitor):
    """
    Whether the planner is done with the latest goal: not planning, and the goal not active.

    A goal is active until the planner finds it reached (``replan.settle_s``
    after its motion) or gives it up (no plan, the recovery limit): a
    correction it will try next keeps it active.
    """
    status = monitor.planner_status or {}
    return not planner_busy(monitor) and status.get('goal_status') != GoalStatus.ACTIVE.value


def reference_end_ns(received, settle_s=0.0):
    """Stamp at which a received reference (plus ``settle_s``) ends."""
    return received.start_ns + int(round((received.reference.duration + settle_s) * NS_PER_S))


class SequenceDriver:
    """
    Send a goal sequence through a :class:`~xr_planner_ros.demo_processes.DemoMonitor`.

    Parameters
    ----------
    monitor : DemoMonitor
        Started monitor; it keeps the latest ``reference`` and the states.
    watch : ReplanWatch
        The monitor's replanning subscriptions.
    processes : dict
        Node processes (the monitor stops waiting if one dies).
    switch_fraction : float
        Part of the motion in progress after which the next goal is sent.

    """

    def __init__(self, monitor, watch, processes, switch_fraction):
        self.monitor = monitor
        self.watch = watch
        self.processes = processes
        self.switch_fraction = check_switch_fraction(switch_fraction)
        self.references = []   # every distinct reference message seen, in order
        self.method = ''       # the planner's method for the first plan
        self._last_msg = None

    def _note_reference(self):
        msg = self.monitor.reference_msg
        if msg is not None and msg is not self._last_msg:
            self._last_msg = msg
            self.references.append(self.monitor.reference)
        return self.references[-1] if self.references else None

    def _spin_until(self, condition, deadline):
        def observed():
            self._note_reference()
            status = self.monitor.planner_status or {}
            if not self.method and status.get('state') == 'planned':
                self.method = status.get('method', '')
            return condition()
        self.monitor.spin_until(observed, deadline, self.processes)

    def send(self, record):
        """Publish one goal."""
        x, y, theta = record.goal
        record.sent_wall_s = time.monotonic()
        self.monitor.goal_pub.publish(Pose2D(x=float(x), y=float(y), theta=float(theta)))

    def wait_first_plan(self, record, deadline):
        """Wait for the first goal's reference (a refusal raises, as for one goal)."""
        def planned():
            status = self.monitor.planner_status or {}
            if status.get('state') in ('failed', 'refused'):
                raise RuntimeError(f"planner: {status.get('reason')}")
            return bool(self.references)
        self._spin_until(planned, deadline)

    def wait_answer(self, record, count_before, deadline):
        """Wait until the planner answered ``record``'s goal, or the answer timeout."""
        log_before = len(self.watch.log)
        events_before = len(self.watch.events)
        answer_deadline = min(deadline, time.monotonic() + ANSWER_TIMEOUT_S)

        def answered():
            new_refs = self.references[count_before:]
            if any(same_goal(reference_goal(ref), record.goal) for ref in new_refs):
                return True
            if any(same_goal(event.goal, record.goal) and event.name in (
                    ReplanEventName.SPLICE.value, ReplanEventName.SPLICE_REFUSED.value)
                   for event in self.watch.events[events_before:]):
                return True
            return any(line.message.startswith(REFUSAL_PREFIXES)
                       for line in self.watch.log[log_before:])
        try:
            self._spin_until(answered, answer_deadline)
        except TimeoutError:
            if time.monotonic() >= deadline:
                raise

    def wait_switch_point(self, deadline):
        """Wait until the motion in progress has run ``switch_fraction`` of its duration."""
        current = self.references[-1]
        switch_ns = current.start_ns + int(round(
            self.switch_fraction * current.reference.duration * NS_PER_S))
        self._spin_until(lambda: self.monitor.states[-1].stamp_ns >= switch_ns, deadline)

    def wait_end(self, settle_s, deadline):
        """Wait until the latest reference has ended plus ``settle_s``, and no plan is made."""
        self._spin_until(lambda: self.monitor.states[-1].stamp_ns >= reference_end_ns(
            self.references[-1], settle_s) and self.monitor.controller_status is not None
            and planner_done(self.monitor), deadline)

    def run(self, goals, settle_s, deadline):
        """Drive the whole sequence; return the :class:`GoalRecord` list."""
        records = [GoalRecord(goal=tuple(float(v) for v in goal)) for goal in goals]
        self.send(records[0])
        self.wait_first_plan(records[0], deadline)
        for record in records[1:]:
            self.wait_switch_point(deadline)
            count_before = len(self.references)
            self.send(record)
            self.wait_answer(record, count_before, deadline)
        self.wait_end(settle_s, deadline)
        for index, record in enumerate(records):
            resolve_outcome(record, records[index + 1:], self.references, self.watch)
        return records


def resolve_outcome(record, later, references, watch):
    """Set ``record``'s outcome, reason and T from what the run saw."""
    events = [event for event in watch.events if same_goal(event.goal, record.goal)]
    planned = [ref for ref in references if same_goal(reference_goal(ref), record.goal)]
    if planned:
        record.T = float(planned[0].reference.duration)
    spliced = [e for e in events if e.name == ReplanEventName.SPLICE.value]
    refused = [e for e in events if e.name == ReplanEventName.SPLICE_REFUSED.value]
    if spliced:
        record.outcome, record.reason = GoalOutcome.SPLICED.value, spliced[0].message
    elif planned:
        record.outcome = GoalOutcome.PLANNED.value
    elif refused:
        record.outcome, record.reason = GoalOutcome.SPLICE_REFUSED.value, refused[0].message
    else:
        until = min((r.sent_wall_s for r in later), default=math.inf)
        lines = [line.message for line in watch.log
                 if record.sent_wall_s <= line.received_s < until
                 and line.message.startswith(REFUSAL_PREFIXES)]
        if lines:
            record.outcome = GoalOutcome.REFUSED.value
            record.reason = lines[0].split(':', 1)[1].strip()


def active_reference_errors(states, references, robot=None):
    """Passive-axis position errors of joint states against the reference active at each."""
    errors = []
    starts = [ref.start_ns for ref in references]
    for state in states:
        index = int(np.searchsorted(starts, state.stamp_ns, side='right')) - 1
        if index < 0:
            continue
        ref = references[index]
        t = (state.stamp_ns - ref.start_ns) / NS_PER_S
        if t <= ref.reference.duration:
            desired = ref.reference.at(t).value
            axis = axis_samples(robot, state.q).q[0]
            errors.append(math.hypot(*(desired[:2] - axis[:2])))
    return np.array(errors)


def goal_records_json(records):
    """JSON-ready list of the goal records."""
    return [{'goal': list(r.goal), 'outcome': r.outcome, 'reason': r.reason, 'T': r.T}
            for r in records]


def goal_lines(summary):
    """Summary lines of a sequence: one per goal, then the replanning counts."""
    lines = []
    for index, record in enumerate(summary.get('goals') or (), start=1):
        x, y, theta = record['goal']
        reason = f" ({record['reason']})" if record['reason'] else ''
        lines.append(f'goal {index} ({x:g}, {y:g}, {math.degrees(theta):g} deg): '
                     f"{record['outcome']}{reason}")
    counts = summary.get('replan_counts')
    if counts:
        lines.append('replanning: ' + ', '.join(f'{name} {n}' for name, n in counts.items()))
    return lines
