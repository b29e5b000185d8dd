"""Subtrees of a compiled MuJoCo model, against a hand-drawn tree."""

import mujoco

from biped.core.body_tree import is_below, subtree

# world ─ a ─ b ─ c
#          └─ d
XML = """<mujoco><worldbody>
  <body name="a"><geom size="0.1"/>
    <body name="b"><geom size="0.1"/><body name="c"><geom size="0.1"/></body></body>
    <body name="d"><geom size="0.1"/></body>
  </body>
</worldbody></mujoco>"""


def test_subtrees_of_a_hand_drawn_tree():
    model = mujoco.MjModel.from_xml_string(XML)
    a, b, c, d = (model.body(n).id for n in "abcd")
    assert subtree(model, a) == sorted([a, b, c, d])
    assert subtree(model, b) == sorted([b, c])
    assert subtree(model, d) == [d]
    assert is_below(model, c, a) and is_below(model, c, c) and not is_below(model, d, b)
    assert not is_below(model, 0, a)  # the world is below nothing
