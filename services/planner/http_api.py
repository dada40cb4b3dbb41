"""HTTP adapter of the planner: multipart forms (a prompt and image files) → `Planner` → JSON. Try it with

    curl -F prompt='clear the table' -F initial_head=@head.png -F current_head=@head.png localhost:8052/v1/propose
    curl -F instruction='grasp the red can' -F head=@head.png localhost:8052/v1/ground
    curl -X PUT -F head=@empty_table.png localhost:8052/v1/background    # workcell set-up; DELETE forgets it
"""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import FastAPI, File, Form, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

from dexgrasp_client import codec
from dexgrasp_client.planner import Background, Trace

from .core import Planner


class TraceModel(BaseModel):
    backend: str
    model: str
    latency_ms: float
    raw_text: str
    prompt_version: str


class ProposeOut(BaseModel):
    instruction: str
    trace: TraceModel


class GroundOut(BaseModel):
    box: list[float]  # XYXY pixels of the head image
    label: str
    description: str
    trace: TraceModel


class VerifyOut(BaseModel):
    success: bool
    reasoning: str
    trace: TraceModel


class CompletionOut(BaseModel):
    done: bool
    reasoning: str
    trace: TraceModel


def _trace(trace: Trace) -> TraceModel:
    return TraceModel(**trace.__dict__)


async def _read(upload: UploadFile, what: str):
    return codec.decode_image_file(await upload.read(), what)


Text = Annotated[str, Form()]
ImageFile = Annotated[UploadFile, File()]


def add_routes(app: FastAPI, planner: Planner) -> None:
    # The planner blocks (vision, a VLM round trip): run it in the thread pool, never on the event loop.
    @app.post("/v1/propose", tags=["planner"], response_model=ProposeOut)
    async def propose(prompt: Text, initial_head: ImageFile, current_head: ImageFile) -> ProposeOut:
        a, b = await asyncio.gather(_read(initial_head, "initial_head"), _read(current_head, "current_head"))
        out = await run_in_threadpool(planner.propose, prompt, a, b)
        return ProposeOut(instruction=out.instruction, trace=_trace(out.trace))

    @app.post("/v1/ground", tags=["planner"], response_model=GroundOut)
    async def ground(instruction: Text, head: ImageFile) -> GroundOut:
        out = await run_in_threadpool(planner.ground, instruction, await _read(head, "head"))
        return GroundOut(box=[float(v) for v in out.box], label=out.label, description=out.description,
                         trace=_trace(out.trace))

    @app.post("/v1/verify", tags=["planner"], response_model=VerifyOut)
    async def verify(instruction: Text, head: ImageFile, wrist: ImageFile) -> VerifyOut:
        h, w = await asyncio.gather(_read(head, "head"), _read(wrist, "wrist"))
        out = await run_in_threadpool(planner.verify, instruction, h, w)
        return VerifyOut(success=out.success, reasoning=out.reasoning, trace=_trace(out.trace))

    @app.post("/v1/check_completion", tags=["planner"], response_model=CompletionOut)
    async def check_completion(prompt: Text, initial_head: ImageFile, current_head: ImageFile) -> CompletionOut:
        a, b = await asyncio.gather(_read(initial_head, "initial_head"), _read(current_head, "current_head"))
        out = await run_in_threadpool(planner.check_completion, prompt, a, b)
        return CompletionOut(done=out.done, reasoning=out.reasoning, trace=_trace(out.trace))

    @app.put("/v1/background", tags=["planner"], response_model=Background)
    async def set_background(head: ImageFile) -> Background:
        """The head camera's view of the empty table, robot at home: the embedded planner tells objects from
        the table against it (a white lid on a white table). `used`: whether the backend compares with it."""
        return await run_in_threadpool(planner.set_background, await _read(head, "head"))

    @app.delete("/v1/background", tags=["planner"], response_model=Background)
    async def clear_background() -> Background:
        return await run_in_threadpool(planner.set_background, None)
