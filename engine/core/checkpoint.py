"""Checkpoint files: plain tensors and containers only, with a checksum, written atomically.

A checkpoint is a dict of tensors, numbers, strings, lists and dicts, saved by `torch.save`.
- Reading uses `torch.load(..., weights_only=True)`: the unpickler admits only those types, so a
  planted file cannot run code (a pickle with a global reference is refused).
- The dict carries `checksum`: the SHA-256 over its content in a canonical order (key names,
  dtypes, shapes and raw bytes of every tensor). A file with flipped bytes either fails to
  unpickle or fails the checksum; both are refused with one line (`CheckpointError`).
- Writing goes to a unique temporary name in the same folder, is fsync'ed, then renamed over the
  old file, and the folder is fsync'ed: a crash leaves the old checkpoint or the new one, never
  half of one, and two writers never share a temporary file.
"""
from __future__ import annotations

import hashlib
import os
import tempfile

import numpy as np
import torch

from engine.core.errors import InputError

FORMAT = "squirmer-mpcd-checkpoint/2"


class CheckpointError(InputError):
    """A checkpoint that cannot be read or fails its checksum (one line, exit code 2)."""

    def __init__(self, path, reason):
        self.field = str(path)
        self.allowed = reason
        self.got = None
        ValueError.__init__(self, f"{path}: {reason}")


def _digest(obj, h):
    """Feed `obj` into the hash `h` in a canonical order (dict keys sorted)."""
    if isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
        if t.numel():
            h.update(t.view(torch.uint8).numpy().tobytes() if t.dtype != torch.bool
                     else t.to(torch.uint8).numpy().tobytes())
    elif isinstance(obj, dict):
        h.update(f"D{len(obj)}".encode())
        for k in sorted(obj, key=str):
            h.update(f"K{k!s}".encode())
            _digest(obj[k], h)
    elif isinstance(obj, (list, tuple)):
        h.update(f"L{len(obj)}".encode())
        for v in obj:
            _digest(v, h)
    elif isinstance(obj, np.ndarray):
        h.update(f"A{obj.dtype}{obj.shape}".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, float):
        h.update(b"F" + np.float64(obj).tobytes())
    else:                                           # int, bool, str, None
        h.update(f"{type(obj).__name__}:{obj!r}".encode())


def checksum(state: dict) -> str:
    h = hashlib.sha256()
    _digest({k: v for k, v in state.items() if k != "checksum"}, h)
    return h.hexdigest()


def save(state: dict, path) -> None:
    """Write `state` (plain tensors and containers) atomically, with its checksum."""
    state = dict(state, format=FORMAT)
    state["checksum"] = checksum(state)
    atomic_write(path, lambda fh: torch.save(state, fh), binary=True)


def atomic_write(path, write, binary=False):
    """Write a file atomically: `write(fh)` into a unique temporary file in the same folder,
    flush and fsync it, rename it over `path`, fsync the folder. A crash leaves the old file or
    the new one; the temporary file is removed on any failure. Used for checkpoints and run.json."""
    path = str(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb" if binary else "w") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(folder)


def _fsync_dir(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def load(path) -> dict:
    """Read a checkpoint written by `save`; refuse (CheckpointError) anything else."""
    path = str(path)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise CheckpointError(path, "is a directory, not a checkpoint")
    except Exception as exc:                    # truncated, garbage, planted code, flipped bytes
        if type(exc).__name__ == "UnpicklingError":
            why = "not a checkpoint of plain tensors and containers (weights_only=True refuses anything else)"
        else:
            first = str(exc).strip().splitlines()[0][:100] if str(exc).strip() else ""
            why = f"{type(exc).__name__}{': ' + first if first else ''}"
        raise CheckpointError(path, f"unreadable checkpoint, truncated or corrupt ({why})") from None
    if not isinstance(state, dict) or "checksum" not in state:
        raise CheckpointError(path, "not a squirmer-mpcd checkpoint (no checksum)")
    if checksum(state) != state["checksum"]:
        raise CheckpointError(path, "checksum mismatch: the file is corrupt")
    return state
