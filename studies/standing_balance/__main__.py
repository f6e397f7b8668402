"""python -m usooc_mj.studies.standing_balance: print the README's table (`main`)."""

from usooc_mj.studies.standing_balance import main

main()
