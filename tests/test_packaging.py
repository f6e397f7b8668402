"""The installed package holds every shipped study: a non-editable install
(`pip install .`) ships only the packages pyproject.toml lists, so a study directory missing
from the list works from a checkout and fails after a wheel install."""

import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_every_study_package_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    studies = {f"usooc_mj.studies.{d.name}" for d in (ROOT / "studies").iterdir() if (d / "__init__.py").is_file()}
    assert studies, "no study packages found"
    assert studies - listed == set()
