"""numpy ⇄ protobuf codecs: round trips, and a clear InvalidArgument for every malformed input."""

import io

import numpy as np
import pytest
from PIL import Image

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.v1 import common_pb2 as pb

DTYPES = ["uint8", "int32", "int64", "float16", "float32", "float64", "bool"]
SHAPES = [(), (0,), (7,), (3, 4), (2, 3, 5), (1, 1369, 8)]


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("shape", SHAPES)
def test_tensor_round_trip(dtype, shape):
    rng = np.random.default_rng(0)
    arr = (rng.standard_normal(shape) * 10).astype(dtype)
    out = codec.decode_tensor(codec.encode_tensor(arr))
    assert out.dtype == arr.dtype and out.shape == arr.shape
    np.testing.assert_array_equal(out, arr)


def test_tensor_big_endian_and_non_contiguous_inputs_are_normalised():
    arr = np.arange(12, dtype=">f4").reshape(3, 4).T  # big-endian, Fortran-ordered view
    out = codec.decode_tensor(codec.encode_tensor(arr))
    np.testing.assert_array_equal(out, arr.astype("<f4"))


def test_bfloat16_bits_round_trip():
    bits = np.array([[0x3F80, 0x4000]], dtype=np.uint16)  # 1.0, 2.0
    msg = codec.encode_bfloat16(bits)
    assert msg.dtype == pb.DTYPE_BFLOAT16
    np.testing.assert_array_equal(codec.decode_tensor(msg), bits)


@pytest.mark.parametrize("msg, needle", [
    (pb.Tensor(dtype=99, shape=[1], data=b"\0"), "unknown dtype"),
    (pb.Tensor(dtype=pb.DTYPE_FLOAT32, shape=[2, 3], data=b"\0" * 20), "needs 24 bytes, got 20"),
    (pb.Tensor(dtype=pb.DTYPE_FLOAT32, shape=[-1, 3], data=b""), "negative dimension"),
    (pb.Tensor(dtype=pb.DTYPE_UINT8, shape=[1 << 40], data=b""), "dimension over"),
    (pb.Tensor(dtype=pb.DTYPE_UINT8, shape=[1 << 20, 1 << 20], data=b""), "exceed the limit"),
    (codec.encode_tensor(np.array([1.0, np.nan])), "NaN or Inf"),
    (codec.encode_tensor(np.array([np.inf], dtype=np.float32)), "NaN or Inf"),
])
def test_malformed_tensors_are_rejected_with_a_reason(msg, needle):
    with pytest.raises(InvalidArgument, match=needle):
        codec.decode_tensor(msg, "actions")


def test_expected_shape_is_enforced():
    msg = codec.encode_tensor(np.zeros((64, 12), np.float32))
    with pytest.raises(InvalidArgument, match=r"expected shape \['\*', 13\], got \[64, 12\]"):
        codec.decode_tensor(msg, "actions", expect_shape=(None, 13))


def test_object_arrays_are_refused():
    with pytest.raises(InvalidArgument, match="pickle"):
        codec.encode_tensor(np.array([{"a": 1}], dtype=object))


@pytest.mark.parametrize("encoding", [pb.IMAGE_ENCODING_RGB8, pb.IMAGE_ENCODING_PNG])
def test_lossless_image_round_trip(encoding):
    img = np.random.default_rng(1).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    msg = codec.encode_image(img, "head", 12.5, encoding)
    assert (msg.width, msg.height, msg.camera_id) == (64, 48, "head")
    assert codec.from_timestamp(msg.capture_time) == pytest.approx(12.5)
    np.testing.assert_array_equal(codec.decode_image(msg), img)


def test_jpeg_round_trip_is_close():
    img = np.full((32, 32, 3), (200, 40, 90), np.uint8)
    out = codec.decode_image(codec.encode_image(img, encoding=pb.IMAGE_ENCODING_JPEG))
    assert np.abs(out.astype(int) - img).max() < 10


@pytest.mark.parametrize("bad, needle", [
    (np.zeros((4, 4, 3), np.float32), "dtype uint8"),
    (np.zeros((4, 4), np.uint8), "H×W×3"),
    (np.zeros((4, 4, 4), np.uint8), "H×W×3"),
    ([[1, 2, 3]], "numpy array"),
])
def test_bad_images_are_rejected_on_encode(bad, needle):
    with pytest.raises(InvalidArgument, match=needle):
        codec.encode_image(bad)


@pytest.mark.parametrize("msg, needle", [
    (pb.Image(encoding=pb.IMAGE_ENCODING_RGB8, width=4, height=4, data=b"\0" * 47), "needs 48 bytes"),
    (pb.Image(encoding=pb.IMAGE_ENCODING_PNG, width=4, height=4, data=b"not a png"), "not a readable"),
    (pb.Image(encoding=pb.IMAGE_ENCODING_RGB8, width=0, height=4, data=b""), "outside"),
    (pb.Image(encoding=pb.IMAGE_ENCODING_RGB8, width=100000, height=4, data=b""), "outside"),
    (pb.Image(encoding=42, width=4, height=4, data=b"x"), "unknown encoding"),
    (pb.Image(), "missing"),
])
def test_bad_images_are_rejected_on_decode(msg, needle):
    with pytest.raises(InvalidArgument, match=needle):
        codec.decode_image(msg, "observation.head")


def test_image_header_must_match_file_and_expected_size():
    buf = io.BytesIO()
    Image.fromarray(np.zeros((10, 20, 3), np.uint8)).save(buf, "PNG")
    with pytest.raises(InvalidArgument, match="header says 30×10"):
        codec.decode_image(pb.Image(encoding=pb.IMAGE_ENCODING_PNG, width=30, height=10, data=buf.getvalue()))
    msg = codec.encode_image(np.zeros((10, 20, 3), np.uint8))
    with pytest.raises(InvalidArgument, match="expected 640×480, got 20×10"):
        codec.decode_image(msg, expect_size=(640, 480))


@pytest.mark.parametrize("encoding", [pb.MASK_ENCODING_PNG, pb.MASK_ENCODING_RLE])
@pytest.mark.parametrize("kind", ["random", "empty", "full", "starts_true"])
def test_mask_round_trip_is_exact(encoding, kind):
    rng = np.random.default_rng(2)
    mask = {"random": rng.random((30, 40)) > 0.5, "empty": np.zeros((30, 40), bool),
            "full": np.ones((30, 40), bool), "starts_true": np.eye(30, 40, dtype=bool)}[kind]
    out = codec.decode_mask(codec.encode_mask(mask, encoding))
    assert out.dtype == bool
    np.testing.assert_array_equal(out, mask)


def test_rle_is_compact_for_blobs():
    mask = np.zeros((480, 640), bool)
    mask[100:200, 300:380] = True
    msg = codec.encode_mask(mask, pb.MASK_ENCODING_RLE)
    assert len(msg.data) < 1000


@pytest.mark.parametrize("msg, needle", [
    (pb.Mask(encoding=pb.MASK_ENCODING_RLE, width=4, height=4, data=np.array([3, 3], "<u4").tobytes()),
     "cover 6 pixels"),
    (pb.Mask(encoding=pb.MASK_ENCODING_RLE, width=4, height=4, data=b"\0\0\0"), "multiple of 4"),
    (pb.Mask(encoding=pb.MASK_ENCODING_PNG, width=4, height=4, data=b"junk"), "not a readable PNG"),
    (pb.Mask(encoding=0, width=4, height=4, data=b""), "unknown or missing encoding"),
])
def test_bad_masks_are_rejected(msg, needle):
    with pytest.raises(InvalidArgument, match=needle):
        codec.decode_mask(msg)


def test_lossy_mask_files_are_refused():
    buf = io.BytesIO()
    Image.fromarray(np.zeros((4, 4), np.uint8), "L").save(buf, "JPEG")
    msg = pb.Mask(encoding=pb.MASK_ENCODING_PNG, width=4, height=4, data=buf.getvalue())
    with pytest.raises(InvalidArgument, match="expected a PNG, got JPEG"):
        codec.decode_mask(msg)


@pytest.mark.parametrize("box, needle", [
    ((10, 10, 10, 20), "zero or negative area"),
    ((30, 10, 20, 20), "zero or negative area"),
    ((float("nan"), 0, 1, 1), "NaN"),
    ((700, 10, 800, 20), "outside the 640×480 image"),
    ((-50, -50, -10, -10), "outside"),
])
def test_bad_boxes_are_rejected(box, needle):
    with pytest.raises(InvalidArgument, match=needle):
        codec.decode_box(codec.encode_box(box), image_size=(640, 480))


def test_box_round_trip():
    np.testing.assert_allclose(codec.decode_box(codec.encode_box((1.5, 2, 30, 40.25))), [1.5, 2, 30, 40.25])
