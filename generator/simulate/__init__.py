"""gen-rp simulate: the command line (cli.py), the runs (engine.py: RK4 in the generated C,
DOP853 over it), the streamed trace (trace.py: CSV text, the plot's summary) and the
plot (plots.py)."""
from .cli import SEED_MATLAB_SECONDS, default_state, main, setup
from .engine import (MAX_STEPS, adaptive, failure, plan, rk4, run, run_adaptive, time_grid)
from .trace import columns

__all__ = ["MAX_STEPS", "SEED_MATLAB_SECONDS", "adaptive", "columns", "default_state", "failure",
           "main", "plan", "rk4", "run", "run_adaptive", "setup", "time_grid"]
