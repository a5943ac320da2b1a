"""The CasADi bridge: P_casadi.c, CasADi external functions (each with its jac_) over P.c."""
