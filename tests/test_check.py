"""`usooc check`'s gravity, qpos0 on a joint limit and passive rest posture, against closed forms
and MuJoCo's own equations of motion."""

import re

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from usooc_mj.check import passive_rest
from usooc_mj.cli import main

# A point mass m = 1 kg at l = 0.5 m below a hinge about y, with a spring k = 2 N·m/rad (rest at 0),
# damping 2.5 N·m·s/rad and a motor of gear 1 whose ctrlrange is [-1, 1].
PENDULUM = '''<mujoco>
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody><body>
    <joint name="hinge" type="hinge" axis="0 1 0" stiffness="2" damping="2.5" {range}/>
    <inertial pos="0 0 -0.5" mass="1" diaginertia="1e-4 1e-4 1e-4"/>
  </body></worldbody>
  <actuator><motor name="m" joint="hinge" gear="1" ctrlrange="-1 1"/></actuator>
</mujoco>'''


def _write(tmp_path, text, name="model.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_passive_rest_is_the_pendulums_static_balance_at_the_smallest_ctrl(tmp_path, capsys):
    """At rest the torques balance: −k q − m g l sin q + gear · ctrl_min = 0 (ctrl_min = −1, the low
    end of the ctrlrange), solved here in closed form by bisection, not by MuJoCo."""
    q_rest = brentq(lambda q: -2.0 * q - 1.0 * 9.81 * 0.5 * np.sin(q) - 1.0, -np.pi / 2, 0.0)
    path = _write(tmp_path, PENDULUM.format(range=""))
    rest = passive_rest(mujoco.MjModel.from_xml_path(str(path)))
    assert rest.settled and not rest.unstable
    assert rest.qpos[0] == pytest.approx(q_rest, abs=1e-4)
    assert main(["check", str(path)]) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if s.startswith("passive rest"))
    assert float(re.search(r"hinge (\S+),", line)[1]) == pytest.approx(q_rest, abs=1e-4)
    assert "at rest after" in line


def test_a_model_that_keeps_moving_did_not_settle(tmp_path, capsys):
    """A free slide pushed by its motor's smallest command (−1 N on 1 kg) accelerates for ever."""
    path = _write(tmp_path, '''<mujoco><option gravity="0 0 0"/><worldbody><body>
        <joint name="s" type="slide" axis="1 0 0"/><geom type="sphere" size="0.1" mass="1"/></body></worldbody>
        <actuator><motor name="m" joint="s" ctrlrange="-1 1"/></actuator></mujoco>''')
    rest = passive_rest(mujoco.MjModel.from_xml_path(str(path)), duration=1.0)
    assert not rest.settled and rest.qacc[0] == pytest.approx(-1.0, rel=1e-3)
    assert main(["check", str(path)]) == 0
    assert "passive rest (from qpos0, every ctrl at its smallest): did not settle (still moving after 5 s" \
        in capsys.readouterr().out


def test_check_prints_gravity_and_qpos0_and_whether_it_lies_on_a_limit(tmp_path, capsys):
    on_limit = _write(tmp_path, PENDULUM.format(range='range="0 1"').replace("0 0 -9.81", "0 -3 -9.81"))
    assert main(["check", str(on_limit)]) == 0
    text = capsys.readouterr().out
    assert "gravity: [0, -3, -9.81] m/s²\n" in text
    assert "qpos0: hinge 0 (on its lower limit)\n" in text
    assert "warning: qpos0 puts hinge on its lower limit (0)" in text
    inside = _write(tmp_path, PENDULUM.format(range='range="-1 1"'), "inside.xml")
    assert main(["check", str(inside)]) == 0
    text = capsys.readouterr().out
    assert "qpos0: hinge 0\n" in text and "limit" not in text
    upper = _write(tmp_path, PENDULUM.format(range='range="-1 0" ref="0"'), "upper.xml")
    assert main(["check", str(upper)]) == 0
    assert "qpos0: hinge 0 (on its upper limit)\n" in capsys.readouterr().out
