"""`python -m t4t_ar` (e.g. under `torchrun -m t4t_ar train ...`) is the t4t-ar command."""

import sys

from t4t_ar.cli.main import main

sys.exit(main())
