"""The numerics policy: every calibrated constant of the resolution rules, with its reason.

``Policy`` is frozen data, passed explicitly to the functions that use it (solver.resolution,
solver.driver); nothing reads a module global.  To change a constant for one call, replace it:

    run_scene(scene, policy=dataclasses.replace(DEFAULT_POLICY, max_cells=800))

(the benchmark's step budget and the tests' small cell budgets do exactly that).  The rules
themselves are in solver/resolution.py; docs/numerics.md "Resolution policy" has the
measurements behind each number.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Policy:
    """Calibrated constants of the grid ladder, the time tolerance, the fast-drying split, the
    skin grid, the peak stop and the quasi-static shortcut (units: cells, or dimensionless)."""

    # --- Grid ladder (measured: docs/numerics.md "Grid convergence").  With cells=None a scene is
    # solved on a ladder of grids N0, 2 N0, 4 N0, ... and the observables that converge smoothly
    # (``extrapolated``) are Richardson-extrapolated (order 2, the measured asymptotic order) from
    # the two finest grids (the last one may be max_cells itself, a ratio r in [1.5, 2):
    # resolution.next_cells, /(r**2 - 1)).  The ladder stops when the error estimate of every
    # target observable is below rtol, or at max_cells with resolved = 0 (the values and their
    # error estimates are still reported):
    #   |x_2N - x_N| / 3 of the last pair (the estimated error of the fine grid, an upper bound for
    #   the extrapolated value in the asymptotic range), or, from three levels on, the change of the
    #   extrapolated value between the last two pairs when that is smaller (an estimate of the error
    #   of the previous extrapolation, so again an upper bound of the last one's when converging).
    # The first grid grows with the drying Peclet number Pe = F_d* / D(J_eq) (D: effective
    # diffusivity at the equilibrium state, i.e. in the dry skin that carries the maximum) and with
    # 1/sqrt(rtol): N0 = grid_c Pe**grid_q (rtol / 1e-3)**-0.5.  Calibrated on 108 drying scenes
    # (F_d* 1e2..1e6 x beta 1..2.5, chi 0/0.4, w 5e-5..5e-4, mu* -5e3/-2e4): the smallest N whose
    # pair (N, 2N) meets 1e-3 on both targets fits 39 Pe**0.40 (log residual std 0.21); grid_c = 45
    # is 1.15x that, so most scenes stop after two levels (tests/sweep/test_resolution.py: >= 80 %
    # of F_d* 1e3..1e5).  Too coarse a start costs a third level (~4x); too fine ~N^2 (the drying
    # front crosses every cell, so steps grow like N).  Free drying and swelling use base_cells
    # (the free-drying maximum sits at the surface at t = 0+ and needs no skin resolution).
    base_cells: int = 48
    grid_c: float = 45.0
    grid_q: float = 0.4
    min_cells: int = 24
    max_cells: int = 1600
    # a last level at max_cells only if it refines by at least this much (test_last_level_uses_the_cell_budget)
    last_ratio_min: float = 1.5
    targets: tuple = ("max_s_theta", "t_crossover")  # the accuracy target of a scene
    extrapolated: tuple = ("max_s_theta", "t_crossover", "t50", "t90", "t99")
    # The order behind the grid term (resolution.grid_term).  For an error C N**-p the pair
    # difference |x_2N - x_N| / 3 bounds the order-2 extrapolation's error only for p >= 1.32
    # (2**p >= 2.5); r/(r**2 - 1) of it (2/3 at r = 2) bounds it for any p >= 1.  The latter is used
    #   - for any_order, t50: in fast drying the front shapes a(t) until about t50, and t50 converges
    #     at order 1.22-1.36 on the ladder's grids 48..384 (F_d* 3e5, 1e6, 1e7, clustered, the same
    #     at tol 1e-2 and 1e-4), where |x_2N - x_N| / 3 fell short (F_d* = 1e6, rtol 1e-2: 6.5e-3
    #     against a true 6.9e-3); t90 and t99 measured 1.42-1.58 and 1.52-1.73 there, inside the
    #     order-2 bound (driver.a_at_ladder uses the any-order bound for a(t), for the same reason);
    #   - for every key of a pair whose coarse grid is below the first grid at rtol order2_rtol
    #     (resolution.order2_grid): the first grid's N ~ rtol**-0.5 assumes order 2 from the start,
    #     but at rtol 1e-2 fast drying's first pairs are pre-asymptotic: max_s_theta's order on
    #     72-144-288 cells at F_d* = 3e5 was 1.0-1.1 (1.15 at 1e5 on 48-96-192, 1.4 at 3e4), the
    #     pair rule 1.8e-3 against a true 2.45e-3 (the time part: < 2e-4, tol 1e-2 against 1e-4);
    #     from the first grid at rtol 1e-3 on the orders were 1.3-1.7 and the pair rule held there
    #     (docs/benchmarks_coverage.md).  At F_d* <= 1e4 the order is ~2 from 24 cells: there the
    #     any-order bound is a 2x margin at rtol 1e-2.
    # Neither adds a solve at rtol <= order2_rtol (t50 stops no ladder; the first grid is then at or
    # above order2_grid).  At rtol 1e-2 the larger term can cost a third level: 1 of the coverage
    # set's 44 rtol-1e-2 ladders (alpha100_1e4), and F_d* ~ 4.5e4 at w 1.09e-4 (32/64 -> 32/64/128).
    any_order: tuple = ("t50",)
    order2_rtol: float = 1e-3

    # --- Time tolerance.  rtol * time_tol_factor so that grid differences dominate, and rtol itself
    # for fast drying (Pe >= pe_loose_time): there the steps are set by the drying front crossing
    # the cells more than by the tolerance: on the fracture-map workload (F_d* 6.8e4..1e6 x 3 beta)
    # going from tol = rtol/4 to rtol moved max_s_theta by <= 2.6e-5, t_crossover by <= 1.1e-5 and
    # t99 by <= 1.3e-4, for 25 % fewer steps; below, slow near-uniform drying makes the maximum
    # sensitive to the time tolerance (it moved by up to 6e-4 at F_d* ~ 2e2 on 24/48 cells).
    time_tol_factor: float = 0.25
    pe_loose_time: float = 10.0
    # Swelling and free drying (and drying whose limit released before t50): rtol/16.  There the
    # late steps grow long while a(t) flattens, and the times t50..t99 found in them move by up to
    # 4 tol (free swelling from mu* -2e4, rtol 1e-2: t99 off by 9.4e-3 at tol = rtol/4 on 192
    # cells, by 4e-5 at tol/100), which at rtol/4 would leave the time term of t99 (time_err_c)
    # above rtol; at rtol/16 it is ~1/4 of rtol, for ~1.6x the steps of those (cheap) scenes.
    time_tol_factor_free: float = 0.0625

    # --- Time-integration term of every error estimate (solver.resolution.time_error).  The grid
    # ladder's Richardson term measures the grid error only: both levels run at the same time
    # tolerance tol, so what the step control leaves is nearly common to both and cancels in
    # their difference (measured: at F_d* = 10, rtol 1e-3, max_s_theta's true error was 45x its
    # Richardson term, t99's 900x; tests/sweep/test_error_estimates.py).  Each reported <key>_err
    # adds c tol |x| (|x| the value; for a(t) the size change |a0 - a_eq|, for the fields the
    # field's value), c = time_err_c[key][regime] of three regimes (solver.resolution.time_regime):
    #   limited: evaporation-limited drying at tol = rtol/4 (Pe < pe_loose_time): a(t) is linear
    #     while the limit binds, the times are well conditioned;
    #   free: swelling and free drying (tol = rtol/4): a(t) ~ sqrt(t) early and flattens late,
    #     so a small error of a moves t90, t99 much (a time error of a is divided by da/dt);
    #   fast: tol = rtol itself (Pe >= pe_loose_time): the steps are set by the drying front
    #     crossing the cells, the time error is far below tol.
    # t_max_s_theta, the time of a flat maximum, moves like the square root of the value's error:
    # c sqrt(tol) t_max; max_s_theta's time error grows faster than tol (the largest single-run
    # errors over the calibration set: 2e-3 at tol 2.5e-3, 1.1e-4 at 2.5e-4, 4e-6 at 2.5e-5, an
    # envelope 3.5 tol**1.25): c tol**1.25 |x|, so that a constant fitted at the loose end does not
    # charge the default rtol four times what it measured there.
    # Calibration (bench.config.CALIBRATION_SCENES: F_d* 1e1..1e6 and free drying, free swelling,
    # both small pairs, each at rtol 1e-2, 1e-3, 1e-4, against its bench reference): per key and
    # regime the largest (|x - x_ref| - grid term - u_ref) / (tol |x_ref|) of the ladder results
    # (the grid term alone: time_err_c = 0), and the largest |x(tol) - x(tol/100)| / (tol |x|) of
    # single runs at the ladders' two finest grids; c is 2x the larger, rounded up
    # (limited / free / fast; free at tol = rtol/16, time_tol_factor_free):
    #   max_s_theta (tol**1.25)  3.5 (F_d* 1e2) / 0.8 / 0.038              -> 7 / 2 / 0.08
    #   t_crossover   0.019 / - / 0.0066                                   -> 0.04 / 0.04 / 0.015
    #   t50           0.013 / 0.68 (free swelling) / 7e-8                  -> 0.03 / 1.4 / 0.01
    #   t90           0.018 / 2.3 (free swelling) / 0.0081                 -> 0.04 / 5 / 0.02
    #   t99           0.020 / 1.5 (free swelling) / 0.062                  -> 0.04 / 3 / 0.15
    #   a(t)          0.015 / 0.32 (free swelling) / 0.0017                -> 0.03 / 0.65 / 0.005
    #   t_max (sqrt)  0.20 / 36 (small swelling: a broad maximum) / 0.29   -> 0.5 / 73 / 0.6
    # (a(t) on top of the step control's own 0.1 tol of solver.driver.a_at_own_err; the fields take
    # a(t)'s constants).  Verified on the held-out scenes of the benchmark's coverage set
    # (docs/benchmarks_coverage.md).
    time_err_c: tuple = (
        ("max_s_theta", (7.0, 2.0, 0.08)),
        ("t_max_s_theta", (0.5, 73.0, 0.6)),
        ("t_crossover", (0.04, 0.04, 0.015)),
        ("t50", (0.03, 1.4, 0.01)),
        ("t90", (0.04, 5.0, 0.02)),
        ("t99", (0.04, 3.0, 0.15)),
        ("a_at", (0.03, 0.65, 0.005)),
        ("fields", (0.03, 0.65, 0.005)),
    )
    # the power of tol in each key's time term (1 where not listed)
    time_err_q: tuple = (("max_s_theta", 1.25),)

    # --- One run: it has settled when |a - a_eq| <= settle |a0 - a_eq|, every cell's
    # |J - J_eq| <= settle |J0 - J_eq|, the limit is released and all requested times are passed
    # (docs/numerics.md "Time integration"; there is no fixed end time); t_max and max_steps end a
    # run that does not settle (status t_max, max_steps).  The benchmark's step budget replaces
    # max_steps (bench/runs.run_budgeted).
    settle: float = 1e-5
    t_max: float = 1e6
    max_steps: int = 2_000_000

    # --- Peak stop: peak-only runs stop once max_r s_t is falling and 5 % below its maximum
    # (kernels.peak.peak_final; tests/kernels/test_peak_stop.py: bit for bit the full run's peak).
    peak_drop: float = 0.05

    # --- Fast drying (Pe >= pe_split): each group of observables gets the resolution it needs.
    # The stress peak and t_crossover need fine grids but only the start of the run (the peak
    # stop), the time course (t50..t99, a(t), a_final) the whole run but coarse grids (its error is
    # set by the bulk, not the skin).  Two ladders: peak runs stopped at the peak from the first
    # grid, and full runs from time_first_grid with their own error estimates on time_reported,
    # stopping on time_targets (t50, t90 get estimates but no criterion).  Below pe_split one
    # ladder of full runs serves both: measured (wall of the single ladder / the split, beta 1.5
    # and 1.85): 0.62-0.97 at Pe 15-35 (the extra coarse runs cost more than the stopped tails
    # save), 0.85 and 1.19 at Pe ~50, 1.07-1.82 at Pe 71-164 (F_d* 5e5-1e6).
    pe_split: float = 60.0
    time_first_grid: int = 48
    time_targets: tuple = ("t99",)  # the drying time
    time_reported: tuple = ("t50", "t90", "t99")

    # --- The skin grid of the peak ladder (docs/numerics.md "Skin grid").  Before the stress peak of
    # fast drying the dry skin grows from the surface to a depth set by the solvent lost, and the
    # error of max_s_theta and t_crossover is set by the cell width where the drying front passes,
    # not at the surface nor in the core (at F_d* = 1e6, beta 1.5: the same values on grids with
    # 8x-2048x surface clustering at equal N, and on skin grids with equal skin widths and
    # different cores).  So the peak ladder puts skin_fraction of its cells, uniformly, in
    # [r_skin, 1]: r_skin from a coarse pilot peak run, by the mass balance of a sharp front at the
    # pilot's stop (solver.physics.skin_front_radius):
    #     R_s^3 = 1 - (a0^3 - a_stop^3) / (a0^3 - a_eq^3),   1 - r_skin = skin_margin (1 - R_s),
    # clipped to skin_r_range, repeated once on the pilot's own skin grid (the first pilot's skin
    # may be a cell or two); margins 1.1-1.6 differ by less than rtol
    # (test_skin_radius_margin_does_not_move_the_result_beyond_rtol).  Pilots on skin_pilot_cells
    # cells, or half the first skin grid when that is smaller (loose rtol: 24-cell pilots place
    # r_skin within 2-4 % of 1 - r_skin of the 48-cell ones, well inside the margin).  First grid
    # skin_c Pe**grid_q (rtol/1e-3)**-0.5: calibrated on 13 scenes (F_d* 4.6e5..3e6 x beta
    # 1.5..2.5, chi 0, w 5e-4, mu* -2e4, alpha 100), whose smallest two-level N lay at 0.6..1.1 of
    # 20 Pe**0.4; at equal accuracy the skin grid needs ~1/2 to 1/3 of the clustered grid's cells.
    skin_fraction: float = 0.9
    skin_margin: float = 1.1
    skin_c: float = 22.0
    skin_pilot_cells: int = 48
    skin_r_range: tuple = (0.02, 0.995)

    # --- Quasi-static shortcut (appendix Quasi-static model).  Its error on max_s_theta is linear in
    # F_d* and, across materials, qs_c * F_d* / D(J*) with D the effective diffusivity at the state
    # of the quasi-static maximum J* = 3 sqrt 3 (a = sqrt 3): qs_c = 0.345 +- 2 % measured for
    # beta 1..2.5, w 5e-5..5e-4, chi 0..0.4, mu -5e3..-2e4 (tests/kernels/test_quasistatic.py
    # re-measures it).  It is used, for method "auto" with cells=None, when qs_safety times that
    # estimate is below rtol.
    qs_c: float = 0.345
    qs_safety: float = 2.0
    # the reported max_s_theta_err and t_crossover_err of the shortcut: its estimate times this (the
    # fit's spread is 2 %; at F_d* = 10 the true error was 1.01x the bare estimate, bench coverage)
    qs_err_margin: float = 1.1

    # --- grid = "paper": the paper's N (appendix Numerical scheme) when cells is not given.
    paper_cells: int = 100


DEFAULT_POLICY = Policy()
