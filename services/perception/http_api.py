"""HTTP adapter of perception: post an image and a box, get the mask back as a PNG.

    curl -F image=@head.png -F box=120,80,200,190 http://127.0.0.1:8053/v1/segment -o mask.png

The reply's headers carry the score, backend and latency (X-Score, X-Backend, X-Latency-Ms).
"""

from __future__ import annotations

import io

import numpy as np
from fastapi import FastAPI, File, Form, UploadFile
from fastapi.responses import Response
from PIL import Image

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument

from .core import Perception


def _parse_box(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise InvalidArgument(f"box: expected 'x1,y1,x2,y2' in pixels, got {text!r}") from None
    if len(values) != 4:
        raise InvalidArgument(f"box: expected 4 comma-separated numbers x1,y1,x2,y2, got {len(values)}")
    return values


def mask_png(mask: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(mask.astype(np.uint8) * 255, "L").save(buf, "PNG")
    return buf.getvalue()


def add_routes(app: FastAPI, perception: Perception) -> None:
    @app.post("/v1/segment", tags=["perception"], response_class=Response,
              responses={200: {"content": {"image/png": {}}, "description": "the mask, 255 inside"}})
    async def segment(image: UploadFile = File(..., description="a PNG or JPEG file"),
                      box: str = Form(..., description="x1,y1,x2,y2 in pixels of the image")) -> Response:
        rgb = codec.decode_image_file(await image.read(), "image")
        result = perception.segment(rgb, _parse_box(box))
        return Response(mask_png(result.mask), media_type="image/png",
                        headers={"X-Score": f"{result.score:.4f}", "X-Backend": result.backend,
                                 "X-Latency-Ms": f"{result.latency_ms:.2f}"})
