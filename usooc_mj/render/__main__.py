"""`python -m usooc_mj.render MODEL OUT.png|OUT.mp4`: a preview of a model with made-up motion."""

import sys

from .cli import _demo_main

sys.exit(_demo_main())
