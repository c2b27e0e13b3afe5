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
CPU burners (``xr_planner_ros.cpu_load``): bounded, and none outlives its owner.

A small driver process owns the burners; it ends normally, by an exception,
by SIGINT (Ctrl-C), by SIGTERM and by SIGKILL, and after each no burner may
be left. A burner also ends by itself at its lifetime bound. The checks wait
for conditions with generous timeouts (the machine stalls).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap

import pytest
from waiting import wait_until
from xr_planner_ros.cpu_load import check_lifetime, check_load, CpuLoad, max_load

BURNER_MODULE = 'xr_planner_ros.cpu_load'
GONE_TIMEOUT_S = 30.0
DRIVER_TIMEOUT_S = 60.0
SHORT_LIFETIME_S = 0.5
TEST_LIFETIME_S = 60.0

# The driver takes Ctrl-C as a terminal's process does, also when the tests run
# in a background job (whose children start with SIGINT ignored).
DRIVER = textwrap.dedent('''
    import signal, sys, time
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from xr_planner_ros.cpu_load import CpuLoad
    how = sys.argv[1]
    with CpuLoad(1, {lifetime}) as load:
        print(' '.join(map(str, load.pids)), flush=True)
        if how == 'raise':
            raise RuntimeError('driver failed on purpose')
        if how == 'wait':
            time.sleep({lifetime})
''').format(lifetime=TEST_LIFETIME_S)


def burner_pids(parent=None):
    """Pids of running burner processes (of ``parent`` if given; zombies excluded)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / 'cmdline').read_bytes().split(b'\0')
            state = (entry / 'stat').read_text().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        if BURNER_MODULE.encode() not in argv or state == 'Z':
            continue
        if parent is None or str(parent).encode() in argv:
            pids.append(int(entry.name))
    return pids


def alive(pid):
    """Whether ``pid`` runs (a zombie does not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


def start_driver(how):
    """Start a driver process owning one burner; return it and the burner pids."""
    driver = subprocess.Popen([sys.executable, '-c', DRIVER, how], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    line = driver.stdout.readline()
    pids = [int(p) for p in line.split()]
    assert pids, driver.stderr.read()
    return driver, pids


def assert_all_gone(pids):
    """Wait until none of ``pids`` runs."""
    wait_until(lambda: not any(alive(pid) for pid in pids), GONE_TIMEOUT_S,
               f'the end of the burners {pids}')


@pytest.mark.parametrize('count', [-1, 1.5, True, '1'])
def test_bad_load_counts_are_refused(count):
    """A negative, fractional, boolean or text count is refused with the range."""
    with pytest.raises(ValueError, match='--load must be an integer from 0'):
        check_load(count)


def test_more_burners_than_cpus_are_refused():
    """The count is bounded by the CPUs this process may use."""
    assert check_load(0) == 0 and check_load(max_load()) == max_load()
    with pytest.raises(ValueError, match=f'from 0 to {max_load()}'):
        CpuLoad(max_load() + 1)


@pytest.mark.parametrize('lifetime', [0.0, -1.0, float('inf'), float('nan'), 1e6])
def test_bad_lifetimes_are_refused(lifetime):
    """A lifetime must be finite, positive and below the hard maximum."""
    with pytest.raises(ValueError, match='lifetime'):
        check_lifetime(lifetime)


def test_burners_run_inside_the_context_and_stop_after():
    """Each burner runs (at the parent's nice value) while the context is open."""
    with CpuLoad(1, TEST_LIFETIME_S) as load:
        pid, = load.pids
        assert alive(pid)
        assert os.getpriority(os.PRIO_PROCESS, pid) == os.getpriority(os.PRIO_PROCESS, 0)
    assert_all_gone([pid])


def test_zero_burners_start_nothing():
    """``--load 0`` (the default) starts no process."""
    with CpuLoad(0) as load:
        assert load.pids == ()


def test_a_burner_ends_at_its_lifetime_bound():
    """Left alone, a burner stops by itself once its lifetime has passed."""
    load = CpuLoad(1, SHORT_LIFETIME_S).start()
    try:
        assert_all_gone(load.pids)
    finally:
        load.stop()


@pytest.mark.parametrize('how', ['exit', 'raise'])
def test_no_burner_survives_a_normal_or_failing_exit(how):
    """The owner ends normally or by an exception: its burners are gone."""
    driver, pids = start_driver(how)
    driver.communicate(timeout=DRIVER_TIMEOUT_S)
    assert driver.returncode == (0 if how == 'exit' else 1)
    assert_all_gone(pids)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_no_burner_survives_a_signal_to_its_owner(signum):
    """Ctrl-C, SIGTERM or SIGKILL to the owner alone (not its group): no burner left."""
    driver, pids = start_driver('wait')
    assert all(alive(pid) for pid in pids)
    driver.send_signal(signum)
    driver.communicate(timeout=DRIVER_TIMEOUT_S)
    assert_all_gone(pids)
