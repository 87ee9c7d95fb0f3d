"""The paper's own scheme: Eulerian finite volumes on a uniformly stretched grid (appendix
"Numerical integration", eq:drdefs, eq:philawFV), as a second, independent discretisation.

Unknowns: y[0..N-1] = phi_i, the mean porosity of cell i, and y[N] = a.  The N cells have equal
width dr = a/N of the CURRENT radius, so every face moves with r_f/a da/dt (eq:drdefs).
Per steradian (eq:philawFV divided by 4 pi), with V_i = (r_{i+1}^3 - r_i^3)/3:

    V_i (dphi_i/dt + 3 phi_i/a da/dt) = B_{i+1} - B_i,
    B_f = r_f^3 phi_f/a da/dt + r_f^2 (1 - phi_f) k(phi_f) dmu/dr|_f,
    B_0 = 0 (centre),  B_N = a^2 da/dt (surface).

Index diagram (faces f = 0..N at r_f = a f/N, centres r_c,i = a (i + 1/2)/N):

    centre |-- cell 0 --|-- cell 1 --| ... |-- cell N-1 --| r = a
         f=0          f=1          f=2  f=N-1            f=N
                 B_1 uses cells 0,1            B_N = a^2 da/dt (surface state)

Choices the paper does not spell out (each marked where it is made):
- u_s (eq:phi_to_u) at cell centres from the cumulative integral of the piecewise-constant phi;
  r^3 - 3 int_0^r r'^2 phi dr' is evaluated as 3 int_0^r r'^2 (1 - phi) dr' (the same quantity,
  without the cancellation).  lam_t = r/(r - u_s), J = 1/(1 - phi), lam_r = J/lam_t^2 (this is
  1 - du_s/dr exactly for the cumulative integral).
- dmu/dr at interior faces (eq:equilibrium): [(s_r - Pi)_{i+1} - (s_r - Pi)_i]/dr
  + (g_i + g_{i+1})/r_f with g = s_r - s_t; (1 - phi) k averaged arithmetically.
- Grid-motion flux r_f^3 phi_f/a da/dt with the DONOR-CELL (upwind) phi: the inner cell when the
  faces move inward (drying), the outer one when they move outward.  Central averaging drives
  phi > 1 within ~130 free-drying steps.
- Surface: the surface state J_s solves s_r(J_s, a) - Pi(J_s) = mu_s (kernels.laws.surface_J),
  so (s_r - Pi)_s = mu_s; the outer half of the surface cell uses it:
  dmu/dr|_a = (mu_s - m_{N-1})/(a - r_c,N-1) + (g_{N-1} + g_s)/((a + r_c,N-1)/2), and the
  permeability there is k(phi_s) of the surface state (the bracket of eq:philawFV is evaluated
  AT r = a).  Free outflow Q = -a^2 k(phi_s) dmu/dr|_a (fluid volume flux relative to the
  surface, which moves with the solid), da/dt = -Q_s/a^2 so d(a^3/3)/dt = -Q_s, and
  Q_s = min(Q(mu_star), a^2 F_d*) (evaporation-limited drying).

Solid volume: the semi-discrete scheme conserves sum_i V_i (1 - phi_i) exactly (the fluxes
telescope to B_N = a^2 da/dt = d(a^3/3)/dt), but it is not a linear function of (phi, a), so a
Runge-Kutta step conserves it only to the time-integration error (measured in the tests).

Time integration (``steps``): RKC2, the recursion of kernels/rkc.py (its public pieces) over this
RHS, with the spectral radius from a warm-started nonlinear power iteration on finite-difference
Jacobian-vector products (the mechanics is non-local: the Jacobian is full, not tridiagonal).
The loop (``loop``): surface modes FREE and CAPPED with located switches, as in kernels/solve.py.

Modules: ``model`` (geometry, cell states, surface, RHS), ``steps`` (the RKC2 step, the spectral
radius, the error norm), ``loop`` (the compiled time loop and its observers).  Everything takes
plain arrays and scalars; the driver that builds them from a scene and reads the result back is
``solver.schemes.solve_paper``.
"""
