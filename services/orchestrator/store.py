"""Where tasks and their events live: in this process (the default) or in Redis (shared, survives restarts).

Both stores keep the same contract: a task is saved whole on every change; events are appended with the next
sequence number of their task and read back in order, optionally waiting for new ones, so a watcher that
reconnects with `after_sequence` misses nothing and sees nothing twice.
"""

from __future__ import annotations

import json
import threading
from typing import Protocol

from dexgrasp_client.errors import InvalidArgument, NotFound, Unavailable
from dexgrasp_client.orchestrator import Task, TaskEvent, TaskStatus


class TaskStore(Protocol):
    def save(self, task: Task) -> None: ...
    def get(self, task_id: str) -> Task: ...
    def by_idempotency_key(self, key: str) -> Task | None: ...
    def list(self, limit: int, status: TaskStatus | None = None) -> list[Task]: ...
    def append(self, event: TaskEvent) -> TaskEvent: ...
    def events(self, task_id: str, after_sequence: int, wait_s: float = 0.0) -> list[TaskEvent]: ...
    def close(self) -> None: ...


def _newest_first(tasks, limit: int, status: TaskStatus | None) -> list[Task]:
    chosen = [t for t in tasks if status is None or t.status == status]
    return sorted(chosen, key=lambda t: t.created, reverse=True)[:limit]


class MemoryTaskStore:
    """Tasks and events in this process; lost when it stops."""

    def __init__(self) -> None:
        self._tasks: dict[str, Task] = {}
        self._events: dict[str, list[TaskEvent]] = {}
        self._keys: dict[str, str] = {}
        self._changed = threading.Condition()

    def save(self, task: Task) -> None:
        with self._changed:
            self._tasks[task.task_id] = Task(**task.__dict__)  # a copy: callers keep mutating theirs
            self._events.setdefault(task.task_id, [])
            if task.idempotency_key:
                self._keys.setdefault(task.idempotency_key, task.task_id)

    def get(self, task_id: str) -> Task:
        with self._changed:
            if task_id not in self._tasks:
                raise NotFound(f"no task {task_id!r}")
            return Task(**self._tasks[task_id].__dict__)

    def by_idempotency_key(self, key: str) -> Task | None:
        with self._changed:
            task_id = self._keys.get(key)
        return self.get(task_id) if task_id else None

    def list(self, limit: int, status: TaskStatus | None = None) -> list[Task]:
        with self._changed:
            return [Task(**t.__dict__) for t in _newest_first(self._tasks.values(), limit, status)]

    def append(self, event: TaskEvent) -> TaskEvent:
        with self._changed:
            log = self._events.setdefault(event.task_id, [])
            event.sequence = len(log) + 1
            log.append(event)
            self._changed.notify_all()
            return event

    def events(self, task_id: str, after_sequence: int, wait_s: float = 0.0) -> list[TaskEvent]:
        with self._changed:
            if task_id not in self._tasks:
                raise NotFound(f"no task {task_id!r}")
            self._changed.wait_for(lambda: len(self._events[task_id]) > after_sequence, timeout=wait_s)
            return list(self._events[task_id][after_sequence:])

    def close(self) -> None:
        pass


class RedisTaskStore:
    """Tasks as JSON strings, events in one Redis stream per task, idempotency keys as plain keys.

    Keys live under `prefix`: `{prefix}task:{id}`, `{prefix}events:{id}` (stream entry ids are `{sequence}-1`), `{prefix}key:{idempotency_key}`, and the sorted set `{prefix}tasks` (scored by creation
    time) for listing. Sequences come from the stream's length inside a MULTI, so two writers cannot collide.
    """

    def __init__(self, url: str, prefix: str = "dexgrasp:orchestrator:", connect_timeout_s: float = 5.0) -> None:
        import redis

        self._redis = redis.Redis.from_url(url, socket_connect_timeout=connect_timeout_s, decode_responses=True)
        self._prefix = prefix
        self._errors = (redis.RedisError, OSError)
        self._conflict = redis.WatchError
        self._url = url
        self._call(self._redis.ping)

    def _call(self, fn, *args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except self._errors as exc:
            raise Unavailable(f"task store {self._url}: {exc}") from None

    def _key(self, kind: str, name: str) -> str:
        return f"{self._prefix}{kind}:{name}"

    def save(self, task: Task) -> None:
        pipe = self._redis.pipeline()
        pipe.set(self._key("task", task.task_id), json.dumps(task.to_json()))
        pipe.zadd(f"{self._prefix}tasks", {task.task_id: task.created})
        if task.idempotency_key:
            pipe.set(self._key("key", task.idempotency_key), task.task_id, nx=True)
        self._call(pipe.execute)

    def get(self, task_id: str) -> Task:
        text = self._call(self._redis.get, self._key("task", task_id))
        if text is None:
            raise NotFound(f"no task {task_id!r}")
        return Task.from_json(json.loads(text))

    def by_idempotency_key(self, key: str) -> Task | None:
        task_id = self._call(self._redis.get, self._key("key", key))
        return self.get(task_id) if task_id else None

    def list(self, limit: int, status: TaskStatus | None = None) -> list[Task]:
        # Filtering by status happens after the read, so read everything when filtering (task counts are small).
        ids = self._call(self._redis.zrevrange, f"{self._prefix}tasks", 0, -1 if status is not None else limit - 1)
        texts = self._call(self._redis.mget, [self._key("task", i) for i in ids]) if ids else []
        return _newest_first([Task.from_json(json.loads(t)) for t in texts if t], limit, status)

    def append(self, event: TaskEvent) -> TaskEvent:
        stream = self._key("events", event.task_id)
        while True:
            try:
                with self._redis.pipeline() as pipe:
                    pipe.watch(stream)
                    event.sequence = int(pipe.xlen(stream)) + 1
                    pipe.multi()
                    pipe.xadd(stream, {"event": json.dumps(event.to_json())}, id=f"{event.sequence}-1")
                    pipe.execute()
                    return event
            except self._conflict:  # another writer appended between WATCH and EXEC: take the next number
                continue
            except self._errors as exc:
                raise Unavailable(f"task store {self._url}: {exc}") from None

    def events(self, task_id: str, after_sequence: int, wait_s: float = 0.0) -> list[TaskEvent]:
        self.get(task_id)  # NotFound for an unknown task, rather than an empty stream forever
        stream = self._key("events", task_id)
        start = f"{after_sequence}-1" if after_sequence else "0-0"
        if wait_s > 0:
            reply = self._call(self._redis.xread, {stream: start}, block=max(1, int(wait_s * 1000)))
            entries = reply[0][1] if reply else []
        else:
            entries = self._call(self._redis.xrange, stream, f"({start}" if after_sequence else "-", "+")
        return [TaskEvent.from_json(json.loads(fields["event"])) for _, fields in entries]

    def close(self) -> None:
        self._redis.close()


def open_store(url: str) -> TaskStore:
    """"memory" or a redis:// (rediss://, unix://) URL."""
    if url == "memory":
        return MemoryTaskStore()
    if url.startswith(("redis://", "rediss://", "unix://")):
        return RedisTaskStore(url)
    raise InvalidArgument(f"store {url!r}: expected 'memory' or a redis://HOST:PORT/DB URL")
