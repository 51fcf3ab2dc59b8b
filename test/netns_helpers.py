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
import re
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNNER = 'hadamard_contact_ros.experiment.bilateral'
"""The runner a side runs (``experiments/bilateral.sh``)."""
SUBNET = ('10.213.0.1/30', '10.213.0.2/30')
"""The pair's addresses; they exist only inside the test's own namespaces."""


class NetnsRefused(RuntimeError):
    """``ip netns add`` is not allowed here (no root, no CAP_SYS_ADMIN, no netns support)."""


def side_env() -> dict[str, str]:
    """A side's environment: this one, DDS over UDP only (the link between the hosts, no shared memory)."""
    return dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS='UDPv4', PYTHONUNBUFFERED='1')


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

    def start_side(self, side: str, domain: int, out: Path, *args: str, **popen) -> subprocess.Popen:
        """``experiments/bilateral.sh --side SIDE`` (the runner's module) on that side's host, in ROS domain
        ``domain`` with subnet discovery over UDP only (:func:`side_env`), writing to ``out/SIDE``; ``args``
        go to the runner, ``popen`` to :class:`subprocess.Popen` (default: stdout and stderr piped, text)."""
        ns = self.master_ns if side == 'master' else self.slave_ns
        argv = [sys.executable, '-m', RUNNER, '--side', side, '--domain-id', str(domain), '--discovery', 'subnet',
                '--peer-timeout', '120', '--out', str(out / side), *args]
        popen = {'stdout': subprocess.PIPE, 'stderr': subprocess.PIPE, 'text': True, **popen}
        return self.spawn(ns, argv, cwd=REPO, env=side_env(), **popen)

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
    sweep_dead()
    token = f'{os.getpid()}x{secrets.token_hex(2)}'  # interfaces: 'hcm' + 7 digits + 5 <= 15 characters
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


OWN_NS = re.compile(r'hcr-[ms]-(\d+)x[0-9a-f]{4}')
"""The namespaces :func:`make_two_hosts` names: ``hcr-m-<creator pid>x<hex>``, ``hcr-s-...``."""


def sweep_dead() -> list[str]:
    """Delete the namespaces :func:`make_two_hosts` made for a process that is gone (a test killed before
    its clean-up) and that nothing runs in; their names. A live creator's namespaces are left alone."""
    listed = ip('netns', 'list', check=False).stdout.split()
    gone = []
    for ns in listed:
        m = OWN_NS.fullmatch(ns)
        if m is None or _pids_in(ns):
            continue
        try:
            os.kill(int(m.group(1)), 0)
            continue  # (a recycled pid keeps a stale pair until it ends)
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        ip('netns', 'del', ns, check=False)
        gone.append(ns)
    return gone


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
