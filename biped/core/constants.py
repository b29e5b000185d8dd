"""Names, paths and fixed rates that the rest of the toolkit refers to. No logic lives here."""

from __future__ import annotations

from models import MODELS_DIR

#: The shipped omnidirectional policy (``biped demo``, ``play`` and ``stress`` use it by default); ``omni-v1``
#: and ``omni-v2`` beside it stay for comparison.
POLICY_DIR = MODELS_DIR / "policies" / "omni-v3"
DEFAULT_POLICY = POLICY_DIR / "policy.onnx"
#: Each shipped robot's shipped policy folder (``biped play --robot NAME`` uses it by default).
SHIPPED_POLICIES = {"mou_biped": POLICY_DIR, "kid_biped": MODELS_DIR / "policies" / "kid-omni-v1",
                    "unitree_g1": MODELS_DIR / "policies" / "g1-omni-v1"}

SIDES = ("left", "right")
#: Root link (the pelvis). placo's HumanoidRobot requires this name.
TRUNK_FRAME = "trunk"
#: Sole-centre frames (z = 0 on the sole surface). placo's HumanoidRobot requires these names.
FOOT_FRAMES = {"left": "left_foot", "right": "right_foot"}
IMU_FRAME = "imu"
REQUIRED_URDF_FRAMES = (TRUNK_FRAME, FOOT_FRAMES["left"], FOOT_FRAMES["right"])

GRAVITY = 9.81  # [m/s^2]
#: MuJoCo friction (sliding, torsional, rolling) of the soles and the floor of a scene built from a URDF, the
#: same as the built-in robot's MJCF default.
SOLE_FRICTION = (1.0, 0.005, 0.0001)
#: Reflected rotor inertia added to every actuated joint [kg·m^2] (not in Table 1; keeps 500 Hz stable).
ARMATURE = 0.01
