"""Column-wise decoding of many CDR messages of one fixed layout.

Decoding message by message costs ~15 us each in Python; a Vicon-rate
ground-truth topic has hundreds of thousands. When every message of a
channel has the same byte length and the same strings (frame ids), all share
one layout, so each field is a fixed byte range: we compute the offsets once
from the type definition (the rosbags type store) and read every field of
every message with one numpy view. Anything else (other byte order,
sequences of structs, messages that differ in length or strings) returns
None and the caller falls back to rosbags' per-message deserialisation.
"""

from __future__ import annotations

import struct

import numpy as np
from rosbags.typesys.store import Nodetype

PRIMITIVES = {
    "bool": ("u1", 1),
    "byte": ("u1", 1),
    "char": ("u1", 1),
    "int8": ("i1", 1),
    "uint8": ("u1", 1),
    "int16": ("<i2", 2),
    "uint16": ("<u2", 2),
    "int32": ("<i4", 4),
    "uint32": ("<u4", 4),
    "int64": ("<i8", 8),
    "uint64": ("<u8", 8),
    "float32": ("<f4", 4),
    "float64": ("<f8", 8),
}
CDR_LE = b"\x00\x01"
HEADER = 4  # encapsulation header; CDR alignment counts from its end


class _Unsupported(Exception):
    pass


def _align(pos: int, size: int) -> int:
    rel = pos - HEADER
    return pos + (-rel) % size


def _layout(store, typename: str, first: bytes, prefix: str, pos: int, fields: dict, strings: list) -> int:
    for name, (kind, detail) in store.fielddefs[typename][1]:
        path = f"{prefix}{name}"
        if kind == Nodetype.NAME:
            pos = _layout(store, detail, first, path + ".", pos, fields, strings)
        elif kind == Nodetype.BASE:
            base = detail[0]
            if base == "string":
                pos = _align(pos, 4)
                (n,) = struct.unpack_from("<I", first, pos)
                strings.append((pos, pos + 4 + n))
                pos += 4 + n
            else:
                dtype, size = PRIMITIVES[base]
                pos = _align(pos, size)
                fields[path] = (pos, dtype, size, None)
                pos += size
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (elem_kind, elem), count = detail
            if elem_kind != Nodetype.BASE or elem[0] == "string":
                raise _Unsupported(path)
            dtype, size = PRIMITIVES[elem[0]]
            if kind == Nodetype.SEQUENCE:
                pos = _align(pos, 4)
                (count,) = struct.unpack_from("<I", first, pos)
                strings.append((pos, pos + 4))  # the count must be the same in every message
                pos += 4
            if count:
                pos = _align(pos, size)
            fields[path] = (pos, dtype, size, count)
            pos += size * count
        else:
            raise _Unsupported(path)
    return pos


def decode_columns(store, typename: str, payloads: list[bytes]) -> dict[str, np.ndarray] | None:
    """{field path: array with one row per message}, or None (see module doc).
    Scalars give shape (N,), fixed arrays and sequences (N, count)."""
    if not payloads:
        return None
    first = payloads[0]
    length = len(first)
    if first[:2] != CDR_LE or any(len(p) != length for p in payloads):
        return None
    fields: dict = {}
    strings: list = []
    try:
        end = _layout(store, typename, first, "", HEADER, fields, strings)
    except (_Unsupported, struct.error):
        return None
    if _align(end, 4) < length - 3 or end > length:
        return None
    buf = np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(len(payloads), length)
    for a, b in strings:
        if not np.array_equal(buf[:, a:b], np.broadcast_to(buf[0, a:b], (len(payloads), b - a))):
            return None
    cols = {}
    for path, (off, dtype, size, count) in fields.items():
        n = 1 if count is None else count
        block = np.ascontiguousarray(buf[:, off : off + size * n])
        arr = block.view(np.dtype(dtype)).reshape(len(payloads), n)
        cols[path] = arr[:, 0] if count is None else arr
    return cols


def columns_from_messages(messages: list, paths: list[str]) -> dict[str, np.ndarray]:
    """The same columns taken from deserialised messages (the slow path)."""

    def get(msg, path):
        for part in path.split("."):
            msg = getattr(msg, part)
        return msg

    return {p: np.array([get(m, p) for m in messages]) for p in paths}
