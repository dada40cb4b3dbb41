"""The `openai` backend: the four prompts to any OpenAI-compatible chat-completions server through httpx.

Works with vLLM, the Qwen/DashScope compatible mode and Ollama's `/v1`: images go as base64 data URLs with
their MIME type; the length limit is sent as `max_tokens` (Ollama ignores `max_completion_tokens`). 429, 5xx,
timeouts and refused connections are retried with exponential backoff (a server's Retry-After is honoured,
capped); when the tries run out the error says so and carries the last answer. JSON-schema structured output
is asked for where the server takes it; a server that refuses `response_format` is remembered and asked in
plain text, and every answer goes through the tolerant readers of `answers.py` either way.
"""

from __future__ import annotations

import base64
import io
import threading
import time
from typing import Any

import httpx
import numpy as np
from PIL import Image as PILImage

from dexgrasp_client.planner import PlannerAnswerError

from .answers import parse_box_answer, parse_judgement, plain_sentence
from .backend import Answer
from .prompts import ImagePart, SubTask, TextPart, render

RETRY_STATUS = frozenset({429, 500, 502, 503, 504})
MAX_RETRY_AFTER_S = 10.0
RAW_EXCERPT = 2000  # characters of a bad answer kept in the error

SCHEMAS: dict[SubTask, dict] = {
    "ground": {"type": "object", "required": ["bbox_2d", "label", "description"], "properties": {
        "bbox_2d": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
        "label": {"type": "string"}, "description": {"type": "string"}}},
    "verify": {"type": "object", "required": ["reasoning", "success"],
               "properties": {"reasoning": {"type": "string"}, "success": {"type": "boolean"}}},
    "check_completion": {"type": "object", "required": ["reasoning", "done"],
                         "properties": {"reasoning": {"type": "string"}, "done": {"type": "boolean"}}},
}  # fmt: skip
_MIME = {"png": "image/png", "jpeg": "image/jpeg"}


def data_url(image: np.ndarray, fmt: str = "png") -> str:
    """An RGB image as a `data:<mime>;base64,...` URL."""
    if fmt not in _MIME:
        raise ValueError(f"image format {fmt!r}; valid: {sorted(_MIME)}")
    buf = io.BytesIO()
    PILImage.fromarray(image, "RGB").save(buf, "PNG" if fmt == "png" else "JPEG",
                                          **({"quality": 90} if fmt == "jpeg" else {}))
    return f"data:{_MIME[fmt]};base64,{base64.b64encode(buf.getvalue()).decode('ascii')}"


class OpenAIBackend:
    name = "openai"

    def __init__(self, base_url: str, model: str, *, api_key: str | None = None, coordinates: str = "qwen2.5-vl",
                 temperature: float = 0.0, max_tokens: int = 512, connect_timeout_s: float = 5.0,
                 read_timeout_s: float = 60.0, retries: int = 3, backoff_s: float = 0.5,
                 structured_output: str = "auto", image_format: str = "png",
                 transport: httpx.BaseTransport | None = None) -> None:
        self.model = model
        self.url = base_url.rstrip("/") + "/chat/completions"
        self.coordinates = coordinates
        self.temperature = temperature
        self.max_tokens = max_tokens
        self.retries = retries
        self.backoff_s = backoff_s
        self.image_format = image_format
        self._schema = {"auto": True, "json_schema": True, "none": False}[structured_output]
        self._schema_forced = structured_output == "json_schema"
        self._lock = threading.Lock()
        headers = {"authorization": f"Bearer {api_key}"} if api_key else {}
        self._http = httpx.Client(headers=headers, transport=transport, timeout=httpx.Timeout(
            read_timeout_s, connect=connect_timeout_s, write=read_timeout_s, pool=connect_timeout_s))

    # -------------------------------------------------------------------------------------------- requests
    def _messages(self, task: SubTask, images: dict[str, np.ndarray], **texts: str) -> list[dict]:
        content: list[dict[str, Any]] = []
        for part in render(task, **texts):
            if isinstance(part, TextPart):
                content.append({"type": "text", "text": part.text})
            elif isinstance(part, ImagePart):
                content.append({"type": "image_url", "image_url": {"url": data_url(images[part.name],
                                                                                   self.image_format)}})
        return [{"role": "user", "content": content}]

    def _body(self, task: SubTask, messages: list[dict], schema: bool) -> dict:
        body: dict[str, Any] = {"model": self.model, "messages": messages, "temperature": self.temperature,
                                "max_tokens": self.max_tokens}
        if schema and task in SCHEMAS:
            body["response_format"] = {"type": "json_schema", "json_schema": {
                "name": f"dexgrasp_{task}", "schema": SCHEMAS[task], "strict": True}}
        return body

    def _post(self, body: dict) -> httpx.Response:
        """One request with retries on 429/5xx/timeouts; the final response, whatever its status."""
        last_error = ""
        for attempt in range(self.retries + 1):
            wait = self.backoff_s * (2 ** attempt)
            try:
                response = self._http.post(self.url, json=body)
            except (httpx.TimeoutException, httpx.TransportError) as exc:
                last_error = f"{type(exc).__name__}: {exc}"
            else:
                if response.status_code not in RETRY_STATUS:
                    return response
                last_error = f"HTTP {response.status_code}: {response.text[:RAW_EXCERPT]}"
                retry_after = response.headers.get("retry-after", "")
                if retry_after.replace(".", "", 1).isdigit():
                    wait = min(float(retry_after), MAX_RETRY_AFTER_S)
            if attempt < self.retries:
                time.sleep(wait)
        raise PlannerAnswerError(f"VLM at {self.url} unavailable after {self.retries + 1} tries; last: {last_error}",
                                 last_error)

    def _complete(self, task: SubTask, images: dict[str, np.ndarray], **texts: str) -> str:
        messages = self._messages(task, images, **texts)
        with self._lock:
            schema = self._schema
        response = self._post(self._body(task, messages, schema))
        if schema and not self._schema_forced and task in SCHEMAS and response.status_code in (400, 422) \
                and "response_format" in response.text:
            with self._lock:  # this server has no structured output: remember, and ask in plain text
                self._schema = False
            response = self._post(self._body(task, messages, False))
        if response.status_code != 200:
            raise PlannerAnswerError(f"VLM at {self.url} answered HTTP {response.status_code}: "
                                     f"{response.text[:RAW_EXCERPT]}", response.text[:RAW_EXCERPT])
        try:
            payload = response.json()
        except ValueError:
            raise PlannerAnswerError(f"VLM at {self.url} answered non-JSON", response.text[:RAW_EXCERPT]) from None
        choices = payload.get("choices") if isinstance(payload, dict) else None
        if not choices:
            raise PlannerAnswerError(f"VLM at {self.url} answered no choices", response.text[:RAW_EXCERPT])
        message = choices[0].get("message") or {}
        text = message.get("content")
        if isinstance(text, list):  # some servers return content parts
            text = "".join(p.get("text", "") for p in text if isinstance(p, dict))
        if not isinstance(text, str) or not text.strip():
            raise PlannerAnswerError(f"VLM at {self.url} answered an empty message", response.text[:RAW_EXCERPT])
        return text

    # ------------------------------------------------------------------------------------------- sub-tasks
    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        text = self._complete("propose", {"initial_head_image": initial_head, "current_head_image": current_head},
                              user_prompt=prompt)
        return Answer(plain_sentence(text), text)

    def ground(self, instruction: str, head: np.ndarray) -> Answer:
        text = self._complete("ground", {"current_head_image": head}, grasping_instruction=instruction)
        h, w = head.shape[:2]
        return Answer(parse_box_answer(text, self.coordinates, w, h), text)

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Answer:
        text = self._complete("verify", {"current_head_image": head, "current_wrist_image": wrist},
                              grasping_instruction=instruction)
        return Answer(parse_judgement(text, "success"), text)

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        text = self._complete("check_completion", {"initial_head_image": initial_head,
                                                   "current_head_image": current_head}, user_prompt=prompt)
        return Answer(parse_judgement(text, "done"), text)

    def set_background(self, head: np.ndarray | None) -> bool:
        return False  # the paper's prompts show the VLM each scene alone

    def close(self) -> None:
        self._http.close()
