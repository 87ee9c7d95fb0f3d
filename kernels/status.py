"""How a run ended: one table of (code, word, message) for every solver (a plain-data module).

The compiled solver (kernels/solve.py), the paper's scheme (kernels/eulerian/), the SciPy
reference path (kernels/reference.py) and the sweep layer (an exception in a scene) all return
these codes, and each code means one thing everywhere: a study that mixes schemes writes one
unambiguous CF ``flag_values``/``flag_meanings`` for its ``status`` variable (sweep/meta.py
takes them from ``ROWS``); tests/kernels/test_state.py checks the table.

The constants are plain ints so that nopython code returns them as compile-time constants.
"""

S_EXCEPTION = -1  # assigned by the sweep layer (sweep/execute.py), never by a solver
S_OK = 0
S_DOMAIN = 1
S_MAXSTEPS = 2
S_TMAX = 3
S_HMIN = 4
S_LINEAR = 5
S_METHOD = 6
S_BUDGET = 7
S_INIT = 8
S_STALLED = 9

# (code, word, message), in code order.  Words are single CF flag_meanings tokens.
ROWS = (
    (S_EXCEPTION, "exception", "the scene raised an exception (the message says which)"),
    (S_OK, "ok", "settled at equilibrium"),
    (S_DOMAIN, "domain", "a state left the model's domain (J <= 1, phi outside (0, 1)) and no smaller step helped"),
    (S_MAXSTEPS, "max_steps", "step budget exhausted before the scene settled"),
    (S_TMAX, "t_max", "did not settle before t_max"),
    (S_HMIN, "step_underflow", "step size underflow"),
    (S_LINEAR, "linear_solve", "singular linear system in the implicit step"),
    (S_METHOD, "method", "the method code is not one of the solver's (kernels.solve.METHODS)"),
    (S_BUDGET, "budget", "wall-time budget exhausted"),
    (S_INIT, "initial_domain", "the initial state is outside the model's domain"),
    (S_STALLED, "stalled", "came to rest away from a_eq: solid volume drifted (tighten rtol)"),
)
WORDS = {code: word for code, word, _ in ROWS}
MESSAGES = {code: message for code, _, message in ROWS}


def word(code: int) -> str:
    """The status word of ``code`` ("error" for a code outside the table)."""
    return WORDS.get(int(code), "error")


def message(code: int) -> str:
    """The status message of ``code``."""
    return MESSAGES.get(int(code), f"status {int(code)}")
