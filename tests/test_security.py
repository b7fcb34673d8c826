"""Security: loopback by default, the optional API key, CORS closed, no path traversal
through ids or upload names, uploads parsed in memory within caps, no pickle / eval of
user input, every dependency pinned."""

from __future__ import annotations

import ast
import asyncio
import re
import tomllib
from pathlib import Path

import pytest
from starlette.datastructures import Headers
from starlette.datastructures import UploadFile

from app.config import Settings
from app.routes.scenes import InMemoryMultiPartParser

ROOT = Path(__file__).resolve().parent.parent
FIG3 = {"scene_id": "paper-fig3"}


def test_api_and_viewer_bind_to_loopback_by_default():
    s = Settings()
    assert s.host == "127.0.0.1"
    main = (ROOT / "app/__main__.py").read_text()
    assert "host=settings.host" in main
    viewer = ROOT / "app/viewer/live.py"
    if viewer.exists():  # the viewer binds the same host setting
        assert "host=self.settings.host" in viewer.read_text()


def test_api_key_guards_write_endpoints_only(make_client):
    c = make_client(api_key="s3cret-key", viewer_enabled=False)
    assert c.post("/api/plans", json=FIG3).status_code == 401
    assert c.post("/api/plans", json=FIG3, headers={"X-API-Key": "wrong"}).status_code == 401
    r = c.post("/api/plans", json=FIG3, headers={"X-API-Key": "s3cret-key"})
    assert r.status_code == 201
    pid = r.json()["id"]
    assert c.get(f"/api/plans/{pid}").status_code == 200 and c.get("/api/scenes").status_code == 200
    assert c.post(f"/api/plans/{pid}/replan", json={"from_t": 5.0}).status_code == 401
    assert c.post("/api/scenes", json={"bounds": [0, 0, 10, 10]}).status_code == 401
    assert c.delete(f"/api/plans/{pid}").status_code == 401
    assert c.delete(f"/api/plans/{pid}", headers={"X-API-Key": "s3cret-key"}).status_code == 204
    r = c.post("/api/plans", json=FIG3)
    assert r.json()["detail"] and r.headers.get("www-authenticate")


def _preflight(c, origin: str):
    return c.options("/api/plans", headers={"Origin": origin, "Access-Control-Request-Method": "POST",
                                            "Access-Control-Request-Headers": "content-type"})


def test_cors_is_closed_by_default(make_client):
    c = make_client(viewer_enabled=False)
    r = _preflight(c, "http://evil.example")
    assert "access-control-allow-origin" not in r.headers
    r = c.get("/api/health", headers={"Origin": "http://evil.example"})
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers


def test_cors_opens_only_to_configured_origins(make_client):
    c = make_client(cors_origins=["http://app.example"], viewer_enabled=False)
    assert _preflight(c, "http://app.example").headers.get("access-control-allow-origin") == "http://app.example"
    assert "access-control-allow-origin" not in _preflight(c, "http://evil.example").headers


@pytest.mark.parametrize("path", [
    "/api/plans/..%2F..%2Fetc%2Fpasswd", "/api/plans/%2e%2e%2f%2e%2e%2fpass", "/api/plans/../../etc/passwd",
    "/api/scenes/..%2F..%2Fetc%2Fpasswd", "/api/scenes/%2e%2e", "/api/scenes/%2e%2e%2fcamtrack.db",
    "/api/scenes/..", "/api/plans/%2e%2e%2f%2e%2e%2f/export", "/static/../app/config.py",
    "/static/%2e%2e/app/config.py", "/static/..%2fapp%2fconfig.py",
])
def test_no_path_traversal_through_ids(client, path):
    r = client.get(path)
    assert r.status_code in (400, 404, 405, 422), (path, r.status_code)
    assert "BaseSettings" not in r.text and "SQLite" not in r.text[:16]


@pytest.mark.parametrize("name", ["../../../tmp/evil.json", "..\\..\\evil.json", "%2e%2e%2fevil.json",
                                  "/etc/passwd.json", "a/../../b.json"])
def test_upload_names_cannot_escape(make_client, data_dir, tmp_path, name):
    c = make_client(viewer_enabled=False)
    doc = b'{"schema": "camtrack.scene/1", "name": "N", "bounds": [0, 0, 10, 10]}'
    r = c.post("/api/scenes", files={"file": (name, doc, "application/json")})
    assert r.status_code in (201, 422), r.text
    if r.status_code == 201:
        assert re.fullmatch(r"[a-z0-9-]+", r.json()["id"])
    # nothing but the database was written, in the data dir only
    assert {p.name for p in data_dir.iterdir()} <= {"camtrack.db", "camtrack.db-wal", "camtrack.db-shm"}
    assert not (tmp_path / "evil.json").exists() and not Path("/tmp/evil.json").exists()


def test_ros_image_name_is_looked_up_by_basename_only(make_client):
    c = make_client(viewer_enabled=False)
    yaml = b"image: ../../../../etc/passwd\nresolution: 1\norigin: [0, 0, 0]\n"
    r = c.post("/api/scenes", files={"file": ("m.yaml", yaml, "text/yaml")})
    assert r.status_code == 422 and "not among the uploaded files" in r.text


def test_uploads_are_parsed_in_memory_within_the_cap(make_client):
    # a 3 MB part (Starlette would spill anything over 1 MB to a temporary file)
    boundary = "XyZ"
    payload = b"x" * (3 * 1024 * 1024)
    body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"a.json\"\r\n"
            f"Content-Type: application/json\r\n\r\n").encode() + payload + f"\r\n--{boundary}--\r\n".encode()

    async def stream():
        yield body

    headers = Headers({"content-type": f"multipart/form-data; boundary={boundary}"})
    form = asyncio.run(InMemoryMultiPartParser(headers, stream(), max_files=16, max_fields=16,
                                               max_part_size=5 * 1024 * 1024).parse())
    up = form["file"]
    assert isinstance(up, UploadFile) and not up.file._rolled  # still in memory, never on disk
    assert up.file._file.getbuffer().nbytes == len(payload)
    # and over the body cap the upload is refused before it is parsed
    c = make_client(max_body_bytes=1024 * 1024, viewer_enabled=False)
    r = c.post("/api/scenes", files={"file": ("a.json", payload, "application/json")})
    assert r.status_code == 413 and "limit" in r.json()["detail"]
    many = {f"f{i}": (f"f{i}.pgm", b"x", "image/x-portable-graymap") for i in range(20)}
    r = c.post("/api/scenes", files={"file": ("m.yaml", b"image: a.pgm", "text/yaml"), **many})
    assert r.status_code == 422 and "multipart" in r.text


_BANNED_CALLS = {"eval", "exec", "compile", "__import__", "input"}
_BANNED_MODULES = {"pickle", "cPickle", "dill", "marshal", "shelve", "cloudpickle", "joblib"}


def test_no_pickle_or_eval_in_the_source():
    found = []
    files = [*ROOT.glob("app/**/*.py"), *ROOT.glob("camtrack/**/*.py")]
    assert len(files) > 20
    for f in files:
        tree = ast.parse(f.read_text(), str(f))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                fn = node.func
                name = fn.id if isinstance(fn, ast.Name) else fn.attr if isinstance(fn, ast.Attribute) else ""
                if name in _BANNED_CALLS and not (isinstance(fn, ast.Attribute) and name == "compile"):
                    found.append(f"{f}:{node.lineno} {name}()")
                if name in ("load", "load_all", "unsafe_load", "full_load") and isinstance(fn, ast.Attribute) \
                        and isinstance(fn.value, ast.Name) and fn.value.id == "yaml":
                    found.append(f"{f}:{node.lineno} yaml.{name}() (use yaml.safe_load)")
                if name in ("load", "loads") and isinstance(fn, ast.Attribute) and isinstance(fn.value, ast.Name) \
                        and fn.value.id in ("np", "numpy") and any(k.arg == "allow_pickle" for k in node.keywords):
                    found.append(f"{f}:{node.lineno} numpy allow_pickle")
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                found += [f"{f}:{node.lineno} import {m}" for m in mods if m.split(".")[0] in _BANNED_MODULES]
    assert not found, found


def test_every_dependency_is_pinned():
    py = tomllib.loads((ROOT / "pyproject.toml").read_text())
    deps = list(py["project"]["dependencies"]) + list(py["build-system"]["requires"])
    for extra in py["project"].get("optional-dependencies", {}).values():
        deps += extra
    assert len(deps) > 10
    pin = re.compile(r"^[A-Za-z0-9_.\-]+(\[[A-Za-z0-9_,\-]+\])?==[0-9][A-Za-z0-9_.+\-]*$")
    loose = [d for d in deps if not pin.match(d.strip())]
    assert not loose, f"not pinned with ==: {loose}"
