# SPDX-License-Identifier: GPL-3.0-or-later
"""What the command line may read and write, in words: inputs that are regular files, outputs that are
never written through a symbolic link or onto anything but a regular file, and why a write failed.

An output is a regular file the run creates, or one it was told to replace (``-o``, ``--json`` naming
an existing file, ``--in-place``). A symbolic link at an output's name is refused, not followed: in a
shared folder a link planted there would otherwise have the run replace whatever it points at.
"""

import errno
import os
import stat
from pathlib import Path

from .errors import UsageError

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def kind_of(mode):
    """A file's kind in words, from its ``st_mode``: 'a regular file', 'a FIFO (named pipe)', ..."""
    if stat.S_ISREG(mode):
        return "a regular file"
    return next((words for test, words in _KINDS if test(mode)), "not a regular file")


def input_problem(path):
    """Why an input cannot be loaded, before anything reads it, or None (a regular file).

    A FIFO or a device would block the loader forever, or feed it endless bytes.
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file"
    except OSError as error:
        return f"cannot be read ({error.strerror or error})"
    if stat.S_ISDIR(mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(mode):
        return f"is {kind_of(mode)}, not a regular file: refused before loading"
    return None


def refuse_unsafe_output(path, option):
    """Refuse an output name that is a symbolic link, or that exists as anything but a regular file."""
    try:
        mode = os.lstat(path).st_mode
    except OSError:  # not there (or its folder is not): whether it can be made is checked next
        return
    if stat.S_ISLNK(mode):
        raise UsageError(f"{path}: {option} is a symbolic link (to {os.readlink(path)}); outputs are never written "
                         "through a link: remove it, or name the file itself")
    if not stat.S_ISREG(mode):
        raise UsageError(f"{path}: cannot be written (is {kind_of(mode)}, not a regular file)")


def write_problem(error, path):
    """Why writing `path` failed, in words: a full disk says so, and where."""
    folder = Path(path).parent
    if error.errno == errno.ENOSPC:
        return f"no space left on the device of {folder}"
    if error.errno == errno.EDQUOT:
        return f"disk quota exceeded in {folder}"
    return f"{error.strerror or error}"


def full_disk_reason(folder, expected_bytes=0):
    """'no space left on the device of FOLDER' when a failed save there is explained by
    free space (less than 1 MiB, or than twice `expected_bytes`), else None.

    Blender says "No such file or directory" when a save to a nearly full disk fails (4.2: its
    temporary ``file@`` is gone when it renames it) and may even report success (5.0); the space left
    is what tells the user what to do.
    """
    try:
        info = os.statvfs(folder)
    except (OSError, AttributeError):
        return None
    free = info.f_bavail * info.f_frsize
    if free >= max(1 << 20, 2 * expected_bytes):
        return None
    return f"no space left on the device of {folder}"
