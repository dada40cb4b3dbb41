"""The controller service's core: validation, dynamic batching and chunk assembly over a `DiffusionPolicy`.

Why a worker thread and a queue: denoising a batch of B observations costs far less than B single ones on
any device (the DiT's matrix products get wider, the Python overhead of the DDIM steps is paid once), so
concurrent requests from several robots are collected for up to `max_wait_ms` or `max_batch` requests and
denoised together. Inference runs only on that worker — never on a gRPC or event-loop thread, which just wait
for their request's future — and the queue is bounded, so an overloaded controller answers
RESOURCE_EXHAUSTED instead of letting latency grow without limit.

Every request is validated before it is queued, so one robot's bad frame is refused with its own error and
never reaches a batch that other robots' requests share.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Protocol

import numpy as np

from dexgrasp_client.controller import CAMERAS, ControllerDescription, ControlRequest, ImageInput, seed_to_wire
from dexgrasp_client.errors import DexgraspError, InvalidArgument, ResourceExhausted, Unavailable
from dexgrasp_client.types import ActionChunk, Observation, Timing

from .policy import PolicyBatch

log = logging.getLogger("dexgrasp.controller")

_SHUTTING_DOWN = "controller is shutting down; retry on another replica"
_STOP = object()  # queue sentinel: the worker finishes the batch it holds and exits


class Policy(Protocol):
    """What the core needs of `services.controller.policy.DiffusionPolicy`."""

    def info(self): ...
    def validate(self, head: np.ndarray, wrist: np.ndarray, state: np.ndarray, mask: np.ndarray) -> None: ...
    def predict(self, batch) -> tuple[np.ndarray, dict[str, float]]: ...


@dataclass
class _Pending:
    head: np.ndarray
    wrist: np.ndarray
    state: np.ndarray
    mask: np.ndarray
    seed: int | None
    observation_id: str
    reference_time: float
    received: float  # perf_counter at the call, before validation
    enqueued: float
    future: Future


@dataclass(frozen=True)
class BatchingStats:
    requests: int  # chunks produced
    batches: int  # policy calls
    largest_batch: int
    rejected_full: int  # requests refused because the queue was full

    @property
    def mean_batch(self) -> float:
        return self.requests / self.batches if self.batches else 0.0


class ControllerCore:
    """`ControllerAPI` in-process: thread-safe; `close()` stops the worker and fails what is still queued."""

    def __init__(self, policy: Policy, *, max_batch: int = 8, max_wait_ms: float = 5.0, queue_size: int = 64,
                 execute_steps: int = 0, on_batch: Callable[[int, dict[str, float]], None] | None = None,
                 worker_init: Callable[[], None] | None = None) -> None:
        """`on_batch(size, stage timing ms)` observes each policy call; `worker_init` runs first on the inference
        thread (per-thread settings such as torch's intra-op thread count)."""
        if max_batch < 1:
            raise InvalidArgument(f"max_batch {max_batch} must be ≥ 1")
        if max_wait_ms < 0:
            raise InvalidArgument(f"max_wait_ms {max_wait_ms} must be ≥ 0")
        if queue_size < 1:
            raise InvalidArgument(f"queue_size {queue_size} must be ≥ 1")
        self._policy = policy
        self._info = policy.info()
        if not 0 <= execute_steps <= self._info.horizon:
            raise InvalidArgument(f"execute_steps {execute_steps} outside 0..{self._info.horizon} "
                                  "(0: the checkpoint's)")
        self._execute_steps = execute_steps or self._info.execute_steps
        self._max_batch = max_batch
        self._max_wait_s = max_wait_ms / 1e3
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._on_batch = on_batch
        self._worker_init = worker_init
        self._step_period_s = 1.0 / self._info.control_hz
        self._stats_lock = threading.Lock()
        self._stats = BatchingStats(0, 0, 0, 0)
        self._closed = threading.Event()
        self._worker = threading.Thread(target=self._serve, name="controller-inference", daemon=True)
        self._worker.start()

    # --- API ---------------------------------------------------------------------------------------------

    def describe(self) -> ControllerDescription:
        info = self._info
        images = [ImageInput(camera, *info.image_sizes[camera]) for camera in CAMERAS]
        return ControllerDescription(
            model_id=info.model_id, preset=info.preset, horizon=info.horizon, action_dim=info.action_dim,
            state_dim=info.state_dim, control_hz=info.control_hz, execute_steps=self._execute_steps,
            inference_steps=info.inference_steps, images=images, mask_width=info.mask_size[0],
            mask_height=info.mask_size[1], joint_names=list(info.joint_names), noise_scale=info.noise_scale)

    def predict(self, observation: Observation, mask: np.ndarray, seed: int | None = None) -> ActionChunk:
        received = time.perf_counter()
        pending = self._admit(observation, mask, seed, received)
        try:
            return self._wait(pending.future)
        except DexgraspError:
            raise
        except Exception as exc:  # the policy failed on a validated request: a server fault, not the caller's
            raise RuntimeError(f"controller inference failed: {type(exc).__name__}: {exc}") from exc

    def _wait(self, future: Future) -> ActionChunk:
        while True:
            try:
                return future.result(timeout=0.5)
            except TimeoutError:
                # A request that slipped in while close() drained the queue would otherwise wait forever.
                if self._closed.is_set() and not self._worker.is_alive() and not future.done():
                    raise Unavailable(_SHUTTING_DOWN) from None

    def control_session(self, requests: Iterable[ControlRequest]) -> Iterator[ActionChunk]:
        """One chunk per request, in order; the first invalid request ends the session with its error."""
        for request in requests:
            yield self.predict(request.observation, request.mask, request.seed)

    def stats(self) -> BatchingStats:
        with self._stats_lock:
            return self._stats

    def close(self) -> None:
        if self._closed.is_set():
            return
        self._closed.set()
        try:
            self._queue.put(_STOP, timeout=1.0)
        except queue.Full:
            pass  # the worker sees _closed when it next looks at the queue
        self._worker.join(timeout=30.0)
        self._fail_queued(Unavailable(_SHUTTING_DOWN))

    # --- admission ---------------------------------------------------------------------------------------

    def _admit(self, observation: Observation, mask: np.ndarray, seed: int | None, received: float) -> _Pending:
        if self._closed.is_set():
            raise Unavailable(_SHUTTING_DOWN)
        for camera in CAMERAS:
            if getattr(observation, camera) is None:
                raise InvalidArgument(f"observation.{camera}: missing image; the controller needs both "
                                      f"{' and '.join(CAMERAS)} frames")
        state = np.asarray(observation.state)
        if state.dtype.kind not in "fiu":
            raise InvalidArgument(f"observation.state: expected numbers, got dtype {state.dtype}")
        if not isinstance(mask, np.ndarray):
            raise InvalidArgument(f"mask: expected a bool H×W numpy array, got {type(mask).__name__}")
        self._policy.validate(observation.head, observation.wrist, state, mask)
        pending = _Pending(observation.head, observation.wrist, state, mask, seed_to_wire(seed) or None,
                           observation.observation_id, observation.capture_time, received,
                           time.perf_counter(), Future())
        try:
            self._queue.put_nowait(pending)
        except queue.Full:
            with self._stats_lock:
                s = self._stats
                self._stats = BatchingStats(s.requests, s.batches, s.largest_batch, s.rejected_full + 1)
            raise ResourceExhausted(f"controller queue is full ({self._queue.maxsize} requests waiting); retry "
                                    "later, add replicas, or raise DEXGRASP_CONTROLLER_QUEUE_SIZE") from None
        return pending

    # --- the inference worker ----------------------------------------------------------------------------

    def _serve(self) -> None:
        if self._worker_init is not None:
            self._worker_init()
        stopping = False
        free_since = time.perf_counter()
        while not stopping:
            first = self._queue.get()
            if first is _STOP or self._closed.is_set():
                if first is not _STOP:  # closing: what is still queued is failed by close(), not run
                    first.future.set_exception(Unavailable(_SHUTTING_DOWN))
                break
            batch = [first]
            # The wait runs from when the request arrived or the worker became free, whichever is later: under
            # load, the robots answered by the previous batch come back within moments and join this one
            # instead of forming a second cohort that alternates with it.
            deadline = max(first.enqueued, free_since) + self._max_wait_s
            while len(batch) < self._max_batch:
                try:
                    item = self._queue.get(timeout=max(0.0, deadline - time.perf_counter()))
                except queue.Empty:
                    break
                if item is _STOP:
                    stopping = True
                    break
                batch.append(item)
            self._run(batch)
            free_since = time.perf_counter()

    def _run(self, batch: list[_Pending]) -> None:
        try:
            self._infer(batch)
        except Exception as exc:  # noqa: BLE001 - the worker must survive anything a batch does
            if len(batch) == 1:
                if not isinstance(exc, DexgraspError):
                    log.error("controller inference failed", exc_info=exc)
                batch[0].future.set_exception(exc)
                return
            # Requests were validated one by one, so a batch failing is unexpected: run each alone, so that
            # only the request that causes it fails and the other robots still get their chunks.
            log.warning(f"batch of {len(batch)} failed ({type(exc).__name__}: {exc}); retrying one by one")
            for pending in batch:
                self._run([pending])

    def _infer(self, batch: list[_Pending]) -> None:
        started = time.perf_counter()
        policy_batch = PolicyBatch(
            head=np.stack([p.head for p in batch]), wrist=np.stack([p.wrist for p in batch]),
            state=np.stack([p.state for p in batch]), mask=np.stack([p.mask for p in batch]),
            seeds=[p.seed for p in batch])
        actions, timing = self._policy.predict(policy_batch)
        done = time.perf_counter()
        with self._stats_lock:
            s = self._stats
            self._stats = BatchingStats(s.requests + len(batch), s.batches + 1, max(s.largest_batch, len(batch)),
                                        s.rejected_full)
        if self._on_batch is not None:
            self._on_batch(len(batch), timing)
        for i, pending in enumerate(batch):
            chunk_timing = Timing(queue_ms=(started - pending.enqueued) * 1e3,
                                  preprocess_ms=timing.get("preprocess", 0.0),
                                  features_ms=timing.get("features", 0.0),
                                  inference_ms=timing.get("inference", 0.0),
                                  total_ms=(done - pending.received) * 1e3)
            pending.future.set_result(ActionChunk(
                actions=np.ascontiguousarray(actions[i], dtype=np.float32), step_period_s=self._step_period_s,
                observation_id=pending.observation_id, reference_time=pending.reference_time,
                timing=chunk_timing, model_id=self._info.model_id))

    def _fail_queued(self, error: Exception) -> None:
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not _STOP:
                item.future.set_exception(error)
