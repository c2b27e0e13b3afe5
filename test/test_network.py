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
Every DDS socket of the package's processes is bound to loopback.

The settings of :mod:`xr_planner_ros.network` are checked in milliseconds.
Then, reading ``/proc`` (Linux only): a bare rclpy node under
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone binds sockets outside
127.0.0.0/8 (the defect); the same node with the loopback profile (and
LOCALHOST, as every process that starts ROS here keeps) binds every socket
that receives to 127.0.0.0/8; nodes with and without the profile still talk
to each other; and during a whole ``xr-demo`` run the same holds for the demo
and every process it starts. The one documented exception: the send sockets
of the UDPv4 transport rmw_fastrtps adds under LOCALHOST (UDP, an ephemeral
port, on 0.0.0.0 and on each interface address), which Fast DDS never reads
(docs/network.md).
"""

import os
from pathlib import Path
import selectors
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree

from proc_sockets import process_sockets, tree_sockets
import pytest
from test_demo import demo_command
from test_nodes_harness import assert_ros_isolated

from xr_planner_ros.network import (Confinement, DISCOVERY_RANGE_VAR, is_confined,
                                    LOCALHOST, LOCALHOST_ONLY_VAR, network_settings,
                                    PROFILE_VARS, shell_lines, SWITCH_STRICT_VALUE,
                                    SWITCH_VAR, SYSTEM_DEFAULT)
from xr_planner_ros.resources import loopback_profile_path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
FASTDDS_NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
LOOPBACK = '127.0.0.1'
needs_proc = pytest.mark.skipif(not Path('/proc/self/net/udp').exists(),
                                reason='reads sockets from /proc (Linux)')

STARTUP_TIMEOUT_S = 60.0
MESSAGE_TIMEOUT_S = 60.0
DEMO_TIMEOUT_S = 240.0
STOP_TIMEOUT_S = 10.0
SCAN_PERIOD_S = 0.2
DEMO_PROCESSES = 4     # xr-demo (monitor and recorder) and its three node processes
EPHEMERAL_PORTS = Path('/proc/sys/net/ipv4/ip_local_port_range')
TOPIC = 'xr_network_check'
# A node that talks (or listens) on TOPIC; prints 'ready' once its node exists
# and 'received' when a listener got a message; ends on SIGINT.
CHILD = f'''
import sys
import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node(sys.argv[1])
got = []
if sys.argv[2] == 'talker':
    pub = node.create_publisher(String, '{TOPIC}', 10)
    node.create_timer(0.1, lambda: pub.publish(String(data='hello')))
else:
    node.create_subscription(String, '{TOPIC}', got.append, 10)
print('ready', flush=True)
try:
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
        if got:
            print('received', flush=True)
            got.clear()
except (KeyboardInterrupt, ExternalShutdownException):
    pass
'''


# --- settings ------------------------------------------------------------------------

def test_profile_is_found_and_binds_only_loopback():
    """The shipped XML: default participant profile, UDPv4 allowed on 127.0.0.1 only."""
    path = loopback_profile_path()
    assert path.is_file()
    root = ElementTree.parse(path).getroot()
    participant = root.find('dds:profiles/dds:participant', FASTDDS_NS)
    assert participant.get('is_default_profile') == 'true'
    rtps = participant.find('dds:rtps', FASTDDS_NS)
    assert rtps.findtext('dds:useBuiltinTransports', namespaces=FASTDDS_NS) == 'false'
    allowed = [interface.get('name') for interface in root.iterfind(
        './/dds:transport_descriptor/dds:interfaces/dds:allowlist/dds:interface', FASTDDS_NS)]
    assert allowed == [LOOPBACK]
    addresses = [element.text for element in rtps.iterfind('.//dds:udpv4/dds:address',
                                                           FASTDDS_NS)]
    assert addresses and set(addresses) == {LOOPBACK}
    assert rtps.find('.//dds:metatrafficMulticastLocatorList', FASTDDS_NS) is None


def test_setup_installs_the_profile():
    """setup.py puts config/fastdds/*.xml into share/xr_planner_ros/config/fastdds."""
    text = (PACKAGE_ROOT / 'setup.py').read_text(encoding='utf-8')
    assert "'/config/fastdds', glob('config/fastdds/*.xml')" in text


def test_profile_settings_keep_localhost():
    """Default: both profile variables beside LOCALHOST (the rule for every ROS process)."""
    environ = {LOCALHOST_ONLY_VAR: '1'}
    settings = network_settings(environ)
    assert settings.confinement is Confinement.PROFILE
    child = settings.environment(environ)
    assert child[DISCOVERY_RANGE_VAR] == LOCALHOST
    assert all(Path(child[name]) == loopback_profile_path().resolve() for name in PROFILE_VARS)
    assert child[LOCALHOST_ONLY_VAR] == '1'
    assert network_settings(child).environment(child) == child
    assert is_confined(child)


def test_strict_profile_settings_replace_localhost():
    """Opt-in strict mode: SYSTEM_DEFAULT, so that the profile alone decides."""
    environ = {SWITCH_VAR: SWITCH_STRICT_VALUE, LOCALHOST_ONLY_VAR: '1'}
    settings = network_settings(environ)
    assert settings.confinement is Confinement.STRICT
    child = settings.environment(environ)
    assert child[DISCOVERY_RANGE_VAR] == SYSTEM_DEFAULT
    assert LOCALHOST_ONLY_VAR not in child
    assert network_settings(child).environment(child) == child
    assert is_confined(child)


@pytest.mark.parametrize('environ, reason', [
    ({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, 'not Fast DDS'),
    ({PROFILE_VARS[0]: '/somewhere/my_profile.xml'}, 'profile of your own'),
])
def test_localhost_where_the_profile_cannot_apply(environ, reason):
    """Another RMW, or a profile of the user's: LOCALHOST as before, with the reason."""
    settings = network_settings(environ)
    assert settings.confinement is Confinement.LOCALHOST
    assert settings.assign == {DISCOVERY_RANGE_VAR: LOCALHOST}
    assert reason in settings.reason


def test_localhost_when_the_profile_is_missing(tmp_path):
    """A broken install (no XML): LOCALHOST, never SYSTEM_DEFAULT without the profile."""
    settings = network_settings({}, profile=tmp_path / 'missing.xml')
    assert settings.confinement is Confinement.LOCALHOST
    assert 'not found' in settings.reason


@pytest.mark.parametrize('switch', [{SWITCH_VAR: '0'}, {SWITCH_VAR: 'off'}, None])
def test_switched_off_keeps_the_users_range(switch):
    """Off (argument or variable): the environment's range, LOCALHOST when unset."""
    enabled = switch is not None
    switch = switch or {}
    assert network_settings(switch, enabled).assign == {DISCOVERY_RANGE_VAR: LOCALHOST}
    subnet = dict(switch, **{DISCOVERY_RANGE_VAR: 'SUBNET'})
    assert network_settings(subnet, enabled).assign == {DISCOVERY_RANGE_VAR: 'SUBNET'}
    assert not is_confined(network_settings(subnet, enabled).environment(subnet))


def test_switched_off_below_a_profile_parent_falls_back_to_localhost():
    """A child with the profile off, of a parent with it on, gets LOCALHOST, not bare Fast DDS."""
    parent = network_settings({}).environment({})
    child = network_settings(parent, loopback_profile=False).environment(parent)
    assert child[DISCOVERY_RANGE_VAR] == LOCALHOST
    assert not any(name in child for name in PROFILE_VARS)


def test_shell_lines_reproduce_the_settings():
    """``python -m xr_planner_ros.network`` lines: unset, then export each variable."""
    settings = network_settings({SWITCH_VAR: SWITCH_STRICT_VALUE, LOCALHOST_ONLY_VAR: '1'})
    lines = shell_lines(settings)
    assert lines[0] == f'unset {LOCALHOST_ONLY_VAR}'
    assert f"export {DISCOVERY_RANGE_VAR}='{SYSTEM_DEFAULT}'" in lines
    assert len(lines) == 1 + len(settings.assign)


def test_session_runs_with_the_profile(ros_isolation):
    """The test session itself (and every subprocess) has the profile unless switched off."""
    assert_ros_isolated(ros_isolation)
    assert os.environ[DISCOVERY_RANGE_VAR] == LOCALHOST


# --- sockets of real processes ---------------------------------------------------------

def start_child(name, role, environ):
    """Start a CHILD node process in ``environ``; return it once it printed 'ready'."""
    process = subprocess.Popen([sys.executable, '-c', CHILD, name, role], env=environ,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert line.strip() == 'ready', process.stderr.read() if process.poll() is not None else line
    return process


def stop(process):
    """SIGINT, then kill; wait for the process."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    for stream in (process.stdout, process.stderr):
        stream.close()


def send_only_exception(found):
    """
    Whether a socket outside loopback is one of rmw_fastrtps's own send sockets.

    Under LOCALHOST the rmw adds a UDPv4 transport without an allowlist; its
    receive ports are taken by the profile's transport on 127.0.0.1, and what
    stays are its send sockets: UDP, an ephemeral port, on 0.0.0.0 or on an
    interface address. DDS ports (7400 + 250 domain + ..., and 7000-7399 of
    ros_discovery_info's unique flow) are below the ephemeral range.
    """
    low, high = (int(value) for value in EPHEMERAL_PORTS.read_text().split())
    return found.table.startswith('udp') and low <= found.port <= high


def outside_loopback(sockets):
    """Sockets bound outside 127.0.0.0/8 and ``::1`` that are not the send-only exception."""
    return sorted(f'pid {found.pid}: {found}' for found in sockets
                  if not found.loopback and not send_only_exception(found))


def sockets_after_talking(process, timeout_s=STARTUP_TIMEOUT_S):
    """Sockets of a talker child once its set has not grown for one second."""
    deadline = time.monotonic() + timeout_s
    seen, stable_since = set(), time.monotonic()
    while time.monotonic() < deadline:
        now = set(process_sockets(process.pid))
        if not now <= seen:
            seen |= now
            stable_since = time.monotonic()
        elif seen and time.monotonic() - stable_since > 1.0:
            return seen
        time.sleep(SCAN_PERIOD_S)
    return seen


def talker_sockets(name, environ):
    """Start a talker child in ``environ``, collect its sockets, stop it."""
    talker = start_child(name, 'talker', environ)
    try:
        return sockets_after_talking(talker)
    finally:
        stop(talker)


@pytest.fixture
def environments(ros_isolation):
    """Environments of a child with the profile and with plain LOCALHOST."""
    assert_ros_isolated(ros_isolation)
    with_profile = network_settings(os.environ)
    if with_profile.confinement is not Confinement.PROFILE:
        pytest.skip(f'loopback profile not applied: {with_profile.reason}')
    without = network_settings(os.environ, loopback_profile=False).environment(os.environ)
    assert without[DISCOVERY_RANGE_VAR] == LOCALHOST
    return {'profile': with_profile.environment(os.environ), 'localhost': without}


@needs_proc
def test_localhost_alone_binds_sockets_outside_loopback(environments):
    """The defect: LOCALHOST confines the traffic, not the sockets (0.0.0.0, eth0)."""
    sockets = talker_sockets('xr_network_localhost', environments['localhost'])
    assert any(not found.loopback for found in sockets), sorted(sockets)


@needs_proc
def test_profile_binds_every_receiving_socket_to_loopback(environments):
    """With the profile, every socket of a bare node is in 127.0.0.0/8 but the rmw's send ones."""
    sockets = talker_sockets('xr_network_profile', environments['profile'])
    assert sockets, 'no socket found: the /proc scan is broken'
    assert any(found.loopback for found in sockets)
    outside = outside_loopback(sockets)
    assert not outside, f'bound outside loopback: {outside}'


@pytest.mark.parametrize('talker_env, listener_env', [('profile', 'localhost'),
                                                      ('localhost', 'profile')])
def test_profile_and_localhost_nodes_talk(environments, talker_env, listener_env):
    """Nodes with the profile and nodes (e.g. a user's ros2 CLI) without it discover each other."""
    talker = start_child(f'xr_network_talker_{talker_env}', 'talker', environments[talker_env])
    listener = start_child(f'xr_network_listener_{listener_env}', 'listener',
                           environments[listener_env])
    try:
        line = _read_line_within(listener, MESSAGE_TIMEOUT_S)
    finally:
        stop(listener)
        stop(talker)
    assert line == 'received'


def _read_line_within(process, timeout_s):
    """Next stdout line of ``process`` (stripped), or '' after ``timeout_s``."""
    selector = selectors.DefaultSelector()
    selector.register(process.stdout, selectors.EVENT_READ)
    ready = selector.select(timeout=timeout_s)
    selector.close()
    return process.stdout.readline().strip() if ready else ''


@needs_proc
def test_demo_binds_only_loopback(environments, tmp_path):
    """
    Scan ``xr-demo`` and its node processes all along a run: only the rmw's send sockets out.

    The demo must succeed, and the scan must have seen sockets in the demo
    and in its three node processes, or it proves nothing.
    """
    demo = subprocess.Popen(demo_command() + ['--json', '--out', str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=environments['profile'], start_new_session=True)
    seen = set()
    deadline = time.monotonic() + DEMO_TIMEOUT_S
    try:
        while demo.poll() is None and time.monotonic() < deadline:
            seen.update(tree_sockets(demo.pid))
            time.sleep(SCAN_PERIOD_S)
    finally:
        if demo.poll() is None:
            demo.send_signal(signal.SIGINT)
        stdout, stderr = demo.communicate(timeout=STOP_TIMEOUT_S * 3)
    assert demo.returncode == 0, stderr[-2000:]
    assert '"network": "loopback profile"' in stdout
    owners = {found.pid for found in seen}
    assert len(owners) >= DEMO_PROCESSES, f'sockets seen in {len(owners)} processes only'
    outside = outside_loopback(seen)
    assert not outside, f'bound outside loopback: {outside}'


@pytest.mark.parametrize('loopback_only, user_range, expected, profile', [
    ('true', 'SUBNET', LOCALHOST, True), ('false', 'SUBNET', 'SUBNET', False),
    ('false', None, LOCALHOST, False)])
def test_launch_argument_sets_the_environment(monkeypatch, loopback_only, user_range,
                                              expected, profile):
    """``loopback_only:=true`` (default) gives the profile; ``false`` the user's range."""
    launch = pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    from importlib.util import module_from_spec, spec_from_file_location
    spec = spec_from_file_location('closed_loop_launch',
                                   PACKAGE_ROOT / 'launch' / 'closed_loop.launch.py')
    module = module_from_spec(spec)
    spec.loader.exec_module(module)
    # Launch changes os.environ itself: monkeypatch restores these after the test.
    for name in (*PROFILE_VARS, LOCALHOST_ONLY_VAR):
        monkeypatch.delenv(name, raising=False)
    if user_range is None:
        monkeypatch.delenv(DISCOVERY_RANGE_VAR)
    else:
        monkeypatch.setenv(DISCOVERY_RANGE_VAR, user_range)
    context = launch.LaunchContext()
    context.launch_configurations['loopback_only'] = loopback_only
    for action in module.network_environment(context):
        action.visit(context)
    assert os.environ[DISCOVERY_RANGE_VAR] == expected
    applied = all(os.environ.get(name) for name in PROFILE_VARS)
    assert applied == profile
    assert is_confined(os.environ) == (expected != 'SUBNET')
