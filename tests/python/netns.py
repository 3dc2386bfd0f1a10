"""Network namespaces, veth links and nftables loss for the network tests (root only).

Every object gets a unique name (pid + counter) and is deleted on exit of its context manager,
also on failure; deleting a namespace also deletes its nft tables and its end of a veth pair.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import subprocess

GROUP = "239.255.76.67"
_ids = itertools.count()


def unique(stem: str) -> str:
    return f"{stem}{os.getpid() % 100000}x{next(_ids)}"


def run(*argv: str) -> None:
    subprocess.run(argv, check=True, capture_output=True, text=True)


def is_root() -> bool:
    return os.geteuid() == 0


@contextlib.contextmanager
def namespace(stem: str = "wcn"):
    """A fresh network namespace with loopback up and the LCM group routed on lo."""
    name = unique(stem)
    run("ip", "netns", "add", name)
    try:
        run("ip", "-n", name, "link", "set", "lo", "up")
        run("ip", "-n", name, "link", "set", "lo", "multicast", "on")
        run("ip", "-n", name, "route", "replace", f"{GROUP}/32", "dev", "lo")
        yield name
    finally:
        subprocess.run(["ip", "netns", "del", name], capture_output=True)


@contextlib.contextmanager
def random_loss(ns: str, percent: float):
    """Drops `percent` % of the UDP packets received in `ns` (nftables numgen random, input hook:
    a drop on output would make the sender's sendto() fail)."""
    table = unique("wcloss")
    per_mille = int(round(percent * 10))
    rules = (f"table inet {table} {{\n  chain in {{\n    type filter hook input priority 0; policy accept;\n"
             f"    meta l4proto udp numgen random mod 1000 < {per_mille} counter drop\n  }}\n}}\n")
    subprocess.run(["ip", "netns", "exec", ns, "nft", "-f", "-"], input=rules, check=True,
                   capture_output=True, text=True)
    try:
        yield table
    finally:
        subprocess.run(["ip", "netns", "exec", ns, "nft", "delete", "table", "inet", table], capture_output=True)


def dropped(ns: str, table: str) -> int:
    out = subprocess.run(["ip", "netns", "exec", ns, "nft", "list", "table", "inet", table],
                         check=True, capture_output=True, text=True).stdout
    words = out.split()
    return int(words[words.index("packets") + 1])


@contextlib.contextmanager
def veth_link(ns_a: str, ns_b: str, subnet: int):
    """A veth pair joining ns_a (10.231.SUBNET.1/30) and ns_b (.2): two "hosts" on one wire, the
    LCM group routed over it (udpm with ttl=1 crosses it and nothing else: no other interface)."""
    a, b = unique("wva"), unique("wvb")
    run("ip", "link", "add", a, "type", "veth", "peer", "name", b)
    try:
        run("ip", "link", "set", a, "netns", ns_a)
        run("ip", "link", "set", b, "netns", ns_b)
        for ns, dev, ip in ((ns_a, a, 1), (ns_b, b, 2)):
            run("ip", "-n", ns, "addr", "add", f"10.231.{subnet}.{ip}/30", "dev", dev)
            run("ip", "-n", ns, "link", "set", dev, "up")
            run("ip", "-n", ns, "link", "set", dev, "multicast", "on")
            run("ip", "-n", ns, "route", "replace", f"{GROUP}/32", "dev", dev)
        yield a, b
    finally:
        for ns, dev in ((ns_a, a), (ns_b, b)):
            subprocess.run(["ip", "-n", ns, "link", "del", dev], capture_output=True)
        subprocess.run(["ip", "link", "del", a], capture_output=True)


def popen_in(ns: str, argv: list[str], **kw) -> subprocess.Popen:
    return subprocess.Popen(["ip", "netns", "exec", ns, *argv], **kw)
