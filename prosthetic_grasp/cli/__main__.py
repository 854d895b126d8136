"""`python -m prosthetic_grasp.cli`: the console script without its launcher."""

import sys

from prosthetic_grasp.cli import main

sys.exit(main())
