"""The orchestrator's core: tasks submitted, queued, run one at a time on the robot, watched through events.

Plain Python, no transport: the gRPC and HTTP adapters and `OrchestratorClient` share this API. One worker
thread runs the queue, because one robot can do one task at a time; submitting, reading, listing, cancelling
and watching never wait for it.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import uuid
from typing import Any, Iterator

import numpy as np

from dexgrasp_client.errors import Cancelled, DexgraspError, FailedPrecondition, InvalidArgument, ResourceExhausted
from dexgrasp_client.orchestrator import Task, TaskEvent, TaskStatus
from dexgrasp_client.planner import MAX_PROMPT_CHARS, Background

from .loop import GraspLoop, LoopSettings, Services
from .store import TaskStore

log = logging.getLogger("dexgrasp.orchestrator")
MAX_ATTEMPTS_PER_GRASP = 20  # limits of a request; above them a typo would keep the robot busy for hours
MAX_GRASPS = 100
MAX_KEY_CHARS = 200
LIST_LIMIT = 1000
_STOP = object()


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


class Orchestrator:
    """`OrchestratorAPI` in-process."""

    def __init__(self, services: Services, store: TaskStore, loop: LoopSettings = LoopSettings(), *,
                 max_attempts_per_grasp: int = 3, max_grasps: int = 10, max_queue: int = 100) -> None:
        self.services = services
        self.store = store
        self.loop_settings = loop
        self.default_attempts = max_attempts_per_grasp
        self.default_grasps = max_grasps
        self._queue: queue.Queue = queue.Queue(maxsize=max_queue)
        self._cancel: set[str] = set()
        self._runs = 0
        self._lock = threading.Lock()  # submit's key check and enqueue, cancel's status change
        self._robot_busy = threading.Lock()  # held while a task runs, or while the empty table is pictured
        self._recover()
        self._worker = threading.Thread(target=self._work, name="orchestrator-tasks", daemon=True)
        self._worker.start()

    # ------------------------------------------------------------------------------------------- the API
    def submit(self, prompt: str, max_attempts_per_grasp: int = 0, max_grasps: int = 0,
               idempotency_key: str = "") -> Task:
        if not isinstance(prompt, str) or not prompt.strip():
            raise InvalidArgument("prompt: empty; say what to grasp, e.g. 'grasp all bottles'")
        prompt = prompt.strip()
        if len(prompt) > MAX_PROMPT_CHARS:
            raise InvalidArgument(f"prompt: {len(prompt)} characters, over the limit of {MAX_PROMPT_CHARS}")
        for name, value, top in (("max_attempts_per_grasp", max_attempts_per_grasp, MAX_ATTEMPTS_PER_GRASP),
                                 ("max_grasps", max_grasps, MAX_GRASPS)):
            if not 0 <= value <= top:
                raise InvalidArgument(f"{name} {value}: expected 1..{top} (0: the server default)")
        if len(idempotency_key) > MAX_KEY_CHARS:
            raise InvalidArgument(f"idempotency_key: {len(idempotency_key)} characters, over {MAX_KEY_CHARS}")
        with self._lock:
            if idempotency_key and (first := self.store.by_idempotency_key(idempotency_key)) is not None:
                if first.prompt != prompt:
                    raise InvalidArgument(f"idempotency_key {idempotency_key!r} was used for task {first.task_id} "
                                          f"with another prompt ({first.prompt!r})")
                return first
            if self._queue.full():
                raise ResourceExhausted(f"{self._queue.maxsize} tasks are queued already; retry when some ended")
            now = time.time()
            task = Task(uuid.uuid4().hex[:16], prompt, TaskStatus.PENDING, now, now,
                        max_attempts_per_grasp=max_attempts_per_grasp or self.default_attempts,
                        max_grasps=max_grasps or self.default_grasps, idempotency_key=idempotency_key)
            self.store.save(task)
            self._event(task, "status", f"queued: {prompt!r}", status=TaskStatus.PENDING)
            self._queue.put_nowait(task.task_id)
        return task

    def get(self, task_id: str) -> Task:
        return self.store.get(task_id)

    def list(self, limit: int = 50, status: TaskStatus | None = None) -> list[Task]:
        if not 0 <= limit <= LIST_LIMIT:
            raise InvalidArgument(f"limit {limit}: expected 1..{LIST_LIMIT} (0: 50)")
        return self.store.list(limit or 50, status)

    def cancel(self, task_id: str) -> Task:
        with self._lock:
            task = self.store.get(task_id)
            if task.status == TaskStatus.PENDING:
                self._finish(task, TaskStatus.CANCELLED, "cancelled before it started")
            elif task.status == TaskStatus.RUNNING:
                self._cancel.add(task_id)  # the loop stops at its next control step
            return task

    def events(self, task_id: str, after_sequence: int = 0, poll_s: float = 1.0) -> Iterator[TaskEvent]:
        """The task's events after `after_sequence`, then live ones, until the task has ended. Checks its
        arguments now (NotFound, InvalidArgument), not at the first `next`, so adapters answer before streaming."""
        if after_sequence < 0:
            raise InvalidArgument(f"after_sequence {after_sequence} must be ≥ 0")
        self.store.get(task_id)
        return self._follow(task_id, after_sequence, poll_s)

    def _follow(self, task_id: str, after_sequence: int, poll_s: float) -> Iterator[TaskEvent]:
        while True:
            batch = self.store.events(task_id, after_sequence, wait_s=poll_s)
            for event in batch:
                after_sequence = event.sequence
                yield event
            if not batch and self.store.get(task_id).status.ended:
                # Read once more: the final status event may have landed between the two reads.
                for event in self.store.events(task_id, after_sequence):
                    yield event
                return

    def capture_background(self) -> Background:
        """Workcell set-up: the table is cleared (the robot at home), so the head camera's view now is the
        planner's picture of the empty table. Refused while a task runs: its objects would be in the picture."""
        if not self._robot_busy.acquire(blocking=False):
            raise FailedPrecondition("a task is running: the table is not empty; capture the background between "
                                     "tasks, with the table cleared")
        try:
            head = self.services.robot.observe(include_images=True).head
            return self.services.planner.set_background(head)
        finally:
            self._robot_busy.release()

    def close(self) -> None:
        with self._lock:
            self._cancel.update(t.task_id for t in self.store.list(LIST_LIMIT, TaskStatus.RUNNING))
        self._queue.put(_STOP)
        self._worker.join(timeout=30)
        self.store.close()

    # ------------------------------------------------------------------------------------------ running
    def _recover(self) -> None:
        """A shared store may hold tasks of an earlier process: queued ones run, interrupted ones fail loudly."""
        for task in reversed(self.store.list(LIST_LIMIT, TaskStatus.RUNNING)):
            self._finish(task, TaskStatus.FAILED, "interrupted: the orchestrator stopped while the task ran "
                                                  "(the robot may be holding an object)")
        for task in reversed(self.store.list(LIST_LIMIT, TaskStatus.PENDING)):
            self._queue.put_nowait(task.task_id)

    def _event(self, task: Task, kind: str, message: str, *, box: np.ndarray | None = None,
               mask: np.ndarray | None = None, status: TaskStatus | None = None, **payload: Any) -> None:
        self.store.append(TaskEvent(task.task_id, 0, time.time(), kind, message, _jsonable(payload),
                                    None if box is None else np.asarray(box, dtype=np.float64), mask, status))

    def _save(self, task: Task) -> None:
        task.updated = time.time()
        self.store.save(task)

    def _finish(self, task: Task, status: TaskStatus, error: str) -> None:
        task.status, task.error = status, error
        self._save(task)
        self._event(task, "status", f"{status.name.lower()}" + (f": {error}" if error else ""), status=status,
                    grasps_succeeded=task.grasps_succeeded, attempts=task.attempts)

    def _work(self) -> None:
        while (task_id := self._queue.get()) is not _STOP:
            task = self.store.get(task_id)
            if task.status != TaskStatus.PENDING:  # cancelled while queued
                continue
            task.status = TaskStatus.RUNNING
            self._save(task)
            self._event(task, "status", "running", status=TaskStatus.RUNNING)
            self._runs += 1
            loop = GraspLoop(self.services, self.loop_settings,
                             emit=lambda kind, message, t=task, **kw: self._event(t, kind, message, **kw),
                             cancelled=lambda t=task_id: t in self._cancel, save=lambda t=task: self._save(t),
                             run_index=self._runs)
            try:
                with self._robot_busy:
                    status, error = loop.run(task)
            except Cancelled:
                status, error = TaskStatus.CANCELLED, "cancelled while running"
            except DexgraspError as exc:
                status, error = TaskStatus.FAILED, f"{type(exc).__name__}: {exc}"
            except Exception as exc:  # a bug must not kill the worker: the task says what happened
                log.exception(f"task {task_id} failed")
                status, error = TaskStatus.FAILED, f"internal error: {exc!r}"
            with self._lock:
                self._cancel.discard(task_id)
                self._finish(task, status, error)
            log.info(f"task {task_id} {status.name.lower()}" + (f": {error}" if error else ""))
