"""Bad input to `python -m sweep scene` and to the top-level parser, in real processes.

Specified for every row: exit status 2, nothing on stdout, exactly one stderr line
``python -m sweep[ scene]: error: <what is wrong>; <what is allowed>`` containing the row's
expected text (which names the parameter or option), no traceback, and nothing written: every
``scene`` row also names an existing trace file (``old.csv``, which must stay byte for byte
and mtime the same) unless the row tests ``--trace`` itself, and the snapshot of the working
directory before and after must be equal (a new trace file would show).

Rows are plain (argv, expected substring); the helper is ``support.assert_bad_input``
so that the ``run`` and ``plot`` tables (in their own files) share it.
"""

import pytest
from support import assert_bad_input

SCENE_ROWS = [
    # each parameter out of range on both sides (what is wrong names the violated end)
    (["--mu0", "1"], "--mu0: mu0 = 1 is above 0"),
    (["--mu0", "-2e6"], "mu0 = -2000000 is below -1e6"),
    (["--mu", "5"], "--mu: mu = 5 is above 0"),
    (["--mu", "-1e7"], "mu = -10000000 is below -1e6"),
    (["--mu", "-5e3", "--mu0", "-5e3"], "mu = -5000 equals mu0"),
    (["--fd-star", "0"], "fd_star = 0 is at or below 0"),
    (["--fd-star=-1"], "fd_star = -1 is at or below 0"),
    (["--beta", "-0.1"], "beta = -0.1 is below 0"),
    (["--beta", "7"], "beta = 7 is above 4"),
    (["--omega-ratio", "0"], "omega_ratio = 0 is at or below 1e-7"),
    (["--omega-ratio", "0.2"], "omega_ratio = 0.2 is above 0.1"),
    (["--alpha", "0.5"], "alpha = 0.5 is below 1"),
    (["--alpha", "1e7"], "alpha = 10000000 is above 1e6"),
    (["--chi", "0.9"], "chi = 0.9 is at or above 0.565246 = (1 + alpha**-0.5)**2/2"),
    (["--chi", "-11"], "chi = -11 is below -10"),
    (["--alpha", "1e6", "--chi", "0.52"], "allowed: [-10, 0.501) for alpha = 1000000"),
    (["--rtol", "1"], "rtol = 1 is above 0.1"),
    (["--rtol", "1e-12"], "rtol = 1e-12 is below 1e-10"),
    (["--cells", "7"], "cells = 7 is below 8"),
    (["--cells", "30000"], "cells = 30000 is above 20000"),
    (["--omega-ratio", "0.1", "--mu", "-5e3"], "numerically dry"),
    # not numbers, NaN, not whole, bad choices, bad times
    (["--beta", "abc"], "--beta: 'abc' is not a number; allowed: [0, 4]"),
    (["--chi", "nan"], "--chi: NaN is not a number"),
    (["--cells", "3.5"], "--cells: '3.5' is not a whole number"),
    (["--cells", "inf"], "--cells: 'inf' is not a whole number"),
    (["--method", "euler"], "method = 'euler' is not known; allowed: one of auto, rosenbrock"),
    (["--grid", "hex"], "grid = 'hex' is not known; allowed: one of clustered, uniform, paper"),
    (["--times", "1,x"], "--times: 'x' is not a number"),
    (["--times=-1"], "times = -1 is not finite and >= 0"),
    (["--times", "1,inf"], "times = inf is not finite and >= 0"),
    # the parser: unknown flag, missing value, stray argument
    (["--no-such-option"], "scene: error: unknown option --no-such-option"),
    (["--fd-str", "1e4"], "unknown option --fd-str (did you mean --fd-star?)"),
    (["stray"], "scene: error: unexpected argument 'stray'"),
    (["--json", "--mu"], "argument --mu: expected one argument"),
    # the trace: rows and path, checked before the solve
    (["--trace", "new.csv", "--trace-rows", "0"], "--trace-rows 0 is below 1"),
    (["--trace", "new.csv", "--trace-rows", "-1"], "--trace-rows -1 is below 1"),
    (["--trace", "new.csv", "--trace-rows", "many"], "--trace-rows 'many' is not a number"),
    (["--trace", "no_such_dir/t.csv"], "--trace no_such_dir/t.csv: directory 'no_such_dir' does not exist"),
    (["--trace", "adir"], "--trace adir is a directory"),
]

TOP_ROWS = [
    ([], "python -m sweep: error: the following arguments are required"),
    (
        ["simulate"],
        "python -m sweep: error: argument {scene,run,plot,critical,fit,fields,cluster-script}: "
        "invalid choice: 'simulate'",
    ),
]


@pytest.fixture
def workdir(tmp_path):
    (tmp_path / "old.csv").write_text("t,a\n0,1\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir" / "keep.txt").write_text("x")
    return tmp_path


@pytest.mark.parametrize("argv, expected", SCENE_ROWS, ids=[" ".join(a) for a, _ in SCENE_ROWS])
def test_scene_bad_input(workdir, argv, expected):
    extra = [] if "--trace" in argv else ["--trace", "old.csv"]
    assert_bad_input(["scene", *argv, *extra], expected, cwd=workdir)


@pytest.mark.parametrize("argv, expected", TOP_ROWS, ids=[" ".join(a) or "(none)" for a, _ in TOP_ROWS])
def test_top_level_bad_input(workdir, argv, expected):
    assert_bad_input(argv, expected, cwd=workdir)


def test_the_table_is_large_and_distinct():
    rows = SCENE_ROWS + TOP_ROWS
    assert len({tuple(a) for a, _ in rows}) == len(rows) >= 20
