"""A model named `PACKAGE:PATH` is a file of an installed Python package, wherever a user names a
model: the resolver itself, a study file's `model`, `usooc study --model` and `usooc check` (`usooc validate
--model` in test_validate.py, the preview in test_render.py)."""

import importlib.util
import textwrap

import pytest

from usooc_mj import mjmodels
from usooc_mj.cli import main
from usooc_mj.errors import ModelError
from usooc_mj.modelpath import resolve_model
from usooc_mj.studyfile import read


def test_a_package_path_is_the_file_inside_the_installed_package(model_package):
    assert resolve_model("fake_models:models/slider.xml") == model_package.resolve()


def test_a_plain_path_is_relative_to_the_base_and_a_drive_letter_is_not_a_package(tmp_path):
    assert resolve_model("m/x.xml", base=tmp_path) == (tmp_path / "m" / "x.xml").resolve()
    assert resolve_model(tmp_path / "x.xml") == (tmp_path / "x.xml").resolve()
    assert resolve_model("C:x.xml", base=tmp_path) == (tmp_path / "C:x.xml").resolve()


def test_a_file_the_package_lacks_names_the_package_folder(model_package):
    with pytest.raises(ModelError, match=r"no file 'models/none\.xml'") as err:
        resolve_model("fake_models:models/none.xml")
    assert str(model_package.parent.parent) in str(err.value)
    with pytest.raises(ModelError, match="no file"):  # a path leading out of the package is not in it
        resolve_model("fake_models:../../x.xml")


def test_a_package_that_is_not_installed_says_what_to_install(monkeypatch):
    with pytest.raises(ModelError, match="'no_such_models', which is not installed: install the distribution"):
        resolve_model("no_such_models:a.xml")
    with pytest.raises(ModelError, match="not installed"):
        resolve_model("no_such_models.sub:a.xml")
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "myo_sim" else real(name, *a))
    with pytest.raises(ModelError, match="pip install --no-deps myo-sim"):
        resolve_model("myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml")


def test_a_module_is_not_a_package_of_files():
    with pytest.raises(ModelError, match="'textwrap' is a module"):
        resolve_model("textwrap:a.xml")


STUDY = textwrap.dedent('''\
    model = "{model}"
    duration = 0.5
    nodes = 50
    alphas = [0.5]
    [initial]
    act = {{ push = 0.1, pull = 0.1 }}
    [target]
    qpos = {{ slide = 0.05 }}
    [disturbance]
    joint_force = {{ joint = "slide", amplitude = 1.0 }}
    ''')


def test_a_study_file_and_usooc_study_model_take_the_package_form(model_package, tmp_path, capsys):
    file = tmp_path / "study.toml"
    file.write_text(STUDY.format(model="fake_models:models/slider.xml"))
    spec = read(file)
    assert spec.model == model_package.resolve()
    assert spec.plant().model_path == model_package.resolve()  # the file the sweep records and fingerprints
    file.write_text(STUDY.format(model="fake_models:models/nothere.xml"))
    out = tmp_path / "out"
    assert main(["study", str(file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{file}: model: " in err and "no file 'models/nothere.xml'" in err
    file.write_text(STUDY.format(model=mjmodels.path("slider")))
    assert main(["study", str(file), "--out", str(out), "--model", "fake_models:models/none.xml"]) == 2
    assert "no file 'models/none.xml'" in capsys.readouterr().err
    assert not out.exists()


def test_usooc_check_takes_the_package_form(model_package, capsys):
    assert main(["check", "fake_models:models/slider.xml"]) == 0
    assert f"model: {model_package.resolve()}\n" in capsys.readouterr().out
    assert main(["check", "fake_models:models/none.xml"]) == 2
    assert "no file 'models/none.xml'" in capsys.readouterr().err
