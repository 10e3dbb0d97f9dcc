"""The atomic write: the whole new content or the old one, never a half-written file."""

from __future__ import annotations

import os
import stat

import pytest

from piratenav import io


def test_writes_creates_the_folder_and_leaves_no_temporary(tmp_path) -> None:
    target = tmp_path / "a" / "b.txt"
    assert io.atomic_write_text(target, "héllo\n") == target
    assert target.read_bytes() == "héllo\n".encode("utf-8")
    io.atomic_write_bytes(target, b"second")
    assert target.read_bytes() == b"second"
    assert os.listdir(target.parent) == ["b.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    target = tmp_path / "keep.json"
    target.write_text("old")

    def broken(src: object, dst: object) -> None:
        raise OSError("disk gone")

    monkeypatch.setattr(io.os, "replace", broken)
    with pytest.raises(OSError, match="disk gone"):
        io.atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["keep.json"]
