"""Tracking sessions: a bounded, thread-safe store whose entries expire after an idle timeout.

gRPC serves calls from a pool of threads; one lock guards the table, and each session has its own lock so
that two frames of one session are tracked in order while different sessions run in parallel.
"""

from __future__ import annotations

import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterator

from dexgrasp_client.errors import NotFound, ResourceExhausted

from .backends import Track


@dataclass
class Session:
    session_id: str
    track: Track
    size: tuple[int, int]  # (width, height) every frame of the session must have
    last_used: float
    frame_index: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


class SessionStore:
    def __init__(self, max_sessions: int, idle_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.max_sessions = max_sessions
        self.idle_s = idle_s
        self._clock = clock
        self._sessions: dict[str, Session] = {}
        self._expired: dict[str, None] = {}  # recent expired ids (bounded), so the error can say "expired"
        self._lock = threading.Lock()

    def _evict_idle(self) -> None:
        now = self._clock()
        for sid in [s for s, v in self._sessions.items() if now - v.last_used > self.idle_s]:
            self._sessions.pop(sid).track.close()
            self._expired[sid] = None
        while len(self._expired) > 4 * self.max_sessions:
            self._expired.pop(next(iter(self._expired)))

    def add(self, track: Track, size: tuple[int, int]) -> Session:
        with self._lock:
            self._evict_idle()
            if len(self._sessions) >= self.max_sessions:
                track.close()
                raise ResourceExhausted(f"{len(self._sessions)} tracking sessions are open (max_sessions="
                                        f"{self.max_sessions}); stop one, or wait {self.idle_s:g}s for idle ones "
                                        "to expire")
            session = Session(uuid.uuid4().hex, track, size, self._clock())
            self._sessions[session.session_id] = session
            return session

    @contextmanager
    def use(self, session_id: str) -> Iterator[Session]:
        """The session, locked for one frame; NotFound for an unknown or expired id."""
        with self._lock:
            self._evict_idle()
            session = self._sessions.get(session_id)
            if session is None:
                state = "expired" if session_id in self._expired else "unknown"
                raise NotFound(f"tracking session {session_id!r} is {state} (sessions expire after "
                               f"{self.idle_s:g}s idle); start a new one with StartTracking")
            session.last_used = self._clock()
        with session.lock:
            yield session
            session.last_used = self._clock()

    def remove(self, session_id: str) -> bool:
        """Closes a session; False when there was none (stop is idempotent)."""
        with self._lock:
            session = self._sessions.pop(session_id, None)
        if session is None:
            return False
        with session.lock:
            session.track.close()
        return True

    def __len__(self) -> int:
        with self._lock:
            self._evict_idle()
            return len(self._sessions)

    def close(self) -> None:
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for session in sessions:
            session.track.close()
