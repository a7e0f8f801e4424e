"""A pool on separate network hosts: Redis, Postgres and the API on one, a worker on each of
two others, each worker with an empty data dir and no library folder.

The natural-seed library reaches the coordinator by ``samara library push`` from a client
host and the workers by its content hash alone: each fetches it from the store once, checks
it and caches it. A design task of real (short) flights runs to the end; in the middle one
worker host's link is taken down while it holds a lease: that sample is flown again on the
other host once the lease has run out, and with the link back the cut worker takes jobs
again. Every sample is scored once. Prints one ``POOL_HOSTS {json}`` line of figures (also
written to ``$SAMARA_POOL_FIGURES`` when set); docs/service.md quotes them.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import pytest
import yaml
from fault_support import REDIS_SERVER, SAMARA, wait_for
from netns_support import Hosts, NamespacePostgres

from shared.config import Settings
from shared.store import Store, libraries, samples, tasks, tokens
from shared.store.models import SampleRow

API_PORT = 8765
"""The API's port inside the coordinator's namespace."""

REDIS_PORT = 6379
"""Redis's port inside the coordinator's namespace (not the machine's Redis: another
network namespace)."""

LEASE_S, HEARTBEAT_S = 8.0, 1.0
ITERATIONS, PROBES = 3, 3
BUDGET = ITERATIONS * (PROBES + 1)

TASK: dict[str, Any] = {
    "name": "pool-across-hosts",
    "kind": "spin",
    "bases": ["seed00", "seed10", "seed20"],
    "mode": "barycentric",
    # real flights of natural seeds, long enough (2 s each on an idle fast core) that work is
    # left for the cut host when its link comes back, after the lease and the other host's
    # re-flight
    "simulation": {"grid": 28, "cells_per_unit": 2.0, "steps": 2000, "record_every": 500},
    "optimizer": {"kind": "random", "iterations": ITERATIONS, "probes": PROBES, "seed": 3},
}

CUT_TRIES = 5
"""Leases of worker host 1 tried before the test gives up cutting one mid-flight."""

PROBE = """
import sys, urllib.request
try:
    with urllib.request.urlopen(sys.argv[1], timeout=3) as r:
        sys.exit(0 if r.status == 200 else 1)
except Exception:
    sys.exit(1)
"""


class Pool:
    """The processes of the test, each in its namespace, their logs in ``tmp``."""

    def __init__(self, hosts: Hosts, tmp: Path, env: dict[str, str]) -> None:
        self.hosts, self.tmp, self.env = hosts, tmp, env
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, ns: str, args: list[str], env: dict[str, str]) -> None:
        log = (self.tmp / f"{name}.log").open("ab")
        self.procs[name] = subprocess.Popen(
            [*self.hosts.exec(ns), *args],
            env={**self.env, **env},
            stdout=log,
            stderr=subprocess.STDOUT,
        )

    def run(self, ns: str, args: list[str], env: dict[str, str]) -> Any:
        """Run a samara command in ``ns``; its JSON answer."""
        done = subprocess.run(
            [*self.hosts.exec(ns), str(SAMARA), *args, "--json"],
            env={**self.env, **env},
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, f"samara {args[:2]} failed: {done.stderr[-2000:]}"
        return json.loads(done.stdout)

    def alive(self, name: str) -> bool:
        """Whether process ``name`` runs; fails the test with its log when it has ended."""
        if self.procs[name].poll() is None:
            return True
        pytest.fail(f"{name} ended:\n{self.log(name)[-3000:]}")

    def answers(self, ns: str, url: str) -> bool:
        probe = [*self.hosts.exec(ns), sys.executable, "-I", "-c", PROBE, url]
        return subprocess.run(probe, capture_output=True, timeout=30).returncode == 0

    def log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


def _rows(store: Store, task_id: str) -> list[SampleRow]:
    with store.reader() as s:
        return samples.task_samples(s, task_id)


def _worker_env(hosts: Hosts, k: int, db: str, tmp: Path) -> dict[str, str]:
    """Worker host ``k``: the two URLs on its link, an empty data dir, no library folder."""
    data = tmp / f"w{k}-data"
    data.mkdir()
    address = hosts.coordinator_address(k)
    return {
        "SAMARA_DATABASE_URL": f"postgresql+psycopg://postgres@{address}:5432/{db}",
        "SAMARA_REDIS_URL": f"redis://{address}:{REDIS_PORT}/0",
        "SAMARA_DATA_DIR": str(data),
        "SAMARA_LIBRARY_DIRS": "[]",
    }


@pytest.mark.reliability
def test_a_pool_on_separate_hosts_runs_a_natural_seed_task_through_a_cut_link(
    tmp_path: Path, seeds_dir: Path
) -> None:
    if REDIS_SERVER is None:
        pytest.skip("redis-server is not installed")
    started = time.time()
    hosts = Hosts(workers=2)
    hosts.create()
    postgres = NamespacePostgres(hosts, hosts.coordinator_addresses)
    pool = Pool(
        hosts,
        tmp_path,
        {
            **os.environ,
            "SAMARA_QUEUE_PREFIX": f"hosts-{uuid.uuid4().hex[:6]}",
            "SAMARA_EXECUTOR": "rq",
            "SAMARA_LEASE_S": str(LEASE_S),
            "SAMARA_HEARTBEAT_S": str(HEARTBEAT_S),
            "SAMARA_POLL_S": "0.2",
            "SAMARA_JOB_RETRIES": "2",
            "SAMARA_SHUTDOWN_GRACE_S": "2",
        },
    )
    try:
        postgres.start("samara")
        store = Store.from_settings(Settings(database_url=postgres.socket_url("samara")))
        with store.session() as s:
            token = tokens.create_token(s, "ana")
        (tmp_path / "c-data").mkdir()
        pool.start(
            "redis",
            hosts.coordinator,
            [
                REDIS_SERVER,
                "--port",
                str(REDIS_PORT),
                "--bind",
                *hosts.coordinator_addresses,
                "--save",
                "",
                "--appendonly",
                "no",
                # reachable from the worker hosts; it listens on the namespace's links only
                "--protected-mode",
                "no",
            ],
            {},
        )
        coordinator = hosts.coordinator_address(1)
        pool.start(
            "api",
            hosts.coordinator,
            [str(SAMARA), "serve", "--host", "0.0.0.0", "--port", str(API_PORT)],
            {
                "SAMARA_DATABASE_URL": f"postgresql+psycopg://postgres@{coordinator}:5432/samara",
                "SAMARA_REDIS_URL": f"redis://{coordinator}:{REDIS_PORT}/0",
                "SAMARA_DATA_DIR": str(tmp_path / "c-data"),
                "SAMARA_LIBRARY_DIRS": "[]",  # libraries arrive by push
            },
        )
        envs = {k: _worker_env(hosts, k, "samara", tmp_path) for k in (1, 2)}
        api = {k: f"http://{hosts.coordinator_address(k)}:{API_PORT}" for k in (1, 2)}
        wait_for(
            lambda: pool.alive("api") and pool.answers(hosts.worker(1), f"{api[1]}/healthz"),
            180,
            "the API to answer on another host",
            every=1.0,
        )
        for k in (1, 2):
            pool.start(
                f"w{k}",
                hosts.worker(k),
                [str(SAMARA), "worker", "--processes", "1", "--name", f"w{k}"],
                envs[k],
            )

        # a client on worker host 2 pushes the library, twice: it is stored once
        natural = seeds_dir / "natural5000"
        push = ["library", "push", str(natural), "--api", api[2], "--token", token]
        first = pool.run(hosts.worker(2), push, envs[2])
        again = pool.run(hosts.worker(2), push, envs[2])
        assert first["stored"] is True and again["stored"] is False
        assert first["library"] == again["library"] and first["seeds"] > 40
        digest = first["digest"]
        with store.reader() as s:
            assert [r.digest for r in libraries.list_libraries(s)] == [digest]

        task_file = tmp_path / "task.yaml"
        task_file.write_text(yaml.safe_dump({**TASK, "library": first["library"]}))
        submitted_at = time.time()
        task_id = pool.run(
            hosts.worker(2), ["submit", str(task_file), "--api", api[2], "--token", token], envs[2]
        )["task_id"]
        with store.reader() as s:
            stored_spec = tasks.get_task(s, task_id).spec
        assert stored_spec["library"] == f"sha256:{digest}"

        # mid-flight, worker host 1's link goes down while it holds a lease (its second job
        # or later: the first, with the library's fetch, is measured below)
        def leased_by_w1() -> SampleRow | None:
            rows = _rows(store, task_id)
            if not any(r.status == "done" and (r.worker or "").startswith("w1") for r in rows):
                return None
            return next(
                (r for r in rows if r.status == "running" and (r.worker or "").startswith("w1")),
                None,
            )

        def cut_mid_flight() -> tuple[SampleRow, float]:
            """Take worker host 1's link down under a sample it is flying, and when. A
            flight can end inside the pause before the cut (under a second on a fast core):
            then nothing was cut, so the link comes back and the next lease is tried."""
            for _ in range(CUT_TRIES):
                leased = wait_for(leased_by_w1, 300, "a sample leased by worker host 1", every=0.2)
                time.sleep(0.1)  # into the flight (a fetch, a shoot, then the lattice)
                at = time.time()
                hosts.set_link(1, up=False)
                with store.reader() as s:
                    row = samples.get_sample(s, leased.id)
                if row.status == "running" and (row.worker or "").startswith("w1"):
                    return leased, at  # w1 can no longer report it: the cut holds a flight
                hosts.set_link(1, up=True)
            raise AssertionError(f"every one of {CUT_TRIES} flights of w1 ended before its cut")

        cut, cut_at = cut_mid_flight()

        def refown() -> SampleRow | None:
            with store.reader() as s:
                row = samples.get_sample(s, cut.id)
            return row if row.status in ("done", "diverged", "failed") else None

        again_row = wait_for(refown, 300, f"sample {cut.id} flown again elsewhere", every=0.5)
        assert (again_row.worker or "").startswith("w2"), again_row.worker
        assert again_row.status == "done" and again_row.attempts >= 2
        rerun_started = float(again_row.started_at or 0.0)
        first_score = (again_row.loss, again_row.worker, again_row.finished_at)
        up_at = time.time()
        hosts.set_link(1, up=True)

        def finished() -> bool:
            with store.reader() as s:
                return tasks.get_task(s, task_id).status in ("done", "failed", "cancelled")

        wait_for(finished, 600, "the task to finish", every=1.0)
        done_at = time.time()
        with store.reader() as s:
            task = tasks.get_task(s, task_id)
            final = samples.get_sample(s, cut.id)
        rows = _rows(store, task_id)
        assert task.status == "done", task.error
        assert task.iteration == ITERATIONS
        assert len(rows) == BUDGET and len({r.id for r in rows}) == BUDGET
        assert all(r.status == "done" and r.loss is not None for r in rows), [
            (r.id, r.status, r.error) for r in rows if r.status != "done"
        ]
        # the cut worker's late result, if it came, changed nothing: scored once
        assert (final.loss, final.worker, final.finished_at) == first_score
        by_worker = {k: [r for r in rows if (r.worker or "").startswith(f"w{k}")] for k in (1, 2)}
        assert len(by_worker[1]) + len(by_worker[2]) == BUDGET
        rejoined = sorted(
            float(r.started_at or 0) for r in by_worker[1] if (r.started_at or 0) > up_at
        )
        assert rejoined, (
            "worker host 1 took no job after its link came back:\n" + pool.log("w1")[-3000:]
        )
        # each worker host fetched the library once, by its hash, and kept it
        for k in (1, 2):
            assert (tmp_path / f"w{k}-data" / "libraries" / digest / "momenta.npz").is_file()
            fetches = pool.log(f"w{k}").count(f"library sha256:{digest} fetched into")
            assert fetches == 1, f"worker host {k} fetched the library {fetches} times"

        first_jobs = {k: min(by_worker[k], key=lambda r: float(r.started_at or 0)) for k in (1, 2)}
        jobs = [float((r.timings or {}).get("job", 0.0)) for r in rows]
        figures = {
            "samples": BUDGET,
            "scored_once": len(rows),
            "library": {"name": "natural5000", "seeds": first["seeds"], "bytes": first["size"]},
            "simulation": TASK["simulation"],
            "lease_s": LEASE_S,
            "heartbeat_s": HEARTBEAT_S,
            "task_seconds": round(done_at - submitted_at, 1),
            "test_seconds": round(done_at - started, 1),
            "job_seconds_median": round(statistics.median(jobs), 2),
            "first_job_library_seconds": {
                f"w{k}": round(float((first_jobs[k].timings or {}).get("library", 0.0)), 2)
                for k in (1, 2)
            },
            "later_job_library_seconds_median": round(
                statistics.median(
                    float((r.timings or {}).get("library", 0.0))
                    for k in (1, 2)
                    for r in by_worker[k]
                    if r.id != first_jobs[k].id
                ),
                4,
            ),
            "samples_by_worker": {f"w{k}": len(by_worker[k]) for k in (1, 2)},
            "link_down_seconds": round(up_at - cut_at, 1),
            "rerun_claimed_after_cut_s": round(rerun_started - cut_at, 1),
            "rejoined_first_claim_after_link_up_s": round(rejoined[0] - up_at, 1),
            "jobs_by_w1_after_link_up": len(rejoined),
            # what became of the cut worker's own flight of the cut sample
            "cut_worker_result": (
                "refused"
                if f"sample {cut.id}: result refused" in pool.log("w1")
                else "not delivered"
            ),
            "load_average_1min": round(os.getloadavg()[0], 1),
            "cores": os.cpu_count(),
        }
        line = json.dumps(figures)
        print(f"POOL_HOSTS {line}")
        if os.environ.get("SAMARA_POOL_FIGURES"):
            Path(os.environ["SAMARA_POOL_FIGURES"]).write_text(json.dumps(figures, indent=2) + "\n")
    finally:
        pool.stop()
        postgres.stop()
        hosts.delete()
