"""SolverSettings: a study's solver settings as one checked value (`Study.solver`)."""

import re
from dataclasses import replace

import pytest

from usooc_mj.solver import GAIN_STARTS, solve
from usooc_mj.solver_settings import SolverSettings
from usooc_mj.studies import toy


def test_a_gain_start_the_solver_does_not_know_is_refused_naming_the_ones_it_does():
    """Refused when the study is declared, with the message solver.solve would give at its first
    solve: the field, the values the solver knows and the one given."""
    for known in (None, *GAIN_STARTS):
        assert SolverSettings(gain_start=known).gain_start == known
    message = re.escape(f"gain_start must be one of {list(GAIN_STARTS)} or None, got 'lqr'")
    with pytest.raises(ValueError, match=message):
        SolverSettings(gain_start="lqr")
    with pytest.raises(ValueError, match=message):
        solve(toy.STUDY.problem(0.5, "symbolic", None, 5, False), gain_start="lqr")


def test_a_study_takes_its_solver_settings_as_one_value_and_refuses_anything_else():
    assert toy.STUDY.solver == SolverSettings()
    with pytest.raises(ValueError, match="Study.solver must be a usooc_mj.solver_settings.SolverSettings"):
        replace(toy.STUDY, solver={"max_iter": 10})
