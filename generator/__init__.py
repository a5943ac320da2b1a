"""gen-rp: recursive Gibbs-Appell equations of motion for revolute-prismatic arms, as C.

The pipeline, one stage per place (docs/development.md):
    description, params -> derive/ -> cse, ir -> backends/c/ (printer, templates/c/) -> C files
pipeline.py runs it; ffi.py loads the C; checks/ holds the oracles, which no product module imports.
"""

__version__ = "0.1.0"
