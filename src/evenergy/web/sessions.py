"""Per-browser sessions of the web app: a random cookie, a private temporary folder, an expiry.

Every session keeps its uploads and results in its own folder under the app's temporary root; the
folder is removed when the session ends (``POST /api/session/end``), when it expires (no request for
``ttl_s`` seconds; swept on every request) and when the server shuts down (:meth:`SessionStore.close`).
Uploaded files are stored under names the server makes (``log-1.csv``, ``route.gpx``): the client's
file name is only ever shown, never used as a path (:func:`display_name`).
"""

from __future__ import annotations

import re
import secrets
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

COOKIE = "evenergy_session"
"""Name of the session cookie (HttpOnly, SameSite=Strict)."""

_SAFE = re.compile(r"[^A-Za-z0-9._ -]+")


def display_name(filename: str | None, fallback: str = "upload") -> str:
    """The client's file name made safe to show: its last component only (``..``, ``/`` and ``\\``
    removed), characters outside ``A-Za-z0-9._ -`` dropped, at most 80 characters."""
    raw = (filename or "").replace("\\", "/").replace("\x00", "")
    name = PurePosixPath(raw).name
    name = _SAFE.sub("", name).strip(" .")
    return name[:80] or fallback


@dataclass
class Session:
    """One browser's state: its folder, uploads and the last results (JSON-ready dictionaries)."""

    sid: str
    folder: Path
    last_seen: float
    lock: threading.Lock = field(default_factory=threading.Lock)
    logs: list[Any] = field(default_factory=list)  # (display name, DataFrame, summary dict)
    vehicle: str | None = None  # a preset name or the session's calibrated vehicle file
    vehicle_label: str | None = None
    calibration: dict[str, Any] | None = None
    calibration_record: dict[str, Any] | None = None
    route: Path | None = None
    route_name: str | None = None
    route_speed: float | None = None
    chargers: list[Any] | None = None
    chargers_name: str | None = None
    prediction: dict[str, Any] | None = None
    plan: dict[str, Any] | None = None
    counter: int = 0
    busy: int = 0  # requests running on this session: it does not expire under them

    def new_path(self, stem: str, suffix: str) -> Path:
        """A fresh path in the session folder, named by the server (``stem-N.suffix``)."""
        self.counter += 1
        self.folder.mkdir(parents=True, exist_ok=True)
        return self.folder / f"{stem}-{self.counter}{suffix}"

    def tidy(self) -> None:
        """Remove the folder if it holds nothing (a failed first upload leaves nothing behind)."""
        try:
            self.folder.rmdir()
        except OSError:
            pass


class SessionStore:
    """The sessions of one app, each with a folder under ``root`` (created here when not given)."""

    def __init__(self, root: Path | None = None, ttl_s: float = 3600.0, max_sessions: int = 64) -> None:
        self._own_root = root is None
        self.root = Path(tempfile.mkdtemp(prefix="evenergy-web-")) if root is None else Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.ttl_s = float(ttl_s)
        self.max_sessions = int(max_sessions)
        self._sessions: dict[str, Session] = {}
        self._lock = threading.Lock()

    def get(self, sid: str | None) -> Session | None:
        with self._lock:
            s = self._sessions.get(sid or "")
            if s is not None:
                s.last_seen = time.monotonic()
            return s

    def checkout(self, sid: str | None) -> Session | None:
        """The session of ``sid`` marked busy (it cannot expire until :meth:`release`), or None."""
        with self._lock:
            s = self._sessions.get(sid or "")
            if s is not None:
                s.last_seen = time.monotonic()
                s.busy += 1
            return s

    def release(self, s: Session) -> None:
        with self._lock:
            s.busy = max(0, s.busy - 1)
            s.last_seen = time.monotonic()

    def create(self, busy: bool = False) -> Session:
        sid = secrets.token_urlsafe(32)
        # the folder name is random too, and not the cookie
        s = Session(sid, self.root / secrets.token_hex(12), time.monotonic(), busy=int(busy))
        with self._lock:
            idle = [x for x in self._sessions.values() if not x.busy]
            while len(self._sessions) >= self.max_sessions and idle:
                oldest = min(idle, key=lambda x: x.last_seen)
                idle.remove(oldest)
                self._drop(oldest.sid)
            self._sessions[sid] = s
        return s

    def end(self, sid: str | None) -> bool:
        with self._lock:
            return self._drop(sid or "")

    def sweep(self) -> int:
        """End the sessions idle for longer than ``ttl_s``; their number."""
        now = time.monotonic()
        with self._lock:
            old = [sid for sid, s in self._sessions.items() if not s.busy and now - s.last_seen > self.ttl_s]
            for sid in old:
                self._drop(sid)
        return len(old)

    def close(self) -> None:
        """End every session and remove their folders (and the root if this store made it)."""
        with self._lock:
            for sid in list(self._sessions):
                self._drop(sid)
        if self._own_root:
            shutil.rmtree(self.root, ignore_errors=True)

    def __len__(self) -> int:
        return len(self._sessions)

    def _drop(self, sid: str) -> bool:
        s = self._sessions.pop(sid, None)
        if s is None:
            return False
        shutil.rmtree(s.folder, ignore_errors=True)
        return True


__all__ = [
    "COOKIE",
    "display_name",
    "Session",
    "SessionStore",
]
