"""Reading images (OpenCV) and match files for ``ptzcal pan``.

Images: any format OpenCV decodes; 8-bit, 16-bit and float images, gray, colour or with alpha, are
returned as 8-bit gray (or BGR): 16-bit and float images are scaled by their own range (min..max of
the finite values) to 0..255, alpha is dropped. An image with more than :data:`MAX_IMAGE_PIXELS`
pixels (100 megapixels; the environment variable ``PTZCAL_MAX_IMAGE_PIXELS`` changes it) is refused with
its size: for PNG, JPEG, BMP, TIFF, WebP and PNM the size is read from the file's header before
anything is decoded (a JPEG's markers are walked to its frame header, however many EXIF, ICC or
thumbnail segments come first), so an absurd file never reaches memory; other formats are checked after
decoding (OpenCV's own limit, 2^30 pixels, applies first).

EXIF orientation (JPEG, PNG ``eXIf``, WebP, TIFF) is not applied: a PTZ camera's frame is what the sensor
saw, and rotating or mirroring it would change the geometry (a mirrored frame turns pan +5 deg into -5).
The pixels are read as stored and a warning names the file and the flag it ignored.

>>> import numpy as np, tempfile, os
>>> d = tempfile.mkdtemp(); p = os.path.join(d, "m.txt")
>>> _ = open(p, "w").write("u1 v1 u2 v2\\n" + "\\n".join("1 2 3 4" for _ in range(8)))
>>> pts1, pts2 = read_matches(p)
>>> pts1.shape, pts2[0].tolist()
((8, 2), [3.0, 4.0])
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import struct
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, PtzcalWarning
from .text import read_table, source_name

#: default largest image accepted, in pixels (width x height); PTZCAL_MAX_IMAGE_PIXELS overrides it
MAX_IMAGE_PIXELS = 100_000_000


def max_image_pixels() -> int:
    """The pixel-count limit in force: ``PTZCAL_MAX_IMAGE_PIXELS`` when set (a positive integer), else the default."""
    raw = os.environ.get("PTZCAL_MAX_IMAGE_PIXELS")
    if raw is None:
        return MAX_IMAGE_PIXELS
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value <= 0:
        raise InputError(f"environment variable PTZCAL_MAX_IMAGE_PIXELS must be a positive integer, got {raw!r}")
    return value


def read_image(path, gray: bool = True) -> np.ndarray:
    """Read an image file with OpenCV as 8-bit gray (H, W) by default, else 8-bit BGR (H, W, 3).

    16-bit and float images are scaled by their range to 0..255; alpha is dropped; a colour image is
    converted to gray with OpenCV's weights (and a gray one to BGR when ``gray`` is False).
    InputError naming the file when it is missing, a folder, empty, not an image OpenCV can decode, or
    larger than :func:`max_image_pixels`.

    >>> import cv2, tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "deep.png")
    >>> _ = cv2.imwrite(p, (np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000))
    >>> read_image(p).tolist()[0]
    [0, 23, 46, 70]
    """
    import cv2

    p = os.fspath(path)
    if not os.path.exists(p):
        raise InputError("image file not found", source=p)
    if os.path.isdir(p):
        raise InputError("is a folder, not an image file", source=p)
    from .atomic import register_input

    register_input(p)
    limit = max_image_pixels()
    try:
        with open(p, "rb") as fh:
            head = fh.read(_HEADER_BYTES)
            header = read_header(head, fh)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=p) from None
    if not head:
        raise InputError("cannot read as an image: the file is empty", source=p)
    if header.size is not None:
        _check_pixels(header.size, limit, p)
    if header.orientation in ORIENTATIONS:
        warnings.warn(f"{p}: EXIF orientation {header.orientation} ({ORIENTATIONS[header.orientation]}) ignored: "
                      "ptzcal uses the pixels as the sensor recorded them, not as a photo viewer shows them",
                      PtzcalWarning, stacklevel=2)
    data = np.fromfile(p, dtype=np.uint8)  # also works for non-ASCII paths
    with native_stderr() as said:  # libpng / libjpeg print to the process's stderr: keep it for the message
        try:
            # OpenCV's own gray conversion (as IMREAD_GRAYSCALE always gave), at the file's bit depth, and the
            # pixels as stored: an EXIF orientation would rotate or mirror the geometry (pan +5 deg read as -5)
            mode = (cv2.IMREAD_GRAYSCALE if gray else cv2.IMREAD_COLOR) | cv2.IMREAD_ANYDEPTH
            img = cv2.imdecode(data, mode | cv2.IMREAD_IGNORE_ORIENTATION)
        except cv2.error:  # e.g. beyond OpenCV's own size limit
            img = None
    if img is None or img.size == 0:
        detail = f": {said[0]}" if said else ""
        raise InputError(f"cannot read as an image (not an image file, a truncated one, or a format OpenCV cannot "
                         f"decode){detail}", source=p)
    _check_pixels((img.shape[1], img.shape[0]), limit, p)
    return _as_8bit(img, gray)


@contextlib.contextmanager
def native_stderr():
    """Capture what C libraries write to file descriptor 2 inside the block (OpenCV's codecs print e.g.
    "libpng error: ..." there, which would break the one-line error contract); yields a list that holds
    the first captured line afterwards. OpenCV's own log is silenced to errors only.
    """
    import cv2

    log = getattr(getattr(cv2, "utils", None), "logging", None)
    level = log.getLogLevel() if log is not None else None
    if log is not None:
        log.setLogLevel(log.LOG_LEVEL_SILENT)
    said: list[str] = []
    # SIGTERM / SIGINT wait while fd 2 points at the capture file (their handlers print a line to stderr)
    can_block = hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT}) if can_block else None
    try:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):  # no real stderr (embedded): nothing to capture
            yield said
            return
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield said
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                lines = [ln.strip() for ln in tmp.read(4096).decode("utf-8", "replace").splitlines() if ln.strip()]
                if lines:
                    said.append(lines[0][:200])
    finally:
        if log is not None:
            log.setLogLevel(level)
        if blocked is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)  # a pending signal is delivered now


def available_memory_bytes() -> int | None:
    """The memory a command may plan for, in bytes: the least of the system's available memory
    (``MemAvailable``), the room left under the process's cgroup limit (a container's ``memory.max``) and
    ``PTZCAL_MEMORY_LIMIT`` (bytes, or with a suffix K, M, G); None when none of them is known."""
    known = []
    raw = os.environ.get("PTZCAL_MEMORY_LIMIT")
    if raw is not None:
        m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([KMG]?)i?B?\s*", raw, re.I)
        if not m:
            raise InputError(f"environment variable PTZCAL_MEMORY_LIMIT must be a size such as 4G or 500M, got {raw!r}")
        known.append(int(float(m.group(1)) * 1024 ** " KMG".index((m.group(2) or " ").upper())))
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    known.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        with open("/sys/fs/cgroup/memory.current") as fh:
            used = int(fh.read().strip())
        if limit != "max":
            known.append(max(int(limit) - used, 0))
    except (OSError, ValueError):
        pass
    return min(known) if known else None


def check_memory(need_bytes: float, what: str, hint: str, source: str | None = None) -> None:
    """InputError when ``what`` would need more than :func:`available_memory_bytes` (refused before it
    starts, with the estimate and ``hint``, what to do instead)."""
    room = available_memory_bytes()
    if room is not None and need_bytes > room:
        raise InputError(f"{what} would need about {_bytes(need_bytes)} of memory, {_bytes(room)} is available: "
                         f"{hint}", source=source)


def _bytes(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("KB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


def _check_pixels(size: tuple[int, int], limit: int, source: str) -> None:
    w, h = size
    if w * h > limit:
        raise InputError(f"image is {w} x {h} = {w * h:,} pixels, above the limit of {limit:,} pixels "
                         "(set PTZCAL_MAX_IMAGE_PIXELS to change it, or downscale the image)", source=source)


def _as_8bit(img: np.ndarray, gray: bool) -> np.ndarray:
    """8-bit gray or BGR from what ``cv2.imdecode`` returns (any depth; 1, 3 or 4 channels)."""
    import cv2

    if img.dtype != np.uint8:  # 16-bit, 32-bit or float: stretch the finite range to 0..255
        f = img.astype(np.float64)
        finite = np.isfinite(f)
        if not finite.any():
            f = np.zeros_like(f)
        else:
            lo, hi = float(f[finite].min()), float(f[finite].max())
            f = np.where(finite, f, lo)
            f = (f - lo) * (255.0 / (hi - lo)) if hi > lo else np.zeros_like(f)
        img = np.clip(np.rint(f), 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        return img if gray else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    code = {3: (cv2.COLOR_BGR2GRAY, None), 4: (cv2.COLOR_BGRA2GRAY, cv2.COLOR_BGRA2BGR)}.get(img.shape[2])
    if code is None:
        raise InputError(f"cannot read as an image: {img.shape[2]} channels")
    if gray:
        return cv2.cvtColor(img, code[0])
    return img if code[1] is None else cv2.cvtColor(img, code[1])


_HEADER_BYTES = 1 << 16  # the first bytes read for the formats whose size is at a fixed place
#: at most this many JPEG segments / PNG or WebP chunks are walked looking for the frame header or EXIF
_MAX_SEGMENTS = 100_000
_MAX_FILL_BYTES = 4096  # 0xFF fill bytes allowed before one JPEG marker
_EXIF_MAX_BYTES = 1 << 16  # an EXIF block is at most one JPEG segment (64 KiB)

#: what a viewer does for each EXIF orientation value (TIFF tag 274); ptzcal does none of it
ORIENTATIONS = {2: "mirror left-right", 3: "rotate 180 deg", 4: "mirror top-bottom",
                5: "mirror along the main diagonal", 6: "rotate 90 deg clockwise",
                7: "mirror along the other diagonal", 8: "rotate 90 deg counter-clockwise"}


@dataclass(frozen=True)
class ImageHeader:
    """What the header of an image file says: ``size`` (width, height) and the EXIF ``orientation`` (1..8),
    each None when the format does not carry it or it cannot be read."""

    size: tuple[int, int] | None = None
    orientation: int | None = None


def image_size_from_header(head: bytes, fh=None) -> tuple[int, int] | None:
    """(width, height) read from the header of a PNG, JPEG, BMP, TIFF, WebP or PNM file; None when
    the format is another one or the header cannot be read (then OpenCV decides). ``head`` holds the
    first bytes; ``fh``, the open file (binary), lets the reader go on where the information is (a
    JPEG's frame header after EXIF / ICC segments of any length, a TIFF's directory at the end).

    >>> import struct
    >>> image_size_from_header(b"\\x89PNG\\r\\n\\x1a\\n" + struct.pack(">I4sII", 13, b"IHDR", 640, 480))
    (640, 480)
    """
    return read_header(head, fh).size


def read_header(head: bytes, fh=None) -> ImageHeader:
    """The :class:`ImageHeader` of an image file from its first bytes ``head`` (and the open file ``fh``,
    read further where the format needs it); never raises on a broken or hostile header."""
    src = fh if fh is not None else io.BytesIO(head)
    try:
        if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
            return ImageHeader(struct.unpack(">II", head[16:24]), _png_orientation(src))
        if head.startswith(b"\xff\xd8"):
            return _jpeg_header(src)
        if head.startswith(b"BM") and len(head) >= 26:
            w, h = struct.unpack("<ii", head[18:26])
            return ImageHeader((abs(w), abs(h)))
        if head[:4] in (b"II*\x00", b"MM\x00*"):
            return ImageHeader(_tiff_size(head, fh), _tiff_orientation(head, fh))
        if head.startswith(b"RIFF") and head[8:12] == b"WEBP":
            return ImageHeader(_webp_size(head), _webp_orientation(src))
        if len(head) >= 2 and head[:1] == b"P" and head[1:2] in b"123456":
            return ImageHeader(_pnm_size(head))
    except (struct.error, IndexError, ValueError, OSError):
        return ImageHeader()
    return ImageHeader()


def _jpeg_header(fh) -> ImageHeader:
    """Walk a JPEG's marker segments from the start of the file to its frame header (SOFn), seeking over
    each segment's body (APPn segments of EXIF, ICC profiles or thumbnails may be any number of 64 KiB);
    the EXIF orientation of the first APP1 ``Exif`` segment on the way."""
    fh.seek(2)
    orientation = None
    for _ in range(_MAX_SEGMENTS):
        byte = fh.read(1)
        if byte != b"\xff":
            return ImageHeader(None, orientation)
        marker = fh.read(1)
        for _ in range(_MAX_FILL_BYTES):  # fill bytes before the marker
            if marker != b"\xff":
                break
            marker = fh.read(1)
        if not marker:
            break
        m = marker[0]
        if m in (0xD8, 0x01) or 0xD0 <= m <= 0xD7:  # no length
            continue
        if m in (0xD9, 0xDA):  # end of image / start of scan before any frame header
            break
        length = struct.unpack(">H", fh.read(2))[0]
        if length < 2:
            break
        if 0xC0 <= m <= 0xCF and m not in (0xC4, 0xC8, 0xCC):  # a start-of-frame
            h, w = struct.unpack(">HH", fh.read(5)[1:5])
            return ImageHeader((w, h), orientation)
        if m == 0xE1 and orientation is None:
            body = fh.read(length - 2)
            if body.startswith(b"Exif\x00\x00"):
                orientation = _tiff_orientation(body[6:])
            continue
        fh.seek(length - 2, os.SEEK_CUR)
    return ImageHeader(None, orientation)


def _tiff_orientation(tiff: bytes, fh=None) -> int | None:
    """The Orientation tag (274) of the first directory of a TIFF structure (a TIFF file's start, or the
    EXIF block of a JPEG, PNG or WebP), or None."""
    if tiff[:2] not in (b"II", b"MM"):
        return None
    value = _ifd_values(*_tiff_ifd(tiff, fh), {274}).get(274)
    return value if value in ORIENTATIONS or value == 1 else None


def _png_orientation(fh) -> int | None:
    """The orientation in a PNG's ``eXIf`` chunk (chunks: length, kind, data, CRC; walked up to IEND)."""
    return _chunk_orientation(fh, 8, ">I4s", b"eXIf", b"IEND", lambda length: length + 4)


def _webp_orientation(fh) -> int | None:
    """The orientation in a WebP's ``EXIF`` chunk (RIFF chunks: kind, length, data padded to an even length)."""
    return _chunk_orientation(fh, 12, "<4sI", b"EXIF", None, lambda length: length + (length & 1), b"Exif\x00\x00")


def _chunk_orientation(fh, start: int, head_format: str, exif_kind: bytes, end_kind: bytes | None, skip,
                       prefix: bytes = b"") -> int | None:
    """The orientation in the EXIF chunk of a chunked file (PNG, RIFF): chunks from offset ``start``, each an
    8-byte head (``head_format``: a length and a kind, in either order) and ``skip(length)`` bytes to the next;
    the walk ends at ``end_kind``, the file's end or :data:`_MAX_SEGMENTS` chunks. ``prefix`` is dropped from
    the chunk's data."""
    fh.seek(start)
    for _ in range(_MAX_SEGMENTS):
        head = fh.read(8)
        if len(head) < 8:
            return None
        a, b = struct.unpack(head_format, head)
        length, kind = (a, b) if isinstance(a, int) else (b, a)
        if kind == exif_kind:
            return _tiff_orientation(fh.read(min(length, _EXIF_MAX_BYTES)).removeprefix(prefix))
        if kind == end_kind:
            return None
        fh.seek(skip(length), os.SEEK_CUR)
    return None


def _tiff_ifd(head: bytes, fh=None) -> tuple[str, bytes]:
    """A TIFF structure's byte order (``<`` or ``>``) and its first directory (read from ``fh`` when it lies
    beyond ``head``)."""
    end = "<" if head[:2] == b"II" else ">"
    offset = struct.unpack(end + "I", head[4:8])[0]
    ifd = head[offset:offset + 2 + 12 * 512]
    if len(ifd) < 2 and fh is not None:
        fh.seek(offset)
        ifd = fh.read(2 + 12 * 512)
    return end, ifd


def _ifd_values(end: str, ifd: bytes, tags: set[int]) -> dict[int, int]:
    """The values of the integer ``tags`` (SHORT or LONG, one value, held in the entry) of a TIFF directory."""
    found = {}
    count = min(struct.unpack(end + "H", ifd[:2])[0], 512)
    for k in range(count):  # a few dozen directory entries at most
        e = 2 + 12 * k
        tag, typ = struct.unpack(end + "HH", ifd[e:e + 4])
        if tag in tags and typ in (3, 4):
            found[tag] = struct.unpack(end + ("H" if typ == 3 else "I"), ifd[e + 8:e + (10 if typ == 3 else 12)])[0]
    return found


def _tiff_size(head: bytes, fh=None) -> tuple[int, int] | None:
    found = _ifd_values(*_tiff_ifd(head, fh), {256, 257})
    return (found[256], found[257]) if len(found) == 2 else None


def _webp_size(head: bytes) -> tuple[int, int] | None:
    kind = head[12:16]
    if kind == b"VP8X":
        w = int.from_bytes(head[24:27], "little") + 1
        h = int.from_bytes(head[27:30], "little") + 1
        return w, h
    if kind == b"VP8L":
        bits = int.from_bytes(head[21:25], "little")
        return (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if kind == b"VP8 ":
        w, h = struct.unpack("<HH", head[26:30])
        return w & 0x3FFF, h & 0x3FFF
    return None


def _pnm_size(head: bytes) -> tuple[int, int] | None:
    text = re.sub(rb"#[^\n]*", b" ", head[2:4096])
    fields = text.split()
    if len(fields) < 2:
        return None
    return int(fields[0]), int(fields[1])


def read_matches(path) -> tuple[np.ndarray, np.ndarray]:
    """Matched pixels from a table with rows ``u1 v1 u2 v2`` (whitespace or commas, ``#`` comments,
    optional header); returns ``(pts1, pts2)``, each (N, 2) float64.
    """
    table = read_table(path, 4, finite=True)
    if len(table) < 8:
        raise InputError(f"need at least 8 matches (rows u1 v1 u2 v2), got {len(table)}", source=source_name(path))
    return table[:, :2].copy(), table[:, 2:].copy()
