"""Robot configs: the built-in robot as one, an odd URDF-only robot with 6-joint legs, and one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.robot_config import RobotConfigError, builtin_robots, load_robot
from biped.core.robot_model import check_robot_model, spec_from_robot
from biped.model.mou_biped import design_spec

# -- an odd robot: other names, other sizes, ankle roll, an arm joint; URDF only ------------------------------
ROLES = ("hy", "hr", "hp", "kn", "ap", "ar")
AXES = {"hy": "0 0 1", "hr": "1 0 0", "hp": "0 1 0", "kn": "0 1 0", "ap": "0 1 0", "ar": "1 0 0"}
DROPS = {"hy": "0 {y} -0.03", "hr": "0 0 -0.02", "hp": "0 0 -0.02", "kn": "0 0 -0.18", "ap": "0 0 -0.18", "ar": "0 0 0"}


def _link(name: str, mass: float = 0.3, inertia: float = 1e-4) -> str:
    return (f'<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="{inertia}" ixy="0" ixz="0" '
            f'iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>')


def odd_urdf(*, zero_mass_link: str | None = None, no_limit: str | None = None, swap: bool = False) -> str:
    parts = ['<robot name="odd">', _link("pelvis_base", 2.0, 0.01)]
    for side, y in (("L", 0.05), ("R", -0.05)):
        parent = "pelvis_base"
        order = list(ROLES)
        if swap and side == "L":
            order[2], order[3] = order[3], order[2]
        for role in order:
            joint, child = f"{side}_{role.upper()}_J", f"{side}_{role}_link"
            mass = 0.0 if child == zero_mass_link else 0.3
            parts.append(_link(child, mass, 0.0 if mass == 0 else 1e-4))
            effort = "0" if joint == no_limit else "12"  # a CAD export without actuator data
            limit = f'<limit lower="-1.2" upper="1.2" effort="{effort}" velocity="{0 if effort == "0" else 8}"/>'
            parts.append(f'<joint name="{joint}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                         f'<origin xyz="{DROPS[role].format(y=y)}"/><axis xyz="{AXES[role]}"/>{limit}'
                         f'<dynamics damping="0.1"/></joint>')
            parent = child
        parts.append(sole_frame(side, parent))
    parts.append(arm("pelvis_base"))
    return "\n".join(parts + ["</robot>"])


def sole_frame(side: str, parent: str) -> str:
    """A sole frame ``l_sole`` / ``r_sole`` fixed 1 cm ahead of and 3 cm below ``parent``'s origin."""
    sole = f"{side.lower()}_sole"
    return (f'<link name="{sole}"/><joint name="{side}_sole_fix" type="fixed"><parent link="{parent}"/>'
            f'<child link="{sole}"/><origin xyz="0.01 0 -0.03"/></joint>')


def arm(trunk: str) -> str:
    """A 0.4 kg arm on a pitch joint of the trunk (what ``other_joints`` holds or merges)."""
    return (_link("arm", 0.4) + '<joint name="arm_pitch" type="revolute">'
            f'<parent link="{trunk}"/><child link="arm"/><origin xyz="0 0.1 0.1"/><axis xyz="0 1 0"/>'
            '<limit lower="-2" upper="2" effort="5" velocity="6"/></joint>')


ROLE_OF = dict(zip(ROLES, ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll"), strict=True))


def odd_toml(**changes: str) -> str:
    legs = "\n".join(
        f"[legs.{side}]\n" + "\n".join(f'{ROLE_OF[r]} = "{s[0]}_{r.upper()}_J"' for r in ROLES)
        for side, s in (("left", "L"), ("right", "R"))
    )
    gains = "\n".join(f"{k} = {v}" for k, v in zip(ROLE_OF.values(), (20, 20, 30, 40, 20, 15), strict=True))
    kd = "\n".join(f"{k} = 1.0" for k in ROLE_OF.values())
    text = f'''name = "odd"
urdf = "odd.urdf"
trunk = "pelvis_base"
[feet]
left = "l_sole"
right = "r_sole"
sole_size = [0.12, 0.06]
{legs}
[stand]
L_HP_J = 0.3
L_KN_J = -0.6
L_AP_J = 0.3
R_HP_J = 0.3
R_KN_J = -0.6
R_AP_J = 0.3
[gains.kp]
{gains}
[gains.kd]
{kd}
'''
    for old, new in changes.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def write_robot(tmp_path, toml: str | None = None, urdf: str | None = None):
    (tmp_path / "odd.urdf").write_text(urdf if urdf is not None else odd_urdf())
    (tmp_path / "robot.toml").write_text(toml if toml is not None else odd_toml())
    return tmp_path / "robot.toml"


# -- the built-in robot -------------------------------------------------------------------------------------------
def test_builtin_robot_is_a_config_that_gives_the_default_spec():
    assert "mou_biped" in builtin_robots()
    cfg = load_robot("mou_biped")
    spec, ref = spec_from_robot(cfg), design_spec()
    assert spec.joint_names == ref.joint_names == cfg.joint_names
    assert [j.kind for j in spec.joints] == [j.kind for j in ref.joints]
    for attr in ("lower", "upper", "peak_torque", "max_velocity", "stiffness", "damping", "kp", "kd"):
        np.testing.assert_allclose(spec.array(attr), ref.array(attr), atol=1e-9, err_msg=attr)  # read from the files
    np.testing.assert_allclose(spec.nominal_q(), ref.nominal_q())
    assert spec.sole_size == ref.sole_size and spec.total_mass == pytest.approx(ref.total_mass)
    assert len(cfg.content_hash()) == 64 and load_robot(cfg.path).content_hash() == cfg.content_hash()


def test_the_generator_writes_the_builtin_config():
    from biped.model.generate import generate_robot_config
    from biped.model.mou_biped import ROBOT_DIR

    assert (ROBOT_DIR / "robot.toml").read_text() == generate_robot_config()


# -- an odd robot ---------------------------------------------------------------------------------------------------
def test_odd_robot_passes_the_model_checks(tmp_path):
    cfg = load_robot(write_robot(tmp_path))
    assert cfg.roles == tuple(ROLE_OF.values())  # six roles: ankle roll present
    facts = check_robot_model(cfg)
    assert facts.other_joints == ("arm_pitch",)
    assert facts.total_mass == pytest.approx(2.0 + 12 * 0.3 + 0.4)
    spec = spec_from_robot(cfg, facts)
    assert spec.num_joints == 12 and spec.joint_names[:6] == tuple(f"L_{r.upper()}_J" for r in ROLES)
    assert spec.array("peak_torque").tolist() == [12.0] * 12 and spec.array("damping").tolist() == [0.1] * 12
    assert spec.joints[5].kind == "ankle_roll" and spec.joints[5].kp == 15.0
    assert spec.nominal_q()[3] == pytest.approx(-0.6) and spec.sole_size == (0.12, 0.06)
    assert load_robot(tmp_path).path == cfg.path  # a folder holding robot.toml works too


@pytest.mark.parametrize(
    ("urdf_kw", "toml_changes", "message"),
    [
        ({}, {'left = "l_sole"': 'left = "l_foot"'}, "left foot frame 'l_foot' is not in"),
        ({"swap": True}, {}, "legs.left.hip_pitch names 'L_HP_J', but the chain makes it the knee_pitch"),
        ({}, {'hip_yaw = "L_HY_J"': 'hip_yaw = "L_HIPYAW"'}, "names 'L_HIPYAW', but it is not on the chain"),
        ({"zero_mass_link": "R_kn_link"}, {}, "zero or missing mass or inertia"),
        ({"no_limit": "L_AR_J"}, {}, "'L_AR_J' needs effort and velocity limits"),
        ({}, {"L_KN_J = -0.6": "L_KN_J = -1.6"}, "outside its limits"),
        ({}, {'trunk = "pelvis_base"': 'trunk = "L_hy_link"'}, "must be the URDF's root link"),
        ({}, {"[stand]": "[stand]\nneck = 0.1"}, "does not have"),
    ],
)
def test_unusable_robots_are_named_in_one_line(tmp_path, urdf_kw, toml_changes, message):
    path = write_robot(tmp_path, odd_toml(**toml_changes), odd_urdf(**urdf_kw))
    with pytest.raises(RobotConfigError, match=message) as err:
        check_robot_model(load_robot(path))
    assert "\n" not in str(err.value) and str(path) in str(err.value)


@pytest.mark.parametrize(
    ("toml_changes", "message"),
    [
        ({'name = "odd"': 'name = "odd"\ncolour = "red"'}, "unknown key"),
        ({"knee_pitch = 40": ""}, "'gains.kp' lacks the role.s. knee_pitch"),
        ({'hip_roll = "L_HR_J"\nhip_pitch = "L_HP_J"': 'hip_roll = "L_HP_J"'},
         "legs.left.hip_roll names 'L_HP_J', but the chain makes it the hip_pitch"),
        ({"[feet]": "[feet]\ntoe = 1"}, "unknown key.s. feet.toe"),
        ({"[stand]": "[legs.middle]\n[stand]"}, "unknown table.s. legs.middle"),
        ({"sole_size = [0.12, 0.06]": "sole_size = [0.12, 0.06]\nsole_offset = [0, 0]"}, "feet.sole_offset"),
        ({'hip_roll = "L_HR_J"': 'hip_roll = "L_HY_J"'}, "more than one role"),
        ({"sole_size = [0.12, 0.06]": "sole_size = [0.12, -0.06]"}, "sole_size"),
        ({"sole_size = [0.12, 0.06]": "sole_size = 0.12"}, "sole_size"),
        ({'urdf = "odd.urdf"': 'urdf = "missing.urdf"'}, "not found"),
        ({"knee_pitch = 40": "knee_pitch = 0"}, "gains.kp.knee_pitch' must be > 0"),
        ({'name = "odd"': 'name = "odd"\nother_joints = "drop"'}, "other_joints"),
        ({'name = "odd"': 'name = "odd" = 3'}, "cannot read"),
        ({'name = "odd"': 'name = "../../../../escaped"'}, "'name' must be a plain name"),
        ({'name = "odd"': 'name = "/tmp/abs"'}, "'name' must be a plain name"),
        ({'name = "odd"': 'name = "a/b"'}, "'name' must be a plain name"),
        ({'name = "odd"': 'name = ".hidden"'}, "'name' must be a plain name"),
    ],
)
def test_bad_configs_are_named_in_one_line(tmp_path, toml_changes, message):
    path = write_robot(tmp_path, odd_toml(**toml_changes))
    with pytest.raises(RobotConfigError, match=message) as err:
        load_robot(path)
    assert "\n" not in str(err.value)


def test_unknown_robot_lists_the_builtin_ones(tmp_path):
    with pytest.raises(RobotConfigError, match="built-in robots: .*mou_biped"):
        load_robot("no_such_robot")


def test_huge_urdfs_are_refused_before_any_model_is_built(tmp_path):
    """A URDF of many fixed links or many megabytes is named in one line, not parsed for minutes."""
    from biped.core.robot_config import MAX_URDF_BYTES, MAX_URDF_LINKS

    links = "".join(f'<link name="x{i}"/><joint name="f{i}" type="fixed"><parent link="pelvis_base"/>'
                    f'<child link="x{i}"/></joint>' for i in range(MAX_URDF_LINKS))
    path = write_robot(tmp_path, urdf=odd_urdf().replace("</robot>", links + "</robot>"))
    with pytest.raises(RobotConfigError, match=f"more than {MAX_URDF_LINKS} links"):
        load_robot(path)
    padding = "<!--" + "x" * MAX_URDF_BYTES + "-->"
    path = write_robot(tmp_path, urdf=odd_urdf().replace("</robot>", padding + "</robot>"))
    with pytest.raises(RobotConfigError, match="MiB: more than the 8 MiB"):
        load_robot(path)
    path = write_robot(tmp_path, urdf="<robot><link></robot>")
    with pytest.raises(RobotConfigError, match="is not XML"):
        load_robot(path)
    assert load_robot(write_robot(tmp_path)).urdf.is_file()  # the odd robot itself is inside the bounds


def test_walk_sets_the_gaits_sizes_and_is_checked(tmp_path):
    from biped.core.robots import get_robot
    from biped.task.config import default_config
    from reference.walk import walk_config

    path = write_robot(tmp_path, odd_toml() + "\n[walk]\nswing_height = 0.02\ncom_height = 0.3\n")
    assert load_robot(path).walk == {"swing_height": 0.02, "com_height": 0.3}
    assert get_robot(path).gait.swing_height == 0.02 == default_config(str(path)).gait.swing_height
    assert walk_config(str(path)).com_height == 0.3 and walk_config(str(path)).gait.swing_height == 0.02
    for bad, message in (("height = 0.1", "unknown key.*walk.height"),
                         ("swing_height = -0.02", "walk.swing_height' must be > 0"),
                         ("com_height = nan", "walk.com_height' must be a finite number")):
        (tmp_path / "robot.toml").write_text(odd_toml() + f"\n[walk]\n{bad}\n")
        with pytest.raises(RobotConfigError, match=message):
            load_robot(tmp_path / "robot.toml")
    (tmp_path / "robot.toml").write_text(odd_toml() + "\n[walk]\ncom_height = 5.0\n")  # above the robot
    with pytest.raises(RobotConfigError, match="walk.com_height' must be below the standing CoM height"):
        get_robot(tmp_path / "robot.toml")
