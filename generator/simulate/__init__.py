"""gen-rp simulate: the command line (cli.py, its output paths in outputs.py), the runs
(engine.py: RK4 in the generated C, DOP853 over it; contacts.py: where their contacts
are), the streamed trace (trace.py: CSV text, the plot's summaries; derived.py: the tip,
the energies and the balance per block), the plot (plots.py), the animation
(animate.py), and --batch FILE.csv (batch_file.py: its rows checked; batch.py: the runs,
the long table or one CSV per run, the summary)."""
from .cli import SEED_MATLAB_SECONDS, default_state, main, setup
from .engine import (MAX_STEPS, adaptive, failure, plan, rk4, run, run_adaptive, time_grid)
from .trace import columns

__all__ = ["MAX_STEPS", "SEED_MATLAB_SECONDS", "adaptive", "columns", "default_state", "failure",
           "main", "plan", "rk4", "run", "run_adaptive", "setup", "time_grid"]
