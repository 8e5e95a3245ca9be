"""sensor_msgs/Image -> RGB uint8 for the detector, with checks that say what is wrong.

Every encoding cv_bridge converts is accepted (rgb8, bgr8, rgba8, bgra8, mono8, mono16, 8/16-bit
1-4 channel CV types, bayer_*, yuv422); 16-bit and float images are scaled to 8 bits. Empty,
truncated or inconsistent images, and unknown encodings, raise ImageError with the reason."""
from __future__ import annotations

import cv2
import numpy as np


class ImageError(ValueError):
    """The image cannot be used; the message says why."""


def image_to_rgb(msg, bridge=None) -> np.ndarray:
    if msg.width == 0 or msg.height == 0:
        raise ImageError(f"empty image ({msg.width}x{msg.height})")
    if not msg.encoding:
        raise ImageError("image has no encoding")
    if msg.step < msg.width:
        raise ImageError(f"step {msg.step} is smaller than the width {msg.width}")
    need = msg.step * msg.height
    if len(msg.data) < need:
        raise ImageError(f"truncated image: {len(msg.data)} bytes of data, {msg.height} rows x step {msg.step} = {need} needed")
    if bridge is None:
        from cv_bridge import CvBridge

        bridge = CvBridge()
    from cv_bridge import CvBridgeError

    enc = msg.encoding.lower()
    try:
        if enc.startswith("bayer") or enc in ("yuv422", "uyvy", "yuyv"):
            return np.ascontiguousarray(bridge.imgmsg_to_cv2(msg, "rgb8"))
        img = bridge.imgmsg_to_cv2(msg, "passthrough")
    except (CvBridgeError, TypeError, ValueError) as e:
        raise ImageError(f"cannot convert an image with encoding '{msg.encoding}': {e}") from e
    img = np.asarray(img)
    if img.dtype != np.uint8:
        if img.dtype.kind == "f":
            finite = np.isfinite(img)
            if not finite.any():
                raise ImageError("float image without a finite pixel")
            lo, hi = float(img[finite].min()), float(img[finite].max())
            img = np.where(finite, img, lo)
            img = ((img - lo) * (255.0 / max(hi - lo, 1e-12))).astype(np.uint8)
        else:
            img = (img.astype(np.float32) * (255.0 / np.iinfo(img.dtype).max)).astype(np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    ch = img.shape[2]
    if ch == 1:
        return cv2.cvtColor(img[..., 0], cv2.COLOR_GRAY2RGB)
    bgr_first = enc.startswith("bgr") or enc in ("8uc3", "8uc4", "16uc3", "16uc4")  # OpenCV's own order
    if ch == 3:
        return np.ascontiguousarray(img[..., ::-1] if bgr_first else img)
    if ch == 4:
        return np.ascontiguousarray(img[..., 2::-1] if bgr_first else img[..., :3])
    raise ImageError(f"cannot use an image with {ch} channels")
