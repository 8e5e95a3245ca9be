"""`scripts/bench station --scenario FILE [--seconds S]`: the whole station on a scenario (what
`make demo` runs), printing its report.json; saved as results/station_<scenario name>.json."""
import argparse
import os
import tempfile


def main(argv):
    from station_run import DEFAULT_SCENARIO, run

    ap = argparse.ArgumentParser(prog="scripts/bench station", description=__doc__)
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ap.add_argument("--seconds", type=float, default=0.0, help="sim seconds (default: the scenario's duration)")
    ap.add_argument("--out", default=None, help="report directory (default: a temporary one)")
    a = ap.parse_args(argv)
    name = os.path.splitext(os.path.basename(a.scenario))[0]
    out = a.out or tempfile.mkdtemp(prefix=f"station_{name}_")
    rep = run(a.scenario, out, a.seconds, video_seconds=30.0)
    if rep.get("aborted"):  # not a measurement: say why, keep the report, save nothing
        raise SystemExit(f"station: the run was aborted, nothing saved; its report is in {out}:\n{rep['aborted']}")
    rep.pop("scenario_values", None)
    rep["report_dir"] = out
    rep["_save_name"] = f"station_{name}"
    return rep
