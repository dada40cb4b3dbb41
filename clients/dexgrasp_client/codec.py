"""numpy ⇄ protobuf for tensors, images, masks, boxes and timestamps, validating everything that arrives.

Every decoder checks what a peer could get wrong — unknown dtype, a shape that does not match the byte
length, negative or huge dimensions, NaN/Inf where not allowed, an image that is not an image — and raises
`InvalidArgument` naming the field, so a service answers INVALID_ARGUMENT instead of crashing or reshaping
silently. Images are RGB uint8 H×W×3 at every boundary; masks are bool H×W and travel losslessly.
"""

from __future__ import annotations

import io
import math
import time

import numpy as np
from google.protobuf.timestamp_pb2 import Timestamp
from PIL import Image as PILImage

from .errors import InvalidArgument
from .v1 import common_pb2 as pb

MAX_DIM = 1 << 24  # a single axis longer than this is a corrupt header, not data
MAX_ELEMENTS = 1 << 28  # 256 Mi elements: above any message size we accept
MAX_IMAGE_SIDE = 8192

_DTYPES: dict[int, np.dtype] = {
    pb.DTYPE_UINT8: np.dtype("<u1"),
    pb.DTYPE_INT32: np.dtype("<i4"),
    pb.DTYPE_INT64: np.dtype("<i8"),
    pb.DTYPE_FLOAT16: np.dtype("<f2"),
    pb.DTYPE_FLOAT32: np.dtype("<f4"),
    pb.DTYPE_FLOAT64: np.dtype("<f8"),
    pb.DTYPE_BOOL: np.dtype("?"),
}
_BFLOAT16 = pb.DTYPE_BFLOAT16  # numpy has no bfloat16: it travels as raw uint16 bit patterns


def _dtype_enum(arr: np.ndarray) -> int:
    for enum, dt in _DTYPES.items():
        if arr.dtype.newbyteorder("<") == dt or arr.dtype == dt:
            return enum
    raise InvalidArgument(f"tensor dtype {arr.dtype} is not supported; use one of "
                          f"{sorted(str(d) for d in _DTYPES.values())} (or bfloat16 via encode_bfloat16)")


def encode_tensor(arr: np.ndarray) -> pb.Tensor:
    arr = np.asarray(arr)
    if arr.dtype == object:
        raise InvalidArgument("object arrays cannot be sent: they would need pickle")
    enum = _dtype_enum(arr)
    data = np.ascontiguousarray(arr, dtype=_DTYPES[enum]).tobytes()
    return pb.Tensor(dtype=enum, shape=list(arr.shape), data=data)


def encode_bfloat16(bits: np.ndarray) -> pb.Tensor:
    """A bfloat16 tensor from its uint16 bit patterns (e.g. `torch_tensor.view(torch.uint16).numpy()`)."""
    bits = np.ascontiguousarray(bits, dtype="<u2")
    return pb.Tensor(dtype=_BFLOAT16, shape=list(bits.shape), data=bits.tobytes())


def _check_shape(shape: list[int], what: str) -> tuple[int, ...]:
    if any(d < 0 for d in shape):
        raise InvalidArgument(f"{what}: negative dimension in shape {list(shape)}")
    if any(d > MAX_DIM for d in shape):
        raise InvalidArgument(f"{what}: dimension over {MAX_DIM} in shape {list(shape)}")
    count = math.prod(shape)
    if count > MAX_ELEMENTS:
        raise InvalidArgument(f"{what}: {count} elements in shape {list(shape)} exceed the limit of {MAX_ELEMENTS}")
    return tuple(int(d) for d in shape)


def decode_tensor(msg: pb.Tensor, what: str = "tensor", *, allow_nonfinite: bool = False,
                  expect_shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """The array a Tensor message holds; bfloat16 comes back as uint16 bit patterns.

    `expect_shape` checks rank and the given (non-None) dimensions.
    """
    if msg.dtype == _BFLOAT16:
        dtype = np.dtype("<u2")
    elif msg.dtype in _DTYPES:
        dtype = _DTYPES[msg.dtype]
    else:
        raise InvalidArgument(f"{what}: unknown dtype enum {msg.dtype}; expected one of "
                              f"{sorted(pb.DType.Name(k) for k in (*_DTYPES, _BFLOAT16))}")
    shape = _check_shape(list(msg.shape), what)
    expected = math.prod(shape) * dtype.itemsize
    if len(msg.data) != expected:
        raise InvalidArgument(f"{what}: shape {list(shape)} of {pb.DType.Name(msg.dtype)} needs {expected} bytes, "
                              f"got {len(msg.data)}")
    if expect_shape is not None:
        if len(shape) != len(expect_shape) or any(e is not None and e != s for e, s in zip(expect_shape, shape)):
            want = ["*" if e is None else e for e in expect_shape]
            raise InvalidArgument(f"{what}: expected shape {want}, got {list(shape)}")
    arr = np.frombuffer(msg.data, dtype=dtype).reshape(shape)
    if not allow_nonfinite and dtype.kind == "f" and not np.isfinite(arr).all():
        raise InvalidArgument(f"{what}: contains NaN or Inf")
    return arr


def decode_vector(values, what: str, length: int | None = None) -> np.ndarray:
    """A finite float64 vector from a repeated double field."""
    arr = np.asarray(list(values), dtype=np.float64)
    if length is not None and arr.shape != (length,):
        raise InvalidArgument(f"{what}: expected {length} values, got {arr.size}")
    if not np.isfinite(arr).all():
        raise InvalidArgument(f"{what}: contains NaN or Inf")
    return arr


# --- time ------------------------------------------------------------------------------------------------

def to_timestamp(t: float | None) -> Timestamp:
    ts = Timestamp()
    sec = time.time() if t is None else float(t)
    ts.FromNanoseconds(int(round(sec * 1e9)))
    return ts


def from_timestamp(ts: Timestamp) -> float:
    return ts.ToNanoseconds() / 1e9


# --- images ----------------------------------------------------------------------------------------------

def check_rgb(image: np.ndarray, what: str = "image") -> np.ndarray:
    """Validates an RGB uint8 H×W×3 array (the only image layout that crosses a boundary)."""
    if not isinstance(image, np.ndarray):
        raise InvalidArgument(f"{what}: expected a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise InvalidArgument(f"{what}: expected dtype uint8, got {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise InvalidArgument(f"{what}: expected shape H×W×3 (RGB), got {image.shape}")
    if not (0 < image.shape[0] <= MAX_IMAGE_SIDE and 0 < image.shape[1] <= MAX_IMAGE_SIDE):
        raise InvalidArgument(f"{what}: size {image.shape[1]}×{image.shape[0]} outside 1..{MAX_IMAGE_SIDE}")
    return image


def encode_image(image: np.ndarray, camera_id: str = "", capture_time: float | None = None,
                 encoding: int = pb.IMAGE_ENCODING_RGB8, jpeg_quality: int = 90) -> pb.Image:
    image = check_rgb(image)
    h, w = image.shape[:2]
    if encoding in (pb.IMAGE_ENCODING_RGB8, pb.IMAGE_ENCODING_UNSPECIFIED):
        encoding, data = pb.IMAGE_ENCODING_RGB8, np.ascontiguousarray(image).tobytes()
    elif encoding in (pb.IMAGE_ENCODING_JPEG, pb.IMAGE_ENCODING_PNG):
        buf = io.BytesIO()
        fmt = "JPEG" if encoding == pb.IMAGE_ENCODING_JPEG else "PNG"
        PILImage.fromarray(image, "RGB").save(buf, fmt, **({"quality": jpeg_quality} if fmt == "JPEG" else {}))
        data = buf.getvalue()
    else:
        raise InvalidArgument(f"unknown image encoding {encoding}")
    msg = pb.Image(encoding=encoding, width=w, height=h, data=data, camera_id=camera_id)
    if capture_time is not None:
        msg.capture_time.CopyFrom(to_timestamp(capture_time))
    return msg


def decode_image(msg: pb.Image, what: str = "image", *, expect_size: tuple[int, int] | None = None) -> np.ndarray:
    """RGB uint8 H×W×3 from an Image message; `expect_size` is (width, height)."""
    if msg.encoding == pb.IMAGE_ENCODING_UNSPECIFIED and not msg.data:
        raise InvalidArgument(f"{what}: missing")
    w, h = int(msg.width), int(msg.height)
    if not (0 < w <= MAX_IMAGE_SIDE and 0 < h <= MAX_IMAGE_SIDE):
        raise InvalidArgument(f"{what}: declared size {w}×{h} outside 1..{MAX_IMAGE_SIDE}")
    if msg.encoding == pb.IMAGE_ENCODING_RGB8:
        if len(msg.data) != w * h * 3:
            raise InvalidArgument(f"{what}: RGB8 {w}×{h} needs {w * h * 3} bytes, got {len(msg.data)}")
        image = np.frombuffer(msg.data, dtype=np.uint8).reshape(h, w, 3)
    elif msg.encoding in (pb.IMAGE_ENCODING_JPEG, pb.IMAGE_ENCODING_PNG):
        image = _decode_compressed(msg.data, what)
        if image.shape[:2] != (h, w):
            raise InvalidArgument(f"{what}: header says {w}×{h} but the file is {image.shape[1]}×{image.shape[0]}")
    else:
        raise InvalidArgument(f"{what}: unknown encoding {msg.encoding}; use RGB8, JPEG or PNG")
    if expect_size is not None and (w, h) != tuple(expect_size):
        raise InvalidArgument(f"{what}: expected {expect_size[0]}×{expect_size[1]}, got {w}×{h}")
    return image


def _decode_compressed(data: bytes, what: str) -> np.ndarray:
    try:
        with PILImage.open(io.BytesIO(data)) as img:
            if img.width * img.height > MAX_IMAGE_SIDE * MAX_IMAGE_SIDE:
                raise InvalidArgument(f"{what}: {img.width}×{img.height} is too large")
            return np.asarray(img.convert("RGB"))
    except InvalidArgument:
        raise
    except Exception as exc:  # PIL raises many types for corrupt input; all mean "not an image"
        raise InvalidArgument(f"{what}: not a readable JPEG/PNG image ({exc})") from None


def decode_image_file(data: bytes, what: str = "image") -> np.ndarray:
    """RGB uint8 from the bytes of a JPEG/PNG file (HTTP uploads)."""
    return _decode_compressed(data, what)


# --- masks -----------------------------------------------------------------------------------------------

def check_mask(mask: np.ndarray, what: str = "mask") -> np.ndarray:
    if not isinstance(mask, np.ndarray) or mask.ndim != 2:
        raise InvalidArgument(f"{what}: expected a 2-D H×W array, got "
                              f"{getattr(mask, 'shape', type(mask).__name__)}")
    if mask.dtype != bool:
        if mask.dtype.kind not in "uib":
            raise InvalidArgument(f"{what}: expected a bool or integer array, got {mask.dtype}")
        mask = mask != 0
    return mask


def mask_to_rle(mask: np.ndarray) -> np.ndarray:
    """Run lengths (uint32) of a bool mask, row-major, starting with a run of False."""
    flat = check_mask(mask).ravel()
    change = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    bounds = np.concatenate(([0], change, [flat.size]))
    runs = np.diff(bounds)
    if flat.size and flat[0]:
        runs = np.concatenate(([0], runs))
    return runs.astype("<u4")


def rle_to_mask(runs: np.ndarray, width: int, height: int, what: str = "mask") -> np.ndarray:
    if int(runs.sum(dtype=np.int64)) != width * height:
        raise InvalidArgument(f"{what}: RLE runs cover {int(runs.sum(dtype=np.int64))} pixels, "
                              f"expected {width}×{height}={width * height}")
    values = np.zeros(runs.size, dtype=bool)
    values[1::2] = True
    return np.repeat(values, runs).reshape(height, width)


def encode_mask(mask: np.ndarray, encoding: int = pb.MASK_ENCODING_PNG) -> pb.Mask:
    mask = check_mask(mask)
    h, w = mask.shape
    if encoding in (pb.MASK_ENCODING_PNG, pb.MASK_ENCODING_UNSPECIFIED):
        buf = io.BytesIO()
        PILImage.fromarray(mask.astype(np.uint8) * 255, "L").save(buf, "PNG", compress_level=1)
        return pb.Mask(encoding=pb.MASK_ENCODING_PNG, width=w, height=h, data=buf.getvalue())
    if encoding == pb.MASK_ENCODING_RLE:
        return pb.Mask(encoding=encoding, width=w, height=h, data=mask_to_rle(mask).tobytes())
    raise InvalidArgument(f"unknown mask encoding {encoding}; use PNG or RLE")


def decode_mask(msg: pb.Mask, what: str = "mask", *, expect_size: tuple[int, int] | None = None) -> np.ndarray:
    """bool H×W from a Mask message; `expect_size` is (width, height)."""
    w, h = int(msg.width), int(msg.height)
    if not (0 < w <= MAX_IMAGE_SIDE and 0 < h <= MAX_IMAGE_SIDE):
        raise InvalidArgument(f"{what}: declared size {w}×{h} outside 1..{MAX_IMAGE_SIDE}")
    if msg.encoding == pb.MASK_ENCODING_PNG:
        try:
            with PILImage.open(io.BytesIO(msg.data)) as img:
                if img.format != "PNG":
                    raise InvalidArgument(f"{what}: expected a PNG, got {img.format}")
                arr = np.asarray(img.convert("L"))
        except InvalidArgument:
            raise
        except Exception as exc:
            raise InvalidArgument(f"{what}: not a readable PNG ({exc})") from None
        if arr.shape != (h, w):
            raise InvalidArgument(f"{what}: header says {w}×{h} but the PNG is {arr.shape[1]}×{arr.shape[0]}")
        mask = arr != 0
    elif msg.encoding == pb.MASK_ENCODING_RLE:
        if len(msg.data) % 4:
            raise InvalidArgument(f"{what}: RLE byte length {len(msg.data)} is not a multiple of 4")
        mask = rle_to_mask(np.frombuffer(msg.data, dtype="<u4"), w, h, what)
    else:
        raise InvalidArgument(f"{what}: unknown or missing encoding {msg.encoding}; use PNG or RLE")
    if expect_size is not None and (w, h) != tuple(expect_size):
        raise InvalidArgument(f"{what}: expected {expect_size[0]}×{expect_size[1]}, got {w}×{h}")
    return mask


# --- boxes -----------------------------------------------------------------------------------------------

def encode_box(box) -> pb.Box:
    x1, y1, x2, y2 = (float(v) for v in box)
    return pb.Box(x1=x1, y1=y1, x2=x2, y2=y2)


def decode_box(msg: pb.Box, what: str = "box", *, image_size: tuple[int, int] | None = None) -> np.ndarray:
    """XYXY float array; with `image_size` (width, height) the box must overlap the image."""
    box = np.array([msg.x1, msg.y1, msg.x2, msg.y2], dtype=np.float64)
    if not np.isfinite(box).all():
        raise InvalidArgument(f"{what}: contains NaN or Inf")
    if not (box[2] > box[0] and box[3] > box[1]):
        raise InvalidArgument(f"{what}: ({box[0]:g}, {box[1]:g}, {box[2]:g}, {box[3]:g}) has zero or negative "
                              "area; expected x1 < x2 and y1 < y2")
    if image_size is not None:
        w, h = image_size
        if box[2] <= 0 or box[3] <= 0 or box[0] >= w or box[1] >= h:
            raise InvalidArgument(f"{what}: ({box[0]:g}, {box[1]:g}, {box[2]:g}, {box[3]:g}) lies outside the "
                                  f"{w}×{h} image")
    return box
