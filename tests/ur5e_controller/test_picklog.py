"""The pick log: rows on disk as they are written, a crash loses at most the row being written,
a restart appends, attempts pair with their results."""
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from ur5e_controller import picklog as PL


def test_rows_round_trip_with_types(tmp_path):
    p = tmp_path / "log.csv"
    log = PL.PickLog(str(p))
    log.write("start", 1.0, reason="controller started")
    log.write("attempt", 2.5, attempt=1, track_id=7, strategy="wait", pred_x=0.1, pred_y=-0.2, pred_z=0.9,
              predicted_time=4.25, horizon=1.75, close_gripper_time=4.5, frame="base", track_age=0.0667,
              fresh_hits=5, predictor="arc: fallback: constant velocity (no fit yet)")
    log.write("result", 6.0, attempt=1, track_id=7, success=False, cause="grasp", reason='closed on "nothing", 0 mm',
              target_reached=4.05)
    log.write("passed", 7.0, track_id=8, reason="not chosen")
    rows = PL.read(str(p))
    assert [r["kind"] for r in rows] == ["start", "attempt", "result", "passed"]
    a, r = rows[1], rows[2]
    assert a["attempt"] == 1 and a["track_id"] == 7 and a["pred_y"] == -0.2 and a["predicted_time"] == 4.25
    assert a["track_age"] == 0.0667 and a["fresh_hits"] == 5
    q = PL.pair_attempts(rows)[0]
    assert q["sent"] == 2.5 and q["track_age"] == 0.0667 and q["fresh_hits"] == 5
    assert q["predictor"] == "arc: fallback: constant velocity (no fit yet)"  # a comma-free text cell
    assert q["target_reached"] == 4.05, "the result row's time at the grasp pose"
    assert r["success"] is False and r["reason"] == 'closed on "nothing", 0 mm' and math.isnan(r["pred_x"])
    with pytest.raises(ValueError, match="kind"):
        log.write("teleport", 1.0)
    with pytest.raises(ValueError, match="columns"):
        log.write("result", 1.0, colour="red")


def test_a_killed_writer_loses_nothing_written_and_a_restart_appends(tmp_path):
    """kill -9 of a process writing rows as fast as it can: every complete row is there; the
    next writer repairs the cut line and appends after it."""
    p = tmp_path / "log.csv"
    code = (f"import sys; sys.path[:0] = {sys.path!r}\n"
            "from ur5e_controller.picklog import PickLog\n"
            f"log = PickLog({str(p)!r})\n"
            "i = 0\n"
            "while True:\n"
            "    i += 1\n"
            "    log.write('passed', float(i), track_id=i, reason='x' * 200)\n"
            "    print(i, flush=True)\n")  # acknowledged
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    acked = []
    t0 = time.time()
    while len(acked) < 100 and time.time() - t0 < 30:
        acked.append(int(proc.stdout.readline()))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    acked += [int(x) for x in proc.stdout.read().split()]
    rows, skipped = PL.read_log(str(p))
    assert len(acked) >= 100, "the writer wrote too little before the kill"
    ids = [r["track_id"] for r in rows]
    assert ids == list(range(1, len(ids) + 1)), "rows lost or out of order"
    assert set(acked) <= set(ids), f"acknowledged rows lost: {sorted(set(acked) - set(ids))[:5]}"
    assert skipped <= 1, "at most the row being written is cut"
    # simulate a cut line, then restart: the new rows start on their own line
    with open(p, "a") as f:
        f.write("1.0,passed,,99")
    log = PL.PickLog(str(p))
    log.write("start", 100.0, reason="restarted")
    rows2 = PL.read(str(p))
    assert len(rows2) == len(rows) + 1 and rows2[-1]["kind"] == "start"
    with open(p) as f:
        assert f.readline().startswith("stamp,kind,"), "the header must be written once, at the top"
        assert sum(1 for line in f if line.startswith("stamp,")) == 0


def test_attempts_pair_with_results_across_a_restart(tmp_path):
    p = tmp_path / "log.csv"
    log = PL.PickLog(str(p))
    log.write("start", 0.0)
    log.write("attempt", 1.0, attempt=1, track_id=3, pred_x=0.1, pred_y=0.2, pred_z=0.9, predicted_time=2.0)
    log.write("result", 3.0, attempt=1, track_id=3, success=True)
    log.write("result", 4.0, attempt=2, track_id=4, success=False, cause="reach", reason="out of reach")
    log.write("attempt", 5.0, attempt=3, track_id=5, predicted_time=6.0)
    # the controller dies here; a new one starts and counts from 1 again
    log.write("start", 9.0)
    log.write("attempt", 10.0, attempt=1, track_id=9, predicted_time=11.0)
    log.write("result", 12.0, attempt=1, track_id=9, success=True)
    picks = PL.pair_attempts(PL.read(str(p)))
    by = {(q["track_id"]): q for q in picks}
    assert len(picks) == 4
    assert by[3]["sent"] == 1.0 and by[3]["success"] and by[3]["predicted"] == (0.1, 0.2, 0.9)
    assert by[4]["sent"] is None and by[4]["cause"] == "reach"
    assert not by[5]["success"] and "stopped" in by[5]["reason"] and by[5]["cause"] == "other"
    assert by[9]["sent"] == 10.0 and by[9]["success"]
    # a pick still running when the log is read (the controller alive) is left out, not failed
    log.write("attempt", 13.0, attempt=2, track_id=10, predicted_time=14.0)
    assert 10 not in {q["track_id"] for q in PL.pair_attempts(PL.read(str(p)), running=True)}
    assert 10 in {q["track_id"] for q in PL.pair_attempts(PL.read(str(p)))}


def test_not_a_pick_log_is_an_error(tmp_path):
    p = tmp_path / "other.csv"
    p.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="not a pick log"):
        PL.read(str(p))


def test_a_log_from_before_the_last_columns_reads(tmp_path):
    """A log written before track_age and fresh_hits were added (its header a prefix of the
    columns) still reads; the missing cells are NaN."""
    p = tmp_path / "old.csv"
    old = PL.COLUMNS[:PL.FIRST_COLUMNS]
    p.write_text(",".join(old) + "\n" + "2.5,attempt,1,7,0,,,wait,0.1,-0.2,0.9,4.25,1.75,4.5,base\n"
                 + "2.6,attempt,2,8,0,,,wait,0.1\n")   # a cut row: skipped
    rows = PL.read(str(p))
    assert len(rows) == 1 and rows[0]["track_id"] == 7 and rows[0]["frame"] == "base"
    assert math.isnan(rows[0]["track_age"]) and math.isnan(rows[0]["fresh_hits"]) and rows[0]["predictor"] == ""
    q = PL.pair_attempts(rows)[0]   # unfinished: no result logged
    assert q["cause"] == "other" and math.isnan(q["track_age"]) and math.isnan(q["fresh_hits"])


def test_a_correction_in_flight_is_what_the_pairing_reports_as_predicted(tmp_path):
    log = PL.PickLog(str(tmp_path / "p.csv"))
    log.write("start", 1.0, reason="controller started")
    log.write("attempt", 2.0, attempt=1, track_id=4, strategy="follow", pred_x=0.1, pred_y=-0.5, pred_z=0.25,
              predicted_time=3.2, horizon=1.2, close_gripper_time=0.0, frame="base")
    log.write("correction", 2.4, attempt=1, track_id=4, strategy="follow", pred_x=0.102, pred_y=-0.496, pred_z=0.25,
              predicted_time=3.2, horizon=1.2, close_gripper_time=0.0, frame="base", reason="corrected")
    log.write("result", 4.0, attempt=1, track_id=4, success=True)
    log.write("attempt", 5.0, attempt=2, track_id=6, strategy="follow", pred_x=0.2, pred_y=-0.5, pred_z=0.25,
              predicted_time=6.2, horizon=1.2, close_gripper_time=0.0, frame="base")
    log.write("correction", 5.5, attempt=9, track_id=6, pred_x=9.0, pred_y=9.0, pred_z=9.0)  # another attempt's: ignored
    log.write("result", 7.0, attempt=2, track_id=6, success=False, cause="grasp")
    log.close()
    a, b = PL.pair_attempts(PL.read(str(tmp_path / "p.csv")))
    assert a["predicted"] == pytest.approx((0.102, -0.496, 0.25)) and a["goal_predicted"] == pytest.approx((0.1, -0.5, 0.25))
    assert b["predicted"] == pytest.approx((0.2, -0.5, 0.25)) and b["goal_predicted"] is None


def test_a_cut_inside_a_quoted_field_costs_only_its_own_line_and_is_counted(tmp_path):
    p = tmp_path / "log.csv"
    log = PL.PickLog(str(p))
    log.write("start", 1.0, reason="controller started")
    log.close()
    with open(p, "a") as f:
        f.write('3.0,result,1,7,0,grasp,"closed on nothing, then the power went\n')  # quote left open
        f.write(",".join(["4.0", "passed", "", "8", "", "timing"] + [""] * (len(PL.COLUMNS) - 6)) + "\n")
        f.write("garbage line\n")
    log = PL.PickLog(str(p))
    log.write("passed", 5.0, track_id=9, reason='a "quoted"\nreason on two lines')
    rows, skipped = PL.read_log(str(p))
    assert [(r["kind"], r["stamp"]) for r in rows] == [("start", 1.0), ("passed", 4.0), ("passed", 5.0)]
    assert skipped == 2
    assert rows[-1]["reason"] == 'a "quoted" reason on two lines', "a row is one line"


def test_a_cut_last_line_is_truncated_on_open(tmp_path):
    p = tmp_path / "log.csv"
    PL.PickLog(str(p)).write("start", 1.0)
    good = p.stat().st_size
    with open(p, "a") as f:
        f.write('2.0,result,1,7,0,grasp,"cut')
    PL.PickLog(str(p))
    assert p.stat().st_size == good and p.read_bytes().endswith(b"\n")


def test_a_full_disk_keeps_the_rows_in_memory_and_never_raises():
    log = PL.PickLog("/dev/full")  # every write: ENOSPC
    log.write("start", 1.0, reason="controller started")
    log.write("result", 2.0, attempt=1, track_id=3, success=True)
    assert log.error and "No space" in log.error and "kept in memory" in log.error, log.error
    assert [r["kind"] for r in log.memory_rows()] == ["start", "result"] and log.in_memory


def test_an_unopenable_log_lives_in_memory(tmp_path):
    (tmp_path / "file").write_text("not a directory")
    log = PL.PickLog(str(tmp_path / "file" / "log.csv"))
    log.write("start", 1.0)
    assert log.error.startswith("cannot open the pick log") and log.memory_rows()[0]["kind"] == "start"


def test_a_short_write_then_a_refusal_is_undone_and_written_later_in_order(tmp_path, monkeypatch):
    """The disk takes half a row, then refuses (ENOSPC): the half row is cut off, nothing is
    glued to it, and once the disk takes rows again the kept ones go out first, in order."""
    p = tmp_path / "log.csv"
    log = PL.PickLog(str(p))
    log.write("start", 1.0)
    real_write, state = os.write, {"calls": 0, "full": True}

    def flaky(fd, data):
        if fd != log._fd or not state["full"]:
            return real_write(fd, data)
        state["calls"] += 1
        if state["calls"] == 1:
            return real_write(fd, bytes(data[:len(data) // 2]))  # a short write
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "write", flaky)
    log.write("attempt", 2.0, attempt=1, track_id=5)
    log.write("result", 3.0, attempt=1, track_id=5, success=True)
    assert len(log.pending) == 2 and "No space" in log.error
    rows, skipped = PL.read_log(str(p))
    assert [r["kind"] for r in rows] == ["start"] and skipped == 0, "the half row was left in the file"
    state["full"] = False
    log.write("passed", 4.0, track_id=6)
    assert log.error is None and not log.pending
    rows, skipped = PL.read_log(str(p))
    assert [r["kind"] for r in rows] == ["start", "attempt", "result", "passed"] and skipped == 0


def test_an_announced_event_without_its_row_is_found_lost(tmp_path):
    p = str(tmp_path / "log.csv")
    log = PL.PickLog(p)
    log.write("attempt", 10.123456789, attempt=1, track_id=4)
    log.write("result", 12.5, attempt=1, track_id=4, success=True)
    log.write("passed", 13.0, attempt=1, track_id=5, reason="not reachable")
    log.close()
    rows = PL.read(p)
    heard = [("attempt", 1, 4, 10.123456789), ("result", 1, 4, 12.5), ("passed", 1, 5, 13.0)]
    assert PL.unlogged(heard, rows) == []
    # a row the log does not hold; the same event twice needs two rows; another track is another row
    lost = PL.unlogged(heard + [("result", 2, 6, 20.0), ("result", 1, 4, 12.5), ("passed", 1, 7, 13.0)], rows)
    assert lost == [("result", 2, 6, 20.0), ("result", 1, 4, 12.5), ("passed", 1, 7, 13.0)]
