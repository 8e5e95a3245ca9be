"""The simulated camera: pixels land where the pinhole/distortion model says they do, with either
renderer. The EGL renderer (PyBullet's eglRenderer plugin, Mesa's llvmpipe here): a render process
draws with it and falls back to TinyRenderer where EGL cannot draw; a lighting fault beyond the
light's direction, which EGL cannot show, is drawn by TinyRenderer in the same process. The EGL
tests are skipped where EGL does not draw."""
import numpy as np
import pybullet as pb
import pytest

from ur5e_pybullet.camera import CameraIntrinsics, Lighting, SimCamera, gl_projection, load_egl
from ur5e_pybullet.render import ProcessRenderer


def scene_with_markers(points):
    """A client with small red spheres at `points` (world = optical frame at the origin; the
    renderer's background is white)."""
    cid = pb.connect(pb.DIRECT)
    vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=0.006, rgbaColor=[1, 0, 0, 1], physicsClientId=cid)
    for p in points:
        pb.createMultiBody(0, -1, vis, basePosition=list(p), physicsClientId=cid)
    return cid


def centroid_near(img, uv, r=16):
    u, v = int(round(uv[0])), int(round(uv[1]))
    u0, v0 = max(u - r, 0), max(v - r, 0)
    patch = img[v0:v + r + 1, u0:u + r + 1].astype(float)
    mask = (patch[..., 0] > 128) & (patch[..., 1] < 100)
    assert mask.sum() > 10, f"no marker drawn near {uv}"
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean() + u0, ys.mean() + v0])


# markers in the optical frame (z forward, x right, y down), 0.5 m away
POINTS = np.array([[0.0, 0.0, 0.5], [0.15, 0.1, 0.5], [-0.18, -0.12, 0.55], [0.2, -0.13, 0.5], [-0.16, 0.12, 0.45]])


@pytest.mark.parametrize("D", [np.zeros(5), np.array([-0.2, 0.05, 0.001, -0.0015, 0.0]),
                               np.array([0.15, -0.02, 0.0, 0.0, 0.0])])
def test_markers_appear_where_the_camera_model_projects_them(D):
    intr = CameraIntrinsics(640, 480, 560.0, 555.0, 330.3, 236.8, D)
    cid = scene_with_markers(POINTS)
    try:
        cam = SimCamera(pb, cid, intr, lighting=None)
        cam.lighting.ambient, cam.lighting.diffuse = 1.0, 0.0
        img = cam.render([0, 0, 0], [0, 0, 0, 1])  # optical frame == world
        expected = intr.project(POINTS)
        # a distorted lens also bends the marker's blob, whose centroid then sits a little off
        # the distorted image of the centre (real optics do the same)
        tol = 0.2 if not intr.distorted else 0.4
        for uv in expected:
            got = centroid_near(img, uv)
            assert np.linalg.norm(got - uv) < tol, f"marker at {got}, model says {uv} (D={D})"
    finally:
        pb.disconnect(cid)


def test_noise_has_the_configured_sigma():
    intr = CameraIntrinsics.from_fov(320, 240, 60)
    cid = scene_with_markers([])
    try:
        clean = SimCamera(pb, cid, intr).render([0, 0, 0], [0, 0, 0, 1]).astype(float)
        noisy = SimCamera(pb, cid, intr, noise_sigma=4.0, seed=2).render([0, 0, 0], [0, 0, 0, 1]).astype(float)
        # the background is white (255): only the negative half of the noise shows
        diff = noisy - clean
        assert np.all(diff <= 0)
        sigma = np.sqrt(2 * np.mean(diff ** 2))  # half-normal: E[x^2] = sigma^2 / 2
        assert sigma == pytest.approx(4.0, rel=0.1)
    finally:
        pb.disconnect(cid)


def test_projection_matrix_is_centred_where_the_renderer_samples():
    # TinyRenderer samples at (2u/w - 1, 1 - 2(v+1)/h): the optical axis maps to NDC (0, 0)
    # for a principal point at (w/2, h/2 - 1)
    P = np.array(gl_projection(500, 500, 320.0, 239.0, 640, 480)).reshape(4, 4).T
    assert P[0, 2] == pytest.approx(0.0) and P[1, 2] == pytest.approx(0.0)


def test_calibration_yaml_round_trip(tmp_path):
    import yaml

    intr = CameraIntrinsics(640, 480, 550.0, 551.0, 320.0, 240.0, [0.1, -0.01, 0.0, 0.0, 0.001])
    f = tmp_path / "cam.yaml"
    f.write_text(yaml.safe_dump(intr.to_calibration_dict()))
    back = CameraIntrinsics.from_calibration_yaml(str(f))
    np.testing.assert_allclose(back.K, intr.K)
    np.testing.assert_allclose(back.D, intr.D)
    with pytest.raises(ValueError, match="not a camera_calibration_parsers"):
        CameraIntrinsics.from_calibration_dict({"image_width": 3})


# ---------------------------------------------------------------- the EGL renderer
def egl_client():
    cid = pb.connect(pb.DIRECT)
    why = load_egl(pb, cid)
    if why:
        pb.disconnect(cid)
        pytest.skip(f"EGL does not draw here: {why}")
    return cid


def markers(cid, points, rgba=(1, 0, 0, 1), radius=0.006):
    vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=radius, rgbaColor=list(rgba), physicsClientId=cid)
    for p in points:
        pb.createMultiBody(0, -1, vis, basePosition=list(p), physicsClientId=cid)


@pytest.mark.parametrize("D", [np.zeros(5), np.array([-0.2, 0.05, 0.001, -0.0015, 0.0])])
def test_egl_markers_appear_where_the_camera_model_projects_them(D):
    intr = CameraIntrinsics(640, 480, 560.0, 555.0, 330.3, 236.8, D)
    cid = egl_client()
    try:
        markers(cid, POINTS)
        cam = SimCamera(pb, cid, intr, renderer="egl")
        img = cam.render([0, 0, 0], [0, 0, 0, 1])
        for uv in intr.project(POINTS):
            got = centroid_near(img, uv)
            assert np.linalg.norm(got - uv) < (0.25 if not intr.distorted else 0.4), \
                f"marker at {got}, model says {uv} (D={D})"
        # TinyRenderer's projection on EGL's sampling puts every marker half a pixel off
        tiny = SimCamera(pb, cid, intr, renderer="tiny")
        cam.projection = tiny.projection
        off = np.array([centroid_near(cam.render([0, 0, 0], [0, 0, 0, 1]), uv) - uv for uv in intr.project(POINTS)])
        assert np.all(np.abs(np.median(off, axis=0) - [-0.5, 0.5]) < 0.2), off
    finally:
        pb.disconnect(cid)


def test_a_bad_renderer_name_is_refused():
    with pytest.raises(ValueError, match="unknown renderer 'opengl'"):
        SimCamera(pb, 0, CameraIntrinsics(64, 48, 50.0, 50.0, 32.0, 24.0), renderer="opengl")


URDF = ('<robot name="r"><link name="base"><visual><origin xyz="0 0 0.5"/><geometry><sphere radius="0.1"/></geometry>'
        '<material name="red"><color rgba="1 0 0 1"/></material></visual></link></robot>')
JOINTS = {}


def test_a_render_process_draws_with_egl_and_a_lighting_fault_with_tinyrenderer():
    cid = egl_client()  # skips where EGL does not draw
    pb.disconnect(cid)
    light = Lighting(direction=(0.0, 0.0, -1.0), ambient=0.55, diffuse=0.45)
    r = ProcessRenderer(URDF, CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5), workers=1, lighting=light,
                        renderer="egl")
    try:
        assert r.renderer == "egl" and r.why_not_egl is None
        snap = (JOINTS, {}, ([0, 0, 0], [0, 0, 0, 1]))  # camera at the origin, looking along +z

        def frame(seq):
            r.submit(seq, snap)
            return r.wait(seq).astype(float)

        a = frame(1)
        assert a[24, 32, 0] > 100 and a[24, 32, 1] < 60, f"the sphere is not drawn: {a[24, 32]}"
        # only the direction changes: EGL draws it
        r.set_lighting(Lighting(direction=(0.3, 0.0, -1.0), ambient=0.55, diffuse=0.45))
        frame(2)
        assert r.frames_by_renderer == {"egl": 2}
        # a dim ambient light (a lighting fault): TinyRenderer draws it, darker
        r.set_lighting(Lighting(direction=(0.0, 0.0, -1.0), ambient=0.1, diffuse=0.1))
        dim = frame(3)
        assert r.frames_by_renderer == {"egl": 2, "tiny": 1}
        assert dim[24, 32, 0] < 0.6 * a[24, 32, 0], (dim[24, 32], a[24, 32])
        r.set_lighting(light)  # and back to EGL
        frame(4)
        assert r.frames_by_renderer == {"egl": 3, "tiny": 1}
    finally:
        r.close()


def test_a_render_process_without_egl_says_why_and_draws_with_tinyrenderer(monkeypatch):
    monkeypatch.setenv("EGL_PLATFORM", "no-such-platform")
    monkeypatch.setenv("LIBGL_ALWAYS_SOFTWARE", "1")
    monkeypatch.setenv("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent.json")
    r = ProcessRenderer(URDF, CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5), workers=1, renderer="egl")
    try:
        if r.renderer == "egl":
            pytest.skip("EGL still draws with its vendor library hidden")
        assert r.why_not_egl, "a fallback names its reason"
        r.submit(1, ({}, {}, ([0, 0, 0], [0, 0, 0, 1])))
        img = r.wait(1)
        assert img[24, 32, 0] > 100 and img[24, 32, 1] < 60
        assert r.frames_by_renderer == {"tiny": 1}
    finally:
        r.close()
