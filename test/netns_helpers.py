"""Two hosts of a test's own: two network namespaces joined by a veth pair.

:func:`make_two_hosts` creates ``hcr-m-<token>`` (the master host) and ``hcr-s-<token>`` (the slave host),
with a veth pair between them, addresses of a private /30 on the pair inside the namespaces only, ``lo`` up
in each and a multicast route over the pair (Fast DDS discovery with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
multicasts to 239.255.0.1). :meth:`TwoHosts.delete` ends whatever still runs in the namespaces (processes
the test started there, nothing else lives in them) and deletes them, the pair with them.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import time
from dataclasses import dataclass, field

SUBNET = ('10.213.0.1/30', '10.213.0.2/30')
"""The pair's addresses; they exist only inside the test's own namespaces."""


class NetnsRefused(RuntimeError):
    """``ip netns add`` is not allowed here (no root, no CAP_SYS_ADMIN, no netns support)."""


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


@dataclass
class TwoHosts:
    master_ns: str
    slave_ns: str
    master_if: str
    slave_if: str
    master_addr: str
    slave_addr: str
    procs: list[subprocess.Popen] = field(default_factory=list)
    """What :meth:`spawn` started, stopped first by :meth:`delete`."""

    def spawn(self, ns: str, argv: list[str], **popen) -> subprocess.Popen:
        """Start ``argv`` inside namespace ``ns`` (``ip netns exec`` execs it: the pid is the program's)."""
        p = subprocess.Popen(['ip', 'netns', 'exec', ns, *argv], **popen)
        self.procs.append(p)
        return p

    def bytes_sent(self, ns: str, ifname: str) -> int:
        """TX bytes of ``ifname`` in ``ns`` (``ip -s link``)."""
        info = json.loads(ip('-n', ns, '-j', '-s', 'link', 'show', 'dev', ifname).stdout)
        return int(info[0]['stats64']['tx']['bytes'])

    def cut(self) -> None:
        """The link down, from the master host's end (the peer loses its carrier too)."""
        ip('-n', self.master_ns, 'link', 'set', self.master_if, 'down')

    def link_up(self, ns: str, ifname: str) -> bool:
        info = json.loads(ip('-n', ns, '-j', 'link', 'show', 'dev', ifname).stdout)
        return 'LOWER_UP' in info[0]['flags']

    def delete(self) -> None:
        """Stop what :meth:`spawn` started (SIGINT: a runner stops its nodes), then anything still in the
        namespaces (only the test's own processes live there), then delete both."""
        _end(self.procs, lambda: [p.pid for p in self.procs if p.poll() is None], grace=30.0)
        for ns in (self.master_ns, self.slave_ns):
            _end([], lambda ns=ns: _pids_in(ns), grace=10.0)
            ip('netns', 'del', ns, check=False)


def make_two_hosts() -> TwoHosts:
    """Create the two namespaces and the link (see the module doc); raises :class:`NetnsRefused` when
    ``ip netns add`` is refused, ``CalledProcessError`` on any later step (after deleting what was made)."""
    token = f'{os.getpid() % 100000}{secrets.token_hex(2)}'
    h = TwoHosts(f'hcr-m-{token}', f'hcr-s-{token}', f'hcm{token}', f'hcs{token}',
                 SUBNET[0].split('/')[0], SUBNET[1].split('/')[0])
    r = ip('netns', 'add', h.master_ns, check=False)
    if r.returncode != 0:
        raise NetnsRefused(f'`ip netns add` refused: {r.stderr.strip() or r.returncode}')
    try:
        ip('netns', 'add', h.slave_ns)
        ip('link', 'add', h.master_if, 'netns', h.master_ns, 'type', 'veth', 'peer', 'name', h.slave_if,
           'netns', h.slave_ns)
        for ns, ifname, addr in ((h.master_ns, h.master_if, SUBNET[0]), (h.slave_ns, h.slave_if, SUBNET[1])):
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            ip('-n', ns, 'addr', 'add', addr, 'dev', ifname)
            ip('-n', ns, 'link', 'set', ifname, 'up')
            ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', ifname)
    except BaseException:
        h.delete()
        raise
    return h


def _pids_in(ns: str) -> list[int]:
    r = ip('netns', 'pids', ns, check=False)
    return [int(p) for p in r.stdout.split()] if r.returncode == 0 else []


def _end(procs: list[subprocess.Popen], pids, grace: float) -> None:
    """SIGINT each process of ``pids()`` by its id, SIGKILL what is left after ``grace`` s; reap ``procs``."""
    for sig in (signal.SIGINT, signal.SIGKILL):
        for pid in pids():
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        while pids() and time.monotonic() < deadline:
            time.sleep(0.05)
    for p in procs:
        try:
            p.communicate(timeout=5)
        except (subprocess.TimeoutExpired, ValueError):
            pass
