"""coursekit.data's registry of optional real assets: local folder, cache, download (loopback HTTP server)."""

from __future__ import annotations

import functools
import hashlib
import http.server
import json
import threading

import pytest

import coursekit as ck
from coursekit.data import registry
from coursekit.data._manifest import MANIFEST
from coursekit.errors import DataError

FOX = "gltf/Fox/Fox.glb"


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def server(shared_data, tmp_path_factory):
    """Two loopback HTTP servers: one serving shared/data, one serving a tampered copy of Fox.glb."""
    bad = tmp_path_factory.mktemp("tampered")
    (bad / "gltf" / "Fox").mkdir(parents=True)
    data = bytearray((shared_data / FOX).read_bytes())
    data[1000] ^= 0xFF
    (bad / FOX).write_bytes(bytes(data))
    servers = []
    for root in (shared_data, bad):
        handler = functools.partial(_Quiet, directory=str(root))
        s = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=s.serve_forever, daemon=True).start()
        servers.append(s)
    yield [f"http://127.0.0.1:{s.server_address[1]}" for s in servers]
    for s in servers:
        s.shutdown()
        s.server_close()


@pytest.fixture
def offline_env(tmp_path, monkeypatch):
    """No local data folder (an empty one) and a fresh cache."""
    empty = tmp_path / "no-data"
    empty.mkdir()
    cache = tmp_path / "cache"
    monkeypatch.setenv("COURSEKIT_DATA_DIR", str(empty))
    monkeypatch.setenv("COURSEKIT_CACHE_DIR", str(cache))
    monkeypatch.delenv("COURSEKIT_DATA_URL", raising=False)
    return cache


def test_manifest_copy_matches_the_course_manifest(shared_data):
    course = {e["file"]: e for e in json.loads((shared_data / "MANIFEST.json").read_text())}
    assert set(MANIFEST) == set(course)
    for k, e in MANIFEST.items():
        assert e["sha256"] == course[k]["sha256"] and e["bytes"] == course[k]["bytes"]
        assert e["pinned_url"] == course[k].get("pinned_url")
        if (shared_data / k).is_file():
            assert hashlib.sha256((shared_data / k).read_bytes()).hexdigest() == e["sha256"], k


def test_reads_the_local_folder_first(shared_data, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_DIR", str(shared_data))
    assert registry.fetch(FOX) == shared_data / FOX


def test_download_verifies_and_caches(server, offline_env, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_URL", server[0])
    p = registry.fetch(FOX)
    assert p == offline_env / FOX and p.is_file()
    assert hashlib.sha256(p.read_bytes()).hexdigest() == MANIFEST[FOX]["sha256"]
    # second time: from the cache, even with the server unreachable
    monkeypatch.setenv("COURSEKIT_DATA_URL", "http://127.0.0.1:9")
    assert registry.fetch(FOX) == p


def test_sha256_mismatch_is_an_error_and_nothing_is_cached(server, offline_env, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_URL", server[1])
    with pytest.raises(DataError, match=r"gltf/Fox/Fox.glb: the download from http://127.0.0.1:\d+/gltf/Fox/Fox.glb does not match its pinned sha256"):
        registry.fetch(FOX)
    assert not (offline_env / FOX).exists()
    leftovers = [f for f in offline_env.rglob("*") if f.is_file()] if offline_env.exists() else []
    assert leftovers == []


def test_corrupt_cache_is_fetched_again(server, offline_env, monkeypatch):
    (offline_env / "gltf" / "Fox").mkdir(parents=True)
    (offline_env / FOX).write_bytes(b"not a fox")
    monkeypatch.setenv("COURSEKIT_DATA_URL", server[0])
    p = registry.fetch(FOX)
    assert hashlib.sha256(p.read_bytes()).hexdigest() == MANIFEST[FOX]["sha256"]


def test_http_404_and_unreachable_are_data_errors(server, offline_env, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_URL", server[0] + "/nowhere")
    with pytest.raises(DataError, match="cannot download"):
        registry.fetch(FOX)
    monkeypatch.setenv("COURSEKIT_DATA_URL", "http://127.0.0.1:9")
    with pytest.raises(DataError, match="set COURSEKIT_DATA_DIR"):
        registry.fetch(FOX)


def test_unknown_files_and_names(offline_env):
    with pytest.raises(DataError, match="did you mean 'gltf/Fox/Fox.glb'"):
        registry.fetch("Fox.glb")
    with pytest.raises(DataError, match="no course character named 'Wolf'"):
        ck.data.load("Wolf")
    # SimpleSkin has no single raw file upstream: a clear message, not a broken URL
    with pytest.raises(DataError, match="no download address"):
        registry.fetch("gltf/SimpleSkin/SimpleSkin.gltf")


def test_load_every_character_from_the_server(server, offline_env, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_URL", server[0])
    for name in ck.data.available():
        if name == "SimpleSkin":
            continue
        a = ck.data.load(name)
        assert a.name == name and a.attribution.endswith(".") and "License:" in a.attribution
        assert a.primitives and a.animations
    assert ck.data.load("md5robot").attribution.startswith("Robot by Antonio Nino Diaz")
    assert [c.name for c in ck.data.load("md5robot", animations=["Bow"]).animations] == ["Bow"]


def test_load_from_the_local_folder(shared_data, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_DIR", str(shared_data))
    a = ck.data.load("simpleskin")
    assert a.name == "SimpleSkin" and "javagl" in a.attribution
    assert ck.data.attribution("gltf/CesiumMan/CesiumMan.glb").startswith("CesiumMan (c) 2017 Cesium")
    assert ck.data.attribution("Fox") == ck.data.load("Fox").attribution
