"""URDF loading helpers."""
import pytest

from ur5e_motion.errors import ModelError
from ur5e_motion.pybullet_model import frame_only_links, resolve_package_uris, with_frame_inertials


def test_package_uris_are_resolved():
    urdf = '<robot name="r"><link name="a"><visual><geometry><mesh filename="package://foo/m.obj"/></geometry></visual></link></robot>'
    out = resolve_package_uris(urdf, lambda p: "/abs/" + p)
    assert 'filename="/abs/foo/m.obj"' in out
    with pytest.raises(ModelError, match="no package resolver"):
        resolve_package_uris(urdf, None)

    def missing(p):
        raise KeyError(p)

    with pytest.raises(ModelError, match="cannot resolve package://foo/"):
        resolve_package_uris(urdf, missing)


def test_frame_links_get_a_negligible_inertial():
    urdf = '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="2"/></inertial></link></robot>'
    assert frame_only_links(urdf) == ["a"]
    assert frame_only_links(with_frame_inertials(urdf)) == []


@pytest.mark.parametrize("bad", ["<robot", "<model name='x'/>"])
def test_bad_urdf_is_refused(bad):
    with pytest.raises(ModelError):
        frame_only_links(bad)
