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
The closed-loop demo's orchestration: processes, goal, monitoring, summary.

Each node runs in its own process (``python -m xr_planner_ros.nodes.<name>``
with the parameter file); an in-process monitor node publishes the goal and
measures the run from ``reference``, ``joint_states`` and ``/diagnostics``.
The monitor and the nodes run with :func:`~xr_planner_ros.network.network_settings`:
by default the loopback-only Fast DDS profile. The robot is the configuration's
(a URDF chain or the PPR robot): the monitor reads ``joint_states`` by its
joint names and measures every error at the passive axis and the link angle.
"""

from dataclasses import dataclass
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose2D
import numpy as np
import rclpy
from rclpy.logging import LoggingSeverity
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
import yaml

from .core.lockstep import LOCKSTEP_NODES, lockstep_parameters, write_node_overrides
from .core.model import PPRRobot
from .core.parameter_files import load_planner_config, parse_override
from .core.parameter_table import (ALL_PLANNER_PARAMS, CONTROLLER_PARAMS, NODE_PARAMS,
                                   PLANNER_NODE_PARAMS, PLANT_PARAMS, spec_table)
from .core.units import NS_PER_S
from .goal_sequence import (active_reference_errors, DEFAULT_SWITCH_FRACTION,
                            goal_records_json, planner_done, reference_end_ns, ReplanWatch,
                            SequenceDriver)
from .network import network_settings
from .nodes.conversions import axis_samples, reference_from_message, state_from_joint_state
from .nodes.qos import DIAGNOSTICS_QOS, GOAL_QOS, REFERENCE_QOS, STATE_QOS

NODES = LOCKSTEP_NODES
EVERY_NODE_PARAM = ALL_PLANNER_PARAMS + PLANNER_NODE_PARAMS + CONTROLLER_PARAMS + PLANT_PARAMS
SPIN_STEP_S = 0.02
STARTUP_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class DemoOptions:
    """
    What the demo runs.

    Attributes
    ----------
    config : str
        ROS parameter file.
    goal : tuple, optional
        ``(x, y, theta_rad)``; default ``task.goal`` of the config.
    next_goals : tuple of tuple
        Goals sent after ``goal``, each mid-motion of the previous one.
    switch_fraction : float
        Part of the motion in progress after which the next goal is sent.
    lockstep : bool
        Deterministic lockstep mode with simulated time.
    rate_hz : float, optional
        Controller and plant rate; default from the config.
    mass_scale : float
        Plant masses relative to the model (mismatch).
    thread_priority : int, optional
        ``SCHED_FIFO`` priority of the controller and the plant (their
        ``thread_priority``); default from the config.
    settle_s : float
        Time after T before the final error is taken.
    timeout_s : float
        Wall-time limit of the whole run.
    namespace : str
        Namespace of the three nodes.
    out_dir : str, optional
        Where node logs go (default: a fresh temporary folder).
    overrides : tuple of str
        ``NAME=VALUE`` ROS parameters passed to every node.
    record : bool
        Record the run to a bag (``<out_dir>/bag``).
    storage : str
        Bag storage: ``mcap`` or ``sqlite3``.
    loopback_profile : bool
        Bind every DDS socket to loopback (the package's Fast DDS profile);
        off: the environment's ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (LOCALHOST
        when unset).

    """

    config: str
    goal: tuple = None
    next_goals: tuple = ()
    switch_fraction: float = DEFAULT_SWITCH_FRACTION
    lockstep: bool = False
    rate_hz: float = None
    mass_scale: float = 1.0
    thread_priority: int = None
    settle_s: float = 2.0
    timeout_s: float = 180.0
    namespace: str = '/xr_demo'
    out_dir: str = None
    overrides: tuple = ()
    record: bool = True
    storage: str = 'mcap'
    loopback_profile: bool = True


class DemoMonitor:
    """In-process node that sends the goal and watches the run."""

    def __init__(self, namespace, use_sim_time, robot):
        self.robot = robot
        self.node = rclpy.create_node(
            'xr_demo_monitor', namespace=namespace,
            parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
        self.node.get_logger().set_level(LoggingSeverity.WARN)
        self.states = []
        self.reference = None
        self.reference_msg = None
        self.planner_status = None
        self.controller_status = None
        self.goal_pub = self.node.create_publisher(Pose2D, 'goal', GOAL_QOS)
        self.node.create_subscription(JointState, 'joint_states', self._on_state, STATE_QOS)
        self.node.create_subscription(JointTrajectory, 'reference', self._on_reference,
                                      REFERENCE_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      DIAGNOSTICS_QOS)

    def _on_state(self, msg):
        self.states.append(state_from_joint_state(msg, self.robot))

    def _on_reference(self, msg):
        self.reference_msg = msg
        self.reference = reference_from_message(msg, self.robot)

    def _on_diagnostics(self, msg):
        namespace = self.node.get_namespace()
        for status in msg.status:
            if status.hardware_id != namespace:
                continue
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(': planner'):
                # A zero stamp: the planner has no clock yet and would refuse a goal.
                if msg.header.stamp.sec or msg.header.stamp.nanosec:
                    self.planner_status = values
            elif status.name.endswith(': controller'):
                self.controller_status = values

    def planner_listens(self):
        """Whether the planner node (not just any node) subscribes to ``goal``."""
        topic = self.node.resolve_topic_name('goal')
        return any(info.node_name == 'planner'
                   for info in self.node.get_subscriptions_info_by_topic(topic))

    def spin_until(self, condition, deadline, processes):
        """Spin until ``condition()`` holds; raise on timeout or a dead node."""
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError('timed out')
            for name, proc in processes.items():
                if proc.poll() is not None:
                    raise RuntimeError(f'node {name} exited with code {proc.returncode}')
            rclpy.spin_once(self.node, timeout_sec=SPIN_STEP_S)

    def destroy(self):
        """Destroy the monitor node."""
        self.node.destroy_node()


def node_overrides(name, options):
    """Parameters the demo sets on one node, over the configuration file."""
    values = lockstep_parameters(name, True) if options.lockstep else {}
    if name in ('plant', 'controller'):
        if options.rate_hz:
            values[f'{name}.rate_hz'] = float(options.rate_hz)
        if options.thread_priority is not None:
            values[f'{name}.thread_priority'] = int(options.thread_priority)
    if name == 'plant':
        values['plant.mass_scale'] = float(options.mass_scale)
    return values


def write_override_file(options, folder):
    """
    Write the demo's per-node overrides as a ROS parameter file.

    Node sections of the configuration file (``/**/<node>``) take precedence
    over plain ``-p`` arguments, so overrides go in a second file, with the
    same section names, passed after the configuration
    (:func:`~xr_planner_ros.core.lockstep.write_node_overrides`).
    """
    values = {name: node_overrides(name, options) for name in NODES}
    table = spec_table(EVERY_NODE_PARAM)
    for text in options.overrides:
        key, value = parse_override(text)
        spec = table.get(key)
        typed = spec.validate(value) if spec is not None else yaml.safe_load(value)
        for node in NODES:
            # A node refuses a parameter file naming what it does not declare.
            if spec is None or key in spec_table(NODE_PARAMS[node]):
                values[node][key] = typed
    return write_node_overrides(Path(folder) / 'demo_overrides.yaml', values)


def node_command(name, options, override_file):
    """Command line of one node process."""
    return [sys.executable, '-m', f'xr_planner_ros.nodes.{name}', '--ros-args',
            '-r', f'__ns:={options.namespace}', '--params-file', options.config,
            '--params-file', str(override_file)]


def start_processes(options, log_dir):
    """Start the three node processes, logs in ``log_dir``."""
    env = network_settings(os.environ, options.loopback_profile).environment(os.environ)
    env['PYTHONUNBUFFERED'] = '1'
    override_file = write_override_file(options, log_dir)
    processes = {}
    for name in NODES:
        log = open(Path(log_dir) / f'{name}.log', 'w', encoding='utf-8')
        processes[name] = subprocess.Popen(node_command(name, options, override_file),
                                           stdout=log,
                                           stderr=subprocess.STDOUT, env=env)
        log.close()
    return processes


def stop_processes(processes):
    """SIGINT every node, then wait; returns their exit codes."""
    for proc in processes.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    codes = {}
    for name, proc in processes.items():
        try:
            codes[name] = proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            codes[name] = proc.wait()
    return codes


def tracking_errors(states, received, T, robot=None):
    """Passive-axis position errors of the joint states against the reference during ``[0, T]``."""
    errors = []
    for state in states:
        t = (state.stamp_ns - received.start_ns) / NS_PER_S
        if 0.0 <= t <= T:
            desired = received.reference.at(t).value
            axis = axis_samples(robot, state.q).q[0]
            errors.append(math.hypot(*(desired[:2] - axis[:2])))
    return np.array(errors)


def demo_robot(config):
    """Return the robot of a :class:`~xr_planner_ros.core.parameter_files.PlannerConfig`."""
    return PPRRobot(config.robot) if config.chain is None else config.chain


def run_demo(options):
    """
    Run the closed-loop demo and return its summary as a dict.

    The dict has ``error`` set (and the other figures NaN) on failure.
    """
    config = load_planner_config(options.config)
    goal = options.goal or (config.goal.x, config.goal.y, config.goal.theta)
    log_dir = Path(options.out_dir or _fresh_dir())
    log_dir.mkdir(parents=True, exist_ok=True)
    network = network_settings(os.environ, options.loopback_profile)
    network.apply(os.environ)
    rclpy.init()
    robot = demo_robot(config)
    monitor = DemoMonitor(options.namespace, options.lockstep, robot)
    watch = ReplanWatch(monitor.node)
    recorder = _start_recorder(monitor, log_dir, options)
    processes = start_processes(options, log_dir)
    summary = {'logs': str(log_dir), 'mode': 'lockstep' if options.lockstep else 'wall time',
               'network': network.confinement.value}
    try:
        if options.next_goals:
            summary.update(_drive_sequence(monitor, watch, processes, goal, options))
        else:
            summary.update(_drive(monitor, processes, goal, options))
    except (TimeoutError, RuntimeError, ValueError) as exc:
        summary.update(_failure(str(exc), monitor))
    finally:
        summary.update(watch.summary())
        summary['bag'] = _close_recorder(recorder)
        monitor.destroy()
        summary['exit_codes'] = stop_processes(processes)
        rclpy.try_shutdown()
    if summary['bag'] and summary.get('error') is None:
        summary.update(_final_error(
            last_recorded_state(summary['bag'], options.namespace, robot),
            (options.next_goals or (goal,))[-1], robot))
    if any(code != 0 for code in summary['exit_codes'].values()) and not summary.get('error'):
        summary['error'] = f"a node exited with an error: {summary['exit_codes']}"
    return summary


def _drive(monitor, processes, goal, options):
    """Send the goal, wait for the motion, and measure it."""
    deadline = time.monotonic() + options.timeout_s
    _wait_for_nodes(monitor, processes, deadline)
    monitor.goal_pub.publish(Pose2D(x=float(goal[0]), y=float(goal[1]), theta=float(goal[2])))

    def planned():
        status = monitor.planner_status or {}
        if status.get('state') in ('failed', 'refused'):
            raise RuntimeError(f"planner: {status.get('reason')}")
        return monitor.reference is not None

    monitor.spin_until(planned, deadline, processes)
    received = monitor.reference
    T = received.reference.duration
    # A recovery plan replaces the reference: wait for the end of the latest one,
    # and for a recovery being planned.
    monitor.spin_until(lambda: monitor.states[-1].stamp_ns >= reference_end_ns(
        monitor.reference, options.settle_s) and monitor.controller_status is not None
        and planner_done(monitor), deadline, processes)
    return _measure(monitor, received, goal, T)


def _drive_sequence(monitor, watch, processes, goal, options):
    """Send ``goal`` then ``options.next_goals``, each mid-motion; measure the run."""
    deadline = time.monotonic() + options.timeout_s
    _wait_for_nodes(monitor, processes, deadline)
    driver = SequenceDriver(monitor, watch, processes, options.switch_fraction)
    records = driver.run((goal,) + tuple(options.next_goals), options.settle_s, deadline)
    figures = _measure(monitor, driver.references[0], records[-1].goal, records[0].T)
    errors = active_reference_errors(monitor.states, driver.references, monitor.robot)
    if errors.size:
        figures['max_tracking_error_m'] = float(errors.max())
        figures['rms_tracking_error_m'] = float(np.sqrt(np.mean(errors ** 2)))
    figures['method'] = driver.method or figures['method']
    figures['goals'] = goal_records_json(records)
    return figures


def _wait_for_nodes(monitor, processes, deadline):
    """Wait until the nodes run and the planner listens and reports."""
    startup = min(deadline, time.monotonic() + STARTUP_TIMEOUT_S)
    # The goal is sent once the planner reports that its clock has started
    # (under use_sim_time: /clock or a joint state reached it), so it cannot be
    # refused for want of a time to stamp the reference with.
    monitor.spin_until(lambda: monitor.states and monitor.planner_listens()
                       and (monitor.planner_status or {}).get('clock_started') == 'true',
                       startup, processes)


def last_recorded_state(bag, namespace, robot=None):
    """Return the last ``joint_states`` message of the recorded bag as a MeasuredState."""
    from rclpy.serialization import deserialize_message
    from .bag.storage import BagSource
    topic = f"{namespace.rstrip('/')}/joint_states"
    last = None
    with BagSource(bag) as source:
        for message in source.messages([topic]):
            last = message
    if last is None:
        raise ValueError(f'the bag has no {topic} message')
    return state_from_joint_state(deserialize_message(last.data, JointState), robot)


def _final_error(final, goal, robot=None):
    """
    Final-state figures at the passive axis: signed link-angle error, actual minus goal.

    The angle error is taken modulo whole turns (``optimizer.passive_winding:
    any`` ends the link at the goal angle plus turns).

    ``final_state`` is the passive-axis pose ``(x, y, theta)``,
    ``final_joints`` the joint positions (the same for the PPR robot).
    """
    axis = axis_samples(robot, final.q).q[0]
    return {
        'final_state': [float(v) for v in axis],
        'final_joints': [float(v) for v in final.q],
        'final_position_error_m': float(math.hypot(axis[0] - goal[0], axis[1] - goal[1])),
        'final_angle_error_rad': float(math.remainder(axis[2] - goal[2], math.tau)),
    }


def _measure(monitor, received, goal, T):
    """Figures of a finished run."""
    errors = tracking_errors(monitor.states, received, T, monitor.robot)
    planner = monitor.planner_status or {}
    controller = monitor.controller_status or {}
    return {
        'T': T, 'method': planner.get('method', ''),
        'goal': [float(g) for g in goal],
        **_final_error(monitor.states[-1], goal, monitor.robot),
        'max_tracking_error_m': float(errors.max()) if errors.size else float('nan'),
        'rms_tracking_error_m': float(np.sqrt(np.mean(errors ** 2))) if errors.size else
        float('nan'),
        'controller_mode': controller.get('mode', ''),
        'controller_rate_hz': _number(controller.get('loop_rate_hz')),
        'controller_period_p50_ms': _number(controller.get('loop_period_p50_ms')),
        'controller_period_p99_ms': _number(controller.get('loop_period_p99_ms')),
        'controller_period_max_ms': _number(controller.get('loop_period_max_ms')),
        'min_abs_rho': _number(controller.get('min_abs_rho')),
        'goal_status': planner.get('goal_status', ''),
        'error': None,
    }


def _start_recorder(monitor, log_dir, options):
    """Record the run's topics to ``<log_dir>/bag`` (None when disabled)."""
    if not options.record:
        return None
    from .bag.record import Recorder
    recorder = Recorder(monitor.node, Path(log_dir) / 'bag', storage=options.storage)
    recorder.start()
    return recorder


def _close_recorder(recorder):
    """Close the bag; return its path (None when not recording)."""
    if recorder is None:
        return None
    recorder.close()
    return str(recorder.path)


def _failure(reason, monitor):
    nan = float('nan')
    keys = ('T', 'final_position_error_m', 'final_angle_error_rad', 'max_tracking_error_m',
            'controller_rate_hz', 'controller_period_p99_ms')
    figures = {key: nan for key in keys}
    figures['error'] = reason
    return figures


def _number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return float('nan')


def _fresh_dir():
    import tempfile
    return tempfile.mkdtemp(prefix='xr_demo_')
