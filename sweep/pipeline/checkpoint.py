"""Crash-safe checkpoint of finished scenes: ``RESULT.nc.partial/``, and the per-batch result format.

One writer (the client process) holds an exclusive ``flock`` on ``lock``.  ``study.json`` is
written once, atomically (temp file, fsync, ``os.replace``, fsync of the directory).

``scenes.bin`` is one append-only log of finished tasks: one framed record per task, in the order
the tasks finished.  A record is the task's results as columns (``Batch``: the flat indices, one
array per recorded key, strings as UTF-8 with their lengths), not a dict per scene::

    "GSB1" | meta length (u32) | payload length (u64) | crc32 of meta + payload (u32) | meta | payload

``meta`` is JSON (the scene count, where each column lies in the payload, its dtype and, for
strings, the longest one in bytes; the status words met), ``payload`` the raw little-endian
arrays.  Floats are the arrays' own bytes, so numbers come back bit for bit.  A record is
written with one ``write`` as soon as its task returns, so a SIGKILL of the client keeps every
finished task (the page cache belongs to the kernel), and is fsync'd at most every
``FSYNC_EVERY`` s and when the run stops (what a power cut can cost).  On resume the log is
read once (CRC of every record; 0.11 s for a million cheap scenes, 215 MB, from the page cache
here): a torn or garbled last
record (SIGKILL in the middle of a write) is dropped and truncated away, damage before it is an
error (``--restart``).

Before (issue #14) the checkpoint was one JSON line per scene, the whole run_scene dict, and
the client kept every record as a dict (~5.5 KB per scene: 797 MB at 100,000 scenes).  Now the
client keeps a bit per scene (``done``) and the batch in hand; the result is assembled from the
log (``Reader``, sweep.pipeline.result) in chunks of contiguous scenes.
"""

from __future__ import annotations

import fcntl
import json
import os
import struct
import time
import zlib
from collections import OrderedDict
from pathlib import Path

import numpy as np

LOG = "scenes.bin"
MAGIC = b"GSB1"
HEAD = struct.Struct("<4sIQI")
FSYNC_EVERY = 1.0  # s; a fsync per task cost ~2-8 ms here, i.e. more than the 1024 cheap scenes it holds

# run_scene keys recorded for every scene besides the study's observables (the dataset's bookkeeping
# variables, sweep.meta.BOOKKEEPING, under their run_scene names)
BOOKKEEPING_KEYS = (
    "status_code",
    "message",
    "warnings",
    "wall_s",
    "steps",
    "rejected",
    "rhs_evals",
    "cells",
    "method",
    "grid",
)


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


# --- what is recorded per scene, and the batch of a task -----------------------------------------


class Schema:
    """The recorded keys of a study: ((run_scene key, kind), ...) with kind "f8", "i8", "str" or
    "times" (a float per requested time), and the number of requested times."""

    __slots__ = ("columns", "ntimes")

    def __init__(self, columns, ntimes: int = 0):
        self.columns = tuple((str(k), str(t)) for k, t in columns)
        self.ntimes = int(ntimes)

    def __reduce__(self):
        return (Schema, (self.columns, self.ntimes))

    def __eq__(self, other):
        return isinstance(other, Schema) and (self.columns, self.ntimes) == (other.columns, other.ntimes)

    def __repr__(self):
        return f"Schema({self.columns!r}, ntimes={self.ntimes})"


def record_schema(study, extra_keys=()) -> Schema:
    """What the checkpoint keeps of each scene of ``study``: its observables (and ``resolved``), the
    bookkeeping keys, and ``extra_keys`` (floats: what the study's analysis stages read from the
    grid, sweep.pipeline.stages.record_keys)."""
    from sweep import meta

    cols = {}
    for name in list(study.observables) + ["resolved"]:
        cols[name] = "times" if name in ("a_at", "a_at_err") else meta.OBSERVABLES[name].dtype
    for key in BOOKKEEPING_KEYS:
        cols[key] = meta.BOOKKEEPING[meta.RENAMED.get(key, key)].dtype
    for key in extra_keys:
        cols.setdefault(key, "f8")
    return Schema(cols.items(), len(study.fixed.get("times") or ()))


def _text(v) -> str:
    return "; ".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v or "")


class Batch:
    """The results of one task as columns: ``idx`` (flat indices, int64), ``cols`` (key -> float or
    int array, or a list of str), ``words`` (status code -> word met in the task).

    ``Batch.live``/``Batch.peak``: scenes held in Batch objects of this process now / at most (the
    client's results in memory; tests/sweep/test_streaming.py checks it stays O(batch))."""

    __slots__ = ("idx", "cols", "words", "n")
    live = 0
    peak = 0

    def __init__(self, idx, cols: dict, words: dict):
        self.idx = np.asarray(idx, dtype=np.int64)
        self.cols = cols
        self.words = {int(k): str(v) for k, v in words.items()}
        self.n = len(self.idx)
        Batch.live += self.n
        Batch.peak = max(Batch.peak, Batch.live)

    def __del__(self):
        Batch.live -= self.n

    def __reduce__(self):  # through __init__, so the counters see unpickled batches too
        return (Batch, (self.idx, self.cols, self.words))

    def __len__(self):
        return self.n


def pack(idx, records, schema: Schema) -> Batch:
    """run_scene dicts (one per flat index in ``idx``) -> a Batch of ``schema``'s columns.

    The same conversions as the dataset's (sweep.pipeline.result.build_dataset): None -> NaN (floats) or -1
    (integers), lists of strings joined with "; ", a(t) lists of the wrong length left NaN."""
    n = len(records)
    cols = {}
    for key, kind in schema.columns:
        vals = [r.get(key) for r in records]
        if kind == "str":
            cols[key] = [_text(v) for v in vals]
        elif kind == "times":
            nt = schema.ntimes
            arr = np.full((n, nt), np.nan)
            for k, a in enumerate(vals):
                if a is not None and len(a) == nt:
                    arr[k] = [np.nan if x is None else x for x in a]
            cols[key] = arr
        else:
            arr = np.full(n, np.nan if kind == "f8" else -1, dtype=kind)
            for k, v in enumerate(vals):
                if v is not None:
                    arr[k] = v
            cols[key] = arr
    words = {}
    for r in records:
        c, w = r.get("status_code"), r.get("status")
        if c is not None and w:
            words.setdefault(int(c), str(w).replace(" ", "_"))
    return Batch(idx, cols, words)


def encode(batch: Batch) -> bytes:
    """One framed log record (the module docstring)."""
    parts, layout = [], []
    off = 0

    def add(buf):
        nonlocal off
        parts.append(buf)
        start, off = off, off + len(buf)
        return [start, len(buf)]

    layout.append(["i", "<i8", [batch.n]] + add(np.ascontiguousarray(batch.idx, "<i8").tobytes()))
    for key, v in batch.cols.items():
        if isinstance(v, list):
            enc = [s.encode() for s in v]
            lens = np.fromiter(map(len, enc), dtype="<i4", count=len(enc))
            entry = [key, "str", [batch.n]] + add(b"".join(enc)) + add(lens.tobytes())
            entry.append(int(lens.max()) if len(lens) else 0)
        else:
            a = np.ascontiguousarray(v)
            a = a.astype(a.dtype.newbyteorder("<"), copy=False)
            entry = [key, a.dtype.str, list(a.shape)] + add(a.tobytes())
        layout.append(entry)
    meta = json.dumps(
        {"n": batch.n, "cols": layout, "words": {str(k): w for k, w in batch.words.items()}}, separators=(",", ":")
    ).encode()
    payload = b"".join(parts)
    crc = zlib.crc32(payload, zlib.crc32(meta))
    return HEAD.pack(MAGIC, len(meta), len(payload), crc) + meta + payload


class _Entry:
    """Where one record lies and which flat indices it holds (lo..hi)."""

    __slots__ = ("offset", "meta_len", "n", "lo", "hi")

    def __init__(self, offset, meta_len, n, lo, hi):
        self.offset, self.meta_len, self.n, self.lo, self.hi = offset, meta_len, n, lo, hi


def _decode_column(meta: dict, key: str, payload: memoryview):
    for e in meta["cols"]:
        if e[0] == key:
            if e[1] == "str":
                blob = bytes(payload[e[3] : e[3] + e[4]])
                lens = np.frombuffer(payload[e[5] : e[5] + e[6]], dtype="<i4")
                ends = np.cumsum(lens)
                return [blob[b - n : b].decode() for b, n in zip(ends.tolist(), lens.tolist())]
            return np.frombuffer(payload[e[3] : e[3] + e[4]], dtype=e[1]).reshape(e[2])
    return None


def scan(path, total: int | None = None, verify: bool = True):
    """Read the log at ``path``: (entries, done mask, good length, status words, longest strings).

    ``verify``: check every record's CRC and keep its indices (resume); False only counts the
    complete records (``peek``).  A bad last record ends the good part (torn write); a bad
    record with good data after it raises CheckpointError."""
    entries, words, longest = [], {}, {}
    done = np.zeros(total or 0, dtype=bool)
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return entries, done, 0, words, longest
    try:
        size = os.fstat(fd).st_size
        pos = 0
        while pos < size:
            head = os.pread(fd, HEAD.size, pos)
            bad = None
            if len(head) < HEAD.size:
                bad = "torn header"
            else:
                magic, ml, pl, crc = HEAD.unpack(head)
                end = pos + HEAD.size + ml + pl
                if magic != MAGIC:
                    bad = "no record marker"
                elif end > size:
                    bad = "torn record"
            if bad is None and not verify:
                meta = json.loads(os.pread(fd, ml, pos + HEAD.size))
                entries.append(_Entry(pos, ml, meta["n"], 0, 0))
                pos = end
                continue
            if bad is None:
                body = os.pread(fd, ml + pl, pos + HEAD.size)
                if zlib.crc32(body) != crc:
                    bad = "checksum mismatch"
                else:
                    try:
                        meta = json.loads(body[:ml])
                        idx = _decode_column(meta, "i", memoryview(body)[ml:])
                    except (ValueError, KeyError, TypeError, IndexError) as e:
                        bad = f"unreadable ({e})"
            if bad is not None:
                # the rest of the file must be a torn tail: no record marker after this point
                rest = os.pread(fd, size - pos, pos)
                if rest.find(MAGIC, 1) != -1:
                    raise CheckpointError(
                        f"{path}: the record at byte {pos} is damaged ({bad}) and more follow; use --restart"
                    )
                return entries, done, pos, words, longest
            n = int(meta["n"])
            if n:
                lo, hi = int(idx.min()), int(idx.max())
                if hi >= len(done):
                    done = np.concatenate([done, np.zeros(hi + 1 - len(done), dtype=bool)])
                done[idx] = True
            else:
                lo, hi = 0, -1
            entries.append(_Entry(pos, ml, n, lo, hi))
            for k, w in meta.get("words", {}).items():
                words.setdefault(int(k), w)
            for e in meta["cols"]:
                if e[1] == "str":
                    longest[e[0]] = max(longest.get(e[0], 0), e[7])
            pos = end
        return entries, done, pos, words, longest
    finally:
        os.close(fd)


def peek(out):
    """(header, scenes saved) of the checkpoint of ``out`` without opening it; (None, 0) if none."""
    d = partial_dir(out)
    try:
        header = json.loads((d / "study.json").read_text())
    except (OSError, ValueError):
        return None, 0
    try:
        entries = scan(d / LOG, verify=False)[0]
    except CheckpointError:
        return header, 0
    return header, sum(e.n for e in entries)


def saved_records(out) -> dict:
    """flat index -> {key: value} of every scene in the checkpoint of ``out`` (tests, inspection:
    this builds a dict per scene, which the run itself never does)."""
    path = partial_dir(out) / LOG
    entries = scan(path)[0]
    out_ = {}
    with open(path, "rb") as f:
        for e in entries:
            meta, payload = _read_record(f.fileno(), e)
            idx = _decode_column(meta, "i", payload)
            cols = {c[0]: _decode_column(meta, c[0], payload) for c in meta["cols"] if c[0] != "i"}
            for k, i in enumerate(idx.tolist()):
                out_[i] = {key: (v[k].tolist() if isinstance(v, np.ndarray) else v[k]) for key, v in cols.items()}
    return out_


def _read_record(fd, e: _Entry):
    head = os.pread(fd, HEAD.size, e.offset)
    _, ml, pl, _ = HEAD.unpack(head)
    body = os.pread(fd, ml + pl, e.offset + HEAD.size)
    return json.loads(body[:ml]), memoryview(body)[ml:]


class Reader:
    """Reads columns of the finished scenes for contiguous ranges of flat indices (the assembly of
    the result, sweep.pipeline.result).  ``entries``: the records; a range reads only the records whose
    indices lie around it (tasks hold sorted runs of the flat order, sweep.pipeline.execute.make_tasks), so
    assembling M scenes reads the log about once per column."""

    def __init__(self, total: int, entries, words: dict, longest: dict, path=None, batches=None):
        self.total = total
        self.entries = entries
        self.words = dict(words)
        self.longest = dict(longest)
        self.path = path
        self._batches = batches  # in memory (out=None): the Batch objects, else None
        self._cache = OrderedDict()  # record -> (meta, payload) or Batch; a few records only
        self._fd = None
        los = np.array([e.lo for e in entries], dtype=np.int64)
        self._order = np.argsort(los, kind="stable")
        self._los = los[self._order]
        self._his = (
            np.maximum.accumulate(np.array([entries[k].hi for k in self._order], dtype=np.int64))
            if len(entries)
            else np.zeros(0, np.int64)
        )

    def _record(self, k: int):
        hit = self._cache.get(k)
        if hit is not None:
            self._cache.move_to_end(k)
            return hit
        if self._batches is not None:
            b = self._batches[k]
            rec = (b.idx, b.cols)
        else:
            if self._fd is None:
                self._fd = os.open(self.path, os.O_RDONLY)
            meta, payload = _read_record(self._fd, self.entries[k])
            rec = (_decode_column(meta, "i", payload), (meta, payload))
        self._cache[k] = rec
        while len(self._cache) > 64:
            self._cache.popitem(last=False)
        return rec

    def _column(self, rec, key):
        if self._batches is not None:
            return rec[1].get(key)
        meta, payload = rec[1]
        return _decode_column(meta, key, payload)

    def read(self, key: str, kind: str, a: int, b: int, ntimes: int = 0):
        """Values of ``key`` for flat indices a..b-1 (missing scenes: NaN, -1 or "")."""
        n = b - a
        if kind == "str":
            out = np.full(n, "", dtype=f"U{max(1, self.longest.get(key, 0))}")
        elif kind == "times":
            out = np.full((n, ntimes), np.nan)
        else:
            out = np.full(n, np.nan if kind == "f8" else -1, dtype=kind)
        if n <= 0 or not len(self.entries):
            return out
        # records with lo < b (sorted by lo) whose hi >= a: the running max of hi bounds the search
        stop = int(np.searchsorted(self._los, b, side="left"))
        start = int(np.searchsorted(self._his[:stop], a, side="left"))
        for k in sorted(self._order[start:stop].tolist()):  # file order: a later record wins
            e = self.entries[k]
            if e.hi < a or e.lo >= b:
                continue
            rec = self._record(k)
            idx = rec[0]
            sel = np.flatnonzero((idx >= a) & (idx < b))
            if not len(sel):
                continue
            col = self._column(rec, key)
            if col is None:
                continue
            if isinstance(col, list):
                out[idx[sel] - a] = [col[j] for j in sel.tolist()]
            else:
                out[idx[sel] - a] = col[sel]
        return out

    def close(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


class Memory:
    """The checkpoint's interface, in memory (``out=None``: nothing is written)."""

    dir = None
    created = True
    old_header = None

    def __init__(self, total: int = 0):
        self.batches = []
        self.done = np.zeros(total, dtype=bool)
        self.count = 0

    def append(self, batch: Batch) -> None:
        self.batches.append(batch)
        new = ~self.done[batch.idx]
        self.count += int(new.sum())
        self.done[batch.idx] = True

    def reader(self) -> Reader:
        entries, words, longest = [], {}, {}
        for b in self.batches:
            entries.append(_Entry(0, 0, b.n, int(b.idx.min()) if b.n else 0, int(b.idx.max()) if b.n else -1))
            for k, w in b.words.items():
                words.setdefault(k, w)
            for key, v in b.cols.items():
                if isinstance(v, list) and v:
                    longest[key] = max(longest.get(key, 0), max(len(s.encode()) for s in v))
        return Reader(len(self.done), entries, words, longest, batches=self.batches)

    def close(self):
        pass

    def remove(self):
        pass


class Checkpoint:
    """Open (or create) the checkpoint of ``out``; use as a context manager.

    ``total``: the study's scene count (``header["scenes"]`` when not given).  ``done`` (a bool per
    scene) and ``count`` say what is saved.  An existing checkpoint that holds no finished scene (a
    run stopped or failed before its first result, e.g. an unreachable scheduler) is discarded
    silently: there is nothing to lose, and it used to block the next run until --resume or
    --restart.  ``created`` tells whether this checkpoint is new (nothing of an earlier run in it).
    """

    def __init__(self, out, header: dict, resume: bool, restart: bool, total: int | None = None):
        self.dir = partial_dir(out)
        self.header = header
        self.total = int(header.get("scenes", 0) if total is None else total)
        self.log = self.dir / LOG
        if self.dir.exists() and not self.dir.is_dir():
            raise CheckpointError(
                f"{self.dir} exists and is not a directory (the checkpoint of {out} goes there); "
                "remove it or choose another --out"
            )
        exists = (self.dir / "study.json").exists()
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.dir / "lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise CheckpointError(f"{self.dir} is locked: another `sweep run` is writing this result") from None
        try:
            saved = sum(e.n for e in scan(self.log, verify=False)[0]) if exists else 0
            if exists and saved == 0:
                exists = False  # an empty checkpoint: nothing to lose (see the class docstring)
            if exists:
                try:
                    old = json.loads((self.dir / "study.json").read_text())
                except ValueError as e:
                    raise CheckpointError(f"{self.dir}/study.json is corrupt ({e}); use --restart") from None
                same = old.get("study_hash") == header.get("study_hash")
                if not restart:
                    n = f"{saved} finished scene" + ("" if saved == 1 else "s")
                    if not same:
                        raise CheckpointError(
                            f"{self.dir} holds a checkpoint ({n}) of a different study "
                            f"{describe(old)}; this study is {describe(header)}: use --restart to discard it, "
                            "or choose another --out"
                        )
                    if not resume:
                        raise CheckpointError(
                            f"{self.dir} holds a checkpoint ({n}) from an earlier run: pass "
                            "--resume to reuse it, or --restart to discard it"
                        )
            if exists and resume and not restart:
                self.old_header = old
                self.created = False
                self.entries, done, good, self.words, self.longest = scan(self.log, self.total)
                self.done = done
                if good != self.log.stat().st_size:
                    with open(self.log, "r+b") as f:
                        f.truncate(good)
                        f.flush()
                        os.fsync(f.fileno())
            else:
                self.old_header = None
                self.created = True
                for name in (LOG, "results.jsonl", "study.json"):  # results.jsonl: the format before issue #14
                    (self.dir / name).unlink(missing_ok=True)
                atomic_write_bytes(self.dir / "study.json", json.dumps(header, indent=1).encode())
                self.entries, self.words, self.longest = [], {}, {}
                self.done = np.zeros(self.total, dtype=bool)
            self.count = int(self.done.sum())
            self._f = open(self.log, "ab")
            self._synced = time.monotonic()
            fsync_dir(self.dir)
        except BaseException:
            self._lock.close()
            raise

    def append(self, batch: Batch) -> None:
        """Record the finished scenes of one task: one write (kept through a SIGKILL), fsync'd at
        most every FSYNC_EVERY s (and by close)."""
        pos = self._f.tell()
        data = encode(batch)
        self._f.write(data)
        self._f.flush()
        now = time.monotonic()
        if now - self._synced >= FSYNC_EVERY:
            os.fsync(self._f.fileno())
            self._synced = now
        n = batch.n
        idx = batch.idx
        self.entries.append(_Entry(pos, 0, n, int(idx.min()) if n else 0, int(idx.max()) if n else -1))
        for k, w in batch.words.items():
            self.words.setdefault(k, w)
        for key, v in batch.cols.items():
            if isinstance(v, list) and v:
                self.longest[key] = max(self.longest.get(key, 0), max(len(s.encode()) for s in v))
        if n:
            hi = int(idx.max())
            if hi >= len(self.done):
                self.done = np.concatenate([self.done, np.zeros(hi + 1 - len(self.done), dtype=bool)])
            self.count += int((~self.done[idx]).sum())
            self.done[idx] = True

    def sync(self) -> None:
        if not self._f.closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._synced = time.monotonic()

    def reader(self) -> Reader:
        self.sync()
        return Reader(max(self.total, len(self.done)), list(self.entries), self.words, self.longest, path=self.log)

    def close(self) -> None:
        if not self._f.closed:
            self.sync()
            self._f.close()
        self._lock.close()

    def remove(self) -> None:
        """Delete the checkpoint (its result is written, or it holds nothing), then release the lock."""
        if not self._f.closed:
            self._f.close()
        for name in (LOG, "results.jsonl", "study.json", "lock"):
            (self.dir / name).unlink(missing_ok=True)
        try:
            self.dir.rmdir()
        except OSError:
            pass
        if not self._lock.closed:
            self._lock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if not self._f.closed:
            self.close()
        return False
