# SPDX-License-Identifier: GPL-3.0-or-later
"""Whether a file that an importer failed on is damaged: cut short, or not what its format says.

An importer can fail on an intact file (Blender 5.0.1's FBX importer fails on a file with a light in
it), so an importer's exception alone says nothing about the file. These checks read the file's own
structure (a BVH file's motion lines, an FBX file's binary records, a glTF file's JSON and buffers,
a GLB file's chunks) and name what is wrong with it; None means they found nothing wrong, and the
failure is the importer's. Read only after an importer failed; no Blender needed.
"""

import base64
import json
import struct
import urllib.parse
from pathlib import Path
from typing import Optional

_FBX_MAGIC = b"Kaydara FBX Binary  \x00"
_FBX_HEADER_SIZE = 27  # the magic, two bytes, the version (uint32)
_GLB_MAGIC = b"glTF"
_GLB_JSON, _GLB_BIN = 0x4E4F534A, 0x004E4942


def damage_of(path: Path) -> Optional[str]:
    """What is wrong with the structure of the file at `path`, in words, or None (nothing found, or a
    format without a check here)."""
    check = {".bvh": _bvh_damage, ".fbx": _fbx_damage, ".gltf": _gltf_damage, ".glb": _glb_damage}.get(
        path.suffix.lower())
    if check is None:
        return None
    try:
        return check(path)
    except OSError:
        return None


def _bvh_damage(path):
    """What is wrong with a BVH file's motion, in words, or None."""
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        channels = sum(int(line.split()[1]) for line in lines if line.strip().startswith("CHANNELS"))
        start = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
        frames = int(lines[start + 1].split(":")[1])
    except (ValueError, IndexError, StopIteration):
        return None
    motion = [line.split() for line in lines[start + 3:] if line.strip()]
    for frame, values in enumerate(motion, start=1):
        if len(values) != channels:
            return f"frame {frame} has {len(values)} values, expected {channels}"
        for value in values:
            try:
                float(value)
            except ValueError:
                return f"frame {frame} has a value that is not a number ({value!r})"
    if len(motion) < frames:
        return f"the file ends after {len(motion)} of its {frames} frames"
    return None


def _fbx_damage(path):
    """Whether a binary FBX file's top-level records lie within the file and end with the closing
    (empty) record. An ASCII FBX file is not damaged (the importer says it does not read them)."""
    size = path.stat().st_size
    with open(path, "rb") as stream:
        header = stream.read(_FBX_HEADER_SIZE)
        if header.lstrip().startswith(b";") or header.lstrip().startswith(b"FBXHeaderExtension"):
            return None  # ASCII FBX
        if len(header) < _FBX_HEADER_SIZE or not header.startswith(_FBX_MAGIC):
            return "it does not start with the binary FBX header ('Kaydara FBX Binary')"
        version = struct.unpack("<I", header[23:27])[0]
        field, width = ("<Q", 8) if version >= 7500 else ("<I", 4)
        record_header = 3 * width + 1
        offset = _FBX_HEADER_SIZE
        while True:
            stream.seek(offset)
            raw = stream.read(record_header)
            if len(raw) < record_header:
                return f"it ends at byte {size:,}, before its closing record"
            end = struct.unpack(field, raw[:width])[0]
            if end == 0:
                return None  # the empty record that closes the top level
            if end <= offset or end > size:
                return (f"the record at byte {offset:,} says it ends at byte {end:,}, but the file has "
                        f"{size:,} bytes")
            offset = end


def _gltf_damage(path):
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        return "it is not UTF-8 text, as a .gltf file is"
    except json.JSONDecodeError as error:
        return f"it is not valid JSON: {error}"
    return _buffers_damage(document, path, binary_chunk=None)


def _glb_damage(path):
    data = path.read_bytes()
    if len(data) < 12 or not data.startswith(_GLB_MAGIC):
        return "it does not start with the GLB header ('glTF')"
    length = struct.unpack("<I", data[8:12])[0]
    if length != len(data):
        return f"its header says {length:,} bytes, but the file has {len(data):,}"
    chunks, offset = {}, 12
    while offset < len(data):
        if offset + 8 > len(data):
            return f"a chunk header at byte {offset:,} is cut short"
        chunk_length, kind = struct.unpack("<II", data[offset:offset + 8])
        if offset + 8 + chunk_length > len(data):
            return f"the chunk at byte {offset:,} needs {chunk_length:,} bytes, more than the file has"
        chunks.setdefault(kind, data[offset + 8:offset + 8 + chunk_length])
        offset += 8 + chunk_length
    if _GLB_JSON not in chunks:
        return "it has no JSON chunk"
    try:
        document = json.loads(chunks[_GLB_JSON].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        return f"its JSON chunk is not valid JSON: {error}"
    return _buffers_damage(document, path, binary_chunk=chunks.get(_GLB_BIN))


def _buffers_damage(document, path, binary_chunk):
    """Whether every buffer of a glTF document holds at least its byteLength."""
    if not isinstance(document, dict):
        return "its JSON is not an object"
    for index, buffer in enumerate(document.get("buffers") or ()):
        wanted = buffer.get("byteLength") if isinstance(buffer, dict) else None
        if not isinstance(wanted, int):
            return f"buffer {index} has no byteLength"
        uri = buffer.get("uri")
        if uri is None:
            held = None if binary_chunk is None else len(binary_chunk)
            where = "the GLB binary chunk"
        elif uri.startswith("data:"):
            try:
                held = len(base64.b64decode(uri.partition(",")[2], validate=False))
            except ValueError:
                return f"buffer {index}'s data URI is not base64"
            where = "its data URI"
        else:
            file = path.parent / urllib.parse.unquote(uri)
            if not file.is_file():
                return f"buffer {index}'s file {uri} is missing"
            held, where = file.stat().st_size, f"its file {uri}"
        if held is None:
            return f"buffer {index} is in the GLB binary chunk, which the file does not have"
        if held < wanted:
            return f"buffer {index} holds {held:,} bytes in {where}, less than its byteLength {wanted:,}"
    return None
