"""The operator panel (offscreen Qt): a click on a marked bottle asks to pick that one."""
import os

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
QtWidgets = pytest.importorskip("PyQt5.QtWidgets")
from PyQt5 import QtCore  # noqa: E402
from PyQt5.QtTest import QTest  # noqa: E402

from ur5e_controller.panel import PanelModel, PanelWindow  # noqa: E402


@pytest.fixture(scope="module")
def app():
    return QtWidgets.QApplication.instance() or QtWidgets.QApplication([])


def test_track_at_picks_the_nearest_within_reach():
    m = PanelModel(max_click_distance=30)
    m.set_tracks([(3, 100, 100), (7, 150, 100), (9, float("nan"), 5)])
    assert m.track_at(110, 102) == 3
    assert m.track_at(140, 100) == 7
    assert m.track_at(400, 400) is None


def test_a_click_on_a_bottle_picks_it(app):
    picked = []
    m = PanelModel()
    w = PanelWindow(m, on_pick=lambda i: (picked.append(i) or True, f"picking {i}"))
    w.image.show_image(np.zeros((480, 640, 3), np.uint8))
    m.set_tracks([(12, 200.0, 300.0), (13, 420.0, 120.0)])
    w.show()
    QTest.mouseClick(w.image, QtCore.Qt.LeftButton, pos=QtCore.QPoint(421, 118))
    QTest.mouseClick(w.image, QtCore.Qt.LeftButton, pos=QtCore.QPoint(600, 470))
    assert picked == [13]
    assert "no bottle" in w.message.text()
    w.status_ready.emit({"mode": "manual", "state": "picking", "target_id": 13, "progress": 3, "message": "",
                         "attempts": 1, "successes": 0})
    app.processEvents()
    assert w.progress.value() == 3 and "bottle 13" in w.state.text()


def test_a_scaled_image_maps_clicks_back_to_image_pixels(app):
    picked = []
    m = PanelModel()
    w = PanelWindow(m, on_pick=lambda i: (picked.append(i) or True, ""))
    w.image.show_image(np.zeros((960, 1280, 3), np.uint8), max_w=640, max_h=480)  # shown at half size
    m.set_tracks([(5, 1000.0, 800.0)])
    QTest.mouseClick(w.image, QtCore.Qt.LeftButton, pos=QtCore.QPoint(500, 400))
    assert picked == [5]
