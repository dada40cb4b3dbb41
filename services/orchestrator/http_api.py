"""HTTP adapter of the orchestrator: tasks as JSON, a task's events as Server-Sent Events.

    curl -X POST http://127.0.0.1:8056/v1/tasks -H 'content-type: application/json' \\
         -d '{"prompt": "grasp all bottles"}'
    curl -N http://127.0.0.1:8056/v1/tasks/TASK_ID/events        # past events, then live ones, until it ends
    curl -X POST http://127.0.0.1:8056/v1/background             # set-up: the table cleared, no task running

Each SSE message has `id` (the event's sequence; a reconnecting client sends it back as Last-Event-ID and
misses nothing), `event` (its kind) and `data` (the event as JSON, masks as run lengths).
"""

from __future__ import annotations

import json
from typing import Any, Iterator

from fastapi import FastAPI, Header, Query
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, StreamingResponse
from pydantic import BaseModel, Field

from dexgrasp_client.orchestrator import TaskStatus
from dexgrasp_client.planner import Background

from .core import Orchestrator


class SubmitIn(BaseModel):
    prompt: str = Field(..., description="what to grasp, e.g. 'grasp all bottles'")
    max_attempts_per_grasp: int = Field(0, description="0: the server's default")
    max_grasps: int = Field(0, description="0: the server's default")
    idempotency_key: str = Field("", description="a resubmission with the same key returns the first task")


def _sse(events: Iterator) -> Iterator[str]:
    for event in events:
        yield f"id: {event.sequence}\nevent: {event.kind}\ndata: {json.dumps(event.to_json())}\n\n"


def add_routes(app: FastAPI, orchestrator: Orchestrator) -> None:
    @app.post("/v1/tasks", tags=["orchestrator"], status_code=202)
    async def submit(body: SubmitIn, idempotency_key: str = Header("", alias="Idempotency-Key")) -> dict[str, Any]:
        task = await run_in_threadpool(orchestrator.submit, body.prompt, body.max_attempts_per_grasp,
                                       body.max_grasps, body.idempotency_key or idempotency_key)
        return task.to_json()

    @app.get("/v1/tasks", tags=["orchestrator"])
    async def list_tasks(limit: int = Query(50), status: str = Query("", description="e.g. running")) -> JSONResponse:
        wanted = TaskStatus.parse(status) if status else None
        tasks = await run_in_threadpool(orchestrator.list, limit, wanted)
        return JSONResponse({"tasks": [t.to_json() for t in tasks]})

    @app.get("/v1/tasks/{task_id}", tags=["orchestrator"])
    async def get_task(task_id: str) -> dict[str, Any]:
        return (await run_in_threadpool(orchestrator.get, task_id)).to_json()

    @app.post("/v1/tasks/{task_id}/cancel", tags=["orchestrator"])
    async def cancel(task_id: str) -> dict[str, Any]:
        return (await run_in_threadpool(orchestrator.cancel, task_id)).to_json()

    @app.get("/v1/tasks/{task_id}/events", tags=["orchestrator"], response_class=StreamingResponse,
             responses={200: {"content": {"text/event-stream": {}}}})
    async def events(task_id: str, after: int = Query(0, description="only events after this sequence"),
                     last_event_id: str = Header("", alias="Last-Event-ID")) -> StreamingResponse:
        after = int(last_event_id) if last_event_id.isdigit() else after
        stream = await run_in_threadpool(orchestrator.events, task_id, after)  # 404 / 422 before streaming
        # A sync iterator: Starlette runs it in the thread pool, so the waiting never blocks the event loop.
        return StreamingResponse(_sse(stream), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache"})

    @app.post("/v1/background", tags=["orchestrator"], response_model=Background)
    async def capture_background() -> Background:
        """Workcell set-up, with the table cleared and no task running: the head camera's view now becomes the
        planner's picture of the empty table (409 while a task runs)."""
        return await run_in_threadpool(orchestrator.capture_background)
