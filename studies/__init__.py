"""The studies: one per paper figure or experiment. `usooc study NAME` runs get(NAME)."""

from importlib import import_module

# study name → (module beside this file, the usooc_mj.sweep.Study in it). Not a sweep over α, so not
# here: standing_balance (a stationary problem), `python -m usooc_mj.studies.standing_balance`.
STUDIES = {
    "wrist": ("wrist", "STUDY"),
    "toy": ("toy", "STUDY"),
    "toy_noisy": ("toy", "NOISY"),
    "pendulum": ("pendulum", "STUDY"),
    "arm": ("arm", "STUDY"),
    "tendon_arm": ("tendon_arm", "STUDY"),
    "wrist_feedback": ("wrist_feedback", "STUDY"),
}
NAMES = tuple(STUDIES)


def get(name: str):
    """The usooc_mj.sweep.Study named `name`."""
    if name not in STUDIES:
        raise KeyError(f"no study named {name!r}; the studies are {list(NAMES)}")
    module, attribute = STUDIES[name]
    return getattr(import_module(f"{__name__}.{module}"), attribute)
