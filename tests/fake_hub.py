"""A small Hugging Face Hub on 127.0.0.1 for the Hub tests: the parts of the API huggingface_hub 0.35 uses to
create repos, commit files (regular and LFS "basic" transfer), tag, list refs and trees, read repo info and
resolve/download files (HEAD + GET with X-Repo-Commit, ETag / X-Linked-Etag, Content-Length and Range).

Responses follow the real Hub's shapes (read from huggingface_hub's hf_api.py, _commit_api.py, lfs.py,
file_download.py and utils/_http.py): errors carry `X-Error-Code` (RepoNotFound, RevisionNotFound,
EntryNotFound) so huggingface_hub raises its own typed errors; writes need `Authorization: Bearer <token>`.
Not implemented: Xet storage (repo info says `xetEnabled: false`, so huggingface-hub 0.35 uses LFS; 1.x needs
HF_HUB_DISABLE_XET=1, which the Hub tests set), multipart LFS, pull
requests, branches other than main, deletes of files, spaces.

Tests can make one request stall (`stall_next`) to kill a client mid-transfer, and read `requests` (a log).
"""

from __future__ import annotations

import base64
import datetime
import fnmatch
import hashlib
import json
import threading
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, unquote, urlsplit

LFS_PATTERNS = ("*.parquet", "*.mp4", "*.safetensors", "*.bin", "*.pt", "*.npy", "*.arrow", "*.png", "*.jpg")
GITATTRIBUTES = "".join(f"{p} filter=lfs diff=lfs merge=lfs -text\n" for p in LFS_PATTERNS).encode()


def git_blob_oid(data: bytes) -> str:
    """git's object id of a blob (what the Hub reports as a regular file's oid and ETag)."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


@dataclass
class StoredFile:
    size: int
    data: bytes | None = None  # regular file
    lfs_oid: str | None = None  # sha256 of an LFS object

    @property
    def oid(self) -> str:
        if self.lfs_oid is not None:
            pointer = f"version https://git-lfs.github.com/spec/v1\noid sha256:{self.lfs_oid}\nsize {self.size}\n"
            return git_blob_oid(pointer.encode())
        return git_blob_oid(self.data or b"")


@dataclass
class Repo:
    repo_type: str
    repo_id: str
    private: bool
    commits: dict[str, dict[str, StoredFile]] = field(default_factory=dict)
    branches: dict[str, str] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)
    lfs: dict[str, bytes] = field(default_factory=dict)  # LFS objects by sha256 (the Hub keeps them per repo)

    def resolve(self, revision: str) -> str | None:
        if revision in self.branches:
            return self.branches[revision]
        if revision in self.tags:
            return self.tags[revision]
        return revision if revision in self.commits else None


@dataclass
class Stall:
    method: str
    path_glob: str
    nth: int  # stall the nth matching request (1-based)
    seen: int = 0
    stalled: threading.Event = field(default_factory=threading.Event)
    release: threading.Event = field(default_factory=threading.Event)


class FakeHub:
    """The Hub's state plus a threaded HTTP server; use as a context manager."""

    def __init__(self, tokens: tuple[str, ...] = ("fake",)) -> None:
        self.tokens = set(tokens)
        self.repos: dict[tuple[str, str], Repo] = {}
        self.requests: list[tuple[str, str]] = []  # (method, path) of every request received
        self.in_flight = 0
        self.lock = threading.Lock()
        self.stall: Stall | None = None
        self.server = ThreadingHTTPServer(("127.0.0.1", 0), _handler_for(self))
        self.server.daemon_threads = True
        self.endpoint = f"http://127.0.0.1:{self.server.server_address[1]}"
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> FakeHub:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.stall is not None:
            self.stall.release.set()
        self.server.shutdown()
        self.server.server_close()

    # ----- helpers for tests -----------------------------------------------------------------------
    def stall_next(self, method: str, path_glob: str, nth: int = 1) -> Stall:
        """Make the nth request matching (method, path glob) hang until `release` is set, then drop it."""
        self.stall = Stall(method, path_glob, nth)
        return self.stall

    def files(self, repo_type: str, repo_id: str, revision: str = "main") -> dict[str, bytes]:
        repo = self.repos[(repo_type, repo_id)]
        tree = repo.commits[repo.resolve(revision)]
        return {p: f.data if f.lfs_oid is None else repo.lfs[f.lfs_oid] for p, f in tree.items()}

    # ----- state changes ---------------------------------------------------------------------------
    def create_repo(self, repo_type: str, repo_id: str, private: bool) -> Repo:
        repo = Repo(repo_type, repo_id, private)
        first = {".gitattributes": StoredFile(size=len(GITATTRIBUTES), data=GITATTRIBUTES)}
        oid = _commit_oid(None, first, "initial commit")
        repo.commits[oid] = first
        repo.branches["main"] = oid
        self.repos[(repo_type, repo_id)] = repo
        return repo

    def commit(self, repo: Repo, branch: str, lines: list[dict]) -> tuple[int, dict]:
        header = next((x["value"] for x in lines if x.get("key") == "header"), None)
        if header is None:
            return 400, {"error": "missing commit header"}
        head = repo.branches[branch]
        if header.get("parentCommit") and header["parentCommit"] != head:
            return 412, {"error": f"parent commit {header['parentCommit']} is not the head of {branch}"}
        tree = dict(repo.commits[head])
        for item in lines:
            key, value = item.get("key"), item.get("value", {})
            if key == "file":
                data = base64.b64decode(value["content"]) if value.get("encoding") == "base64" else \
                    value["content"].encode()
                tree[value["path"]] = StoredFile(size=len(data), data=data)
            elif key == "lfsFile":
                if value["oid"] not in repo.lfs:
                    return 422, {"error": f"LFS object {value['oid']} of {value['path']} was never uploaded"}
                tree[value["path"]] = StoredFile(size=len(repo.lfs[value["oid"]]), lfs_oid=value["oid"])
            elif key == "deletedFile":
                tree.pop(value["path"], None)
            elif key != "header":
                return 400, {"error": f"unsupported commit operation {key!r}"}
        oid = _commit_oid(head, tree, header.get("summary", ""))
        repo.commits[oid] = tree
        repo.branches[branch] = oid
        return 200, {"success": True, "commitOid": oid, "commitUrl": f"{self.endpoint}/{_url_prefix(repo)}"
                     f"{repo.repo_id}/commit/{oid}", "pullRequestUrl": None}


def _commit_oid(parent: str | None, tree: dict[str, StoredFile], message: str) -> str:
    h = hashlib.sha1(f"{parent}\n{message}\n{datetime.datetime.now().isoformat()}".encode())
    for path in sorted(tree):
        h.update(f"{path}:{tree[path].oid}\n".encode())
    return h.hexdigest()


def _url_prefix(repo: Repo) -> str:
    return "" if repo.repo_type == "model" else f"{repo.repo_type}s/"


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%S.000Z")


def _handler_for(hub: FakeHub) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args) -> None:  # quiet
            pass

        # ----- plumbing ----------------------------------------------------------------------------
        def _body(self) -> bytes:
            if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
                out = b""
                while True:
                    size = int(self.rfile.readline().strip(), 16)
                    if size == 0:
                        self.rfile.readline()
                        return out
                    out += self.rfile.read(size)
                    self.rfile.readline()
            return self.rfile.read(int(self.headers.get("Content-Length") or 0))

        def _send(self, status: int, body: bytes = b"", headers: dict | None = None, head_only: bool = False) -> None:
            self.send_response(status)
            headers = {"Content-Type": "application/json", **(headers or {})}
            headers.setdefault("Content-Length", str(len(body)))
            for k, v in headers.items():
                self.send_header(k, v)
            self.end_headers()
            if not head_only:
                self.wfile.write(body)

        def _json(self, status: int, obj, headers: dict | None = None) -> None:
            self._send(status, json.dumps(obj).encode(), headers)

        def _error(self, status: int, message: str, code: str | None = None) -> None:
            headers = {"X-Error-Message": message}
            if code:
                headers["X-Error-Code"] = code
            self._send(status, json.dumps({"error": message}).encode(), headers,
                       head_only=self.command == "HEAD")

        def _authorized(self) -> bool | None:
            """True: a valid token; False: a wrong one; None: none sent."""
            auth = self.headers.get("Authorization", "")
            if not auth.startswith("Bearer "):
                return None
            return auth.removeprefix("Bearer ") in hub.tokens

        def _require_write(self) -> bool:
            ok = self._authorized()
            if ok:
                return True
            if ok is False:
                self._error(401, "Invalid credentials in Authorization header")
            else:
                self._error(401, "You must be authenticated to do this", code=None)
            return False

        def _repo(self, repo_type: str, repo_id: str) -> Repo | None:
            repo = hub.repos.get((repo_type, repo_id))
            if repo is None or (repo.private and not self._authorized()):
                self._error(404, "Repository not found", "RepoNotFound")
                return None
            return repo

        def _stall_if_asked(self, path: str) -> bool:
            stall = hub.stall
            if stall is None or stall.method != self.command or not fnmatch.fnmatch(path, stall.path_glob):
                return False
            with hub.lock:
                stall.seen += 1
                hit = stall.seen == stall.nth
            if not hit:
                return False
            stall.stalled.set()
            stall.release.wait(120)
            self.close_connection = True
            return True

        def _dispatch(self) -> None:
            url = urlsplit(self.path)
            path, query = unquote(url.path), parse_qs(url.query)
            with hub.lock:
                hub.requests.append((self.command, path))
                hub.in_flight += 1
            try:
                if self._stall_if_asked(path):
                    return
                self._route(path, query)
            except (ConnectionError, BrokenPipeError):  # the client went away (a test killed it)
                self.close_connection = True
            finally:
                with hub.lock:
                    hub.in_flight -= 1

        do_GET = do_POST = do_PUT = do_DELETE = do_HEAD = _dispatch

        # ----- routes ------------------------------------------------------------------------------
        def _route(self, path: str, query: dict) -> None:
            parts = path.strip("/").split("/")
            m = self.command
            if parts[:3] == ["api", "repos", "create"] and m == "POST":
                return self._create_repo()
            if parts[:2] == ["api", "validate-yaml"] and m == "POST":
                self._body()
                return self._json(200, {"errors": [], "warnings": []})
            if parts[0] == "api" and len(parts) >= 4 and parts[1] in ("models", "datasets"):
                repo_type, repo_id, rest = parts[1][:-1], "/".join(parts[2:4]), parts[4:]
                return self._api(repo_type, repo_id, rest, query)
            if parts[:2] in (["lfs", "upload"], ["lfs", "verify"]) and len(parts) == 6:
                repo = hub.repos.get((parts[2], f"{parts[3]}/{parts[4]}"))
                if repo is None:
                    return self._error(404, "Repository not found", "RepoNotFound")
                if parts[1] == "upload" and m == "PUT":
                    return self._lfs_put(repo, parts[5])
                if parts[1] == "verify" and m == "POST":
                    return self._lfs_verify(repo, parts[5])
            repo_type = "model"
            if parts[0] == "datasets":
                repo_type, parts = "dataset", parts[1:]
            if len(parts) >= 2 and parts[1].endswith(".git") and parts[2:] == ["info", "lfs", "objects", "batch"]:
                return self._lfs_batch(repo_type, f"{parts[0]}/{parts[1].removesuffix('.git')}")
            if len(parts) >= 5 and parts[2] == "resolve" and m in ("GET", "HEAD"):
                return self._resolve(repo_type, "/".join(parts[:2]), parts[3], "/".join(parts[4:]))
            self._error(404, f"no route for {m} {path}")

        def _create_repo(self) -> None:
            body = json.loads(self._body() or b"{}")
            if not self._require_write():
                return
            repo_type = body.get("type") or "model"
            repo_id = f"{body.get('organization')}/{body['name']}" if body.get("organization") else body["name"]
            url = f"{hub.endpoint}/{'' if repo_type == 'model' else repo_type + 's/'}{repo_id}"
            if (repo_type, repo_id) in hub.repos:
                return self._json(409, {"error": "You already created this repo", "url": url})
            hub.create_repo(repo_type, repo_id, bool(body.get("private", False)))
            self._json(200, {"url": url, "name": repo_id, "id": hashlib.sha1(repo_id.encode()).hexdigest()[:24]})

        def _api(self, repo_type: str, repo_id: str, rest: list[str], query: dict) -> None:
            m = self.command
            body = self._body() if m in ("POST", "PUT") else b""
            if m in ("POST", "PUT", "DELETE") and not self._require_write():
                return
            repo = self._repo(repo_type, repo_id)
            if repo is None:
                return
            if not rest and m == "GET":
                return self._info(repo, "main")
            if rest[:1] == ["revision"] and m == "GET":
                return self._info(repo, "/".join(rest[1:]))
            if rest[:1] == ["refs"] and m == "GET":
                def ref(kind: str, name: str, oid: str) -> dict:
                    return {"name": name, "ref": f"refs/{kind}/{name}", "targetCommit": oid}
                return self._json(200, {"branches": [ref("heads", n, o) for n, o in repo.branches.items()],
                                        "converts": [], "tags": [ref("tags", n, o) for n, o in repo.tags.items()]})
            if rest[:1] == ["preupload"] and m == "POST":
                return self._preupload(repo, "/".join(rest[1:]), json.loads(body))
            if rest[:1] == ["commit"] and m == "POST":
                branch = "/".join(rest[1:])
                if branch not in repo.branches:
                    return self._error(404, f"Invalid rev id: {branch}", "RevisionNotFound")
                lines = [json.loads(x) for x in body.splitlines() if x.strip()]
                status, out = hub.commit(repo, branch, lines)
                return self._json(status, out)
            if rest[:1] == ["tag"] and m == "POST":
                tag = json.loads(body)["tag"]
                target = repo.resolve("/".join(rest[1:]))
                if target is None:
                    return self._error(404, f"Invalid rev id: {'/'.join(rest[1:])}", "RevisionNotFound")
                if tag in repo.tags:
                    return self._error(409, f"Tag {tag} already exists")
                repo.tags[tag] = target
                return self._json(200, {"name": tag, "ref": f"refs/tags/{tag}", "targetCommit": target})
            if rest[:1] == ["tag"] and m == "DELETE":
                tag = "/".join(rest[1:])
                if repo.tags.pop(tag, None) is None:
                    return self._error(404, f"Invalid rev id: {tag}", "RevisionNotFound")
                return self._json(200, {})
            if rest[:1] == ["tree"] and m == "GET":
                return self._tree(repo, rest[1], "/".join(rest[2:]), query)
            self._error(404, f"no route for {m} /api/{repo_type}s/{repo_id}/{'/'.join(rest)}")

        def _info(self, repo: Repo, revision: str) -> None:
            oid = repo.resolve(revision)
            if oid is None:
                return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
            tree = repo.commits[oid]
            self._json(200, {"_id": hashlib.sha1(repo.repo_id.encode()).hexdigest()[:24], "id": repo.repo_id,
                             "author": repo.repo_id.split("/")[0], "sha": oid, "private": repo.private,
                             "gated": False, "disabled": False, "lastModified": _now(), "createdAt": _now(),
                             "tags": [], "xetEnabled": False, "siblings": [{"rfilename": p} for p in sorted(tree)]})

        def _tree(self, repo: Repo, revision: str, prefix: str, query: dict) -> None:
            oid = repo.resolve(revision)
            if oid is None:
                return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
            recursive = query.get("recursive", ["false"])[0].lower() in ("1", "true")
            out, folders = [], set()
            for path, f in sorted(repo.commits[oid].items()):
                if prefix and not path.startswith(prefix.rstrip("/") + "/"):
                    continue
                rel = path[len(prefix.rstrip("/")) + 1:] if prefix else path
                if "/" in rel and not recursive:
                    folders.add((prefix.rstrip("/") + "/" if prefix else "") + rel.split("/")[0])
                    continue
                item = {"type": "file", "oid": f.oid, "size": f.size, "path": path}
                if f.lfs_oid:
                    item["lfs"] = {"oid": f.lfs_oid, "size": f.size, "pointerSize": 134}
                out.append(item)
            if recursive:
                folders = {"/".join(p.split("/")[:i]) for p in repo.commits[oid] for i in range(1, p.count("/") + 1)}
            out += [{"type": "directory", "oid": "0" * 40, "size": 0, "path": d} for d in sorted(folders)]
            self._json(200, out)

        def _preupload(self, repo: Repo, revision: str, body: dict) -> None:
            head = repo.resolve(revision)
            if head is None:
                return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
            tree = repo.commits[head]
            files = []
            for f in body["files"]:
                sample = base64.b64decode(f["sample"])
                lfs = any(fnmatch.fnmatch(f["path"].split("/")[-1], p) for p in LFS_PATTERNS) or b"\0" in sample
                existing = tree.get(f["path"])
                remote_oid = None if existing is None else (existing.lfs_oid or existing.oid)
                files.append({"path": f["path"], "uploadMode": "lfs" if lfs else "regular", "shouldIgnore": False,
                              "oid": remote_oid})
            self._json(200, {"files": files, "commitOid": head})

        def _lfs_batch(self, repo_type: str, repo_id: str) -> None:
            body = json.loads(self._body())
            if not self._require_write():
                return
            repo = self._repo(repo_type, repo_id)
            if repo is None:
                return
            objects = []
            for obj in body["objects"]:
                oid, size = obj["oid"], obj["size"]
                entry = {"oid": oid, "size": size, "authenticated": True}
                if oid not in repo.lfs:
                    where = f"{repo.repo_type}/{repo.repo_id}/{oid}"
                    entry["actions"] = {"upload": {"href": f"{hub.endpoint}/lfs/upload/{where}", "expires_in": 3600},
                                        "verify": {"href": f"{hub.endpoint}/lfs/verify/{where}", "expires_in": 3600}}
                objects.append(entry)
            self._send(200, json.dumps({"transfer": "basic", "objects": objects, "hash_algo": "sha256"}).encode(),
                       {"Content-Type": "application/vnd.git-lfs+json"})

        def _lfs_put(self, repo: Repo, oid: str) -> None:
            data = self._body()
            if hashlib.sha256(data).hexdigest() != oid:
                return self._error(400, f"content does not match sha256 {oid}")
            repo.lfs[oid] = data
            self._send(200, b"", {"ETag": f'"{hashlib.md5(data).hexdigest()}"'})

        def _lfs_verify(self, repo: Repo, oid: str) -> None:
            body = json.loads(self._body())
            if oid not in repo.lfs or len(repo.lfs[oid]) != body.get("size"):
                return self._error(404, f"LFS object {oid} not found")
            self._json(200, {"success": True})

        def _resolve(self, repo_type: str, repo_id: str, revision: str, filename: str) -> None:
            head_only = self.command == "HEAD"
            repo = self._repo(repo_type, repo_id)
            if repo is None:
                return
            oid = repo.resolve(revision)
            if oid is None:
                return self._error(404, f"Invalid rev id: {revision}", "RevisionNotFound")
            f = repo.commits[oid].get(filename)
            if f is None:
                return self._error(404, f"Entry not found: {filename}", "EntryNotFound")
            data = f.data if f.lfs_oid is None else repo.lfs[f.lfs_oid]
            headers = {"Content-Type": "application/octet-stream", "Accept-Ranges": "bytes", "X-Repo-Commit": oid,
                       "ETag": f'"{f.lfs_oid or f.oid}"'}
            if f.lfs_oid:
                headers |= {"X-Linked-Etag": f'"{f.lfs_oid}"', "X-Linked-Size": str(f.size)}
            rng = self.headers.get("Range")
            status = 200
            if rng and rng.startswith("bytes=") and not head_only:
                start_s, _, end_s = rng.removeprefix("bytes=").partition("-")
                start = int(start_s)
                end = int(end_s) if end_s else len(data) - 1
                if start >= len(data):
                    return self._send(416, b"", {"Content-Range": f"bytes */{len(data)}"})
                headers["Content-Range"] = f"bytes {start}-{end}/{len(data)}"
                data, status = data[start:end + 1], 206
            headers["Content-Length"] = str(len(data))
            self._send(status, data, headers, head_only=head_only)

    return Handler
