"""The station's pick log (ROS-free): every pick attempt and every bottle that passed, one CSV row
each, appended and synced to disk as it happens, so a crash of any node (or of the machine) loses
at most the row being written.

Why CSV and not SQLite: the log is append-only and read whole by the report; a line-oriented
text file survives a kill -9 in the middle of a write with only its last line cut (which
:func:`read` skips), can be followed with `tail -f`, and needs no schema migration.

What is acknowledged is kept (issue 25): a row is one physical line (newlines in a reason become
spaces), written whole (write() is repeated until every byte is out); attempts, results and
starts are also fsync'ed (a machine crash keeps them), passed bottles not (they are written from
the camera callback). On open a cut last line is truncated away. A write that fails (a full
disk, a directory that went read-only) is undone to the last whole row, and that row and every
later one are kept in memory (`pending`, with the reason in `error`) and written out, in order,
by the first write that succeeds again; a log whose file cannot be opened at all lives in memory
from the start. :func:`read_log` reads line by line, so a cut inside a quoted field costs only
its own line, and counts the lines it skipped.

Rows (column `kind`):
    attempt  a pick goal was sent: the target track, the predicted lip (tracking frame) and the
             sim time it is predicted there, the horizon, the close time, the strategy, and what
             the camera had of the target then: track_age (s from its last detection to the
             newest frame), fresh_hits (its detections since the camera came back from the
             last pick), predictor (the prediction's method, and its status where it was a
             fallback: "arc: fallback: constant velocity (...)")
    result   how the attempt ended: success (as the controller saw it), cause, reason, and
             target_reached (the movement server's sim time at which the TCP reached the grasp
             pose; empty where it never did); also a refusal before any goal was sent (attempt
             columns then empty)
    correction  a follow pick corrected in flight from the wrist camera (after its attempt row,
             before its result): the corrected lip (pred_*) for the same predicted_time; the
             pairing then reports the corrected prediction (what the arm went for) and keeps the
             goal's as `goal_predicted`
    passed   a confirmed track that left the tracker without being picked, and why
    start    the controller started (a restart after a crash shows as a second start)
    note     anything else worth keeping (e.g. a bottle found in the gripper at start, placed)
"""
from __future__ import annotations

import csv
import io
import math
import os
import threading
from typing import Dict, Iterable, List, Optional

COLUMNS = ("stamp", "kind", "attempt", "track_id", "success", "cause", "reason", "strategy",
           "pred_x", "pred_y", "pred_z", "predicted_time", "horizon", "close_gripper_time", "frame",
           "track_age", "fresh_hits", "predictor", "target_reached")
KINDS = ("start", "attempt", "result", "passed", "note", "correction")
FIRST_COLUMNS = 15  # a log's header has at least these (logs from before track_age, fresh_hits, ... were added)


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return " ".join(str(v).splitlines())  # one row, one line


def _line(values: Iterable) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(list(values))
    return buf.getvalue().encode()


class PickLog:
    """Append-only CSV at `path` (made with its header if new; appended to if it exists, as after
    a restart). Thread-safe. Never raises on a disk error: `error` says what failed (None while
    the disk takes every row) and `pending` holds the rows not on disk yet."""

    def __init__(self, path: str):
        self.path = os.path.abspath(os.path.expanduser(path))
        self._lock = threading.Lock()
        self._fd: Optional[int] = None
        self.pending: List[bytes] = []
        self.error: Optional[str] = None
        try:
            os.makedirs(os.path.dirname(self.path), exist_ok=True)
            new = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            if not new:
                self._repair_tail()
        except OSError as e:
            self.error = f"cannot open the pick log {self.path}: {e.strerror or e} (rows kept in memory)"
            new = True
        if new:
            self._write(_line(COLUMNS), True)

    @property
    def in_memory(self) -> bool:
        return bool(self.pending) or self._fd is None

    def _repair_tail(self):
        """A crash mid-write leaves a last line without its newline: cut it off (it was never
        acknowledged), so the next row starts on its own line."""
        with open(self.path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            if size == 0:
                return
            back = min(size, 65536)
            f.seek(size - back)
            tail = f.read(back)
        if tail.endswith(b"\n"):
            return
        nl = tail.rfind(b"\n")
        keep = size - back + nl + 1 if nl >= 0 else 0
        os.truncate(self.path, keep)

    def _write_all(self, data: bytes, sync: bool) -> None:
        """Every byte of `data` at the file's end, or the file as it was and OSError."""
        start = os.lseek(self._fd, 0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                n = os.write(self._fd, view)
                if n <= 0:
                    raise OSError(28, "no byte written")
                view = view[n:]
            if sync:
                os.fsync(self._fd)
        except OSError:
            try:  # undo a partial row: the next one must not be glued to it
                os.ftruncate(self._fd, start)
            except OSError:
                pass
            raise

    def _write(self, data: bytes, sync: bool) -> None:
        with self._lock:
            self.pending.append(data)
            if self._fd is None:
                return
            try:
                while self.pending:
                    self._write_all(self.pending[0], sync)
                    self.pending.pop(0)
                self.error = None
            except OSError as e:
                self.error = (f"cannot write the pick log {self.path}: {e.strerror or e} "
                              f"({len(self.pending)} rows kept in memory until it can)")

    def write(self, kind: str, stamp: float, sync: Optional[bool] = None, **fields) -> None:
        """Append a row. Once write() returns the row survives the process's death (the kernel has
        it; or, while the disk refuses it, it is in `pending` and `error` says so); `sync`
        (default: all rows but "passed") also waits for the disk, so it survives the machine's.
        "passed" rows come from the camera frame callback, where an fsync's tens of
        milliseconds on a slow disk would hold up perception."""
        if kind not in KINDS:
            raise ValueError(f"unknown pick log row kind {kind!r} (one of {KINDS})")
        unknown = set(fields) - set(COLUMNS)
        if unknown:
            raise ValueError(f"unknown pick log columns {sorted(unknown)}")
        row = dict(fields, kind=kind, stamp=stamp)
        self._write(_line(_cell(row.get(c)) for c in COLUMNS), kind != "passed" if sync is None else sync)

    def memory_rows(self) -> List[Dict]:
        """The rows not on disk (the header left out), parsed as read() would."""
        with self._lock:
            lines = [b.decode() for b in self.pending]
        rows, _ = _read_lines([",".join(COLUMNS)] + [ln for ln in lines if not ln.startswith("stamp,kind,")], "memory")
        return rows

    def close(self):
        with self._lock:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None


def _parse(row: Dict[str, str]) -> Dict:
    out: Dict = {}
    for k, v in row.items():
        if k in ("kind", "cause", "reason", "strategy", "frame", "predictor"):
            out[k] = v or ""
        elif k in ("attempt", "track_id"):
            out[k] = int(v) if v else None
        elif k == "success":
            out[k] = v == "1"
        else:
            out[k] = float(v) if v else math.nan
    return out


def _read_lines(lines: Iterable[str], where: str):
    """(rows, skipped) of a pick log's lines, the header first."""
    rows: List[Dict] = []
    skipped = 0
    it = iter(lines)
    first = next(it, None)
    if first is None:
        return rows, 0
    header = next(csv.reader([first.rstrip("\n")]), [])
    cols = tuple(header)
    if len(cols) < FIRST_COLUMNS or cols != COLUMNS[:len(cols)]:
        raise ValueError(f"{where}: not a pick log (header {header})")
    missing = [""] * (len(COLUMNS) - len(cols))
    for line in it:
        line = line.rstrip("\n")
        if not line:
            continue
        try:
            values = next(csv.reader([line], strict=True))
            if len(values) != len(cols):
                raise ValueError("wrong column count")
            row = _parse(dict(zip(COLUMNS, values + missing)))
            if row["kind"] not in KINDS:
                raise ValueError("unknown kind")
        except (csv.Error, ValueError, StopIteration):
            skipped += 1
            continue
        rows.append(row)
    return rows, skipped


def read_log(path: str):
    """(rows, skipped): the rows (dicts, typed, with every column) of a pick log, and the number
    of lines skipped (cut by a crash, or garbled: wrong column count, bad numbers, a quote left
    open). A log from before the last columns were added reads with those cells empty (NaN)."""
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        return _read_lines(f, path)


def unlogged(events: Iterable, rows: List[Dict]) -> List:
    """The acknowledged rows a log lost: every event (kind, attempt, track_id, stamp) the
    controller announced on ~pick_events (it logs a row before it publishes its event) that no
    row of `rows` matches (same kind, attempt, track and stamp to the microsecond)."""
    key = lambda k, a, t, s: (k, a, t, round(float(s), 6))  # noqa: E731
    have = {}
    for r in rows:
        k = key(r["kind"], r["attempt"], r["track_id"], r["stamp"])
        have[k] = have.get(k, 0) + 1
    lost = []
    for e in events:
        k = key(*e)
        if have.get(k, 0) > 0:
            have[k] -= 1
        else:
            lost.append(tuple(e))
    return lost


def read(path: str) -> List[Dict]:
    """The rows of a pick log (read_log without the count of skipped lines)."""
    return read_log(path)[0]


def _paired(a: Optional[Dict], r: Dict, success, cause: str, reason: str) -> Dict:
    """One attempt (its row `a`, None for a refusal before a goal) with its end: result row `r`
    (or the attempt itself for one that never ended)."""
    src = a if a is not None else r
    c = src.get("_correction")
    goal = (src["pred_x"], src["pred_y"], src["pred_z"])
    return {"attempt": r["attempt"], "track_id": r["track_id"], "sent": a["stamp"] if a else None,
            "result": r["stamp"], "success": success, "cause": cause, "reason": reason,
            "strategy": src["strategy"],
            "predicted": goal if c is None else (c["pred_x"], c["pred_y"], c["pred_z"]),
            "goal_predicted": goal if c is not None else None,
            "predicted_time": src["predicted_time"], "horizon": src["horizon"],
            "close_gripper_time": src["close_gripper_time"], "frame": src["frame"],
            "track_age": src["track_age"], "fresh_hits": src["fresh_hits"], "predictor": src["predictor"],
            "target_reached": r["target_reached"] if r is not a else math.nan}


def _unfinished(a: Dict) -> Dict:
    return _paired(a, a, False, "other", "no result logged (the controller stopped during the pick)")


def pair_attempts(rows: List[Dict], running: bool = False) -> List[Dict]:
    """Attempts paired with their results: one dict per result row, with the attempt row's
    stamp as `sent` (None for a refusal before a goal was sent) and its prediction; an attempt
    whose result never came (the controller died during the pick) ends as a failure ("other").
    Attempt numbers restart with a restarted controller: pairing is within each start.
    running: the last controller is still running (a pick of its still open is left out)."""
    out, open_attempt = [], {}
    for r in rows:
        if r["kind"] == "start":
            out.extend(_unfinished(a) for a in open_attempt.values())
            open_attempt = {}
        elif r["kind"] == "attempt":
            open_attempt[r["attempt"]] = dict(r)
        elif r["kind"] == "correction":
            if r["attempt"] in open_attempt:
                open_attempt[r["attempt"]]["_correction"] = r
        elif r["kind"] == "result":
            a: Optional[Dict] = open_attempt.pop(r["attempt"], None)
            out.append(_paired(a, r, r["success"], r["cause"], r["reason"]))
    if not running:
        out.extend(_unfinished(a) for a in open_attempt.values())
    return out
