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
The real ``ros2`` command of ``../shared/ros2cli`` for tests (no tests here).

- :func:`cli_venv` makes a scratch venv that sees the test venv's packages
  (rclpy and the messages, through a ``.pth`` file) and runs the shared
  ``install.sh`` in it. It is cached in the temporary folder under a key of
  the wheels', ``install.sh``'s and the test interpreter's identity, so it is
  built once per machine (a few seconds) and rebuilt when any of them changes.
- :func:`colcon_workspace` builds the package with colcon into a scratch
  workspace, as ``test_packaging.py`` does.
- :func:`cli_environment` sources ``ros2cli-env.sh`` and the workspace's
  ``install/setup.bash`` in bash and returns the environment, so that every
  command then runs as in a shell where a user sourced both.
- :class:`Ros2` runs ``ros2`` verbs and starts long-running ones in a process
  group of their own, so that Ctrl-C can go to the whole group as a terminal
  sends it.

``python test/ros2_cli_harness.py cycles N`` runs N launch + Ctrl-C cycles
and prints each node's exit code (``scripts/launch_ctrl_c_cycles.sh``).
"""

import argparse
import contextlib
import fcntl
import hashlib
import json
import os
from pathlib import Path
import re
import shlex
import shutil
import signal
import site
import subprocess
import sys
import sysconfig
import tempfile
import time

import waiting

PACKAGE = 'xr_planner_ros'
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SHARED_ROS2CLI = PACKAGE_ROOT.parent / 'shared' / 'ros2cli'
README = PACKAGE_ROOT / 'README.md'
CACHE_PREFIX = 'xr_ros2cli_'
READY_MARKER = 'xr_ready'
TEST_VENV_PTH = 'xr_test_venv.pth'
INSTALL_TIMEOUT_S = 600.0
COLCON_TIMEOUT_S = 300.0
CLI_TIMEOUT_S = 120.0
# Graph verbs discover without the daemon, spinning this long [s].
GRAPH_ARGS = ('--no-daemon', '--spin-time', '2')
STOP_TIMEOUT_S = 60.0
# Ctrl-C pressed twice: the second press this long after the first [s].
SECOND_CTRL_C_DELAY_S = 0.2
# Domain of a cycles run without ROS_DOMAIN_ID: as conftest.py derives it.
DOMAIN_BASE = 100
DOMAIN_SPAN = 100
POLL_PERIOD_S = 0.2
LOOPBACK_ONLY = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
NODES = ('plant', 'controller', 'planner')
# What graph verbs print when discovery did not find the node in time.
NODE_MISSED = ('Node not found', 'Unable to find node')

# The stand-in node of :func:`stand_in_package`.
STAND_IN_NODE = '''#!{python}
"""Stand-in node: takes any parameter, exits 0 on SIGINT/SIGTERM."""
import signal
import sys
import threading

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

stop = threading.Event()
for signum in (signal.SIGINT, signal.SIGTERM):
    signal.signal(signum, lambda *_: stop.set())
rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
node = Node('{node_name}', allow_undeclared_parameters=True,
            automatically_declare_parameters_from_overrides=True)
while not stop.is_set():
    rclpy.spin_once(node, timeout_sec=0.1)
# Ignored, not default: Python's finalisation restores default handlers, and a
# late Ctrl-C would then end the process with -2.
for signum in (signal.SIGINT, signal.SIGTERM):
    signal.signal(signum, signal.SIG_IGN)
node.destroy_node()
rclpy.try_shutdown()
'''
# launch's line for each process that ended: exit code 0, or the code.
EXIT_LINE = re.compile(r'\[(?P<name>[A-Za-z_][\w]*)-\d+\]: process has (?:finished cleanly'
                       r'|died \[pid \d+, exit code (?P<code>-?\d+))')
# One README table entry: `name`, then an optional "(type, details)".
README_ENTRY = re.compile(r'`(?P<name>[^`]+)`\s*(?:\((?P<detail>[^)]*)\))?')
README_TYPE = re.compile(r'^(?P<package>\w+)/(?P<name>\w+)')
INTERFACE_HEADING = '## ROS interface'
# README table columns and the ``ros2 node info`` sections they describe.
INFO_SECTIONS = {'subscribes': 'Subscribers', 'publishes': 'Publishers',
                 'services': 'Service Servers'}
# What every rclpy node has, documented nowhere in the README table: topics,
# and services under the node's own name (``/ns/node/list_parameters``...).
BUILTIN_TOPICS = {'Publishers': {'/parameter_events', '/rosout'},
                  'Subscribers': {'/clock'}, 'Service Servers': set()}
BUILTIN_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
                    'get_type_description', 'list_parameters', 'set_parameters',
                    'set_parameters_atomically')


def shared_ros2cli():
    """Folder of the shared ros2 CLI wheels, or None when there is none beside the repo."""
    if (SHARED_ROS2CLI / 'install.sh').is_file() and any(SHARED_ROS2CLI.glob('wheels/*.whl')):
        return SHARED_ROS2CLI
    return None


def venv_key(folder):
    """Cache key of the CLI venv: the wheels, install.sh and the test interpreter."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob('wheels/*.whl')) + [folder / 'install.sh']:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(sys.prefix.encode())
    digest.update(sys.version.encode())
    return digest.hexdigest()[:16]


def cli_venv(folder):
    """
    Return the scratch venv with the ros2 CLI of ``folder``, made once and cached.

    A lock file serialises sessions that build it at the same time; a venv
    without its ready marker (an interrupted build) is made anew.
    """
    venv = Path(tempfile.gettempdir()) / f'{CACHE_PREFIX}{venv_key(folder)}'
    with open(f'{venv}.lock', 'w', encoding='utf-8') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (venv / READY_MARKER).is_file():
            shutil.rmtree(venv, ignore_errors=True)
            make_cli_venv(venv, folder)
            (venv / READY_MARKER).write_text(str(folder) + '\n', encoding='utf-8')
    return venv


def make_cli_venv(venv, folder):
    """Create ``venv`` on top of the test venv's packages and install the CLI into it."""
    subprocess.run([sys.executable, '-m', 'venv', '--without-pip', str(venv)], check=True,
                   timeout=INSTALL_TIMEOUT_S)
    purelib = Path(sysconfig.get_paths(vars={'base': str(venv), 'platbase': str(venv)})
                   ['purelib'])
    # A plain path per line: the test venv's packages come after the venv's own.
    (purelib / TEST_VENV_PTH).write_text('\n'.join(site.getsitepackages()) + '\n',
                                         encoding='utf-8')
    done = subprocess.run(['bash', str(folder / 'install.sh'), str(venv)], capture_output=True,
                          text=True, timeout=INSTALL_TIMEOUT_S, check=False)
    if done.returncode != 0:
        raise RuntimeError(f'{folder}/install.sh {venv} failed:\n{done.stdout}{done.stderr}')


def colcon_workspace(workspace):
    """Build the package with colcon in ``workspace``; return its ``install`` folder."""
    from test_packaging import colcon_command, copy_package
    copy_package(workspace / 'src' / PACKAGE)
    done = subprocess.run([colcon_command(), 'build', '--base-paths', 'src'], cwd=workspace,
                          capture_output=True, text=True, timeout=COLCON_TIMEOUT_S,
                          env=dict(os.environ, **LOOPBACK_ONLY), check=False)
    if done.returncode != 0:
        raise RuntimeError(f'colcon build failed:\n{done.stdout}{done.stderr}')
    return workspace / 'install'


def cli_environment(venv, install):
    """
    Environment of a shell that sourced the CLI's and the workspace's setup files.

    The test venv (the ros-jazzy wheels' prefix, like ``/opt/ros/jazzy``) is
    on ``AMENT_PREFIX_PATH`` under the CLI venv.
    """
    script = ' && '.join([
        f'source {shlex.quote(str(venv / "ros2cli-env.sh"))}',
        f'export AMENT_PREFIX_PATH="$AMENT_PREFIX_PATH:{sys.prefix}"',
        f'source {shlex.quote(str(install / "setup.bash"))}',
        'env -0'])
    done = subprocess.run(['bash', '-c', script], capture_output=True, check=True,
                          env=dict(os.environ, **LOOPBACK_ONLY), timeout=CLI_TIMEOUT_S)
    entries = done.stdout.decode().split('\0')
    return dict(entry.split('=', 1) for entry in entries if '=' in entry)


class Ros2:
    """The ``ros2`` command in a sourced environment; output of started verbs in ``logs``."""

    def __init__(self, env, logs, install):
        self.env = dict(env, PYTHONUNBUFFERED='1')
        self.logs = Path(logs)
        self.install = Path(install)
        self.started = []

    @property
    def config(self):
        """Return the installed ``config/ppr.yaml``."""
        return self.install / PACKAGE / 'share' / PACKAGE / 'config' / 'ppr.yaml'

    def run(self, *args, timeout_s=CLI_TIMEOUT_S):
        """Run ``ros2 ARGS`` to its end; return the CompletedProcess (text, stderr merged)."""
        return subprocess.run(['ros2', *map(str, args)], env=self.env, stdin=subprocess.DEVNULL,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=timeout_s, check=False)

    def graph(self, *args, timeout_s=CLI_TIMEOUT_S):
        """
        Run a graph verb (``node info``, ``param get``...) without the daemon.

        Discovery within the spin time can miss a node on a loaded machine;
        the verb is then run again until ``timeout_s`` has passed.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            done = self.run(*args, *GRAPH_ARGS, timeout_s=timeout_s)
            missed = done.returncode != 0 and any(text in done.stdout for text in NODE_MISSED)
            if not missed or time.monotonic() > deadline:
                return done

    def start(self, label, *args):
        """
        Start ``ros2 ARGS`` in a new process group, output to ``logs/label.log``.

        Standard input is not a terminal, as in CI (``ros2 launch`` is then
        non-interactive and forwards SIGINT to its processes itself).
        """
        path = self.logs / f'{label}.log'
        with open(path, 'w', encoding='utf-8') as log:
            process = subprocess.Popen(['ros2', *map(str, args)], env=self.env,
                                       stdin=subprocess.DEVNULL, stdout=log,
                                       stderr=subprocess.STDOUT, start_new_session=True)
        process.log_path = path
        self.started.append(process)
        return process

    def with_ament_prefix(self, prefix):
        """Return this CLI with ``prefix`` first on ``AMENT_PREFIX_PATH`` (processes shared)."""
        path = f'{prefix}{os.pathsep}{self.env["AMENT_PREFIX_PATH"]}'
        env = dict(self.env, AMENT_PREFIX_PATH=path)
        other = Ros2(env, self.logs, self.install)
        other.started = self.started
        return other

    def node_names(self):
        """Fully qualified names of the nodes ``ros2 node list`` shows."""
        return set(self.graph('node', 'list').stdout.split())

    def stop_all(self):
        """End every started process still running: SIGINT to its group, then SIGKILL."""
        for process in self.started:
            stop_group(process)


def stand_in_package(prefix, package, node_name):
    """
    Install a stand-in ROS package with one executable into ament prefix ``prefix``.

    Its executable (named like the package) is an rclpy node ``node_name``
    that accepts any parameter and ends with code 0 on SIGINT or SIGTERM,
    however often they come. It stands for a C++ package that has no wheel
    (robot_state_publisher), so that the launch file's use of it is tested.
    """
    index = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    (index / package).write_text('', encoding='utf-8')
    (Path(prefix) / 'share' / package).mkdir(parents=True, exist_ok=True)
    executable = Path(prefix) / 'lib' / package / package
    executable.parent.mkdir(parents=True, exist_ok=True)
    executable.write_text(STAND_IN_NODE.format(python=sys.executable, node_name=node_name),
                          encoding='utf-8')
    executable.chmod(0o755)
    return executable


@contextlib.contextmanager
def default_sigint():
    """
    Let processes started inside have the default SIGINT disposition.

    A process started in the background by a non-interactive shell (a CI
    runner, ``nohup ... &``) ignores SIGINT, and its children inherit that:
    ``ros2 launch`` then never sees Ctrl-C. Python's own handler in this
    process is reset to the default in a child at exec, an ignored one is not.
    """
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def log_text(process):
    """Output of a started process so far."""
    return Path(process.log_path).read_text(encoding='utf-8', errors='replace')


def signal_group(process, signum):
    """Send ``signum`` to the process group of ``process`` (as a terminal's Ctrl-C does)."""
    try:
        os.killpg(process.pid, signum)
    except ProcessLookupError:
        pass


def stop_group(process, timeout_s=STOP_TIMEOUT_S):
    """Interrupt a process group, kill it if it does not end; return the exit code."""
    if process.poll() is None:
        signal_group(process, signal.SIGINT)
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pass
    # Whatever the group left behind (a node launch did not stop) goes too.
    signal_group(process, signal.SIGKILL)
    return process.wait()


def wait_until(condition, timeout_s, what):
    """Poll ``condition`` every POLL_PERIOD_S until true (see :func:`waiting.wait_until`)."""
    return waiting.wait_until(condition, timeout_s, what, POLL_PERIOD_S)


def launch_exit_codes(text):
    """``{process name: exit code}`` from the lines launch prints when a process ends."""
    return {match['name']: int(match['code'] or 0) for match in EXIT_LINE.finditer(text)}


def plain_type(name):
    """``pkg/Name`` of ``pkg/msg/Name`` or ``pkg/srv/Name`` (the README's spelling)."""
    parts = name.split('/')
    return f'{parts[0]}/{parts[-1]}' if len(parts) == 3 else name


def readme_interfaces(text=None):
    """
    Parse the README's "ROS interface" table: ``{node: {column: {name: type or None}}}``.

    Names are as written (relative or absolute); a type is taken from the
    parenthesis after a name when it starts with ``package/Type``.
    """
    text = README.read_text(encoding='utf-8') if text is None else text
    section = text.split(INTERFACE_HEADING, 1)[1].split('\n## ', 1)[0]
    rows = [line for line in section.splitlines() if line.startswith('|')]
    header = [cell.strip() for cell in rows[0].strip('|').split('|')]
    table = {}
    for row in rows[2:]:
        cells = dict(zip(header, (cell.strip() for cell in row.strip('|').split('|'))))
        node = cells['node'].strip('`')
        table[node] = {column: readme_entries(cells[column]) for column in INFO_SECTIONS}
    return table


def readme_entries(cell):
    """``{name: type or None}`` of one table cell."""
    entries = {}
    for match in README_ENTRY.finditer(cell):
        kind = README_TYPE.match((match['detail'] or '').strip())
        entries[match['name']] = f'{kind["package"]}/{kind["name"]}' if kind else None
    return entries


def node_info(text):
    """``{section: {name: type}}`` of ``ros2 node info`` output."""
    sections = {}
    current = None
    for line in text.splitlines():
        stripped = line.strip()
        if line.startswith('  ') and not line.startswith('    ') and stripped.endswith(':'):
            current = sections.setdefault(stripped[:-1], {})
        elif current is not None and ': ' in stripped:
            name, kind = stripped.split(': ', 1)
            current[name] = kind
    return sections


def resolve(name, namespace):
    """Fully qualified name of a README name in ``namespace``."""
    return name if name.startswith('/') else f'{namespace.rstrip("/")}/{name}'


def interface_differences(info, documented, namespace, node):
    """
    List what ``ros2 node info`` and the README table disagree on, as readable lines.

    Built-in endpoints (parameter services, ``/rosout``, ...) are not compared.
    """
    problems = []
    builtin_services = {f'{resolve(node, namespace)}/{name}' for name in BUILTIN_SERVICES}
    for column, section in INFO_SECTIONS.items():
        builtin = BUILTIN_TOPICS[section] | builtin_services
        shown = {name: plain_type(kind) for name, kind in info.get(section, {}).items()
                 if name not in builtin}
        expected = {resolve(name, namespace): kind
                    for name, kind in documented[column].items()}
        for name, kind in expected.items():
            if name not in shown:
                problems.append(f'{node} {column} {name}: in the README, not in node info')
            elif kind is not None and kind != shown[name]:
                problems.append(f'{node} {column} {name}: README {kind}, node info {shown[name]}')
        problems += [f'{node} {column} {name} ({shown[name]}): in node info, not in the README'
                     for name in shown if name not in expected]
    return problems


def interrupt_launch(launch, group, times):
    """
    Press Ctrl-C ``times`` times in a row; return launch's exit code and each process's.

    ``group``: SIGINT to the whole process group, as a terminal sends it;
    otherwise to the launch process only. The code is None if launch did
    not end within ``STOP_TIMEOUT_S``.
    """
    for index in range(times):
        if index:
            time.sleep(SECOND_CTRL_C_DELAY_S)
        if group:
            signal_group(launch, signal.SIGINT)
        else:
            launch.send_signal(signal.SIGINT)
    try:
        code = launch.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        code = None
    return code, launch_exit_codes(log_text(launch))


def cycle(ros2, index, run_s, group):
    """One launch + Ctrl-C-twice cycle; return launch's exit code and each process's."""
    namespace = f'/cycle_{os.getpid()}_{index}'
    launch = ros2.start(f'cycle_{index}', 'launch', PACKAGE, 'closed_loop.launch.py',
                        f'namespace:={namespace}')
    expected = {f'{namespace}/{name}' for name in NODES}
    wait_until(lambda: expected <= ros2.node_names() or launch.poll() is not None,
               CLI_TIMEOUT_S, f'the nodes of {namespace}')
    time.sleep(run_s)
    try:
        return interrupt_launch(launch, group, times=2)
    finally:
        stop_group(launch)


def session_domain():
    """``ROS_DOMAIN_ID``, else ``XR_TEST_ROS_DOMAIN_ID``, else one derived from the pid."""
    chosen = os.environ.get('ROS_DOMAIN_ID') or os.environ.get('XR_TEST_ROS_DOMAIN_ID')
    return chosen or str(DOMAIN_BASE + os.getpid() % DOMAIN_SPAN)


def main(argv=None):
    """Run launch + Ctrl-C cycles with the shared CLI; print the exit codes; 1 if any is not 0."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('command', choices=['cycles'])
    parser.add_argument('count', type=int, nargs='?', default=20)
    parser.add_argument('--run-s', type=float, default=5.0,
                        help='how long each launch runs before Ctrl-C [s]')
    parser.add_argument('--launch-process-only', action='store_true',
                        help='SIGINT to the launch process, not to its whole group')
    args = parser.parse_args(argv)
    folder = shared_ros2cli()
    if folder is None:
        print(f'no ros2 CLI wheels at {SHARED_ROS2CLI}', file=sys.stderr)
        return 2
    os.environ.update(LOOPBACK_ONLY, ROS_DOMAIN_ID=session_domain())
    scratch = Path(tempfile.mkdtemp(prefix='xr_ctrl_c_cycles_'))
    install = colcon_workspace(scratch / 'ws')
    ros2 = Ros2(cli_environment(cli_venv(folder), install), scratch, install)
    failures = 0
    with default_sigint(), contextlib.ExitStack() as cleanup:
        cleanup.callback(ros2.stop_all)
        for index in range(args.count):
            launch_code, codes = cycle(ros2, index, args.run_s, not args.launch_process_only)
            clean = launch_code == 0 and set(NODES) <= set(codes) and \
                not any(codes.values())
            failures += not clean
            print(json.dumps({'cycle': index + 1, 'clean': clean, 'launch': launch_code,
                              'nodes': codes}), flush=True)
    print(f'{args.count - failures} of {args.count} cycles exited cleanly; logs in {scratch}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.exit(main())
