"""gen-rp compare: Gibbs-Appell against Lagrange and Kane, through the same CSE, printer and C.

    gen-rp compare --links 1..8 [--methods gibbs-appell,lagrange,kane] [--budget 120]
                   [--out out/compare] [--twist 0] [--states 100] [--repeat 3]
                   [--exact-up-to 3] [--markdown docs/compare.md]

--links takes a range 1..8, a list 2,4,6, or both (1..3,6).  Per n and method, one worker
process (worker.py) derives the seed's chain of n links (twist --twist on every joint),
generates the C that `gen-rp --links n --method M --functions
mass_matrix,rhs,dynamics,forward_dynamics_ldlt` writes into OUT/M/rp<n>/, compiles it with
the harness templates/c/compare_harness.c.jinja, times P_mass_matrix + P_rhs in a C loop
(CPU time) and evaluates both at random states; for n <= --exact-up-to it also checks that
the difference from Gibbs-Appell reduces to zero symbolically.  A worker that runs past
--budget seconds is stopped; that method's remaining n show "over budget".  Gibbs-Appell
always runs: it is the reference of the agreement columns.
Written to OUT, each file atomically (report.py): compare.csv, compare.txt (the terminal
table), compare.md (the same as Markdown), compare.png (log scale: operations and
derivation time against n per method, with the seed's count); with --markdown FILE also
the block between <!-- compare:begin --> and <!-- compare:end --> of FILE.
"""
from .cli import DEFAULT_BUDGET, DEFAULT_OUT, main, parse_links
from .report import (COLUMN_MEANING, COLUMNS, GOAL_FRACTION, csv_text, goal_lines, machine,
                     plot_png, table_markdown, table_text)
from .worker import FROM_I_AND_RE, OVER, TIMING_RUNS, compare, max_rel_diff, random_states, run_one

__all__ = ["COLUMNS", "COLUMN_MEANING", "DEFAULT_BUDGET", "DEFAULT_OUT", "FROM_I_AND_RE", "GOAL_FRACTION",
           "OVER", "TIMING_RUNS", "compare", "csv_text", "goal_lines", "machine", "main", "max_rel_diff",
           "parse_links", "plot_png", "random_states", "run_one", "table_markdown", "table_text"]
