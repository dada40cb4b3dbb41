"""A real HTTP server that speaks OpenAI chat completions, answering from a script, for the planner's tests.

Each request pops the next scripted reply: `("text", content)` answers 200 with that message content,
`(status, body)` answers that HTTP status, `("hang", seconds)` sleeps before answering, `("raw", bytes)` sends
a 200 body as is, `("empty_choices", None)` a 200 with no choices. Requests are recorded for inspection.
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class FakeVLM:
    def __init__(self) -> None:
        self.script: list[tuple] = []
        self.requests: list[dict] = []
        self.default: tuple = ("text", "True")
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output quiet
                pass

            def do_POST(self):
                length = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                owner.requests.append({"path": self.path, "body": body, "headers": dict(self.headers)})
                kind, value = owner.script.pop(0) if owner.script else owner.default
                if kind == "hang":
                    time.sleep(value)
                    kind, value = "text", "True"
                if kind == "text":
                    self._send(200, json.dumps({"id": "x", "object": "chat.completion", "model": body.get("model"),
                                                "choices": [{"index": 0, "finish_reason": "stop", "message": {
                                                    "role": "assistant", "content": value}}]}).encode())
                elif kind == "raw":
                    self._send(200, value)
                elif kind == "empty_choices":
                    self._send(200, json.dumps({"id": "x", "choices": []}).encode())
                else:
                    self._send(int(kind), json.dumps(value).encode() if not isinstance(value, bytes) else value)

            def _send(self, status: int, data: bytes) -> None:
                try:
                    self.send_response(status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):  # the client gave up (a timeout test)
                    pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def reply(self, *items: tuple) -> "FakeVLM":
        self.script = list(items)
        self.requests.clear()
        return self

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()
