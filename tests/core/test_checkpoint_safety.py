"""Checkpoints are data, never code: weights_only loading, a checksum, atomic unique writes."""
import os
import pickle

import pytest
import torch
import yaml

from engine.core import checkpoint
from engine.cli import main

SCENE = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 5, "dt": 0.1},
         "run": {"steps": 10, "checkpoint_every": 5, "seed": 3, "dtype": "float64"}}


def _run_dir(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(SCENE))
    out = tmp_path / "run"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    return p, out


class _Evil:
    def __reduce__(self):
        return (os.system, ("touch PWNED_BY_CHECKPOINT",))


def test_planted_checkpoint_does_not_run_code(tmp_path, capsys, monkeypatch):
    p, out = _run_dir(tmp_path)
    monkeypatch.chdir(tmp_path)
    torch.save({"x": torch.zeros(3), "evil": _Evil()}, out / "checkpoint.pt")
    assert main(["run", str(p), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert not (tmp_path / "PWNED_BY_CHECKPOINT").exists()
    assert len(err.splitlines()) == 1 and "unreadable checkpoint" in err, err
    # the same with a raw pickle (no torch zip container)
    (out / "checkpoint.pt").write_bytes(pickle.dumps(_Evil()))
    assert main(["run", str(p), "--out", str(out), "--resume", "--quiet"]) == 2
    assert not (tmp_path / "PWNED_BY_CHECKPOINT").exists()


def test_flipped_bytes_are_refused(tmp_path, capsys):
    p, out = _run_dir(tmp_path)
    ck = out / "checkpoint.pt"
    good = ck.read_bytes()
    st = checkpoint.load(ck)
    assert st["step"] == 10 and len(st["checksum"]) == 64
    # flip 64 bytes inside the velocity tensor's storage: unpickles fine, fails the checksum
    raw = st["v"].numpy().tobytes()
    at = good.find(raw[:64])
    assert at > 0
    bad = bytearray(good)
    for i in range(at + 8, at + 72):
        bad[i] ^= 0x5A
    ck.write_bytes(bytes(bad))
    with pytest.raises(checkpoint.CheckpointError, match="checksum mismatch"):
        checkpoint.load(ck)
    assert main(["run", str(p), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "checksum mismatch" in capsys.readouterr().err


@pytest.mark.parametrize("content", [b"", b"garbage" * 10, None])
def test_truncated_empty_or_garbage_checkpoint_is_one_line(tmp_path, capsys, content):
    p, out = _run_dir(tmp_path)
    ck = out / "checkpoint.pt"
    ck.write_bytes(ck.read_bytes()[:300] if content is None else content)
    assert main(["run", str(p), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(ck) in err


def test_save_is_atomic_with_unique_temporary_names(tmp_path, monkeypatch):
    path = tmp_path / "c.pt"
    checkpoint.save({"a": torch.arange(5)}, path)
    real = torch.save

    def crash(obj, fh, *a, **k):
        real(obj, fh, *a, **k)
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(OSError):
        checkpoint.save({"a": torch.arange(7)}, path)
    monkeypatch.setattr(torch, "save", real)
    assert torch.equal(checkpoint.load(path)["a"], torch.arange(5))     # the old one survives
    assert sorted(os.listdir(tmp_path)) == ["c.pt"]                       # no temporary left
