"""package:// meshes found without ROS: by the package's folder name, its package.xml, the config's search paths."""

import struct

import mujoco
import pytest

from biped.core.robot_config import RobotConfigError, load_robot
from biped.core.robot_urdf import working_urdf
from biped.core.urdf_packages import PackageNotFound, resolve_mesh
from tests.core.test_robot_config import odd_toml, odd_urdf, write_robot


def _stl(path):
    """A 5 cm binary STL tetrahedron."""
    path.parent.mkdir(parents=True, exist_ok=True)
    v = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
    with path.open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", 4))
        for a, b, c in ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)):
            f.write(struct.pack("<12fH", 0, 0, 0, *v[a], *v[b], *v[c], 0))
    return path


def test_plain_and_file_paths_are_made_absolute(tmp_path):
    assert resolve_mesh("meshes/a.stl", tmp_path) == (tmp_path / "meshes" / "a.stl").resolve()
    assert resolve_mesh(f"file://{tmp_path}/b.stl", tmp_path / "x") == (tmp_path / "b.stl").resolve()
    assert resolve_mesh("/abs/c.stl", tmp_path) == (tmp_path / "/abs/c.stl").resolve()


def test_a_package_is_found_by_its_folder_its_manifest_or_the_search_paths(tmp_path):
    # the vendor's layout: my_robot_description/{urdf,meshes}
    mesh = _stl(tmp_path / "ws" / "my_robot_description" / "meshes" / "foot.STL")
    urdf_dir = tmp_path / "ws" / "my_robot_description" / "urdf"
    urdf_dir.mkdir()
    uri = "package://my_robot_description/meshes/foot.STL"
    assert resolve_mesh(uri, urdf_dir) == mesh.resolve()  # an ancestor folder of that name
    # renamed on download (my_robot_description-main): its package.xml still names it
    renamed = tmp_path / "dl" / "my_robot_description-main"
    _stl(renamed / "meshes" / "foot.STL")
    (renamed / "urdf").mkdir()
    (renamed / "package.xml").write_text("<package><name> my_robot_description </name></package>")
    assert resolve_mesh(uri, renamed / "urdf") == (renamed / "meshes" / "foot.STL").resolve()
    # the URDF elsewhere: the config's search path holds the package, or is it
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    assert resolve_mesh(uri, elsewhere, [tmp_path / "ws"]) == mesh.resolve()
    assert resolve_mesh(uri, elsewhere, [renamed]) == (renamed / "meshes" / "foot.STL").resolve()


def test_a_package_nowhere_to_be_found_or_a_bad_uri_is_one_line(tmp_path):
    with pytest.raises(PackageNotFound, match="no package 'vendor' holding 'meshes/x.stl'") as err:
        resolve_mesh("package://vendor/meshes/x.stl", tmp_path, [tmp_path])
    assert "package_paths" in str(err.value) and "\n" not in str(err.value)
    (tmp_path / "package.xml").write_text("<package><name>broken")  # unreadable manifests are skipped
    with pytest.raises(PackageNotFound):
        resolve_mesh("package://vendor/x.stl", tmp_path)
    for bad in ("package://", "package://vendor", "package:///x.stl"):
        with pytest.raises(ValueError, match="a package URI is package://NAME/path"):
            resolve_mesh(bad, tmp_path)


def test_a_robot_with_package_meshes_gets_them_in_its_working_urdf_and_mujoco_reads_it(tmp_path):
    _stl(tmp_path / "packages" / "odd_description" / "meshes" / "foot.STL")  # not above the URDF
    urdf = odd_urdf().replace(
        '<link name="L_ar_link"><inertial>',
        '<link name="L_ar_link"><collision><geometry><mesh filename="package://odd_description/meshes/foot.STL"/>'
        '</geometry></collision><inertial>')
    folder = tmp_path / "robot"
    folder.mkdir()
    searched = odd_toml(**{'name = "odd"': 'name = "odd"\npackage_paths = ["../packages"]'})
    cfg = load_robot(write_robot(folder, searched, urdf))
    assert cfg.package_paths == ((tmp_path / "packages").resolve(),)
    text = working_urdf(cfg)
    mesh = (tmp_path / "packages" / "odd_description" / "meshes" / "foot.STL").resolve()
    assert str(mesh) in text and "package://" not in text
    assert mujoco.MjModel.from_xml_string(text).nmesh == 1
    # without the search path the package is not under the URDF's folder: one line naming the config
    cfg = load_robot(write_robot(folder, odd_toml(), urdf))
    with pytest.raises(RobotConfigError, match="no package 'odd_description'") as err:
        working_urdf(cfg)
    assert str(cfg.path) in str(err.value)
    with pytest.raises(RobotConfigError, match="'package_paths' folder .* not found"):
        load_robot(write_robot(folder, odd_toml(**{'name = "odd"': 'name = "odd"\npackage_paths = ["nowhere"]'}), urdf))
