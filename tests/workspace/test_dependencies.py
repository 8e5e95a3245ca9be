"""The workspace's dependency rules (issue 21; docs/architecture.md):

- the cell side (what a real cell runs) never imports or declares the simulator, the tooling or
  the heavy tooling libraries: each of its modules imports in a fresh interpreter in which they
  cannot be imported (the failure names the import chain);
- no cycle among the workspace's packages, and no cell-side package declares a simulation or
  tooling package (package.xml) or names one in a launch file;
- every third-party module a package's Python imports is declared in its package.xml (tests'
  imports as test_depend), by its rosdep key.
No roscore; the workspace is sourced (make test) for the message modules.
"""
from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from typing import Dict, List, Set

import pytest

from conftest import SRC

#: what a real cell runs
CELL = ["ur5e_description", "robotiq_2f85_description", "wrist_camera_description", "base_station_description",
        "conveyor_belt_description", "ur5e_station_description", "ur5e_station_msgs", "control_msgs", "ur_dashboard_msgs",
        "ur5e_motion", "ur5e_calibration", "ur5e_controller"]
#: the simulation side and the tooling side: they may use the cell side, never the reverse
SIM = ["ur5e_pybullet", "model_spawner"]
TOOLS = ["ur5e_station_tools"]
#: never imported by the cell side
FORBIDDEN = ["ur5e_pybullet", "model_spawner", "ur5e_station_tools", "torch", "matplotlib", "motmetrics", "pandas"]

#: third-party Python modules -> their rosdep keys (pip-only ones: catkin_ws/rosdep.yaml)
ROSDEP = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "cv2": "python3-opencv", "yaml": "python3-yaml",
    "rospkg": "python3-rospkg", "PyQt5": "python3-pyqt5", "matplotlib": "python3-matplotlib",
    "pandas": "python3-pandas", "tqdm": "python3-tqdm", "hypothesis": "python3-hypothesis",
    "pytest": "python3-pytest", "catkin_pkg": "python3-catkin-pkg", "rosgraph": "rosgraph", "rostest": "rostest",
    "pybullet": "python3-pybullet-pip", "ruckig": "python3-ruckig-pip", "onnxruntime": "python3-onnxruntime-pip",
    "onnx": "python3-onnx-pip", "torch": "python3-torch-pip", "motmetrics": "python3-motmetrics-pip",
    "mss": "python3-mss-pip", "xacro": "xacro", "ultralytics": None,  # optional, never installed: said in docs
    "conftest": None, "stationlib": None,
}
#: ROS Python modules whose package has another name
ROS_MODULES = {"tf2_ros": "tf2_ros", "cv_bridge": "cv_bridge", "image_geometry": "image_geometry", "rosnode": "rosnode",
               "roslaunch": "roslaunch", "rosbag": "rosbag", "rosservice": "rosservice", "rostopic": "rostopic",
               "rosparam": "rosparam", "rospy": "rospy", "actionlib": "actionlib", "tf2_geometry_msgs": "tf2_geometry_msgs",
               "genpy": "genpy", "rosgraph": "rosgraph", "rosmsg": "rosmsg", "roslib": "roslib"}


def packages() -> Dict[str, str]:
    out = {}
    for name in sorted(os.listdir(SRC)):
        if os.path.isfile(os.path.join(SRC, name, "package.xml")):
            out[name] = os.path.join(SRC, name)
    return out


def declared(pkg_dir: str) -> Dict[str, Set[str]]:
    """{'run': build/exec/depend keys, 'test': test_depend keys} of a package.xml."""
    root = ET.parse(os.path.join(pkg_dir, "package.xml")).getroot()
    run = {e.text.strip() for tag in ("depend", "exec_depend", "build_depend", "build_export_depend", "buildtool_depend")
           for e in root.findall(tag)}
    return {"run": run, "test": {e.text.strip() for e in root.findall("test_depend")}}


def python_files(pkg_dir: str, tests: bool) -> List[str]:
    out = []
    for d, dirs, files in os.walk(pkg_dir):
        dirs[:] = [x for x in dirs if not x.startswith(".")]
        in_test = os.path.relpath(d, pkg_dir).split(os.sep)[0] == "test"
        if in_test != tests:
            continue
        for f in files:
            p = os.path.join(d, f)
            if f.endswith(".py") and f != "setup.py":
                out.append(p)
            elif not os.path.splitext(f)[1] and os.access(p, os.X_OK):
                with open(p, "rb") as fh:
                    if b"python" in fh.readline():
                        out.append(p)
    return out


def imported_modules(path: str) -> Set[str]:
    """Top-level names of the absolute imports anywhere in a file (functions included)."""
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def key_of(module: str, own: str, ws: Dict[str, str]):
    """The rosdep key a module needs, None for none (stdlib, the package itself)."""
    if module in sys.stdlib_module_names or module == "__future__" or module == own:
        return None
    if module in ws or module.endswith("_msgs") or module in ("std_srvs", "actionlib_msgs"):
        return module
    if module in ROS_MODULES:
        return ROS_MODULES[module]
    if module not in ROSDEP:
        raise AssertionError(f"no rosdep key known for the module {module!r}: add it to ROSDEP in {__file__}")
    return ROSDEP[module]


def test_the_sides_cover_the_workspace():
    assert sorted(CELL + SIM + TOOLS) == sorted(packages()), \
        "every package is on one side (update the lists here and docs/architecture.md)"


@pytest.mark.parametrize("pkg", sorted(packages()))
def test_package_xml_declares_every_import(pkg):
    ws = packages()
    d = declared(ws[pkg])
    gaps = []
    for tests, have, what in ((False, d["run"], "depend/exec_depend"), (True, d["run"] | d["test"], "test_depend")):
        for path in python_files(ws[pkg], tests):
            for m in sorted(imported_modules(path)):
                if os.path.exists(os.path.join(os.path.dirname(path), m + ".py")):
                    continue  # a module beside the script (the rostests' stationtest.py)
                key = key_of(m, pkg, ws)
                if key is not None and key not in have:
                    gaps.append(f"{os.path.relpath(path, ws[pkg])} imports {m}: add <{what}>{key}</...>")
    assert not gaps, f"{pkg}/package.xml misses:\n  " + "\n  ".join(sorted(set(gaps)))


def test_no_package_cycle_and_the_cell_side_declares_neither_simulator_nor_tools():
    ws = packages()
    deps = {p: (declared(d)["run"] & set(ws)) - {p} for p, d in ws.items()}
    for p in CELL:
        bad = deps[p] & set(SIM + TOOLS)
        assert not bad, f"the cell-side package {p} declares {sorted(bad)} in its package.xml"
    for p in SIM:
        assert not deps[p] & set(TOOLS), f"the simulator package {p} declares the tooling {sorted(deps[p] & set(TOOLS))}"
    state: Dict[str, int] = {}

    def visit(p, path):
        if state.get(p) == 1:
            raise AssertionError("package cycle: " + " -> ".join(path + [p]))
        if state.get(p) == 2:
            return
        state[p] = 1
        for q in sorted(deps[p]):
            visit(q, path + [p])
        state[p] = 2

    for p in sorted(ws):
        visit(p, [])


@pytest.mark.parametrize("pkg", CELL)
def test_cell_side_launch_files_name_no_simulator_or_tool_package(pkg):
    bad = []
    for d, _, files in os.walk(os.path.join(SRC, pkg)):
        for f in files:
            if f.endswith((".launch", ".xml", ".xacro")) and f != "package.xml":
                text = open(os.path.join(d, f)).read()
                for other in SIM + TOOLS:
                    if re.search(rf"\(find {other}\)|pkg=\"{other}\"|package://{other}/", text):
                        bad.append(f"{os.path.relpath(os.path.join(d, f), SRC)} names {other}")
    assert not bad, "\n".join(bad)


# A meta path finder that refuses the forbidden modules and says who asked for them: the chain of
# modules executing their top level when the import came.
_BLOCKER = r"""
import importlib, json, runpy, sys, traceback

FORBIDDEN = set(json.loads(sys.argv[1]))


def chain():
    out, f = [], sys._getframe(2)
    while f is not None:
        if f.f_code.co_name == "<module>":
            out.append(f.f_globals.get("__name__") or f.f_code.co_filename)
        f = f.f_back
    return " <- ".join(out)


class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in FORBIDDEN:
            raise ImportError(f"forbidden import of {name!r} by: {chain()}")
        return None


sys.meta_path.insert(0, Blocker())
failed = []
for target in json.loads(sys.argv[2]):
    try:
        if target.endswith(".py") or "/" in target:
            runpy.run_path(target, run_name="__not_main__")
        else:
            importlib.import_module(target)
    except ImportError as e:
        failed.append(f"{target}: {e}")
    except Exception as e:  # noqa: BLE001  (anything else is not this test's business, but say it)
        failed.append(f"{target}: raised {type(e).__name__} on import: {e}")
print(json.dumps(failed))
"""


def _cell_modules() -> List[str]:
    """Dotted names of every cell-side Python module, and the paths of its node scripts."""
    out = []
    for pkg in CELL:
        src = os.path.join(SRC, pkg, "src")
        for d, _, files in os.walk(src):
            for f in sorted(files):
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(d, f), src)[:-3].replace(os.sep, ".")
                    out.append(rel[: -len(".__init__")] if rel.endswith(".__init__") else rel)
        nodes = os.path.join(SRC, pkg, "nodes")
        if os.path.isdir(nodes):
            out += [os.path.join(nodes, f) for f in sorted(os.listdir(nodes))]
    return out


def test_the_cell_side_imports_without_simulator_tools_torch_or_plotting():
    mods = _cell_modules()
    assert len(mods) > 40, mods
    r = subprocess.run([sys.executable, "-c", _BLOCKER, json.dumps(FORBIDDEN), json.dumps(mods)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    failed = json.loads(r.stdout.strip().splitlines()[-1])
    assert not failed, "cell-side modules that need a forbidden module:\n  " + "\n  ".join(failed)


def test_the_blocker_catches_a_forbidden_import_and_names_the_chain(tmp_path):
    """The test above can fail: a module that imports ur5e_pybullet through another is caught."""
    (tmp_path / "cell_a.py").write_text("import cell_b\n")
    (tmp_path / "cell_b.py").write_text("import ur5e_pybullet.simulation\n")
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    r = subprocess.run([sys.executable, "-c", _BLOCKER, json.dumps(FORBIDDEN), json.dumps(["cell_a"])],
                       capture_output=True, text=True, timeout=60, env=env)
    failed = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(failed) == 1 and "ur5e_pybullet" in failed[0] and "cell_b <- cell_a" in failed[0], failed


TRUTH = (r"ur5e_pybullet|import torch|sim/ground_truth|sim/bottle_events|sim/camera_mount_truth|sim/camera_published"
         r"|BottleState|BottleEvent")


def test_the_cell_side_sources_name_neither_the_simulator_nor_torch_nor_ground_truth():
    """The issue's grep: no 'ur5e_pybullet' and no 'import torch' in the cell side's non-test
    Python; and none of it names the simulator's ground truth (its topics, services, messages)."""
    hits = []
    for pkg in CELL:
        if pkg == "ur5e_station_msgs":  # defines the ground truth's messages (for the simulator)
            continue
        for path in python_files(os.path.join(SRC, pkg), tests=False):
            for i, line in enumerate(open(path), 1):
                if re.search(TRUTH, line):
                    hits.append(f"{os.path.relpath(path, SRC)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_every_pip_only_key_is_in_the_workspaces_rosdep_file():
    import yaml

    with open(os.path.join(os.path.dirname(SRC), "rosdep.yaml")) as f:
        keys = set(yaml.safe_load(f))
    used = {k for d in packages().values() for k in declared(d)["run"] | declared(d)["test"] if k.endswith("-pip")}
    assert used, "no pip-only key is used: the test checks nothing"
    assert used <= keys, f"catkin_ws/rosdep.yaml lacks {sorted(used - keys)}"
    assert {v for v in ROSDEP.values() if v and v.endswith("-pip")} <= keys
