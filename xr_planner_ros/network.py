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
The network environment of the package's ROS processes: sockets on loopback only.

With the loopback profile (the default), a process gets
``FASTRTPS_DEFAULT_PROFILES_FILE`` and ``FASTDDS_DEFAULT_PROFILES_FILE`` set
to ``config/fastdds/loopback.xml`` and keeps
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (the project's rule for every
process that starts ROS): every socket that receives is bound to 127.0.0.1,
and only the send sockets of the UDPv4 transport that rmw_fastrtps adds of
its own under ``LOCALHOST`` stay on ``0.0.0.0`` and the interface addresses
(ephemeral ports that Fast DDS never reads). ``XR_PLANNER_LOOPBACK_PROFILE=strict``
also sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, so that the rmw
adds nothing and the profile alone binds every socket to 127.0.0.1; it is
for users who want no socket outside loopback at all, and relies on the
profile being parsed (Fast DDS falls back to its defaults, multicast on
every interface, when it is not). Where the profile cannot apply (another
RMW, a Fast DDS profile of the user's, a missing file) or when it is
switched off, the process gets ``LOCALHOST`` alone. See docs/network.md.

This module does not import rclpy: it only computes environment variables.
``python -m xr_planner_ros.network`` prints them as shell commands.
"""

from dataclasses import dataclass, field
from enum import Enum
import os
from pathlib import Path
import sys

from .resources import loopback_profile_path

DISCOVERY_RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
# Deprecated since Iron; when set to 1, rcl forces LOCALHOST over any range.
LOCALHOST_ONLY_VAR = 'ROS_LOCALHOST_ONLY'
RMW_VAR = 'RMW_IMPLEMENTATION'
SWITCH_VAR = 'XR_PLANNER_LOOPBACK_PROFILE'
SWITCH_OFF_VALUES = ('0', 'false', 'off', 'no')
SWITCH_STRICT_VALUE = 'strict'
FASTDDS_RMWS = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
LOCALHOST = 'LOCALHOST'
SYSTEM_DEFAULT = 'SYSTEM_DEFAULT'


class Confinement(Enum):
    """How a process's ROS traffic is kept on the machine."""

    PROFILE = 'loopback profile'
    """Fast DDS profile with LOCALHOST: receiving sockets on 127.0.0.1."""

    STRICT = 'strict loopback profile'
    """Fast DDS profile with SYSTEM_DEFAULT: every socket on 127.0.0.1 (opt-in)."""

    LOCALHOST = 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'
    """rmw discovery range: traffic on loopback, sockets on every interface."""

    USER = 'the user\'s ROS_AUTOMATIC_DISCOVERY_RANGE'
    """Profile switched off: the range of the environment (LOCALHOST if unset)."""


@dataclass(frozen=True)
class NetworkSettings:
    """
    Environment changes for a ROS process, and why.

    Attributes
    ----------
    confinement : Confinement
        What keeps the traffic on the machine.
    assign : dict
        Variables to set.
    remove : tuple of str
        Variables to remove.
    reason : str
        Why the profile is not applied (empty when it is).

    """

    confinement: Confinement
    assign: dict = field(default_factory=dict)
    remove: tuple = ()
    reason: str = ''

    def apply(self, environ):
        """Change the mapping ``environ`` (e.g. ``os.environ``) in place; return it."""
        for name in self.remove:
            environ.pop(name, None)
        environ.update(self.assign)
        return environ

    def environment(self, base):
        """Return a copy of ``base`` with the changes."""
        return self.apply(dict(base))


def profile_switched_on(environ):
    """Whether ``XR_PLANNER_LOOPBACK_PROFILE`` leaves the profile on (the default)."""
    return environ.get(SWITCH_VAR, '').strip().lower() not in SWITCH_OFF_VALUES


def is_loopback_profile(path, profile=None):
    """Whether the file at ``path`` is the package's loopback profile (same content)."""
    profile = Path(profile or loopback_profile_path())
    try:
        return Path(path).read_bytes() == profile.read_bytes()
    except OSError:
        return False


def network_settings(environ, loopback_profile=True, profile=None):
    """
    Return the :class:`NetworkSettings` of a ROS process started from ``environ``.

    Parameters
    ----------
    environ : mapping
        The environment the process would inherit.
    loopback_profile : bool
        Apply the loopback profile (also off when ``XR_PLANNER_LOOPBACK_PROFILE``
        is ``0``, ``false``, ``off`` or ``no``).
    profile : path, optional
        Profile file; default :func:`~xr_planner_ros.resources.loopback_profile_path`.

    """
    profile = Path(profile or loopback_profile_path())
    ours = tuple(name for name in PROFILE_VARS
                 if environ.get(name) and is_loopback_profile(environ[name], profile))
    if not (loopback_profile and profile_switched_on(environ)):
        return NetworkSettings(Confinement.USER,
                               assign={DISCOVERY_RANGE_VAR: _own_range(environ, ours)},
                               remove=ours, reason='switched off')
    reason = _why_not_applicable(environ, profile, ours)
    if reason:
        return NetworkSettings(Confinement.LOCALHOST, assign={DISCOVERY_RANGE_VAR: LOCALHOST},
                               reason=reason)
    assign = {name: str(profile.resolve()) for name in PROFILE_VARS}
    if environ.get(SWITCH_VAR, '').strip().lower() != SWITCH_STRICT_VALUE:
        assign[DISCOVERY_RANGE_VAR] = LOCALHOST
        return NetworkSettings(Confinement.PROFILE, assign=assign)
    assign[DISCOVERY_RANGE_VAR] = SYSTEM_DEFAULT
    return NetworkSettings(Confinement.STRICT, assign=assign, remove=(LOCALHOST_ONLY_VAR,))


def is_confined(environ, profile=None):
    """Whether ``environ`` keeps ROS traffic on the machine (either confinement)."""
    if environ.get(DISCOVERY_RANGE_VAR) == LOCALHOST:
        return True
    return (environ.get(DISCOVERY_RANGE_VAR) == SYSTEM_DEFAULT
            and all(is_loopback_profile(environ.get(name, ''), profile)
                    for name in PROFILE_VARS))


def _own_range(environ, ours):
    """
    Return the environment's discovery range, LOCALHOST when unset.

    SYSTEM_DEFAULT that came with the loopback profile (a parent process's
    settings) is LOCALHOST too: without the profile it would mean Fast DDS's
    defaults, multicast on every interface.
    """
    value = environ.get(DISCOVERY_RANGE_VAR)
    if not value or (ours and value == SYSTEM_DEFAULT):
        return LOCALHOST
    return value


def _why_not_applicable(environ, profile, ours):
    """Reason the profile cannot apply to a process of ``environ``, or ''."""
    rmw = environ.get(RMW_VAR, '')
    if rmw and rmw not in FASTDDS_RMWS:
        return f'{RMW_VAR}={rmw} is not Fast DDS'
    foreign = [name for name in PROFILE_VARS if environ.get(name) and name not in ours]
    if foreign:
        return f'{foreign[0]} names a profile of your own'
    if not profile.is_file():
        return f'{profile} not found'
    return ''


def shell_lines(settings):
    """POSIX shell lines that make the current shell's environment match ``settings``."""
    lines = [f'unset {name}' for name in settings.remove]
    lines += [f"export {name}='{value}'" for name, value in settings.assign.items()]
    return lines


def main(argv=None):
    """
    Print the shell commands of the loopback profile for this environment.

    ``eval "$(python -m xr_planner_ros.network)"`` gives a shell (and the
    ``ros2 run`` nodes started from it) the same settings as ``xr-demo``.
    """
    del argv
    settings = network_settings(os.environ)
    if settings.reason:
        print(f'# loopback profile not applied: {settings.reason}', file=sys.stderr)
    print('\n'.join(shell_lines(settings)))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
