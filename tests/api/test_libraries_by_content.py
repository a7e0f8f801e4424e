"""Libraries by content: the archive, the cache of a worker, registration through the API,
and a task whose samples name content, never a folder of the coordinator."""

from __future__ import annotations

import io
import shutil
import tarfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from service_support import bearer, inline_api_client, inline_api_settings, task_body

from services.catalog import LibraryCatalog
from shared.config import Limits, Settings
from shared.errors import LibraryError, NotFound
from shared.shapes.archive import (
    content_ref,
    digest_of,
    pack_library,
    parse_content_ref,
    unpack_library,
)
from shared.shapes.library import BUILTIN_DIR, load_library
from shared.shapes.library_cache import CACHE_FOLDER, LibraryCache
from shared.store import Store, libraries, samples, tasks
from worker.context import WorkerContext

BUILTIN_ARCHIVE = pack_library(BUILTIN_DIR)
BUILTIN_DIGEST = digest_of(BUILTIN_ARCHIVE)


def _tar(members: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def test_a_folder_packs_to_the_same_bytes_every_time(tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(BUILTIN_DIR, copy)  # other mtimes, another path: the same content
    assert pack_library(copy) == BUILTIN_ARCHIVE
    assert parse_content_ref(content_ref(BUILTIN_DIGEST)) == BUILTIN_DIGEST
    assert parse_content_ref("natural5000") is None
    unpack_library(BUILTIN_ARCHIVE, tmp_path / "out", max_bytes=len(BUILTIN_ARCHIVE))
    assert load_library(tmp_path / "out").keys == load_library(BUILTIN_DIR).keys


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"not a tar at all" * 100, "not a library archive"),
        (_tar({"template.ply": b"x", "momenta.npz": b"y", "../evil": b"z"}), "unexpected member"),
        (_tar({"template.ply": b"x"}), "lacks momenta.npz"),
        (_tar({"template.ply": b"x", "template.ply ": b"x"}), "unexpected member"),
    ],
)
def test_an_archive_that_is_no_library_is_refused(
    data: bytes, message: str, tmp_path: Path
) -> None:
    with pytest.raises(LibraryError, match=message):
        unpack_library(data, tmp_path / "out", max_bytes=10**6)


def test_an_archive_past_the_limit_is_refused(tmp_path: Path) -> None:
    with pytest.raises(LibraryError, match="exceeds the limit"):
        unpack_library(BUILTIN_ARCHIVE, tmp_path / "out", max_bytes=1000)


def test_the_cache_fetches_once_checks_the_hash_and_notices_damage(tmp_path: Path) -> None:
    fetched: list[str] = []

    def fetch(digest: str) -> bytes:
        fetched.append(digest)
        return BUILTIN_ARCHIVE

    cache = LibraryCache(tmp_path / "cache", fetch, max_bytes=10**7)
    lib = cache.load(BUILTIN_DIGEST)
    assert lib.name == content_ref(BUILTIN_DIGEST) and len(lib.keys) == 6
    assert LibraryCache(tmp_path / "cache", fetch, 10**7).load(BUILTIN_DIGEST).keys == lib.keys
    assert fetched == [BUILTIN_DIGEST]  # the second process found it on disk
    (tmp_path / "cache" / BUILTIN_DIGEST / "species.csv").write_text("key,species_id\n")
    cache.load(BUILTIN_DIGEST)  # damaged on disk: fetched afresh
    assert fetched == [BUILTIN_DIGEST, BUILTIN_DIGEST]

    liar = LibraryCache(tmp_path / "other", lambda d: BUILTIN_ARCHIVE + b"\0", 10**7)
    with pytest.raises(LibraryError, match="refused"):
        liar.load(BUILTIN_DIGEST)
    assert not (tmp_path / "other" / BUILTIN_DIGEST).exists()


@pytest.fixture
def lib_dirs(tmp_path: Path) -> Path:
    folder = tmp_path / "libs"
    shutil.copytree(BUILTIN_DIR, folder / "mylib")
    return folder


@pytest.fixture
def settings(tmp_path: Path, lib_dirs: Path) -> Settings:
    return inline_api_settings(
        tmp_path / "coordinator",
        library_dirs=[lib_dirs],
        limits=Limits(max_library_bytes=len(BUILTIN_ARCHIVE) + 10),
    )


@pytest.fixture
def store(settings: Settings) -> Store:
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    return Store.from_settings(settings)


@pytest.fixture
def client(settings: Settings, store: Store) -> Iterator[TestClient]:
    catalog = LibraryCatalog.from_settings(settings, store)
    with inline_api_client(settings, store, catalog, raise_server_exceptions=False) as c:
        yield c


def _rows(store: Store) -> int:
    with store.reader() as s:
        return len(libraries.list_libraries(s))


def test_a_pushed_library_is_stored_once_and_refused_when_bad(
    client: TestClient, store: Store
) -> None:
    auth = bearer(store, "ana")
    url = f"/api/v1/libraries/{BUILTIN_DIGEST}?name=builtin-copy"
    first = client.put(url, content=BUILTIN_ARCHIVE, headers=auth)
    assert first.status_code == 201, first.text
    assert first.json()["library"] == f"sha256:{BUILTIN_DIGEST}" and first.json()["stored"]
    again = client.put(url, content=BUILTIN_ARCHIVE, headers=auth)
    assert again.status_code == 200 and again.json()["stored"] is False
    assert _rows(store) == 1
    info = client.get(f"/api/v1/libraries/{BUILTIN_DIGEST}", headers=auth)
    assert info.json()["seeds"] == 6 and info.json()["size"] == len(BUILTIN_ARCHIVE)
    archive = client.get(f"/api/v1/libraries/{BUILTIN_DIGEST}/archive", headers=auth)
    assert archive.content == BUILTIN_ARCHIVE

    other = "0" * 64
    wrong = client.put(f"/api/v1/libraries/{other}?name=x", content=BUILTIN_ARCHIVE, headers=auth)
    assert wrong.status_code == 422 and "damaged on the way" in wrong.json()["detail"]
    big = BUILTIN_ARCHIVE + b"\0" * 100
    too_big = client.put(f"/api/v1/libraries/{digest_of(big)}?name=x", content=big, headers=auth)
    assert too_big.status_code == 413 and "larger than" in too_big.json()["detail"]
    junk = b"junk" * 10
    bad = client.put(f"/api/v1/libraries/{digest_of(junk)}?name=x", content=junk, headers=auth)
    assert bad.status_code == 422 and "not a library archive" in bad.json()["detail"]
    assert client.put(url, content=BUILTIN_ARCHIVE).status_code == 401
    assert client.get(f"/api/v1/libraries/{other}", headers=auth).status_code == 404
    assert _rows(store) == 1


def test_a_task_naming_a_folder_here_sends_its_samples_content(
    client: TestClient, store: Store, settings: Settings, tmp_path: Path
) -> None:
    auth = bearer(store, "ana")
    body = task_body(library="mylib", bases=["single_wing", "paired_wings"])
    created = client.post("/api/v1/tasks", json=body, headers=auth)
    assert created.status_code == 201, created.text
    with store.reader() as s:
        row = tasks.get_task(s, created.json()["task_id"])
    assert row.spec["library"] == "mylib"  # the task as submitted
    assert row.library_ref == f"sha256:{BUILTIN_DIGEST}"  # what its samples will name
    assert _rows(store) == 1

    by_content = task_body(library=f"sha256:{BUILTIN_DIGEST}", bases=["single_wing"])
    assert client.post("/api/v1/tasks", json=by_content, headers=auth).status_code == 201
    unknown = task_body(library=f"sha256:{'1' * 64}", bases=["single_wing"])
    refused = client.post("/api/v1/tasks", json=unknown, headers=auth)
    assert refused.status_code == 422 and "push it first" in refused.json()["detail"]

    sim = client.post(
        "/api/v1/simulations",
        json={"library": "mylib", "weights": {"weights": {"single_wing": 1.0}}},
        headers=auth,
    )
    assert sim.status_code == 201, sim.text
    with store.reader() as s:
        spec = samples.get_sample(s, sim.json()["id"]).spec
    assert spec["library"] == f"sha256:{BUILTIN_DIGEST}"


def test_a_worker_with_an_empty_data_dir_fetches_checks_and_reuses(
    store: Store, settings: Settings, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with store.session() as s:
        libraries.put_library(
            s,
            digest=BUILTIN_DIGEST,
            archive=BUILTIN_ARCHIVE,
            name="b",
            seeds=6,
            vertices=1,
            owner="ana",
        )
    worker_settings = settings.model_copy(
        update={"data_dir": tmp_path / "worker", "library_dirs": []}
    )
    ref = content_ref(BUILTIN_DIGEST)
    ctx = WorkerContext(settings=worker_settings, store=store)
    assert len(ctx.library(ref).keys) == 6
    assert (tmp_path / "worker" / CACHE_FOLDER / BUILTIN_DIGEST / "momenta.npz").is_file()

    def unreachable(*_: object) -> bytes:
        raise AssertionError("fetched although cached")

    monkeypatch.setattr(libraries, "get_archive", unreachable)
    restarted = WorkerContext(settings=worker_settings, store=store)
    assert restarted.library(ref).keys == ctx.library(ref).keys
    monkeypatch.undo()
    with pytest.raises(NotFound):
        restarted.library(content_ref("2" * 64))
    with pytest.raises(LibraryError, match="not found"):
        restarted.library("mylib")  # a name means a folder of this machine: it has none
