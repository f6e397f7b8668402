"""python -m usooc_mj.studies.reaching [--task NAME ...] [--rollouts N] [--perturbed N] [--seed S]
[--out FOLDER]: paper 001's reaching tasks (usooc_mj.studies.reaching.command)."""

from usooc_mj.studies.reaching.command import main

if __name__ == "__main__":
    main()
