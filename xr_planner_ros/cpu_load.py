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
Bounded CPU-burner processes: a busy machine, reproducibly (``xr-demo --load N``).

Each burner is a child process (``python -m xr_planner_ros.cpu_load``) that
spins on arithmetic at the nice value of its parent (increment 0: it competes
with the nodes on equal terms). Every burner ends by itself, whatever happens
to its parent:

* its own deadline: it stops after ``lifetime_s`` of wall time;
* a kernel bound: ``RLIMIT_CPU`` of ``lifetime_s`` (rounded up, plus one second)
  CPU seconds, after which the kernel kills it;
* its parent's death: ``PR_SET_PDEATHSIG`` delivers SIGKILL when the parent
  ends (also when the parent is killed), and a burner whose parent is already
  gone when it starts stops at once.

:class:`CpuLoad` starts them and stops them on exit, on an exception and on
Ctrl-C (a context manager); the parent-death signal covers SIGTERM and SIGKILL
of the parent, which run no Python cleanup.
"""

import argparse
from dataclasses import dataclass
import math
import os
import resource
import select
import signal
import subprocess
import sys
import time

BURNER_NICE_INCREMENT = 0
MIN_LOAD = 0
DEFAULT_LIFETIME_S = 600.0
MAX_LIFETIME_S = 3600.0
CPU_LIMIT_MARGIN_S = 1
STOP_TIMEOUT_S = 5.0
START_TIMEOUT_S = 10.0
READY_LINE = 'burning'
# Arithmetic steps between two checks of the deadline and of the parent.
STEPS_PER_CHECK = 20_000
PR_SET_PDEATHSIG = 1


def max_load():
    """Largest accepted burner count: the CPUs this process may run on."""
    return len(os.sched_getaffinity(0))


def check_load(count):
    """
    Return ``count`` if it is a sane number of burners.

    Raises
    ------
    ValueError
        ``count`` is not an integer from 0 to the number of usable CPUs.

    """
    top = max_load()
    if isinstance(count, bool) or not isinstance(count, int) or not MIN_LOAD <= count <= top:
        raise ValueError(f'--load must be an integer from {MIN_LOAD} to {top} (the CPUs this '
                         f'machine lets us use), got {count!r}')
    return count


def check_lifetime(lifetime_s):
    """
    Return ``lifetime_s`` if it is a usable burner lifetime [s].

    Raises
    ------
    ValueError
        Not a finite number in ``(0, MAX_LIFETIME_S]``.

    """
    value = float(lifetime_s)
    if not (math.isfinite(value) and 0.0 < value <= MAX_LIFETIME_S):
        raise ValueError(f'a burner lifetime must be in (0, {MAX_LIFETIME_S:g}] s, '
                         f'got {lifetime_s!r}')
    return value


@dataclass(frozen=True)
class BurnerExit:
    """
    How the burners ended.

    Attributes
    ----------
    pids : tuple of int
        The burner processes.
    killed : int
        How many had to be killed (SIGKILL) after SIGTERM was not enough.

    """

    pids: tuple
    killed: int


class CpuLoad:
    """
    ``count`` burner processes, for use as a context manager.

    Parameters
    ----------
    count : int
        Number of burners, from 0 to :func:`max_load`.
    lifetime_s : float
        Hard bound of each burner's life [s].

    """

    def __init__(self, count, lifetime_s=DEFAULT_LIFETIME_S):
        self.count = check_load(count)
        self.lifetime_s = check_lifetime(lifetime_s)
        self.processes = []

    @property
    def pids(self):
        """Pids of the burners started."""
        return tuple(proc.pid for proc in self.processes)

    def start(self):
        """Start the burners; return once each one runs its loop."""
        command = [sys.executable, '-m', 'xr_planner_ros.cpu_load', '--lifetime',
                   repr(self.lifetime_s), '--parent', str(os.getpid())]
        try:
            for _ in range(self.count):
                self.processes.append(subprocess.Popen(
                    command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                    stderr=subprocess.DEVNULL, text=True))
            for proc in self.processes:
                _wait_ready(proc)
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self):
        """SIGTERM every burner, SIGKILL those still running after a grace time."""
        for proc in self.processes:
            if proc.poll() is None:
                proc.terminate()
        killed = 0
        for proc in self.processes:
            try:
                proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                killed += 1
            if proc.stdout is not None:
                proc.stdout.close()
        return BurnerExit(self.pids, killed)

    def __enter__(self):
        """Start the burners."""
        return self.start()

    def __exit__(self, *exc_info):
        """Stop the burners (also on an exception or Ctrl-C)."""
        self.stop()
        return False


def _wait_ready(proc):
    """Wait for a burner's ready line; raise if it ends or says nothing in time."""
    readable, _, _ = select.select([proc.stdout], [], [], START_TIMEOUT_S)
    line = proc.stdout.readline() if readable else ''
    if line.strip() != READY_LINE:
        raise RuntimeError(f'a CPU burner did not start within {START_TIMEOUT_S:g} s '
                           f'(exit code {proc.poll()})')


def _die_with_parent(parent_pid):
    """Ask the kernel for SIGKILL when the parent ends; False if it already has."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the polling of the parent below still bounds the life
    return os.getppid() == parent_pid


def burn(lifetime_s, parent_pid):
    """
    Spin until ``lifetime_s`` has passed or the parent is gone; return the steps run.

    Also sets the kernel's CPU-time limit, so the burner cannot outlive its
    bound even if this loop were stuck.
    """
    lifetime_s = check_lifetime(lifetime_s)
    cpu_limit = math.ceil(lifetime_s) + CPU_LIMIT_MARGIN_S
    resource.setrlimit(resource.RLIMIT_CPU, (cpu_limit, cpu_limit))
    os.nice(BURNER_NICE_INCREMENT)
    if not _die_with_parent(parent_pid):
        return 0
    print(READY_LINE, flush=True)
    deadline = time.monotonic() + lifetime_s
    steps, value = 0, 1.0
    while time.monotonic() < deadline and os.getppid() == parent_pid:
        for _ in range(STEPS_PER_CHECK):
            value = value * 1.0000001 + 1e-9
        steps += STEPS_PER_CHECK
    return steps


def main(argv=None):
    """Entry point of one burner process (started by :class:`CpuLoad`)."""
    parser = argparse.ArgumentParser(description='One bounded CPU burner.')
    parser.add_argument('--lifetime', type=float, required=True, help='wall-time bound [s]')
    parser.add_argument('--parent', type=int, required=True, help='pid to die with')
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        burn(args.lifetime, args.parent)
    except ValueError as exc:
        print(f'cpu_load: error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
