"""A minimal RGBA PNG writer and reader (zlib and struct only)."""

from __future__ import annotations

import os
import struct
import zlib
from typing import Tuple, Union

__all__ = ["encode_png", "write_png", "read_png"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_Buffer = Union[bytes, bytearray, memoryview]


def _chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(kind + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def encode_png(rgba: _Buffer, width: int, height: int, stride: int = 0, level: int = 6) -> bytes:
    """Encode a top-row-first 8-bit RGBA image as PNG bytes.

    rgba: any object supporting the buffer protocol (bytes, bytearray, a
    C-contiguous numpy uint8 array of shape (h, w, 4), ...). stride: bytes
    between rows, 0 meaning ``4 * width``.
    """
    if width < 1 or height < 1:
        raise ValueError(f"PNG size must be at least 1x1, got {width}x{height}")
    row = 4 * width
    stride = stride or row
    view = memoryview(rgba).cast("B")
    if stride < row or len(view) < stride * (height - 1) + row:
        raise ValueError(f"buffer of {len(view)} bytes is too small for {width}x{height} RGBA (stride {stride})")
    # Filter type 0 (None) before every row.
    raw = bytearray((row + 1) * height)
    for y in range(height):
        start = y * (row + 1)
        raw[start + 1 : start + 1 + row] = view[y * stride : y * stride + row]
    # bit depth 8, colour type 6 (RGBA), deflate, adaptive filtering, no interlace
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return PNG_SIGNATURE + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(bytes(raw), level)) + _chunk(b"IEND", b"")


def write_png(path: Union[str, "os.PathLike[str]"], rgba: _Buffer, width: int, height: int, stride: int = 0) -> None:
    """Write a top-row-first 8-bit RGBA image to path as PNG."""
    data = encode_png(rgba, width, height, stride)
    with open(path, "wb") as fh:
        fh.write(data)


def read_png(data: bytes) -> Tuple[int, int, bytes]:
    """Decode a PNG written by :func:`encode_png` (8-bit RGBA, unfiltered or
    any filter, not interlaced) into (width, height, rgba bytes).

    Checks the signature and every chunk's CRC. Meant for tests and tools,
    not as a general PNG decoder.
    """
    if data[:8] != PNG_SIGNATURE:
        raise ValueError("not a PNG: bad signature")
    pos = 8
    width = height = None
    idat = bytearray()
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            raise ValueError(f"PNG chunk {kind!r}: bad CRC")
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if (depth, colour, interlace) != (8, 6, 0):
                raise ValueError("only 8-bit RGBA non-interlaced PNGs are supported")
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    if width is None or height is None:
        raise ValueError("PNG has no IHDR")
    raw = zlib.decompress(bytes(idat))
    row = 4 * width
    out = bytearray(row * height)
    prev = bytearray(row)
    for y in range(height):
        ftype = raw[y * (row + 1)]
        line = bytearray(raw[y * (row + 1) + 1 : (y + 1) * (row + 1)])
        for i in range(row if ftype != 0 else 0):
            a = line[i - 4] if i >= 4 else 0
            b = prev[i]
            c = prev[i - 4] if i >= 4 else 0
            if ftype == 1:
                pred = a
            elif ftype == 2:
                pred = b
            elif ftype == 3:
                pred = (a + b) // 2
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            else:
                raise ValueError(f"bad PNG filter type {ftype}")
            line[i] = (line[i] + pred) & 0xFF
        out[y * row : (y + 1) * row] = line
        prev = line
    return width, height, bytes(out)
