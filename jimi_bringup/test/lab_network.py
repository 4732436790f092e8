"""The lab's hosts as network namespaces on one Linux bridge, for the three-host test.

Each host is a network namespace with one veth (`eth0`) on a bridge of its own, an address
of a private /24 and multicast routed to eth0: separate machines on one switch as far as DDS
and UDP can tell (the file system stays shared, which the test uses for files only). Needs
root, `ip` (iproute2) and, for a firewall, `nft` (nftables); `unavailable()` says what is
missing. Names carry the test process id, so parallel runs do not collide; `close()` removes
everything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import os
import re
import shutil
import subprocess
from typing import Any

HOSTS = ('robot', 'vicon', 'workstation', 'stranger')


def _run(*cmd: str, stdin: str | None = None) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True, input=stdin)


def unavailable() -> str:
    """Why namespaces cannot be made here ('' when they can)."""
    if os.geteuid() != 0:
        return 'needs root (network namespaces)'
    for tool in ('ip', 'nft'):
        if shutil.which(tool) is None:
            return f'needs {tool} ({"iproute2" if tool == "ip" else "nftables"})'
    probe = f'jimi_probe_{os.getpid()}'
    try:
        _run('ip', 'netns', 'add', probe)
        _run('ip', 'netns', 'del', probe)
    except subprocess.CalledProcessError as exc:
        return f'cannot create a network namespace: {exc.stderr.strip()}'
    return ''


class LabNetwork:
    """Namespaces `HOSTS` on a bridge, 10.213.<n>.<i>/24 (i = 1 for the first host)."""

    def __init__(self, hosts: Sequence[str] = HOSTS) -> None:
        """Create the bridge and one namespace per host (removed again if a step fails)."""
        tag = os.getpid() % 100_000
        self.bridge = f'jb{tag}'
        self.ns = {h: f'jimi{tag}_{h}' for h in hosts}
        self._veth = {h: f'jv{tag}{h[0]}' for h in hosts}  # the host's side of the cable
        subnet = f'10.213.{tag % 250}'
        self.ip = {h: f'{subnet}.{i + 1}' for i, h in enumerate(hosts)}
        try:
            _run('ip', 'link', 'add', self.bridge, 'type', 'bridge')
            # no IGMP querier here: snooping would starve DDS's multicast discovery
            _run('ip', 'link', 'set', self.bridge, 'type', 'bridge', 'mcast_snooping', '0')
            _run('ip', 'link', 'set', self.bridge, 'up')
            for host, ns in self.ns.items():
                _run('ip', 'netns', 'add', ns)
                _run('ip', 'link', 'add', self._veth[host], 'type', 'veth', 'peer', 'name',
                     'eth0', 'netns', ns)  # fmt: skip
                _run('ip', 'link', 'set', self._veth[host], 'master', self.bridge, 'up')
                _run('ip', '-n', ns, 'addr', 'add', f'{self.ip[host]}/24', 'dev', 'eth0')
                _run('ip', '-n', ns, 'link', 'set', 'eth0', 'up')
                _run('ip', '-n', ns, 'link', 'set', 'lo', 'up')
                _run('ip', '-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        except subprocess.CalledProcessError:
            self.close()
            raise

    def command(self, host: str, cmd: Sequence[str]) -> list[str]:
        """`cmd` run on `host`."""
        return ['ip', 'netns', 'exec', self.ns[host], *cmd]

    def popen(self, host: str, cmd: Sequence[str], env: Mapping[str, str], **kw: Any):
        """Start `cmd` on `host` with `env` (subprocess.Popen keywords in `kw`)."""
        return subprocess.Popen(self.command(host, cmd), env=dict(env), **kw)

    def allow_only(self, host: str, peers: Sequence[str]) -> None:
        """Firewall `host`: accept IP only from itself and `peers` (nftables, input hook)."""
        addresses = ', '.join(self.ip[p] for p in peers)
        rules = (
            'table inet jimi_lab {\n'
            '  chain input {\n'
            '    type filter hook input priority 0; policy drop;\n'
            '    iif lo accept\n'
            f'    ip saddr {{ {addresses} }} accept\n'
            '    counter drop\n'
            '  }\n'
            '}\n'
        )
        _run('ip', 'netns', 'exec', self.ns[host], 'nft', '-f', '-', stdin=rules)

    def dropped(self, host: str) -> int:
        """Packets the firewall of `host` has dropped so far."""
        out = subprocess.run(
            ['ip', 'netns', 'exec', self.ns[host], 'nft', 'list', 'chain', 'inet', 'jimi_lab',
             'input'], capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        match = re.search(r'counter packets (\d+) bytes \d+ drop', out)
        return int(match[1]) if match else 0

    def received_datagrams(self, host: str) -> int:
        """UDP datagrams `host` has received so far (reassembled: one per DDS message)."""
        out = subprocess.run(
            ['ip', 'netns', 'exec', self.ns[host], 'cat', '/proc/net/snmp'],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        header, values = (line.split() for line in out.splitlines() if line.startswith('Udp:'))
        return int(values[header.index('InDatagrams')])

    def unplug(self, host: str) -> None:
        """Pull `host`'s cable: its veth goes down, the others see it vanish."""
        _run('ip', 'link', 'set', self._veth[host], 'down')

    def dds_env(self, base: Mapping[str, str], host: str, peers: Sequence[str]) -> dict[str, str]:
        """The DDS settings of docs/launch.md: discovery on the host itself and static peers."""
        env = dict(base)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['ROS_STATIC_PEERS'] = ';'.join(self.ip[p] for p in peers)
        return env

    def close(self) -> None:
        """Remove the namespaces (their processes must be gone), veths and the bridge."""
        for ns in self.ns.values():
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
        for veth in self._veth.values():
            subprocess.run(['ip', 'link', 'del', veth], capture_output=True)
        subprocess.run(['ip', 'link', 'del', self.bridge], capture_output=True)
