"""The image reader: formats, bit depths, channels, truncated / empty / absurd files."""

from __future__ import annotations

import re
import struct
import warnings

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import InputError, PtzcalWarning
from ptzcal.io import images
from ptzcal.io.images import image_size_from_header, read_image

HEADER_FORMATS = (".png", ".jpg", ".bmp", ".tif", ".webp", ".pgm", ".ppm")


@pytest.fixture
def photo(rng):
    return (rng.random((60, 80, 3)) * 255).astype(np.uint8)


def test_sixteen_bit_is_scaled_by_its_range(tmp_path):
    deep = (np.arange(60 * 80, dtype=np.uint16).reshape(60, 80) % 4096)  # 12-bit data in a 16-bit file
    p = tmp_path / "deep.png"
    cv2.imwrite(str(p), deep)
    gray = read_image(p)
    assert gray.dtype == np.uint8 and gray.shape == (60, 80)
    assert gray.min() == 0 and gray.max() == 255  # stretched, not divided by 256 (which would give 0..15)
    np.testing.assert_allclose(gray, np.rint(deep / 4095 * 255), atol=0.5)


def test_float_image_with_nan_is_scaled_and_finite(tmp_path):
    f = np.linspace(-1, 3, 60 * 80, dtype=np.float32).reshape(60, 80)
    f[5, 5] = np.nan
    p = tmp_path / "f.pfm"
    assert cv2.imwrite(str(p), f)
    gray = read_image(p)
    assert gray.dtype == np.uint8 and gray.shape == (60, 80) and gray.max() == 255


def test_alpha_gray_and_colour_conversions(tmp_path, photo):
    bgra = cv2.cvtColor(photo, cv2.COLOR_BGR2BGRA)
    bgra[..., 3] = 7
    cv2.imwrite(str(tmp_path / "a.png"), bgra)
    cv2.imwrite(str(tmp_path / "c.png"), photo)
    cv2.imwrite(str(tmp_path / "g.png"), photo[..., 1])
    np.testing.assert_array_equal(read_image(tmp_path / "a.png", gray=False), photo)  # alpha dropped
    opencv_gray = cv2.imread(str(tmp_path / "c.png"), cv2.IMREAD_GRAYSCALE)  # OpenCV's own conversion
    np.testing.assert_array_equal(read_image(tmp_path / "a.png"), opencv_gray)
    np.testing.assert_array_equal(read_image(tmp_path / "c.png"), opencv_gray)
    assert np.abs(opencv_gray.astype(int) - cv2.cvtColor(photo, cv2.COLOR_BGR2GRAY)).max() <= 1
    g = read_image(tmp_path / "g.png", gray=False)
    assert g.shape == (60, 80, 3) and np.array_equal(g[..., 0], photo[..., 1])


@given(w=st.integers(1, 700), h=st.integers(1, 700), ext=st.sampled_from(HEADER_FORMATS))
@settings(deadline=None)
def test_header_size_matches_the_decoded_size(tmp_path_factory, w, h, ext):
    p = tmp_path_factory.mktemp("hdr") / f"x{ext}"
    img = np.full((h, w, 3), 128, np.uint8)
    assert cv2.imwrite(str(p), img[..., 0] if ext == ".pgm" else img)
    with open(p, "rb") as fh:
        assert image_size_from_header(fh.read(1 << 16), fh) == (w, h)


@given(head=st.binary(max_size=300))
def test_header_reader_never_raises_on_random_bytes(head):
    size = image_size_from_header(head)
    assert size is None or (len(size) == 2 and all(isinstance(v, int) for v in size))


@pytest.mark.parametrize("ext", [".png", ".jpg", ".tif", ".pgm", ".ras"])
def test_more_pixels_than_the_limit_is_refused(tmp_path, monkeypatch, ext):
    p = tmp_path / f"big{ext}"
    cv2.imwrite(str(p), np.zeros((120, 100), np.uint8))
    monkeypatch.setenv("PTZCAL_MAX_IMAGE_PIXELS", "10000")
    with pytest.raises(InputError, match=r"big\.\w+: image is 100 x 120 = 12,000 pixels, above the limit of "
                                         r"10,000 pixels \(set PTZCAL_MAX_IMAGE_PIXELS"):
        read_image(p)
    monkeypatch.setenv("PTZCAL_MAX_IMAGE_PIXELS", "12000")
    assert read_image(p).shape == (120, 100)


def test_an_absurd_header_is_refused_before_decoding(tmp_path):
    # a PNG header claiming 100000 x 100000 pixels and no data: refused by its header, never decoded
    ihdr = struct.pack(">I4sIIBBBBB", 13, b"IHDR", 100_000, 100_000, 8, 0, 0, 0, 0)
    p = tmp_path / "huge.png"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + ihdr + b"\0" * 4)
    with pytest.raises(InputError, match=r"100000 x 100000 = 10,000,000,000 pixels, above the limit of 100,000,000"):
        read_image(p)


def test_bad_limit_setting(tmp_path, monkeypatch, photo):
    cv2.imwrite(str(tmp_path / "a.png"), photo)
    monkeypatch.setenv("PTZCAL_MAX_IMAGE_PIXELS", "lots")
    with pytest.raises(InputError, match="PTZCAL_MAX_IMAGE_PIXELS must be a positive integer, got 'lots'"):
        read_image(tmp_path / "a.png")


@pytest.mark.parametrize("case", ["empty", "text", "truncated_png", "truncated_jpg", "folder", "missing"])
def test_unreadable_files_name_the_file(tmp_path, photo, case, capfd):
    p = tmp_path / ("x.jpg" if case == "truncated_jpg" else "x.png")
    if case == "empty":
        p.write_bytes(b"")
    elif case == "text":
        p.write_text("not an image\n")
    elif case.startswith("truncated"):
        cv2.imwrite(str(p), photo)
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif case == "folder":
        p.mkdir()
    want = {"empty": "the file is empty", "folder": "is a folder", "missing": "image file not found"}
    with pytest.raises(InputError, match=want.get(case, "cannot read as an image")) as err:
        read_image(p)
    assert str(err.value).startswith(str(p))
    assert capfd.readouterr().err == ""  # libpng / OpenCV messages do not leak to stderr


@given(data=st.binary(min_size=1, max_size=2000), prefix=st.sampled_from(
    [b"", b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"BM", b"II*\x00", b"MM\x00*", b"RIFF\0\0\0\0WEBP", b"P5\n", b"P6 "]))
@settings(deadline=None)
def test_random_bytes_are_an_input_error_or_an_8bit_image(tmp_path_factory, data, prefix):
    p = tmp_path_factory.mktemp("rnd") / "r.img"
    p.write_bytes(prefix + data)
    try:
        img = read_image(p)
    except InputError as exc:
        assert str(p) in str(exc)
    else:
        assert img.dtype == np.uint8 and img.ndim == 2 and img.size > 0


def test_the_default_limit_is_documented():
    assert images.MAX_IMAGE_PIXELS == 100_000_000
    assert "PTZCAL_MAX_IMAGE_PIXELS" in images.__doc__ and "100 megapixels" in images.__doc__


# ----- EXIF orientation (issue 12): the pixels as stored, and a warning naming the file and the flag


def exif_block(orientation: int, big_endian: bool = True) -> bytes:
    """A TIFF-structured EXIF block whose first directory holds one entry: Orientation (274) = ``orientation``."""
    end = ">" if big_endian else "<"
    return ((b"MM\x00*" if big_endian else b"II*\x00") + struct.pack(end + "I", 8) + struct.pack(end + "H", 1)
            + struct.pack(end + "HHIHH", 274, 3, 1, orientation, 0) + struct.pack(end + "I", 0))


def with_exif(encoded: bytes, ext: str, orientation: int) -> bytes:
    """``encoded`` (a JPEG, PNG or WebP file) with an EXIF block carrying ``orientation`` inserted."""
    import zlib

    block = exif_block(orientation, big_endian=orientation % 2 == 0)
    if ext == ".jpg":
        seg = b"Exif\x00\x00" + block
        return encoded[:2] + b"\xff\xe1" + struct.pack(">H", len(seg) + 2) + seg + encoded[2:]
    if ext == ".png":
        chunk = struct.pack(">I", len(block)) + b"eXIf" + block + struct.pack(">I", zlib.crc32(b"eXIf" + block))
        return encoded[:33] + chunk + encoded[33:]  # after IHDR
    assert ext == ".webp"
    chunk = b"EXIF" + struct.pack("<I", len(block)) + block + b"\0" * (len(block) & 1)
    body = encoded[12:] + chunk
    return b"RIFF" + struct.pack("<I", len(body) + 4) + b"WEBP" + body


@pytest.mark.parametrize("ext", [".jpg", ".png"])
@pytest.mark.parametrize("orientation", range(1, 9))
def test_exif_orientation_is_not_applied_and_is_reported(tmp_path, photo, ext, orientation):
    photo = photo[:40]  # 40 x 80: a rotation would swap the sides
    ok, buf = cv2.imencode(ext, photo)
    assert ok
    plain, flagged = tmp_path / f"plain{ext}", tmp_path / f"flagged{ext}"
    plain.write_bytes(buf.tobytes())
    flagged.write_bytes(with_exif(buf.tobytes(), ext, orientation))
    if orientation != 1:  # OpenCV itself rotates or mirrors such a file
        assert cv2.imread(str(flagged)).shape[:2] != photo.shape[:2] or not np.array_equal(
            cv2.imread(str(flagged)), cv2.imread(str(plain)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got_gray, got_bgr = read_image(flagged), read_image(flagged, gray=False)
    np.testing.assert_array_equal(got_gray, read_image(plain))
    np.testing.assert_array_equal(got_bgr, read_image(plain, gray=False))
    said = [str(w.message) for w in caught if issubclass(w.category, PtzcalWarning)]
    if orientation == 1:
        assert said == []
    else:
        assert said and all(re.match(rf"{re.escape(str(flagged))}: EXIF orientation {orientation} \(.*\) ignored", m)
                            for m in said), said


def test_webp_exif_orientation_is_read():
    ok, buf = cv2.imencode(".webp", np.full((8, 16, 3), 9, np.uint8))
    assert ok
    data = with_exif(buf.tobytes(), ".webp", 6)
    assert images.read_header(data[:1 << 16]) == images.ImageHeader((16, 8), 6)


def test_jpeg_frame_header_after_70_kb_of_app_segments_is_read(tmp_path, monkeypatch):
    """The size limit is applied from the header even when the frame header lies beyond the first 64 KiB."""
    ok, buf = cv2.imencode(".jpg", np.zeros((120, 100), np.uint8))
    assert ok
    app = b"".join(b"\xff\xe2" + struct.pack(">H", 35_000 + 2) + bytes([k]) * 35_000 for k in range(2))
    p = tmp_path / "big.jpg"
    p.write_bytes(buf.tobytes()[:2] + app + buf.tobytes()[2:])
    with open(p, "rb") as fh:
        assert image_size_from_header(fh.read(1 << 16), fh) == (100, 120)
    monkeypatch.setenv("PTZCAL_MAX_IMAGE_PIXELS", "10000")

    def no_decoding(*a, **k):
        raise AssertionError("the file was read for decoding")

    monkeypatch.setattr(images.np, "fromfile", no_decoding)
    with pytest.raises(InputError, match=r"big\.jpg: image is 100 x 120 = 12,000 pixels"):
        read_image(p)


@given(body=st.binary(max_size=400), orientation=st.integers(0, 70000))
def test_header_walk_never_raises(body, orientation):
    """A JPEG / PNG / WebP / TIFF start followed by anything: an ImageHeader, never an exception."""
    for start in (b"\xff\xd8", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"RIFF\0\0\0\0WEBP", b"MM\x00*"):
        data = start + body + exif_block(orientation % 65536)
        h = images.read_header(data)
        assert h.orientation is None or 1 <= h.orientation <= 8
