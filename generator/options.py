"""How to generate: Options, the public functions, and the rules for a C prefix."""
from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from typing import Optional

from .backends.c.printer import REALS
from .description import Robot

C_KEYWORDS = set("""auto break case char const continue default do double else enum extern
float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
bool true false asm class delete new operator private protected public template this
throw try catch virtual namespace using friend typename mutable explicit""".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}\Z")
# Stems of the C (C99..C23), POSIX and common system headers: `<prefix>.h` in a folder on
# the include path would shadow them (`-I<out>` and `#include <math.h>` reads ours).
# Compared without case, as macOS and Windows file systems do.
C_HEADERS = set("""assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp
signal stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn
string tgmath threads time uchar wchar wctype
aio cpio dirent dlfcn fcntl fmtmsg fnmatch ftw glob grp iconv langinfo libgen libintl monetary
mqueue ndbm netdb nl_types poll pthread pwd regex sched search semaphore spawn strings stropts
syslog tar termios trace ulimit unistd utime utmp utmpx wordexp
alloca byteswap endian err error execinfo features getopt malloc memory sgtty shadow sysexits
termio values xlocale""".split())

# forward_dynamics is the O(n) articulated-body recursion (aba.py); forward_dynamics_ldlt
# the LDL^T of I from P_dynamics.  bench (make bench), gcc -O2, rough ns per call (best of
# runs on a busy 2-core machine): a tie at n = 1, the recursion ahead from n = 2 on planar
# and twisted seed chains, 4-14x at n = 20; so P_forward_dynamics is the recursion at every n.
FUNCTIONS = ("mass_matrix", "rhs", "dynamics", "forward_dynamics", "forward_dynamics_ldlt",
             "inverse_dynamics", "tip_pose", "frame_origins", "tip_jacobian", "tip_pose_jacobian", "tip_bias", "energy",
             "gravity",
             "inverse_dynamics_derivatives", "forward_dynamics_derivatives", "rk4_step")
# What a function calls in C, so it is emitted too (forward_dynamics_ldlt: P_dynamics;
# the derivatives, issue 17: dFD/dx = -I^-1 dID/dx at ddtheta = FD(x)).
NEEDS = {"forward_dynamics_ldlt": ("dynamics",),
         "forward_dynamics_derivatives": ("forward_dynamics", "inverse_dynamics_derivatives", "mass_matrix"),
         "rk4_step": ("forward_dynamics", "forward_dynamics_derivatives")}
FUNCTIONS += ("forward_dynamics_batch", "inverse_dynamics_batch", "dynamics_batch")  # P_<single>_batch: many states
BATCH_ROUTES = ("auto", "vector", "loop")  # Options.batch_route; backends/c/batch.py batch_route
FD_ROUTES = ("auto", "recursion", "solve")  # Options.fd_route; backends/c/derivatives.py fd_route
METHODS = ("gibbs-appell",)
# What P_sim.c calls (templates/c/sim.c.jinja): P_forward_dynamics while nothing is held,
# P_dynamics for the held set, P_mass_matrix for the impulse at a contact.
SIM_NEEDS = ("mass_matrix", "dynamics", "forward_dynamics")
# What P_casadi.c calls (templates/casadi/casadi.c.jinja): each bridge function and what
# its jac_ is made of.
CASADI_NEEDS = ("forward_dynamics", "forward_dynamics_derivatives", "inverse_dynamics",
                "inverse_dynamics_derivatives", "mass_matrix", "rk4_step", "tip_pose", "tip_jacobian")


def check_prefix(prefix: str) -> str:
    """A prefix becomes C identifiers: letters, digits, '_', starting with a letter."""
    if not _IDENT.match(prefix or ""):
        raise ValueError(f"prefix {prefix!r} is not a C identifier (letter first, then letters, "
                         "digits or '_', at most 31 characters)")
    if prefix in C_KEYWORDS or keyword.iskeyword(prefix):
        raise ValueError(f"prefix {prefix!r} is a reserved word")
    if prefix.lower() in C_HEADERS:
        raise ValueError(f"prefix {prefix!r} would write {prefix}.h, which shadows the standard "
                         f"header <{prefix.lower()}.h>")
    return prefix


@dataclass(frozen=True)
class Options:
    """How to generate, in one place.

    prefix:    C prefix of every public name (default: the robot's name, rp<n> for --links)
    real:      "double" or "float": the C type of every number
    functions: which public functions to emit, a non-empty tuple of FUNCTIONS names
               (each brings what it calls, NEEDS, as forward_dynamics_ldlt brings dynamics;
               sim brings SIM_NEEDS, casadi CASADI_NEEDS)
    bake:      fold the description's numbers into the code; P_params is then not read
    sim:       also emit P_sim.h/.c, the RK4 loop with joint stops
    casadi:    also emit P_casadi.c, CasADi external functions with their jac_ (wrapper.py
               of backends/casadi)
    casadi_params: with casadi, the numbers of P_params as a last input p of each function
               (not with bake, which folds them away)
    batch_route: how the batch functions run their states: "vector" (the single call's
               straight lines in a loop over lanes, vectorised across states), "loop" (a loop
               of single calls: no extra compile cost) or "auto" (vector up to
               BATCH_VECTOR_MAX coordinates, loop beyond; backends/c/batch.py)
    fd_route:  how P_forward_dynamics_derivatives is computed: "recursion" (forward mode
               through the articulated-body recursion, lowered: fewer instructions, 3-4x the C), "solve"
               (composed in C of the inverse-dynamics derivatives and an LDL^T solve:
               compact, O(N^3)) or "auto" (recursion up to FD_RECURSION_MAX coordinates,
               solve beyond; backends/c/derivatives.py)
    command:   the command line recorded in the files' preamble
    """

    prefix: Optional[str] = None
    real: str = "double"
    functions: tuple = FUNCTIONS
    bake: bool = False
    sim: bool = False
    casadi: bool = False
    casadi_params: bool = False
    batch_route: str = "auto"
    fd_route: str = "auto"
    command: Optional[str] = None

    def __post_init__(self):
        if self.prefix is not None:
            if not isinstance(self.prefix, str):
                raise ValueError(f"prefix must be a string, got {self.prefix!r}")
            check_prefix(self.prefix)
        if self.real not in REALS:
            raise ValueError(f"real type must be one of {', '.join(REALS)}, got {self.real!r}")
        if isinstance(self.functions, str) or not isinstance(self.functions, (tuple, list)):
            raise ValueError(f"functions must be a tuple of names from {', '.join(FUNCTIONS)}, "
                             f"got {self.functions!r}")
        unknown = [f for f in self.functions if f not in FUNCTIONS]
        if unknown:
            raise ValueError(f"unknown function(s): {', '.join(map(str, unknown))}; "
                             f"choose from {', '.join(FUNCTIONS)}")
        if not self.functions:
            raise ValueError(f"functions is empty; choose from {', '.join(FUNCTIONS)}")
        object.__setattr__(self, "functions", tuple(self.functions))
        for name in ("bake", "sim", "casadi", "casadi_params"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.casadi_params and not self.casadi:
            raise ValueError("casadi_params is an input of the CasADi functions: it needs casadi")
        if self.casadi_params and self.bake:
            raise ValueError("casadi_params passes P_params at run time, which bake folds into the code")
        if self.batch_route not in BATCH_ROUTES:
            raise ValueError(f"batch route must be one of {', '.join(BATCH_ROUTES)}, got {self.batch_route!r}")
        if self.fd_route not in FD_ROUTES:
            raise ValueError(f"fd route must be one of {', '.join(FD_ROUTES)}, got {self.fd_route!r}")
        if self.command is not None and not isinstance(self.command, str):
            raise ValueError(f"command must be a string, got {self.command!r}")

    @staticmethod
    def given(options) -> "Options":
        """options as passed to an entry point: None means Options(); anything else but an
        Options is a TypeError (no loose keyword beside it)."""
        if options is None:
            return Options()
        if not isinstance(options, Options):
            raise TypeError(f"options must be an options.Options, got {type(options).__name__}")
        return options

    def prefix_for(self, robot: Robot) -> str:
        return check_prefix(self.prefix or robot.name)

    def wanted(self) -> tuple:
        """The functions emitted, in FUNCTIONS order: those asked for, what they call (NEEDS,
        transitively: the LDL^T route calls P_dynamics), and with sim what P_sim.c calls
        (SIM_NEEDS), with casadi what P_casadi.c calls (CASADI_NEEDS), and the single function
        of a batch one."""
        want = set(self.functions)
        if self.sim:
            want |= set(SIM_NEEDS)
        if self.casadi:
            want |= set(CASADI_NEEDS)
        want |= {f[:-len("_batch")] for f in want if f.endswith("_batch")}  # lowered from the single's IR
        while True:
            more = {f for w in want for f in NEEDS.get(w, ())} - want
            if not more:
                break
            want |= more
        return tuple(f for f in FUNCTIONS if f in want)
