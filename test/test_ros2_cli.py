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
The package as a ROS user drives it: colcon, ``ros2 run``, ``ros2 launch`` and the graph verbs.

The real Jazzy ``ros2`` CLI comes from ``../shared/ros2cli`` (a user's clone
has none: then every test here skips). The package is built with colcon into
a scratch workspace whose ``install/setup.bash`` is sourced, and everything
else goes through ``ros2`` commands:

- the three nodes under ``ros2 run`` with the installed ``config/ppr.yaml``
  (wall time): ``ros2 param set`` valid and invalid, ``ros2 service call`` of
  ``plan`` and ``cancel``, Ctrl-C to each terminal's process group;
- ``ros2 launch`` in lockstep in a namespace with ``robot_description:=true``:
  ``ros2 node info`` against the README's interface table, a goal by
  ``ros2 topic pub --once``, the final state read by ``ros2 topic echo``,
  Ctrl-C to the launch process;
- ``ros2 launch`` in wall time with another ``params_file``, Ctrl-C twice in a
  row to the whole process group.

Every node must exit with code 0 on Ctrl-C (launch prints each code).
"""

import math
import os
import re
import signal

import pytest
from ros2_cli_harness import (CLI_TIMEOUT_S, cli_environment, cli_venv, colcon_workspace,
                              default_sigint, interface_differences, interrupt_launch,
                              log_text, node_info, NODES, PACKAGE, readme_interfaces, Ros2,
                              SHARED_ROS2CLI, shared_ros2cli, stand_in_package, STOP_TIMEOUT_S,
                              wait_until)
import yaml

DISCOVERY_TIMEOUT_S = 120.0
MOTION_TIMEOUT_S = 300.0
PAPER_GOAL = (1.5, 2.0, math.pi / 4.0)
GOAL_POSITION_TOL_M = 1e-3
GOAL_ANGLE_TOL_RAD = math.radians(0.1)
REST_VELOCITY_TOL = 1e-3
WALL_INITIAL_STATE = (0.6, 1.1, 0.0)
STATE_TOL = 1e-6
ROBOT_STATE_PUBLISHER = 'robot_state_publisher'
# The goal by ros2 topic pub: publisher lifetime after sending [s], attempts, and
# how long each waits for the planner's log line.
GOAL_KEEP_ALIVE_S = 3.0
GOAL_ATTEMPTS = 3
GOAL_SEEN_TIMEOUT_S = 60.0
PLANNING_LOG = 'planning: goal'
# A pose position in the printed GetPlan response.
POINT = re.compile(r'position=geometry_msgs\.msg\.Point\(x=([-+\d.e]+), y=([-+\d.e]+)')


@pytest.fixture(scope='module')
def ros2(ros_isolation, tmp_path_factory):
    """Give the ros2 CLI with the package built and sourced; started verbs end after."""
    folder = shared_ros2cli()
    if folder is None:
        pytest.skip(f'no ros2 CLI wheels at {SHARED_ROS2CLI} (a user clone has no ../shared)')
    scratch = tmp_path_factory.mktemp('ros2_cli')
    install = colcon_workspace(scratch / 'ws')
    cli = Ros2(cli_environment(cli_venv(folder), install), scratch, install)
    with default_sigint():
        try:
            yield cli
        finally:
            cli.stop_all()


def namespace_of(label):
    """Return a namespace unique to this session."""
    return f'/{label}_{os.getpid()}'


def wait_for_nodes(ros2, namespace, processes, names=NODES):
    """Wait until ``ros2 node list`` shows every node of ``namespace``."""
    expected = {f'{namespace}/{name}' for name in names}

    def listed():
        for process in processes:
            assert process.poll() is None, log_text(process)
        return expected <= ros2.node_names()
    wait_until(listed, DISCOVERY_TIMEOUT_S, f'ros2 node list to show {sorted(expected)}')


def assert_ok(done, *expected):
    """Fail with the output unless the command exited 0 and printed each expected text."""
    assert done.returncode == 0, done.stdout
    for text in expected:
        assert text in done.stdout, done.stdout


def assert_clean_exit(code, codes, names, log):
    """Launch exited 0, printed an exit code for each of ``names``, and every code is 0."""
    assert code == 0, log
    assert set(names) <= set(codes), (codes, log)
    assert not any(codes.values()), (codes, log)


def pose_filter(pose):
    """``ros2 topic echo --filter`` expression: robot at rest at ``pose``."""
    x, y, theta = pose
    return (f'abs(m.position[0] - {x!r}) < {GOAL_POSITION_TOL_M}'
            f' and abs(m.position[1] - {y!r}) < {GOAL_POSITION_TOL_M}'
            f' and abs(m.position[2] - {theta!r}) < {GOAL_ANGLE_TOL_RAD}'
            f' and max(abs(v) for v in m.velocity) < {REST_VELOCITY_TOL}')


def echo_state(ros2, namespace, condition, timeout_s):
    """
    First ``joint_states`` of ``namespace`` meeting ``condition`` (ros2 topic echo).

    ``--no-lost-messages``: under load echo otherwise prints its "A message was
    lost" report on stdout, in the middle of the YAML.
    """
    done = ros2.run('topic', 'echo', f'{namespace}/joint_states', 'sensor_msgs/msg/JointState',
                    '--once', '--no-daemon', '--no-lost-messages', '--filter', condition,
                    timeout_s=timeout_s)
    assert done.returncode == 0, done.stdout
    return yaml.safe_load(done.stdout.split('\n---', 1)[0])


def publish_goal(ros2, launch, namespace, pose):
    """
    Send a goal with ``ros2 topic pub --once`` until the planner logs that it plans it.

    The publisher may end before a loaded subscriber has matched it, and a
    reliable sample is then lost: the publisher stays up ``GOAL_KEEP_ALIVE_S``,
    and the goal is sent again if the planner has not logged it.
    """
    x, y, theta = pose
    for _ in range(GOAL_ATTEMPTS):
        done = ros2.run('topic', 'pub', '--once', '--keep-alive', GOAL_KEEP_ALIVE_S,
                        f'{namespace}/goal', 'geometry_msgs/msg/Pose2D',
                        f'{{x: {x}, y: {y}, theta: {theta}}}')
        assert_ok(done, 'publishing #1')
        try:
            return wait_until(lambda: PLANNING_LOG in log_text(launch), GOAL_SEEN_TIMEOUT_S,
                              'the planner to log the goal')
        except AssertionError:
            continue
    raise AssertionError(f'the planner never logged a goal:\n{log_text(launch)}')


# ros2 run: the three nodes in wall time, one terminal each.

@pytest.fixture(scope='module')
def run_namespace():
    """Namespace of the ``ros2 run`` nodes."""
    return namespace_of('cli_run')


@pytest.fixture(scope='module')
def run_nodes(ros2, run_namespace):
    """``ros2 run xr_planner_ros NODE --ros-args --params-file <installed ppr.yaml>``."""
    processes = {name: ros2.start(f'run_{name}', 'run', PACKAGE, name, '--ros-args',
                                  '--params-file', ros2.config, '-r', f'__ns:={run_namespace}')
                 for name in NODES}
    wait_for_nodes(ros2, run_namespace, processes.values())
    return processes


def test_ros2_run_starts_each_node_with_the_installed_config(ros2, run_nodes, run_namespace):
    """The nodes run under ``ros2 run``: the plant holds the config's initial state."""
    initial = yaml.safe_load(ros2.config.read_text(encoding='utf-8'))
    pose = initial['/**/plant']['ros__parameters']['plant']['initial_state']
    state = echo_state(ros2, run_namespace, pose_filter(pose), CLI_TIMEOUT_S)
    assert max(abs(a - b) for a, b in zip(state['position'], pose)) < STATE_TOL


def test_ros2_param_set_valid_value_is_applied(ros2, run_nodes, run_namespace):
    """A value within the declared range is set and read back."""
    planner = f'{run_namespace}/planner'
    assert_ok(ros2.graph('param', 'set', planner, 'optimizer.method', 'scan'),
              'Set parameter successful')
    assert_ok(ros2.graph('param', 'get', planner, 'optimizer.method'), 'scan')
    assert_ok(ros2.graph('param', 'set', planner, 'optimizer.method', 'pso'),
              'Set parameter successful')


@pytest.mark.parametrize('name, value, reason', [
    ('optimizer.method', 'newton', 'must be one of'),
    ('optimizer.safety_margin', '0.9', 'optimizer.safety_margin'),
    ('robot.m1', '3.0', 'read-only'),
])
def test_ros2_param_set_invalid_value_is_refused_with_the_reason(ros2, run_nodes,
                                                                 run_namespace, name, value,
                                                                 reason):
    """An invalid value is refused with why; the node keeps its value and runs on."""
    done = ros2.graph('param', 'set', f'{run_namespace}/planner', name, value)
    assert 'Setting parameter failed' in done.stdout, done.stdout
    assert reason in done.stdout, done.stdout
    assert run_nodes['planner'].poll() is None, log_text(run_nodes['planner'])


def test_ros2_param_get_after_refused_sets_shows_the_old_value(ros2, run_nodes, run_namespace):
    """The refused values left the parameters as they were."""
    assert_ok(ros2.graph('param', 'get', f'{run_namespace}/planner', 'optimizer.method'),
              'String value is: pso')


def test_ros2_service_call_plan_returns_the_path_to_the_goal(ros2, run_nodes, run_namespace):
    """``plan`` (GetPlan) answers with a Path that ends at the goal."""
    x, y, theta = PAPER_GOAL
    request = ('{start: {pose: {orientation: {w: 0.0}}}, goal: {pose: {position: '
               f'{{x: {x}, y: {y}}}, orientation: {{z: {math.sin(theta / 2)}, '
               f'w: {math.cos(theta / 2)}}}}}}}}}')
    done = ros2.run('service', 'call', f'{run_namespace}/plan', 'nav_msgs/srv/GetPlan', request,
                    timeout_s=CLI_TIMEOUT_S)
    assert_ok(done, 'response:', 'poses=[geometry_msgs.msg.PoseStamped(')
    points = POINT.findall(done.stdout)
    assert len(points) > 1, done.stdout
    last = [float(value) for value in points[-1]]
    assert math.hypot(last[0] - x, last[1] - y) < GOAL_POSITION_TOL_M, points[-1]


def test_ros2_service_call_cancel_answers_when_nothing_runs(ros2, run_nodes, run_namespace):
    """``cancel`` (Trigger) answers, with nothing to cancel, that no plan was running."""
    done = ros2.run('service', 'call', f'{run_namespace}/cancel', 'std_srvs/srv/Trigger')
    assert_ok(done, 'success=False', 'no plan was running')


def test_ctrl_c_ends_each_ros2_run_with_code_0(ros2, run_nodes):
    """Ctrl-C to each terminal (the ``ros2 run`` process group) ends every node with code 0."""
    for process in run_nodes.values():
        os.killpg(process.pid, signal.SIGINT)
    codes = {name: process.wait(timeout=STOP_TIMEOUT_S) for name, process in run_nodes.items()}
    assert codes == {name: 0 for name in NODES}, \
        {name: log_text(process)[-2000:] for name, process in run_nodes.items()}


# ros2 launch, lockstep, in a namespace.

@pytest.fixture(scope='module')
def lockstep_namespace():
    """Namespace of the lockstep launch."""
    return namespace_of('cli_lockstep')


@pytest.fixture(scope='module')
def lockstep_launch(ros2, lockstep_namespace):
    """``ros2 launch xr_planner_ros closed_loop.launch.py`` in lockstep with robot_description."""
    launch = ros2.start('launch_lockstep', 'launch', PACKAGE, 'closed_loop.launch.py',
                        f'namespace:={lockstep_namespace}', 'lockstep:=true',
                        'robot_description:=true')
    wait_for_nodes(ros2, lockstep_namespace, [launch])
    return launch


@pytest.mark.parametrize('node', NODES)
def test_ros2_node_info_matches_the_readme_interface_table(ros2, lockstep_launch,
                                                           lockstep_namespace, node):
    """Topics and services of each node, as ``ros2 node info`` shows them, are the README's."""
    done = ros2.graph('node', 'info', f'{lockstep_namespace}/{node}')
    assert_ok(done, 'Subscribers:')
    documented = readme_interfaces()[node]
    assert not interface_differences(node_info(done.stdout), documented, lockstep_namespace,
                                     node), done.stdout


def test_launch_without_robot_state_publisher_says_so(ros2, lockstep_launch):
    """``robot_description:=true`` starts robot_state_publisher, or says it is not installed."""
    if ros2.run('pkg', 'prefix', 'robot_state_publisher').returncode == 0:
        wait_until(lambda: '/robot_state_publisher' in ' '.join(ros2.node_names()),
                   DISCOVERY_TIMEOUT_S, 'robot_state_publisher')
    else:
        assert 'robot_state_publisher is not installed: starting without it' in \
            log_text(lockstep_launch)


def test_goal_by_ros2_topic_pub_ends_at_the_goal(ros2, lockstep_launch, lockstep_namespace):
    """A goal sent with ``ros2 topic pub --once`` brings the robot to rest at the goal."""
    x, y, theta = PAPER_GOAL
    assert_ok(ros2.graph('param', 'get', f'{lockstep_namespace}/plant', 'plant.lockstep'),
              'True')
    publish_goal(ros2, lockstep_launch, lockstep_namespace, PAPER_GOAL)
    state = echo_state(ros2, lockstep_namespace, pose_filter(PAPER_GOAL), MOTION_TIMEOUT_S)
    assert state['name'] == ['x', 'y', 'theta']
    assert math.hypot(state['position'][0] - x, state['position'][1] - y) < GOAL_POSITION_TOL_M
    assert abs(state['position'][2] - theta) < GOAL_ANGLE_TOL_RAD
    assert 'reference accepted' in log_text(lockstep_launch)


def test_ctrl_c_to_the_launch_process_ends_every_node_with_code_0(lockstep_launch):
    """SIGINT to the launch process: launch and each of its nodes exit with code 0."""
    code, codes = interrupt_launch(lockstep_launch, group=False, times=1)
    assert_clean_exit(code, codes, NODES, log_text(lockstep_launch))


# ros2 launch, wall time, another parameter file.

@pytest.fixture(scope='module')
def wall_namespace():
    """Namespace of the wall-time launch."""
    return namespace_of('cli_wall')


@pytest.fixture(scope='module')
def wall_launch(ros2, wall_namespace):
    """
    Launch in wall time with ``params_file:=`` a copy of ppr.yaml (plant moved).

    A stand-in robot_state_publisher package is installed in an ament prefix
    of its own, and ``robot_description:=true`` starts it.
    """
    document = yaml.safe_load(ros2.config.read_text(encoding='utf-8'))
    document['/**/plant']['ros__parameters']['plant']['initial_state'] = list(WALL_INITIAL_STATE)
    params_file = ros2.logs / 'wall_params.yaml'
    params_file.write_text(yaml.safe_dump(document), encoding='utf-8')
    prefix = ros2.logs / 'stand_in_prefix'
    stand_in_package(prefix, ROBOT_STATE_PUBLISHER, ROBOT_STATE_PUBLISHER)
    launch = ros2.with_ament_prefix(prefix).start(
        'launch_wall', 'launch', PACKAGE, 'closed_loop.launch.py', f'namespace:={wall_namespace}',
        'lockstep:=false', f'params_file:={params_file}', 'robot_description:=true')
    wait_for_nodes(ros2, wall_namespace, [launch], NODES + (ROBOT_STATE_PUBLISHER,))
    return launch


def test_launch_in_wall_time_uses_the_given_params_file(ros2, wall_launch, wall_namespace):
    """``lockstep:=false``: no sim time, and the plant starts where ``params_file`` says."""
    assert_ok(ros2.graph('param', 'get', f'{wall_namespace}/controller', 'use_sim_time'),
              'False')
    state = echo_state(ros2, wall_namespace, pose_filter(WALL_INITIAL_STATE), CLI_TIMEOUT_S)
    assert max(abs(a - b) for a, b in zip(state['position'], WALL_INITIAL_STATE)) < STATE_TOL


def test_robot_description_goes_to_robot_state_publisher(ros2, wall_launch, wall_namespace):
    """``robot_description:=true`` gives robot_state_publisher the installed ppr.urdf."""
    urdf = (ros2.install / PACKAGE / 'share' / PACKAGE / 'urdf' / 'ppr.urdf').read_text(
        encoding='utf-8')
    done = ros2.graph('param', 'get', f'{wall_namespace}/{ROBOT_STATE_PUBLISHER}',
                      'robot_description')
    assert_ok(done, 'String value is: ', '<robot name="ppr">')
    assert done.stdout.split('String value is: ', 1)[1].strip() == urdf.strip()
    assert_ok(ros2.graph('param', 'get', f'{wall_namespace}/{ROBOT_STATE_PUBLISHER}',
                         'use_sim_time'), 'False')


def test_ctrl_c_twice_to_the_process_group_ends_every_node_with_code_0(wall_launch):
    """Ctrl-C twice in a row to the whole group (a terminal): every node exits with code 0."""
    code, codes = interrupt_launch(wall_launch, group=True, times=2)
    assert_clean_exit(code, codes, NODES + (ROBOT_STATE_PUBLISHER,), log_text(wall_launch))
