"""Hand-made URDF legs for the leg-chain tests: any hip order, any axis signs, spheres or a sole frame as feet."""

from __future__ import annotations

from tests.core.test_robot_config import _link, arm, sole_frame

#: Trunk-frame axis of each role on the left leg (the usual convention: the right's roll and yaw reflected).
AXIS = {"hy": (0, 0, 1), "hr": (1, 0, 0), "hp": (0, 1, 0), "kn": (0, 1, 0), "ap": (0, 1, 0), "ar": (1, 0, 0)}
#: The joints' origins by place in the chain (the first carries the hip's offset).
DROPS = ("0 {y} -0.03", "0 0 -0.02", "0 0 -0.02", "0 0 -0.18", "0 0 -0.18", "0 0 0")
#: Foot spheres: radius [m] and centres in the last link's frame (x ±0.05, y ±0.025, z -0.03).
SPHERE_RADIUS = 0.01
SPHERES = [(x, y, -0.03) for x in (-0.05, 0.05) for y in (-0.025, 0.025)]


def leg_urdf(order: tuple[str, ...] = ("hy", "hr", "hp", "kn", "ap", "ar"), *, same_axes: bool = False,
             flip: tuple[str, ...] = (), feet: str = "frame", right_mass: float = 0.3,
             right_order: tuple[str, ...] | None = None) -> str:
    """A 12-joint biped and an arm; ``order`` the roles trunk to foot, ``flip`` roles whose axes are negated on both
    legs, ``same_axes`` gives the right leg the left's roll and yaw axes (not reflected), ``feet`` "frame" (a sole
    frame ``l_sole``) or "spheres" (four collision spheres on the last link, no sole frame)."""
    parts = ['<robot name="legs">', _link("pelvis", 2.0, 0.01)]
    for side, y, s in (("L", 0.05, 1), ("R", -0.05, -1)):
        parent = "pelvis"
        for place, role in enumerate(right_order or order if side == "R" else order):
            axis = AXIS[role]
            if role in ("hy", "hr", "ar") and not same_axes:
                axis = tuple(s * a for a in axis)
            if role in flip:
                axis = tuple(-a for a in axis)
            child = f"{side}_{role}_link"
            mass = right_mass if side == "R" and role == "kn" else 0.3
            body = _link(child, mass)
            if feet == "spheres" and place == len(order) - 1:  # the last link is the foot
                spheres = "".join(f'<collision><origin xyz="{x} {yy} {z}"/><geometry><sphere radius="{SPHERE_RADIUS}"/>'
                                  f'</geometry></collision>' for x, yy, z in SPHERES)
                body = body.replace("</link>", spheres + "</link>")
            parts.append(body)
            parts.append(f'<joint name="{side}_{role.upper()}_J" type="revolute"><parent link="{parent}"/>'
                         f'<child link="{child}"/><origin xyz="{DROPS[place].format(y=y)}"/>'
                         f'<axis xyz="{" ".join(str(a) for a in axis)}"/>'
                         f'<limit lower="-1.2" upper="1.2" effort="12" velocity="8"/><dynamics damping="0.1"/></joint>')
            parent = child
        if feet == "frame":
            parts.append(sole_frame(side, parent))
    parts.append(arm("pelvis"))
    return "\n".join(parts + ["</robot>"])


def legs_toml(feet: str = 'left = "l_sole"\nright = "r_sole"\nsole_size = [0.12, 0.06]',
              stand: dict[str, float] | None = None, other: str = "merge") -> str:
    """A config naming no leg role: the chain tells them."""
    stand = stand if stand is not None else {"HP": 0.3, "KN": -0.6, "AP": 0.3}
    pose = "\n".join(f"{side}_{j}_J = {v}" for side in ("L", "R") for j, v in stand.items())
    roles = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
    kp = "\n".join(f"{r} = {v}" for r, v in zip(roles, (20, 20, 30, 40, 20, 15), strict=True))
    kd = "\n".join(f"{r} = 1.0" for r in roles)
    return (f'name = "legs"\nurdf = "legs.urdf"\ntrunk = "pelvis"\nother_joints = "{other}"\n[feet]\n{feet}\n'
            f"[stand]\n{pose}\n[gains.kp]\n{kp}\n[gains.kd]\n{kd}\n")


def write_legs(tmp_path, urdf: str, toml: str):
    """Write ``legs.urdf`` and ``robot.toml`` into ``tmp_path``; the config's path."""
    (tmp_path / "legs.urdf").write_text(urdf)
    (tmp_path / "robot.toml").write_text(toml)
    return tmp_path / "robot.toml"
