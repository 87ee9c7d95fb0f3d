"""Crash-safe checkpoint of finished scenes: ``RESULT.nc.partial/``.

One writer (the client process) holds an exclusive ``flock`` on ``lock``.  ``study.json`` is
written once, atomically (temp file, fsync, ``os.replace``, fsync of the directory).
``results.jsonl`` gets one JSON line per finished scene, ``{"i": flat index, "r": run_scene
dict}``, appended and fsync'd after every task, so a SIGKILL at any moment loses at most the
line being written; a torn last line is dropped (and truncated away) on resume.  Floats are
written by ``json`` with ``repr`` precision and ``Infinity``/``NaN`` literals, so numbers come
back bit for bit.
"""
from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path


class CheckpointError(RuntimeError):
    pass


def fsync_dir(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path, data: bytes) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def partial_dir(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".partial")


def describe(header: dict) -> str:
    """'TITLE' (FILE, hash H) of a checkpoint header or a result's attributes."""
    title = header.get("title")
    lead = f"{title!r} " if title else ""
    return f"{lead}({header.get('study_file', '?')}, hash {header.get('study_hash', '?')})"


def peek(out):
    """(header, finished lines) of the checkpoint of ``out`` without opening it; (None, 0) if none."""
    d = partial_dir(out)
    try:
        header = json.loads((d / "study.json").read_text())
    except (OSError, ValueError):
        return None, 0
    p = d / "results.jsonl"
    try:
        return header, p.read_bytes().count(b"\n")
    except OSError:
        return header, 0


class Checkpoint:
    """Open (or create) the checkpoint of ``out``; use as a context manager.

    An existing checkpoint that holds no finished scene (a run stopped or failed before its first
    result, e.g. an unreachable scheduler) is discarded silently: there is nothing to lose, and it
    used to block the next run until --resume or --restart.  ``created`` tells whether this
    checkpoint is new (nothing of an earlier run in it).
    """

    def __init__(self, out, header: dict, resume: bool, restart: bool):
        self.dir = partial_dir(out)
        self.header = header
        self.records: dict[int, dict] = {}
        if self.dir.exists() and not self.dir.is_dir():
            raise CheckpointError(f"{self.dir} exists and is not a directory (the checkpoint of {out} goes there); "
                                  "remove it or choose another --out")
        exists = (self.dir / "study.json").exists()
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.dir / "lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise CheckpointError(f"{self.dir} is locked: another `sweep run` is writing this result") from None
        try:
            if exists and self._count_lines() == 0:
                exists = False   # an empty checkpoint: nothing to lose (see the class docstring)
            if exists:
                try:
                    old = json.loads((self.dir / "study.json").read_text())
                except ValueError as e:
                    raise CheckpointError(f"{self.dir}/study.json is corrupt ({e}); use --restart") from None
                same = old.get("study_hash") == header.get("study_hash")
                if not restart:
                    n = self._count_lines()
                    n = f"{n} finished scene" + ("" if n == 1 else "s")
                    if not same:
                        raise CheckpointError(
                            f"{self.dir} holds a checkpoint ({n}) of a different study "
                            f"{describe(old)}; this study is {describe(header)}: use --restart to discard it, "
                            "or choose another --out")
                    if not resume:
                        raise CheckpointError(
                            f"{self.dir} holds a checkpoint ({n}) from an earlier run: pass "
                            "--resume to reuse it, or --restart to discard it")
            if exists and resume and not restart:
                self.old_header = old
                self.created = False
                self._load()
            else:
                self.old_header = None
                self.created = True
                for name in ("results.jsonl", "study.json"):
                    (self.dir / name).unlink(missing_ok=True)
                atomic_write_bytes(self.dir / "study.json", json.dumps(header, indent=1).encode())
            self._f = open(self.dir / "results.jsonl", "ab")
            fsync_dir(self.dir)
        except BaseException:
            self._lock.close()
            raise

    def _count_lines(self) -> int:
        p = self.dir / "results.jsonl"
        return p.read_bytes().count(b"\n") if p.exists() else 0

    def _load(self) -> None:
        p = self.dir / "results.jsonl"
        if not p.exists():
            return
        data = p.read_bytes()
        good = 0
        lines = data.split(b"\n")
        for k, line in enumerate(lines):
            last = k == len(lines) - 1
            if last:
                # Text after the final newline is a torn write (SIGKILL mid-line): drop it.
                break
            try:
                rec = json.loads(line)
                self.records[int(rec["i"])] = rec["r"]
            except (ValueError, KeyError, TypeError) as e:
                raise CheckpointError(f"{p}: line {k + 1} is corrupt ({e}); use --restart") from None
            good += len(line) + 1
        if good != len(data):
            with open(p, "r+b") as f:
                f.truncate(good)
                f.flush()
                os.fsync(f.fileno())

    def append(self, pairs) -> None:
        """Record finished scenes [(flat index, result dict), ...] durably."""
        buf = b"".join(json.dumps({"i": i, "r": r}, allow_nan=True).encode() + b"\n" for i, r in pairs)
        self._f.write(buf)
        self._f.flush()
        os.fsync(self._f.fileno())
        for i, r in pairs:
            self.records[i] = r

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()
        self._lock.close()

    def remove(self) -> None:
        """Delete the checkpoint (its result is written, or it holds nothing), then release the lock."""
        for name in ("results.jsonl", "study.json", "lock"):
            (self.dir / name).unlink(missing_ok=True)
        try:
            self.dir.rmdir()
        except OSError:
            pass
        if not self._lock.closed:
            self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if not self._f.closed:
            self.close()
        return False
