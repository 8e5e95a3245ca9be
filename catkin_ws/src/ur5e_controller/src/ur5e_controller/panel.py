"""The operator panel: the annotated camera image; click a bottle to pick it; the pick's progress.

PanelModel is ROS-free (which track is under a click); PanelWindow is the Qt window (Debian's
PyQt5); PanelNode (in panel_node) wires it to the controller's topics and services. The image is
shown 1:1 (or scaled down to fit), so a click maps back to image pixels exactly.
"""
from __future__ import annotations

import math
import threading
from typing import Callable, List, Optional, Tuple

import numpy as np

try:
    from PyQt5 import QtCore, QtGui, QtWidgets
except ImportError:  # the panel needs Qt; the model does not
    QtCore = QtGui = QtWidgets = None

PROGRESS_TEXT = {0: "", 1: "planned", 2: "moving", 3: "at the bottle", 4: "gripper done", 5: "going home"}


class PanelModel:
    """The latest tracks in image coordinates: [(id, u, v), ...]."""

    def __init__(self, max_click_distance: float = 35.0):
        self.max_click_distance = max_click_distance
        self._lock = threading.Lock()
        self._tracks: List[Tuple[int, float, float]] = []

    def set_tracks(self, tracks: List[Tuple[int, float, float]]) -> None:
        with self._lock:
            self._tracks = [(int(i), float(u), float(v)) for i, u, v in tracks if math.isfinite(u) and math.isfinite(v)]

    def track_at(self, u: float, v: float) -> Optional[int]:
        """The track nearest the pixel (u, v) within max_click_distance, or None."""
        with self._lock:
            best, dist = None, self.max_click_distance
            for i, tu, tv in self._tracks:
                d = math.hypot(tu - u, tv - v)
                if d <= dist:
                    best, dist = i, d
            return best


if QtWidgets is not None:

    class ImageLabel(QtWidgets.QLabel):
        clicked = QtCore.pyqtSignal(float, float)  # image pixel coordinates

        def __init__(self):
            super().__init__()
            self.setObjectName("image")
            self.setAlignment(QtCore.Qt.AlignLeft | QtCore.Qt.AlignTop)
            self.setMinimumSize(320, 240)
            self._scale = 1.0

        def show_image(self, rgb: np.ndarray, max_w: int = 960, max_h: int = 720):
            h, w = rgb.shape[:2]
            self._scale = min(1.0, max_w / w, max_h / h)
            img = QtGui.QImage(np.ascontiguousarray(rgb).data, w, h, 3 * w, QtGui.QImage.Format_RGB888).copy()
            pm = QtGui.QPixmap.fromImage(img)
            if self._scale < 1.0:
                pm = pm.scaled(int(w * self._scale), int(h * self._scale), QtCore.Qt.KeepAspectRatio,
                               QtCore.Qt.SmoothTransformation)
            self.setPixmap(pm)
            self.setFixedSize(pm.size())

        def mousePressEvent(self, ev):
            if ev.button() == QtCore.Qt.LeftButton:
                # pixel centres at integer coordinates: the widget pixel x shows image x / scale
                self.clicked.emit((ev.x() + 0.5) / self._scale - 0.5, (ev.y() + 0.5) / self._scale - 0.5)

    class PanelWindow(QtWidgets.QWidget):
        """Args: model; on_pick(track_id); on_auto(bool); on_home(); on_stop() (each returns
        (ok, message))."""

        image_ready = QtCore.pyqtSignal(object)
        status_ready = QtCore.pyqtSignal(object)

        def __init__(self, model: PanelModel, on_pick: Callable[[int], Tuple[bool, str]],
                     on_auto: Callable[[bool], Tuple[bool, str]] = None, on_home: Callable[[], Tuple[bool, str]] = None,
                     on_stop: Callable[[], Tuple[bool, str]] = None):
            super().__init__()
            self.model, self.on_pick, self.on_auto, self.on_home = model, on_pick, on_auto, on_home
            self.on_stop = on_stop
            self.setWindowTitle("Station panel")
            self.image = ImageLabel()
            self.image.clicked.connect(self._clicked)
            self.state = QtWidgets.QLabel("waiting for the controller ...")
            self.state.setObjectName("state")
            self.progress = QtWidgets.QProgressBar()
            self.progress.setRange(0, 5)
            self.progress.setFormat("%v/5")
            self.message = QtWidgets.QLabel("")
            self.message.setObjectName("message")
            self.message.setWordWrap(True)
            self.auto = QtWidgets.QCheckBox("auto: pick bottles continuously")
            self.auto.setObjectName("auto")
            self.auto.toggled.connect(self._auto)
            home = QtWidgets.QPushButton("home")
            home.clicked.connect(lambda: self._say(*(self.on_home() if self.on_home else (False, "no home service"))))
            self.stop = QtWidgets.QPushButton("STOP")
            self.stop.setObjectName("stop")
            self.stop.setStyleSheet("QPushButton { background: #c62828; color: white; font-weight: bold; }")
            self.stop.setToolTip("cancel the running motion and turn auto mode off (not an emergency stop: "
                                 "use the robot's own for that)")
            self.stop.clicked.connect(lambda: self._say(*(self.on_stop() if self.on_stop else (False, "no stop service"))))
            self.robot = QtWidgets.QLabel("robot: ?")
            self.robot.setObjectName("robot")
            # what the controller chose from the belt it sees (strategy, prediction, observation pose), and why
            self.setup = QtWidgets.QLabel("")
            self.setup.setObjectName("setup")
            self.setup.setWordWrap(True)
            self.setup.setStyleSheet("QLabel { color: #555; }")
            row = QtWidgets.QHBoxLayout()
            row.addWidget(self.stop)
            row.addWidget(self.auto)
            row.addWidget(home)
            row.addWidget(self.robot)
            row.addStretch(1)
            lay = QtWidgets.QVBoxLayout(self)
            lay.setContentsMargins(0, 0, 0, 0)
            lay.addWidget(self.image)
            lay.addWidget(self.state)
            lay.addWidget(self.progress)
            lay.addLayout(row)
            lay.addWidget(self.message)
            lay.addWidget(self.setup)
            self.image_ready.connect(self.image.show_image)
            self.status_ready.connect(self._status)
            self.last_pick: Optional[int] = None

        def _say(self, ok: bool, text: str):
            self.message.setText(("" if ok else "not done: ") + text)

        def _clicked(self, u: float, v: float):
            tid = self.model.track_at(u, v)
            if tid is None:
                self._say(False, f"no bottle at ({u:.0f}, {v:.0f}): click on a marked bottle")
                return
            self.last_pick = tid
            ok, text = self.on_pick(tid)
            self._say(ok, text)

        def _auto(self, on: bool):
            if self.on_auto:
                self._say(*self.on_auto(on))

        def _status(self, st):
            """st: dict with mode, state, target_id, progress, message, attempts, successes, and
            (optional) strategy, robot_ok, robot, speed_scaling, holding, setup, passed, pick_log,
            calibration, drift."""
            self.state.setText(f"{st['mode']} | {st['state']}" + (f" | bottle {st['target_id']}" if st["target_id"] else "")
                               + f" | picked {st['successes']} of {st['attempts']}"
                               + (f" | strategy {st['strategy']}" if st.get("strategy") else "")
                               + (" | holding a bottle" if st.get("holding") else ""))
            if "robot" in st:
                scaling = st.get("speed_scaling", 1.0)
                self.robot.setText(f"robot: {st['robot']} | speed {100 * scaling:.0f} %")
                ok = st.get("robot_ok", True) and scaling >= 0.999
                self.robot.setStyleSheet("" if ok else "QLabel { color: #c62828; font-weight: bold; }")
            self.progress.setValue(int(st["progress"]))
            self.progress.setFormat(f"%v/5 {PROGRESS_TEXT.get(int(st['progress']), '')}")
            if st.get("message"):
                self.message.setText(st["message"])
            if "setup" in st:
                cal = st.get("calibration", "")
                drift = st.get("drift", "")
                self.setup.setText("\n".join(x for x in (st.get("setup", "").replace("; ", "\n"), st.get("passed", ""),
                                                         st.get("pick_log", ""), cal and f"calibration: {cal}",
                                                         drift and f"drift monitor: {drift}") if x))
            self.auto.blockSignals(True)
            self.auto.setChecked(st["mode"] == "auto")
            self.auto.blockSignals(False)
