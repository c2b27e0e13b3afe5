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
Helpers shared by the ROS-level node tests (this module holds no tests).

The node tests build their nodes in-process on the ``ros_context`` and
``spinning`` fixtures of ``conftest.py`` (one ``LeanExecutor``
spinning every node in a background thread), or start the real entry points
as subprocesses. Everything here is plain functions and small classes; the
fixtures live in the test modules.
"""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose2D
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from waiting import wait_until
from xr_planner_ros.core.lockstep import LOCKSTEP_NODES, lockstep_parameters
from xr_planner_ros.core.lockstep import write_node_overrides
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.network import is_confined
from xr_planner_ros.nodes.conversions import time_msg, to_ns
from xr_planner_ros.nodes.qos import DIAGNOSTICS_QOS, GOAL_QOS

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
CONFIG_FILE = PACKAGE_ROOT / 'config' / 'ppr.yaml'
PARAMS_FILE_ARGS = ['--ros-args', '--params-file', str(CONFIG_FILE)]
PROCESS_STOP_TIMEOUT_S = 15.0

PAPER_START = (0.5, 1.0, 0.0)
PAPER_GOAL = (1.5, 2.0, math.pi / 4.0)
GOAL_POSITION_TOL_M = 1e-3
GOAL_ANGLE_TOL_RAD = math.radians(0.1)
HOLD_TIME_S = 2.0
# In lockstep the simulation runs on (about twice real time here) while the planner
# samples, builds and publishes the 883-point reference and the controller receives it;
# under load that took up to 1.8 s of simulated time, more than the configured
# planner.start_delay_s (0.5 s), and the controller then rejects the reference as
# starting in the past. The closed-loop tests run with the launch file's and the
# demo's lockstep parameters, whose start delay survives the load.
LOCKSTEP_PARAMETERS = {name: lockstep_parameters(name, True) for name in LOCKSTEP_NODES}


def assert_ros_isolated(settings):
    """Fail unless ROS traffic is confined to loopback and the session's own domain."""
    assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
    assert is_confined(os.environ)
    assert os.environ.get('ROS_DOMAIN_ID') == settings['ROS_DOMAIN_ID']
    assert os.environ['ROS_DOMAIN_ID'] not in ('', '0')


def unique_namespace(label):
    """
    Namespace of one test, unique to this session.

    A session's ROS domain comes from its pid modulo 100, so two sessions can
    share a domain; the pid in the namespace keeps their topics apart.
    """
    return f'/{label}_{os.getpid()}'


def parameters(values):
    """``rclpy`` parameter overrides from a ``{name: value}`` dict."""
    return [Parameter(name, value=value) for name, value in values.items()]


def make_node(ros_context, factory, namespace, overrides=None):
    """Build one package node on ``ros_context`` with the parameter file and overrides."""
    return factory(context=ros_context, namespace=namespace, cli_args=PARAMS_FILE_ARGS,
                   parameter_overrides=parameters(overrides or {}))


def clock_started(node):
    """Whether a node's ROS clock runs (with ``use_sim_time``: a ``/clock`` arrived)."""
    return node.get_clock().now().nanoseconds > 0


def seconds(ns):
    """Seconds of a nanosecond count."""
    return ns / NS_PER_S


class TopicLog:
    """Every message of one topic, with the receiving node's clock at arrival."""

    def __init__(self, node, msg_type, topic, qos):
        self.node = node
        self.messages = []
        self.arrivals_ns = []
        self.subscription = node.create_subscription(msg_type, topic, self._on_message, qos)

    def _on_message(self, msg):
        self.arrivals_ns.append(self.node.get_clock().now().nanoseconds)
        self.messages.append(msg)

    @property
    def last(self):
        """Return the latest message, or None."""
        return self.messages[-1] if self.messages else None

    def wait_for_count(self, count, timeout_s):
        """Wait until ``count`` messages arrived; return the latest."""
        wait_until(lambda: len(self.messages) >= count, timeout_s,
                   f'{count} message(s) on {self.subscription.topic_name}')
        return self.messages[-1]


class StatusLog:
    """
    The ``/diagnostics`` statuses of one node of one namespace.

    Each entry is ``(level, message, values)``; ``level`` is the one-byte
    ``bytes`` value of ``DiagnosticStatus`` and ``values`` a ``{key: text}``
    dict; ``stamps_ns`` holds the header stamps, in the same order.
    """

    def __init__(self, node, node_name, role):
        self.namespace = node.get_namespace()
        self.name = f'{node_name}: {role}'
        self.entries = []
        self.stamps_ns = []
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_array,
                                 DIAGNOSTICS_QOS)

    def _on_array(self, msg):
        for status in msg.status:
            if status.name == self.name and status.hardware_id == self.namespace:
                values = {kv.key: kv.value for kv in status.values}
                self.stamps_ns.append(stamp_ns(msg))
                self.entries.append((status.level, status.message, values))

    def clock_started(self):
        """Whether the node has stamped a status with a started clock (time > 0)."""
        return any(stamp > 0 for stamp in self.stamps_ns)

    def wait_for(self, predicate, timeout_s, what, since=0):
        """Wait for an entry from index ``since`` on that satisfies ``predicate``; return it."""
        def match():
            for entry in self.entries[since:]:
                if predicate(*entry):
                    return entry
            return None
        return wait_until(match, timeout_s, f'{self.name} diagnostics: {what}')

    def wait_for_value(self, key, value, timeout_s, since=0):
        """Wait for an entry whose ``key`` equals ``value``; return it."""
        return self.wait_for(lambda level, message, values: values.get(key) == value,
                             timeout_s, f'{key} == {value!r}', since)


def goal_message(pose):
    """``geometry_msgs/Pose2D`` of an ``(x, y, theta)`` tuple."""
    return Pose2D(x=float(pose[0]), y=float(pose[1]), theta=float(pose[2]))


def make_probe(ros_context, namespace, name='probe', use_sim_time=False):
    """Plain test-side node in ``namespace`` with a goal publisher as ``probe.goal_pub``."""
    node = Node(name, context=ros_context, namespace=namespace,
                parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
    node.goal_pub = node.create_publisher(Pose2D, 'goal', GOAL_QOS)
    return node


def rest_state_message(pose, stamp):
    """``JointState`` (no effort) of the robot at rest at ``pose``, stamped ``stamp`` [ns]."""
    msg = JointState()
    msg.header.stamp = time_msg(stamp)
    msg.name = ['x', 'y', 'theta']
    msg.position = [float(v) for v in pose]
    msg.velocity = [0.0, 0.0, 0.0]
    return msg


def pose_error(state, goal):
    """Position [m] and angle [rad] distance of a ``MeasuredState`` from a goal tuple."""
    position = math.hypot(state.q[0] - goal[0], state.q[1] - goal[1])
    return position, abs(state.q[2] - goal[2])


def stamp_ns(msg):
    """Header stamp of a message in nanoseconds."""
    return to_ns(msg.header.stamp)


def wait_past_hold(states, received, timeout_s):
    """Wait until the states' simulated time reaches the reference's T + hold; return it [ns]."""
    T = received.reference.duration
    end_ns = received.start_ns + int(round((T + HOLD_TIME_S) * NS_PER_S))
    wait_until(lambda: stamp_ns(states.last) >= end_ns, timeout_s,
               'simulated time to reach T + 2 s')
    return end_ns


def first_state_at_or_after(states, stamp):
    """Return the first ``JointState`` stamped at or after ``stamp`` [ns]."""
    return next(msg for msg in states.messages if stamp_ns(msg) >= stamp)


def console_script(name):
    """
    Command of an installed entry point, or ``python -m`` of its module.

    The package's console scripts (``planner``, ``controller``, ``plant``)
    sit next to the interpreter of the venv.
    """
    script = Path(sys.executable).with_name(name)
    if script.exists():
        return [str(script)]
    return [sys.executable, '-m', f'xr_planner_ros.nodes.{name}']


def write_override_file(path, overrides):
    """
    Write ``{node: {parameter: value}}`` as a ROS parameter file; return its path.

    The configuration's ``/**/<node>`` sections take precedence over plain
    ``-p`` arguments, so node parameters are overridden with a second
    parameter file with the same section names, given after the first.
    """
    return write_node_overrides(path, overrides)


def node_process_command(name, namespace, override_file=None, extra_args=()):
    """Command line of one node entry point with the parameter file(s) and ``namespace``."""
    command = console_script(name) + PARAMS_FILE_ARGS + ['-r', f'__ns:={namespace}']
    if override_file is not None:
        command += ['--params-file', str(override_file)]
    return command + list(extra_args)


def start_process(command, log_path):
    """Start a node process with the test's environment, output to ``log_path``."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    with open(log_path, 'w', encoding='utf-8') as log:
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)


def interrupt(process, timeout_s=PROCESS_STOP_TIMEOUT_S):
    """Send SIGINT (Ctrl-C) and wait; kill if it does not exit. Return the exit code."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        return None
