"""Separate network hosts on one machine: network namespaces of the test's own, linked by veth.

:class:`Hosts` makes a coordinator host and worker hosts, each its own network namespace,
each worker host joined to the coordinator host by a veth pair of its own (a /24 per link,
addresses that exist only inside these namespaces), and deletes them afterwards. A private
Postgres (:class:`NamespacePostgres`: initdb into a temporary folder as the ``postgres``
user) and Redis listen on the coordinator host's link addresses only; the test itself reaches
the database through the Postgres unix socket in that folder (sockets in the file system are
not namespaced). Nothing here touches the machine's own Postgres, Redis or interfaces.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import pytest

IP = shutil.which("ip")
SUBNET = "10.213"
"""The first two octets of every link's addresses: link k is ``10.213.k.0/24``, the
coordinator at ``.1``, the worker host at ``.2``."""


def _run(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(list(args), capture_output=True, text=True, timeout=30, check=check)


@dataclass
class Hosts:
    """A coordinator namespace and ``workers`` worker namespaces, one veth link each."""

    workers: int
    tag: str = field(default_factory=lambda: uuid.uuid4().hex[:6])
    made: list[str] = field(default_factory=list)

    @property
    def coordinator(self) -> str:
        return f"smr{self.tag}-c"

    def worker(self, k: int) -> str:
        """The namespace of worker host ``k`` (1-based)."""
        return f"smr{self.tag}-w{k}"

    def coordinator_address(self, k: int) -> str:
        """The coordinator's address on the link to worker host ``k``."""
        return f"{SUBNET}.{k}.1"

    def worker_address(self, k: int) -> str:
        return f"{SUBNET}.{k}.2"

    def worker_link(self, k: int) -> str:
        """The name of worker host ``k``'s end of its link (inside its namespace)."""
        return f"w{k}-c"

    @property
    def coordinator_addresses(self) -> list[str]:
        return [self.coordinator_address(k) for k in range(1, self.workers + 1)]

    def create(self) -> None:
        """Make the namespaces and links; skip the test, with the reason, where the
        privilege (CAP_SYS_ADMIN, CAP_NET_ADMIN) or the ``ip`` tool is missing."""
        if IP is None:
            pytest.skip("network namespaces: the `ip` tool (iproute2) is not installed")
        if os.geteuid() != 0:
            pytest.skip("network namespaces need root (CAP_SYS_ADMIN and CAP_NET_ADMIN)")
        first = _run(IP, "netns", "add", self.coordinator, check=False)
        if first.returncode != 0:
            pytest.skip(f"cannot create a network namespace: {first.stderr.strip()}")
        self.made.append(self.coordinator)
        try:
            _run(IP, "-n", self.coordinator, "link", "set", "lo", "up")
            for k in range(1, self.workers + 1):
                ns = self.worker(k)
                _run(IP, "netns", "add", ns)
                self.made.append(ns)
                _run(IP, "-n", ns, "link", "set", "lo", "up")
                here, there = f"c-w{k}", self.worker_link(k)
                # both ends made inside their namespaces: the links never appear outside
                _run(
                    IP,
                    "link",
                    "add",
                    here,
                    "netns",
                    self.coordinator,
                    "type",
                    "veth",
                    "peer",
                    "name",
                    there,
                    "netns",
                    ns,
                )
                _run(
                    IP,
                    "-n",
                    self.coordinator,
                    "addr",
                    "add",
                    f"{self.coordinator_address(k)}/24",
                    "dev",
                    here,
                )
                _run(IP, "-n", ns, "addr", "add", f"{self.worker_address(k)}/24", "dev", there)
                _run(IP, "-n", self.coordinator, "link", "set", here, "up")
                _run(IP, "-n", ns, "link", "set", there, "up")
        except subprocess.CalledProcessError as exc:
            self.delete()
            pytest.skip(f"cannot link the network namespaces: {exc.stderr.strip()}")

    def set_link(self, k: int, up: bool) -> None:
        """Take worker host ``k``'s link down (nothing reaches it, nor leaves it) or up."""
        assert IP is not None
        _run(IP, "-n", self.worker(k), "link", "set", self.worker_link(k), "up" if up else "down")

    def exec(self, ns: str) -> list[str]:
        """The command prefix that runs a program inside ``ns``."""
        assert IP is not None
        return [IP, "netns", "exec", ns]

    def delete(self) -> None:
        """Delete the namespaces (and with them their links)."""
        assert IP is not None
        for ns in reversed(self.made):
            _run(IP, "netns", "delete", ns, check=False)
        self.made.clear()


class NamespacePostgres:
    """A Postgres of the test's own: its cluster in a temporary folder, run as ``postgres``
    inside a namespace, listening on given addresses and on a unix socket in that folder."""

    def __init__(self, hosts: Hosts, addresses: list[str]) -> None:
        self.hosts = hosts
        self.addresses = addresses
        self.root = Path(tempfile.mkdtemp(prefix="samara-pg-"))
        self.data = self.root / "data"
        self.socket = self.root / "socket"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, database: str = "samara") -> None:
        initdb, runuser = shutil.which("initdb"), shutil.which("runuser")
        if initdb is None or shutil.which("postgres") is None or runuser is None:
            pytest.skip("a private Postgres needs initdb, postgres and runuser")
        _run("chown", "postgres", str(self.root))
        self.socket.mkdir()
        _run("chown", "postgres", str(self.socket))
        made = _run(
            runuser,
            "-u",
            "postgres",
            "--",
            initdb,
            "-D",
            str(self.data),
            "-A",
            "trust",
            "-U",
            "postgres",
            "--no-sync",
            check=False,
        )
        if made.returncode != 0:
            pytest.skip(f"initdb failed: {made.stderr.strip()[-400:]}")
        with (self.data / "pg_hba.conf").open("a") as hba:
            hba.write(f"host all all {SUBNET}.0.0/16 trust\n")
        log = (self.root / "postgres.log").open("ab")
        self.proc = subprocess.Popen(
            [
                *self.hosts.exec(self.hosts.coordinator),
                runuser,
                "-u",
                "postgres",
                "--",
                shutil.which("postgres") or "postgres",
                "-D",
                str(self.data),
                "-k",
                str(self.socket),
                "-c",
                f"listen_addresses={','.join(self.addresses)}",
                "-c",
                "fsync=off",
                "-c",
                "shared_buffers=32MB",
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        import psycopg

        deadline = time.monotonic() + 60
        while True:
            try:
                with psycopg.connect(
                    f"host={self.socket} user=postgres dbname=postgres", autocommit=True
                ) as conn:
                    conn.execute(f'CREATE DATABASE "{database}"')
                return
            except psycopg.OperationalError:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    raise
                time.sleep(0.3)

    def socket_url(self, database: str = "samara") -> str:
        """The database through the unix socket (for the test, outside the namespaces)."""
        return f"postgresql+psycopg://postgres@/{database}?host={self.socket}"

    def stop(self) -> None:
        """Stop the server at once (the cluster is thrown away) and remove its folder."""
        pg_ctl, runuser = shutil.which("pg_ctl"), shutil.which("runuser")
        if self.proc is not None and self.proc.poll() is None and pg_ctl and runuser:
            # by its postmaster.pid, as its user: no network, and not through runuser's parent
            _run(
                runuser,
                "-u",
                "postgres",
                "--",
                pg_ctl,
                "stop",
                "-D",
                str(self.data),
                "-m",
                "immediate",
                check=False,
            )
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        shutil.rmtree(self.root, ignore_errors=True)
