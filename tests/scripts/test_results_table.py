"""scripts/results_table: every row finds its figure in results/*.json, and the README's table is
the one the JSON files make (no figure typed in by hand)."""
import importlib.machinery
import importlib.util
import json
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _load(name):
    """A script of scripts/ (no .py suffix) as a module."""
    path = os.path.join(ROOT, "scripts", name)
    loader = importlib.machinery.SourceFileLoader(name.replace("-", "_"), path)
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def results_table():
    return _load("results_table")


def test_lookup_takes_a_key_with_a_dot_as_one_name_before_a_path(results_table):
    result = {"idf1_camera_0.40m": 0.99, "backends": {"onnx": {"ap50": 0.98}}}
    assert results_table.lookup(result, "idf1_camera_0.40m") == 0.99
    assert results_table.lookup(result, "backends.onnx.ap50") == 0.98
    assert results_table.lookup(result, "backends.torch.ap50") is None
    assert results_table.lookup(result, "missing") is None
    assert results_table.lookup({"a": 1}, "a.b") is None


def test_every_row_of_a_saved_bench_finds_its_figure(results_table):
    missing = []
    for bench, key, *_ in results_table.ROWS:
        path = os.path.join(ROOT, "results", f"{bench}.json")
        if not os.path.exists(path):
            continue  # a bench not run yet shows "not measured yet", as it should
        with open(path) as f:
            result = json.load(f)["result"]
        if results_table.lookup(result, key) is None:
            missing.append(f"{bench}: {key}")
    assert not missing, f"rows whose bench was saved but whose key is not in its JSON: {missing}"


@pytest.mark.parametrize("name,headline", [("README.md", True), ("docs/results.md", False)])
def test_each_table_is_the_one_the_results_make(results_table, name, headline):
    with open(os.path.join(ROOT, name)) as f:
        text = f.read()
    inside = text.split(results_table.BEGIN, 1)[1].split(results_table.END, 1)[0]
    assert inside.strip() == results_table.table(headline=headline).strip(), (
        f"{name}'s results table differs from results/*.json: run scripts/results_table")


def test_every_headline_row_is_a_row(results_table):
    rows = {(r[0], r[1]) for r in results_table.ROWS}
    unknown = [h for h in results_table.HEADLINE if h not in rows]
    assert not unknown, f"HEADLINE names rows that ROWS lacks: {unknown}"
    assert len(results_table.table(headline=True).splitlines()) == 2 + len(results_table.HEADLINE)


def test_a_run_records_the_code_it_started_on(tmp_path):
    """scripts/bench's code_state: the commit, and the tracked files that differ from it (the
    results it writes itself aside): a run from a clone with an edited setting says so."""
    import subprocess

    bench = _load("bench")
    repo = tmp_path / "r"
    (repo / "results").mkdir(parents=True)
    (repo / "a.yaml").write_text("x: 1\n")
    (repo / "results" / "r.json").write_text("{}\n")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run(git + ["add", "-A"], check=True)
    subprocess.run(git + ["commit", "-q", "-m", "x"], check=True)
    head = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    bench.ROOT = str(repo)
    (repo / "results" / "r.json").write_text('{"new": 1}\n')
    assert bench.code_state() == head
    (repo / "a.yaml").write_text("x: 2\n")
    assert bench.code_state() == f"{head} with changes to a.yaml"
    bench.ROOT = str(tmp_path / "nowhere")
    assert bench.code_state() == "unknown"
