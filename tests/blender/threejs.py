"""three.js as the oracle of Export Check: the pinned three.js of tests/node played under Node.

:func:`ensure_threejs` installs it (``npm ci`` from the committed package-lock.json) the first time;
:func:`play` plays every clip of a .glb with three's AnimationMixer at the times asked for and returns
the node quaternions (x, y, z, w) it plays.
"""

import json
import os
import shutil
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np

NODE_FOLDER = Path(__file__).resolve().parents[1] / "node"
SCRIPT = NODE_FOLDER / "play_clips.mjs"


def ensure_threejs():
    """None when three.js is ready to play clips, else why not (node or npm missing, npm ci failed)."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        return "node and npm are needed to run three.js (node 20 or newer)"
    if not (NODE_FOLDER / "node_modules" / "three" / "package.json").exists():
        done = subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=NODE_FOLDER, capture_output=True,
                              text=True, timeout=600)
        if done.returncode != 0:
            return f"npm ci in {NODE_FOLDER} failed: {done.stderr.strip().splitlines()[-1:]}"
    return None


def play(glb_path, times_by_clip):
    """{clip: {node index: ndarray (N, 4) of (x, y, z, w)}} that three.js plays at the given seconds."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as stream:
        json.dump({name: [float(t) for t in times] for name, times in times_by_clip.items()}, stream)
    try:
        done = subprocess.run([shutil.which("node"), str(SCRIPT), str(glb_path), stream.name],
                              capture_output=True, text=True, timeout=600)
    finally:
        os.unlink(stream.name)
    if done.returncode != 0:
        raise RuntimeError(f"three.js could not play {glb_path}: {done.stderr.strip()}")
    return {clip: {int(node): np.array(q) for node, q in nodes.items()}
            for clip, nodes in json.loads(done.stdout).items()}


def glb_json(glb_path):
    """The JSON chunk of a .glb file."""
    data = Path(glb_path).read_bytes()
    length, = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + length])
