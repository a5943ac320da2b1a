"""gen-rp: recursive Gibbs-Appell equations of motion for revolute-prismatic arms, as C.

Pipeline, one module per stage:
    description -> gibbs_appell (derivation) -> cse -> printer -> render (templates) -> C
with lagrange and reference as independent checks and ffi to load the C.
"""

__version__ = "0.1.0"
