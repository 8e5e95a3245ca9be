"""Every cv_bridge encoding in, RGB out; bad images give a clear error."""
import numpy as np
import pytest
from cv_bridge import CvBridge
from sensor_msgs.msg import Image

from ur5e_controller.detection.image_conv import ImageError, image_to_rgb

RGB = np.zeros((6, 8, 3), np.uint8)
RGB[..., 0] = 200  # red
RGB[..., 2] = 30


@pytest.mark.parametrize("enc", ["rgb8", "bgr8", "rgba8", "bgra8", "mono8", "mono16", "8UC3", "16UC3", "bgr16", "rgb16"])
def test_encodings(enc):
    b = CvBridge()
    if enc in ("mono8", "mono16"):
        src = RGB[..., 0] if enc == "mono8" else (RGB[..., 0].astype(np.uint16) * 257)
    elif enc in ("rgb8", "8UC3"):
        src = RGB if enc == "rgb8" else RGB[..., ::-1].copy()  # 8UC3 is OpenCV's BGR
    elif enc == "bgr8":
        src = RGB[..., ::-1].copy()
    elif enc == "rgba8":
        src = np.dstack([RGB, np.full(RGB.shape[:2], 255, np.uint8)])
    elif enc == "bgra8":
        src = np.dstack([RGB[..., ::-1], np.full(RGB.shape[:2], 255, np.uint8)])
    elif enc in ("16UC3", "bgr16"):
        src = (RGB[..., ::-1].astype(np.uint16) * 257).copy()
    else:  # rgb16
        src = RGB.astype(np.uint16) * 257
    out = image_to_rgb(b.cv2_to_imgmsg(src, enc), b)
    assert out.shape == (6, 8, 3) and out.dtype == np.uint8
    if enc.startswith("mono"):
        assert np.all(out[..., 0] == out[..., 1])
    else:
        assert out[0, 0, 0] > 150 and out[0, 0, 2] < 60, f"{enc}: channels swapped {out[0, 0]}"


def test_bad_images_raise_with_the_reason():
    m = Image(height=0, width=0, encoding="rgb8")
    with pytest.raises(ImageError, match="empty"):
        image_to_rgb(m)
    m = Image(height=10, width=10, encoding="rgb8", step=30, data=b"\x00" * 100)
    with pytest.raises(ImageError, match="truncated"):
        image_to_rgb(m)
    m = Image(height=2, width=2, encoding="rainbow42", step=6, data=b"\x00" * 12)
    with pytest.raises(ImageError, match="rainbow42"):
        image_to_rgb(m)
    m = Image(height=2, width=2, encoding="", step=6, data=b"\x00" * 12)
    with pytest.raises(ImageError, match="no encoding"):
        image_to_rgb(m)
