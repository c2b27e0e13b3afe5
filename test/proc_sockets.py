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
The IP sockets of a process and its descendants, read from ``/proc`` (Linux).

A socket belongs to a process when one of the process's ``/proc/<pid>/fd``
entries is ``socket:[<inode>]``; its local address and port come from the
line with that inode in ``/proc/<pid>/net/{udp,udp6,tcp,tcp6}``.
"""

from dataclasses import dataclass
import ipaddress
import os
from pathlib import Path
import socket
import struct

PROC = Path('/proc')
TABLES = ('udp', 'udp6', 'tcp', 'tcp6')
SOCKET_LINK_PREFIX = 'socket:['
HEX = 16
IPV4_HEX_DIGITS = 8
WORD_HEX_DIGITS = 8
PPID_FIELD = 1          # in /proc/<pid>/stat after the ')' that ends the command name
INODE_COLUMN = 9
LOCAL_ADDRESS_COLUMN = 1


@dataclass(frozen=True, order=True)
class BoundSocket:
    """An IP socket: protocol table, local address and port, and the owning pid."""

    table: str
    address: str
    port: int
    pid: int = 0

    @property
    def loopback(self):
        """Whether the local address is in 127.0.0.0/8 or is ``::1``."""
        return ipaddress.ip_address(self.address).is_loopback

    def __str__(self):
        """Return e.g. ``udp 127.0.0.1:7400``."""
        return f'{self.table} {self.address}:{self.port}'


def _socket_inodes(pid):
    """Inodes of the sockets among the open file descriptors of ``pid``."""
    inodes = set()
    try:
        entries = os.listdir(PROC / str(pid) / 'fd')
    except OSError:
        return inodes
    for entry in entries:
        try:
            link = os.readlink(PROC / str(pid) / 'fd' / entry)
        except OSError:
            continue
        if link.startswith(SOCKET_LINK_PREFIX):
            inodes.add(int(link[len(SOCKET_LINK_PREFIX):-1]))
    return inodes


def _address(hex_address):
    """Text form of a ``/proc/net`` address (host-order 32-bit words in hex)."""
    if len(hex_address) == IPV4_HEX_DIGITS:
        return socket.inet_ntop(socket.AF_INET, struct.pack('<I', int(hex_address, HEX)))
    words = [struct.pack('<I', int(hex_address[i:i + WORD_HEX_DIGITS], HEX))
             for i in range(0, len(hex_address), WORD_HEX_DIGITS)]
    return socket.inet_ntop(socket.AF_INET6, b''.join(words))


def process_sockets(pid):
    """Return the IP sockets (UDP and TCP, v4 and v6) that process ``pid`` holds."""
    inodes = _socket_inodes(pid)
    found = []
    for table in TABLES:
        try:
            lines = (PROC / str(pid) / 'net' / table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            columns = line.split()
            if int(columns[INODE_COLUMN]) in inodes:
                address, port = columns[LOCAL_ADDRESS_COLUMN].split(':')
                found.append(BoundSocket(table, _address(address), int(port, HEX), pid))
    return found


def descendants(pid):
    """Return ``pid`` and the pids of all its descendants that are alive."""
    children = {}
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        parent = int(stat.rsplit(')', 1)[1].split()[PPID_FIELD])
        children.setdefault(parent, []).append(int(entry.name))
    tree, pending = [], [pid]
    while pending:
        current = pending.pop()
        tree.append(current)
        pending.extend(children.get(current, ()))
    return tree


def tree_sockets(pid):
    """Return the IP sockets of ``pid`` and its descendants."""
    return [found for member in descendants(pid) for found in process_sockets(member)]
