"""Synthetic images shared by the detection tests: bright discs at sub-pixel centres."""
import numpy as np


def scene(h=120, w=160, centres=((40.0, 30.0), (100.25, 70.75), (80.0, 60.0))):
    """Bright discs (radius 4 px) at sub-pixel centres on a mid-grey background (pixel i at i)."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.full((h, w, 3), 90.0)
    for cx, cy in centres:
        img[np.hypot(xx - cx, yy - cy) <= 4.0] = (230.0, 60.0, 40.0)
    c = np.array(centres, float)
    boxes = np.concatenate([c - 4.0 + 0.5, c + 4.0 + 0.5], 1)  # edge coords: pixel i spans [i, i + 1]
    return img.astype(np.uint8), boxes, c


def disc_centre(img, c, r=9):
    """Centroid of the bright (non-background) pixels near c."""
    h, w = img.shape[:2]
    x0, x1 = int(max(0, c[0] - r)), int(min(w, c[0] + r + 1))
    y0, y1 = int(max(0, c[1] - r)), int(min(h, c[1] + r + 1))
    patch = np.abs(img[y0:y1, x0:x1] - img[0, 0]).sum(2)
    patch = np.where(patch > 0.5 * patch.max(), patch, 0.0)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    return np.array([(xx * patch).sum(), (yy * patch).sum()]) / patch.sum()
