"""The station's pick log (ROS-free): every pick attempt and every bottle that passed, one CSV row
each, appended and synced to disk as it happens, so a crash of any node (or of the machine) loses
at most the row being written.

Why CSV and not SQLite: the log is append-only and read whole by the report; a line-oriented
text file survives a kill -9 in the middle of a write with only its last line cut (which
:func:`read` skips), can be followed with `tail -f`, and needs no schema migration. Each row is
written with one write() of the whole line; attempts, results and starts are also fsync'ed
(a machine crash keeps them), passed bottles not (they are written from the camera callback).

Rows (column `kind`):
    attempt  a pick goal was sent: the target track, the predicted lip (tracking frame) and the
             sim time it is predicted there, the horizon, the close time, the strategy, and what
             the camera had of the target then: track_age (s from its last detection to the
             newest frame), fresh_hits (its detections since the camera came back from the
             last pick)
    result   how the attempt ended: success (as the controller saw it), cause, reason; also a
             refusal before any goal was sent (attempt columns then empty)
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
           "track_age", "fresh_hits")
KINDS = ("start", "attempt", "result", "passed", "note", "correction")
FIRST_COLUMNS = 15  # a log's header has at least these (logs from before track_age, fresh_hits were added)


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


class PickLog:
    """Append-only CSV at `path` (made with its header if new; appended to if it exists, as after
    a restart). Thread-safe."""

    def __init__(self, path: str):
        self.path = os.path.abspath(os.path.expanduser(path))
        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        new = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
        self._lock = threading.Lock()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if not new:
            self._repair_tail()
        if new:
            self._write_line(COLUMNS)

    def _repair_tail(self):
        """A crash mid-write leaves a last line without its newline: end it, so the next row
        starts on its own line (read() drops the cut one)."""
        with open(self.path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return
            f.seek(-1, os.SEEK_END)
            last = f.read(1)
        if last != b"\n":
            os.write(self._fd, b"\n")

    def _write_line(self, values: Iterable, sync: bool = True):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(list(values))
        data = buf.getvalue().encode()
        with self._lock:
            os.write(self._fd, data)
            if sync:
                os.fsync(self._fd)

    def write(self, kind: str, stamp: float, sync: Optional[bool] = None, **fields) -> None:
        """Append a row. Once write() returns the row survives the process's death (the kernel has
        it); `sync` (default: all rows but "passed") also waits for the disk, so it survives the
        machine's. "passed" rows come from the camera frame callback, where an fsync's tens of
        milliseconds on a slow disk would hold up perception."""
        if kind not in KINDS:
            raise ValueError(f"unknown pick log row kind {kind!r} (one of {KINDS})")
        unknown = set(fields) - set(COLUMNS)
        if unknown:
            raise ValueError(f"unknown pick log columns {sorted(unknown)}")
        row = dict(fields, kind=kind, stamp=stamp)
        self._write_line((_cell(row.get(c)) for c in COLUMNS), kind != "passed" if sync is None else sync)

    def close(self):
        with self._lock:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None


def _parse(row: Dict[str, str]) -> Dict:
    out: Dict = {}
    for k, v in row.items():
        if k in ("kind", "cause", "reason", "strategy", "frame"):
            out[k] = v or ""
        elif k in ("attempt", "track_id"):
            out[k] = int(v) if v else None
        elif k == "success":
            out[k] = v == "1"
        else:
            out[k] = float(v) if v else math.nan
    return out


def read(path: str) -> List[Dict]:
    """The rows (dicts, typed, with every column) of a pick log; rows cut by a crash (wrong
    column count, bad numbers) are skipped. A log from before the last columns were added reads
    with those cells empty (NaN)."""
    rows = []
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r, None)
        if header is None:
            return rows
        cols = tuple(header)
        if len(cols) < FIRST_COLUMNS or cols != COLUMNS[:len(cols)]:
            raise ValueError(f"{path}: not a pick log (header {header})")
        missing = [""] * (len(COLUMNS) - len(cols))
        for values in r:
            if len(values) != len(cols):
                continue
            try:
                row = _parse(dict(zip(COLUMNS, values + missing)))
            except ValueError:
                continue
            if row["kind"] in KINDS:
                rows.append(row)
    return rows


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
            "track_age": src["track_age"], "fresh_hits": src["fresh_hits"]}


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
