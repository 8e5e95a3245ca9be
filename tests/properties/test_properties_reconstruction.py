"""Property tests of the reconstruction core: pixel -> undistort -> ray -> lip plane.

A lip point is made from the camera geometry alone (a viewing direction inside the image and the
plane), projected with OpenCV's own model (cv2.projectPoints, independent of our inversion) and
reconstructed: the round trip must give the point back for any camera pose the plane is in front
of (tilted too), any intrinsics and distortion in sensible ranges. Non-finite pixels and rays that
miss the plane give the documented status with NaN; non-finite inputs of the camera or the plane
are refused with a ValueError."""
import math

import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ur5e_controller.tracking import CameraModel, reconstruct
from ur5e_controller.tracking import reconstruction as R

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None)
W, H = 640, 480


def rot(axis, a):
    c, s = math.cos(a), math.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    M = np.eye(3)
    M[i, i], M[i, j], M[j, i], M[j, j] = c, -s, s, c
    return M


@st.composite
def cameras(draw, distorted=True):
    """(K, D): focal lengths 250..1500 px, principal point within 15 % of the image centre, no skew;
    plumb_bob or rational distortion of ordinary lenses (or none)."""
    fx = draw(st.floats(250.0, 1500.0))
    fy = fx * draw(st.floats(0.95, 1.05))
    cx = W / 2 + draw(st.floats(-0.15, 0.15)) * W
    cy = H / 2 + draw(st.floats(-0.15, 0.15)) * H
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    kind = draw(st.sampled_from(["none", "plumb_bob", "rational"] if distorted else ["none"]))
    if kind == "none":
        return K, np.zeros(5)
    k1, k2, k3 = draw(st.floats(-0.35, 0.35)), draw(st.floats(-0.15, 0.15)), draw(st.floats(-0.05, 0.05))
    p1, p2 = draw(st.floats(-0.003, 0.003)), draw(st.floats(-0.003, 0.003))
    if kind == "plumb_bob":
        return K, np.array([k1, k2, p1, p2, k3])
    k4, k5, k6 = draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.05, 0.05)), draw(st.floats(-0.02, 0.02))
    return K, np.array([k1, k2, p1, p2, k3, k4, k5, k6])


@st.composite
def poses(draw, plane_z):
    """Optical frame pose: looking down, tilted up to 60 deg about a random horizontal axis, any yaw,
    0.1..2 m above the plane z = plane_z."""
    T = np.eye(4)
    tilt = draw(st.floats(0.0, math.radians(60.0)))
    az, yaw = draw(st.floats(-math.pi, math.pi)), draw(st.floats(-math.pi, math.pi))
    T[:3, :3] = rot(2, az) @ rot(0, tilt) @ rot(2, -az) @ rot(2, yaw) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0)), plane_z + draw(st.floats(0.1, 2.0))]
    return T


def radial_monotonic(D, r_max):
    """The lens maps radii 0..r_max one to one (else no inversion can be unique)."""
    r = np.linspace(0.0, r_max, 200)
    k = np.zeros(8)
    k[:len(D)] = D
    r2 = r * r
    d = r * (1 + k[0] * r2 + k[1] * r2 ** 2 + k[4] * r2 ** 3) / (1 + k[5] * r2 + k[6] * r2 ** 2 + k[7] * r2 ** 3)
    return bool(np.all(np.diff(d) > 0))


def project(P, T, K, D):
    Pc = (P - T[:3, 3]) @ T[:3, :3]
    uv, _ = cv2.projectPoints(Pc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    return uv.reshape(-1, 2), Pc


@SETTINGS
@given(cam=cameras(), h=st.floats(-0.5, 1.5), data=st.data(), n=st.integers(1, 8))
def test_lip_points_round_trip_through_the_image(cam, h, data, n):
    K, D = cam
    T = data.draw(poses(h))
    # directions inside the image (ideal model), at most 0.6 normalised radius (62 deg field)
    u = np.array([data.draw(st.floats(0.0, W - 1.0)) for _ in range(n)])
    v = np.array([data.draw(st.floats(0.0, H - 1.0)) for _ in range(n)])
    xy = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]], axis=1)
    assume(np.all(np.hypot(xy[:, 0], xy[:, 1]) <= 0.6) and radial_monotonic(D, 0.65))
    d = np.concatenate([xy, np.ones((n, 1))], axis=1) @ T[:3, :3].T
    d /= np.linalg.norm(d, axis=1)[:, None]
    cos = -d[:, 2]                                  # the ray against the plane's normal
    assume(np.all(cos > 0.15))                      # meets the plane in front, not grazing
    lam = (T[2, 3] - h) / cos
    P = T[:3, 3] + lam[:, None] * d
    P[:, 2] = h
    uv, _ = project(P, T, K, D)
    rec = reconstruct(uv, K, D, T, h)
    assert rec.valid.all(), rec.status
    # the inversion converges to 1e-10 px: allow 1e-6 px, i.e. an angle of 1e-6 / f, stretched by
    # the range and the incidence on the plane
    tol = 1e-6 / min(K[0, 0], K[1, 1]) * lam / cos ** 2 + 1e-12
    err = np.linalg.norm(rec.points - P, axis=1)
    assert np.all(err <= tol), (err, tol)
    assert np.abs(rec.points[:, 2] - h).max() <= 1e-12, "reconstructed points lie on the plane"
    np.testing.assert_allclose(rec.ranges, np.linalg.norm(P - T[:3, 3], axis=1), rtol=1e-9, atol=1e-9)
    # the CameraModel gives the same, and its own projection is the inverse
    model = CameraModel(W, H, K, D)
    rec2 = model.reconstruct(uv, T, h)
    np.testing.assert_array_equal(rec2.points, rec.points)
    uv2, front = model.project(rec.points, T)
    assert front.all()
    assert np.abs(uv2 - uv).max() < 1e-6


@SETTINGS
@given(cam=cameras(), h=st.floats(-0.5, 1.5), data=st.data(),
       bad=st.lists(st.sampled_from([math.nan, math.inf, -math.inf]), min_size=1, max_size=2),
       which=st.integers(0, 2), n=st.integers(1, 6))
def test_non_finite_pixels_get_their_status_and_leave_the_others_alone(cam, h, data, bad, which, n):
    K, D = cam
    T = data.draw(poses(h))
    px = np.stack([[data.draw(st.floats(0.0, W - 1.0)) for _ in range(n)],
                   [data.draw(st.floats(0.0, H - 1.0)) for _ in range(n)]], axis=1)
    k = data.draw(st.integers(0, n - 1))
    bad_px = px.copy()
    cols = [0] if which == 0 else [1] if which == 1 else [0, 1]
    for c, b in zip(cols, bad * 2):
        bad_px[k, c] = b
    rec = reconstruct(bad_px, K, D, T, h)       # never raises for a bad pixel
    assert rec.status[k] == R.INVALID_PIXEL
    assert np.isnan(rec.points[k]).all() and np.isnan(rec.ranges[k])
    others = np.arange(n) != k
    alone = reconstruct(px[others], K, D, T, h)
    np.testing.assert_array_equal(rec.status[others], alone.status)
    np.testing.assert_allclose(rec.points[others], alone.points, rtol=0, atol=1e-12)
    # whatever is not OK is NaN, whatever is OK is finite and on the plane: never a silent NaN
    ok = rec.valid
    assert np.isfinite(rec.points[ok]).all() and np.all(np.abs(rec.points[ok, 2] - h) <= 1e-12)
    assert np.isnan(rec.points[~ok]).all() and np.isnan(rec.ranges[~ok]).all()


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")    # (range of a PARALLEL ray, discarded)
@SETTINGS
@given(origin=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), h=st.floats(-1.0, 1.0),
       az=st.floats(-math.pi, math.pi), tilt=st.floats(-1.2, 1.2), heading=st.floats(-math.pi, math.pi))
def test_rays_parallel_to_the_plane_are_reported_not_intersected(origin, h, az, tilt, heading):
    # a plane of any orientation, a ray exactly in it (to rounding)
    n = rot(2, az) @ rot(0, tilt) @ np.array([0.0, 0.0, 1.0])
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    d = math.cos(heading) * e1 + math.sin(heading) * e2
    rec = R.intersect_plane(origin, [d, -n if float(np.dot(origin, n)) > h else n], h, normal=n)
    assert rec.status[0] == R.PARALLEL
    assert np.isnan(rec.points[0]).all() and np.isnan(rec.ranges[0])
    # the ray straight at the plane still meets it (unless the origin is on it)
    dist = abs(float(np.dot(origin, n)) - h)
    assume(dist > 1e-6)
    assert rec.status[1] == R.OK
    assert abs(float(rec.points[1] @ n) - h) < 1e-12
    np.testing.assert_allclose(rec.ranges[1], dist, rtol=1e-9)


@SETTINGS
@given(cam=cameras(distorted=False), yaw=st.floats(-math.pi, math.pi), h=st.floats(-0.5, 1.5),
       above=st.floats(0.05, 2.0))
def test_a_camera_looking_horizontally_sees_the_plane_only_below_its_centre_row(cam, yaw, h, above):
    K, D = cam
    T = np.eye(4)
    # optical z horizontal (along yaw), optical y pointing down
    z = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    y = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.stack([np.cross(y, z), y, z], axis=1)
    T[:3, 3] = [0.0, 0.0, h + above]
    px = np.array([[K[0, 2], K[1, 2]], [K[0, 2], K[1, 2] - 100.0], [K[0, 2], K[1, 2] + 100.0]])
    rec = reconstruct(px, K, D, T, h)
    assert rec.status[0] == R.PARALLEL       # the principal ray is parallel to the plane
    assert rec.status[1] == R.BEHIND          # above the horizon
    assert rec.status[2] in (R.OK, R.TOO_FAR)
    if rec.status[2] == R.OK:
        assert abs(rec.points[2, 2] - h) <= 1e-12
    assert np.isnan(rec.points[:2]).all()


NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])


@SETTINGS
@given(where=st.sampled_from(["K", "D", "pose", "height", "normal", "max_range"]), bad=NONFINITE,
       i=st.integers(0, 15))
def test_non_finite_camera_or_plane_inputs_are_refused_with_a_value_error(where, bad, i):
    K = np.array([[560.0, 0.0, 330.3], [0.0, 555.0, 236.8], [0.0, 0.0, 1.0]])
    D = np.array([-0.2, 0.05, 0.001, -0.001, 0.0])
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = 1.0
    args = dict(K=K, D=D, T_frame_cam=T, height=0.25, normal=np.array([0.0, 0.0, 1.0]), max_range=20.0)
    if where == "max_range":
        bad = math.nan      # +inf is a legitimate "no limit"; -inf makes every point TOO_FAR (a status)
    if where in ("height", "max_range"):
        args[where] = bad
    else:
        key = {"pose": "T_frame_cam"}.get(where, where)
        a = args[key].copy()
        a.reshape(-1)[i % a.size] = bad
        args[key] = a
    px = [[320.0, 240.0], [100.0, 50.0]]
    try:
        rec = reconstruct(px, **args)
    except ValueError:
        return
    raise AssertionError(f"a non-finite {where} was accepted: status {rec.status}, points {rec.points}")
