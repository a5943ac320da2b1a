"""The return codes of the generated C, in one table: P.h's and P_sim.h's #defines are
rendered from it, Model.Status is made from it, and messages read its meanings.

    STATUS      P_OK, P_ERR_*        (P.h: every function that returns int)
    SIM_STATUS  P_SIM_ERR_*          (P_sim.h: P_simulate, besides STATUS)
"""
from __future__ import annotations

import enum
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Code:
    name: str      # after "<prefix>_": OK, ERR_NONFINITE, SIM_ERR_ARGS, ...
    value: int
    meaning: str   # one line, for headers and messages

    def define(self, prefix: str, note: bool = True) -> str:
        """`#define P_NAME  value  /* meaning */` as the headers spell it (P_OK bare)."""
        text = f"#define {prefix}_{self.name:<16}{self.value}"
        return text + (f"  /* {self.meaning} */" if note and self.value else "")


STATUS = (
    Code("OK", 0, "success"),
    Code("ERR_NONFINITE", 1, "an input, parameter or the result is NaN or infinite"),
    Code("ERR_NOT_SPD", 2, "I(Theta) is not (numerically) positive definite"),
)
SIM_STATUS = (
    Code("SIM_ERR_ARGS", 10, "P_simulate refused its arguments"),
    Code("SIM_ERR_STALL", 11, "too many contacts and releases within one step (chatter at a stop)"),
    Code("SIM_ERR_BLOWUP", 12, "a state entry grew beyond P_SIM_STATE_LIMIT (RK4 unstable)"),
)


def codes(sim: bool = False) -> tuple:
    """The codes of P.h (and P_sim.h)."""
    return STATUS + (SIM_STATUS if sim else ())


def enum_for(prefix: str, sim: bool = False) -> type:
    """An IntEnum of the codes, members named without the prefix (Status.OK, ...)."""
    return enum.IntEnum(f"{prefix}_status", [(c.name, c.value) for c in codes(sim)])


def describe(code: int, prefix: str = "P") -> str:
    """One line for a return code: `P_ERR_NOT_SPD (2): I(Theta) is not ...`."""
    for c in codes(sim=True):
        if c.value == int(code):
            return f"{prefix}_{c.name} ({c.value}): {c.meaning.replace('P_', prefix + '_')}"
    return f"code {int(code)} (not a gen-rp status)"


def from_header(header: str, prefix: str) -> dict:
    """name -> value of the `#define P_OK 0`, `P_ERR_... k`, `P_SIM_ERR_... k` lines of a
    header's text (P.h, and P_sim.h after it): a cross-check of a header against the table."""
    found = re.findall(rf"^#define[ \t]+{re.escape(prefix)}_(OK|(?:SIM_)?ERR_\w+)[ \t]+(\d+)\b",
                       header, re.M)
    if not any(name == "OK" for name, _ in found):
        raise ValueError(f"{prefix}.h defines no {prefix}_OK: not a gen-rp header")
    return {name: int(v) for name, v in found}
