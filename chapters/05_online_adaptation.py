# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 5. Online adaptation: the coefficients, learned in flight
#
# Chapters 3 and 4 learned two representations offline: $\phi_m$, shared by every wind
# condition, and $\phi_r$, for the latent effects. Offline, their coefficients came from
# least squares: one $a_m$ per labelled condition, one $a_r$ per sliding window. In
# flight there are no labels and no windows. The controller must find
# $\hat a = [\hat a_m;\ \hat a_r]$ from the noisy force measurements as they arrive, 100
# times a second, while it is already using $\hat a$ to fly. That is the paper's
# Sec. III-D: a control law (eq. 6), an adaptation law (eq. 7) and an update of the
# matrix $P$ (eq. 8).
#
# **You will:** derive the reference velocity of the control law, and see that the
# paper's printed sign would make it unstable; derive the $P$ update for two blocks with
# different forgetting rates; watch $P$ set the adaptation gain by itself; then fly HMAC
# with the trained features and look at $\hat a_m$ and $\hat a_r$ over time and in
# frequency (the paper's Fig. 8), and ask whether that figure shows something about the
# data or only about the gains (chapter 8 measures, with features that are exactly right,
# what the hierarchy could buy at all).

# %%
import dataclasses

import numpy as np
from scipy import signal

from hmac_mini import views
from hmac_mini.views import prose
from hmac_mini.studies.book.models import book_features
from hmac_mini.control.adaptive_controller import RecordCovariance
from hmac_mini.control.composite import CompositeAdaptation
from hmac_mini.control.step_function import fly_with_step
from hmac_mini.control.factory import make_controller
from hmac_mini.world.environment import Scenario
from hmac_mini.flight.metrics import rms
from hmac_mini.flight.simulator import Flight, Simulator
from hmac_mini.control.gains import ADAPTIVE_GAINS, LATENT, MANAGEABLE, label_noise_std
from hmac_mini.world.params import RateParams, SensorParams, VehicleParams
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.data.residual import network_input
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.views import blueprints
from hmac_mini.your_code import HOW, your_function

QUICK = quick_mode()
OUT = output_dir()  # recordings and cached data go here
DURATION = 60.0 if QUICK else 180.0  # [s] of the figure-8 flight whose a^ we analyse
TRANSIENT = 5.0  # [s] skipped: the path ramps in over 2 s and a^ starts from zero
SEED = 0
PAIRED_SEEDS = range(3) if QUICK else range(10)  # for the gain comparison at the end
vehicle, dt = VehicleParams(), RateParams().control_dt
m = vehicle.mass
print(f"{'quick' if QUICK else 'full'} mode: {DURATION:.0f} s figure-8 in wind3, seed {SEED}")

# %% [markdown]
# ## The control law (eq. 6), and the sign of the reference velocity
#
# With the nominal structure of Sec. IV-A ($M = mI$, $C = 0$, $g(q) = (0, mg)$) the law is
#
# $$ u = m\,\ddot q_r + g - K s - \Phi(x)\,\hat a, \qquad s = \dot q - \dot q_r . $$
#
# $\Phi(x)$ is the regressor of both feature blocks, $\phi_m(x)$ and $\phi_r(x)$ laid out per
# axis as in the paper's eq. 14 (the paper writes it $\phi$; chapter 6 uses the same $\Phi$,
# and the notation page maps the symbols).
#
# The paper calls $s = \dot{\tilde q} + \Lambda \tilde q$ the composite tracking error, with
# $\tilde q = q - q_d$. Both definitions of $s$ agree only if
#
# $$ \dot q_r = \dot q_d - \Lambda \tilde q = \dot q_d - \Lambda (q - q_d), \qquad
#    \ddot q_r = \ddot q_d - \Lambda \dot{\tilde q} . $$
#
# The paper prints $\dot q_r = \dot q_d - \Lambda(q_d - q)$: the opposite sign. Does it
# matter? Put the law into $m\ddot q + g = u + f$ with a perfect estimate $\Phi\hat a = f$:
# everything cancels but $m(\ddot q - \ddot q_r) = -K s$, i.e. $m\dot s + K s = 0$. Write
# $s = \dot{\tilde q} + \sigma\Lambda\tilde q$ with $\sigma = +1$ (derived) or $-1$
# (printed); then
#
# $$ \ddot{\tilde q} = -\sigma\Lambda\dot{\tilde q}
#    - \tfrac{K}{m}\big(\dot{\tilde q} + \sigma\Lambda\tilde q\big), $$
#
# a linear system in $(\tilde q, \dot{\tilde q})$:

# %%
Lambda, K = ADAPTIVE_GAINS.feedback.Lambda, ADAPTIVE_GAINS.feedback.K(m)


def error_dynamics(sigma):
    """d/dt [q~, q~'] = A [q~, q~'] for eq. 6 with a perfect estimate and
    s = q~' + sigma Lambda q~."""
    return np.array([[0.0, 1.0],
                     [-sigma * Lambda * K / m, -sigma * Lambda - K / m]])


poles = {}
for sigma, label in ((+1, "derived: q_r' = q_d' - Lambda (q - q_d)"),
                     (-1, "printed: q_r' = q_d' - Lambda (q_d - q)")):
    poles[label] = np.sort(np.linalg.eigvals(error_dynamics(sigma)).real)
    print(f"{label:42s} poles {poles[label].round(3)} rad/s")
print(f"(Lambda = {Lambda} rad/s, K/m = {K / m} rad/s: hmac_mini/control/gains.py)")

# %% [markdown]
# With the derived sign the poles are $-\Lambda$ and $-K/m$: the error decays. With the
# printed sign one pole sits at $+\Lambda$: driving $s$ to zero would make the error grow
# like $e^{4.5 t}$. It is a typo (the paper's own definition of $s$ fixes it), and the
# library uses the derived sign (`hmac_mini/control/adaptive_controller.py`). With an imperfect
# estimate, $\tilde a = \hat a - a$, the same algebra gives the closed loop
#
# $$ m\dot s + K s = -\Phi\,\tilde a + d , $$
#
# where $d$ collects what the estimate's model cannot hold: the part of $f$ outside the
# features' span, the inner attitude loop's error and the sensors' noise (chapter 6 measures
# it, and on the horizontal axis it is not small). Apart from $d$, the estimate's error
# drives $s$: the whole chapter is about making $\Phi\hat a$ follow $f$.
#
# ## The adaptation law (eq. 7) and the update of $P$ (eq. 8)
#
# $$ \dot{\hat a} = -\lambda\hat a - P\Phi^\top R^{-1}(\Phi\hat a - y) + P\Phi^\top s, \qquad
#    \dot P = -\lambda P - P\lambda^\top + Q - P\Phi^\top R^{-1}\Phi P . $$
#
# This is *composite adaptation* (Slotine and Li, *Applied Nonlinear Control*, 1991; see the
# bibliography): the estimate is driven by two error signals at once, the prediction error
# $\Phi\hat a - y$ (the prediction term) and the tracking error $s$ (the tracking term).
# Read the terms of eq. 7 one at a time: $-\lambda\hat a$ forgets, slowly pulling $\hat a$
# back to zero; $-P\Phi^\top R^{-1}(\Phi\hat a - y)$ corrects the prediction error against
# the measured residual $y$ (chapter 2's label, here from the controller's own filtered
# acceleration, never the simulator's force); $P\Phi^\top s$ is the tracking term, which
# in chapter 6's Lyapunov function cancels the coupling between $s$ and $\tilde a$ (the
# loop is stable without it too, chapter 6 shows). Without the tracking term these two equations are
# exactly a Kalman-Bucy filter for the model $\dot a = -\lambda a + w$ (process noise of
# intensity $Q$) measured as $y = \Phi a + v$ (noise of intensity $R$).
#
# **Why $-\lambda P - P\lambda^\top$.** The paper prints $-2\Lambda P$ (it also reuses
# $\Lambda$ for the forgetting rate). For HMAC the forgetting rate is block diagonal,
# $\lambda = \mathrm{diag}(\lambda_m I, \lambda_r I)$. $P$ is the covariance of the
# estimate's error $e$, and $\dot e = -\lambda e + \dots$ gives
# $\tfrac{d}{dt}(e e^\top) = -\lambda e e^\top - e e^\top \lambda^\top + \dots$: the decay
# acts on both factors. Entry $(i,j)$ of $P$ decays at $\lambda_i + \lambda_j$, so the
# block that couples $a_m$ and $a_r$ decays at $\lambda_m + \lambda_r$. The printed form
# makes it decay at $2\lambda_i$: a different rate above and below the diagonal, so $P$
# would not even stay symmetric. Check both on a random covariance, with the book's gains:

# %%
blocks = (MANAGEABLE, LATENT)
hmac_filter = CompositeAdaptation((3, 2), [b.forgetting for b in blocks],
                                  [b.process_noise for b in blocks],
                                  [b.prior_variance for b in blocks],
                                  ADAPTIVE_GAINS.label_variance(), dt)
lam = np.diag(hmac_filter.forgetting)  # per parameter, laid out [a_m,x; a_m,z; a_r,x; a_r,z]
rng = np.random.default_rng(1)
root = rng.standard_normal((10, 10))
P = root @ root.T / 10  # some symmetric positive definite P

derived = -lam @ P - P @ lam.T
printed = -2.0 * lam @ P
cross = tuple(hmac_filter.block_slices())  # the a_m-a_r block of P
print(f"asymmetry of the derived rate: {np.abs(derived - derived.T).max():.1e}; "
      f"of the printed one: {np.abs(printed - printed.T).max():.1e}")
rate_of = lambda M, block: np.unique((-M[block] / P[block]).round(6))  # noqa: E731
print(f"decay rate of the a_m-a_r block, derived: {rate_of(derived, cross)} 1/s "
      f"(lambda_m + lambda_r = {MANAGEABLE.forgetting + LATENT.forgetting:.6f})")
print(f"                                 printed: {rate_of(printed, cross)} 1/s above, "
      f"{rate_of(printed, cross[::-1])} 1/s below the diagonal")

# %% [markdown]
# **The discrete update.** The controller runs every $\Delta t = 10$ ms. The library
# (`hmac_mini/control/composite.py`) discretises the Kalman part *exactly*: over one period the
# model $\dot a = -\lambda a + w$ has $F = e^{-\lambda\Delta t}$ and process noise
# $Q_d = Q(1 - e^{-2\lambda\Delta t})/(2\lambda)$, and then it runs the discrete Kalman
# filter, predict then correct:
#
# $$ P^- = F P F^\top + Q_d, \qquad G = P^-\Phi^\top(\Phi P^-\Phi^\top + R_d)^{-1}, \qquad
#    \hat a \leftarrow F\hat a + G\,(y - \Phi F\hat a), \qquad P = P^- - \mathrm{sym}(G\Phi P^-), $$
#
# with $R_d = R/\Delta t$ the per-sample label variance and $\mathrm{sym}(M) = (M +
# M^\top)/2$, which keeps $P$ exactly symmetric; the tracking term is added after, by
# explicit Euler. As $\Delta t \to 0$ these steps tend to eqs. 7-8: $Q_d \to Q\Delta t$
# (exactly so for $\lambda = 0$), $P^- - P = \Delta t(-\lambda P - P\lambda^\top + Q) +
# O(\Delta t^2)$, and the correction subtracts $\Delta t\,P\Phi^\top R^{-1}\Phi P +
# O(\Delta t^2)$. Without the tracking term one step is a textbook discrete Kalman filter's
# predict and update with $F$, $Q_d$, $R_d$ from `CompositeAdaptation.discrete_model()` and
# $H = \Phi$ (chapter 6 checks it against filterpy).
#
# Here is that step as the library flies it (`hmac_mini/control/composite.py`), one line per
# equation above: `predict` is $\hat a \leftarrow F\hat a$, $P^- = FPF^\top + Q_d$ ($F$ is
# diagonal, so $FPF^\top$ is $P$ times $ff^\top$ element by element); `correct` is the Kalman
# gain and the correction; `track` is eq. 7's tracking term; `step` runs the three in that order.
# Every array carries a leading flight axis (one row per flight of a batch, chapter 1).

# %%
step_sources = views.show_source(CompositeAdaptation.predict, CompositeAdaptation.correct,
                                 CompositeAdaptation.track, CompositeAdaptation.step)

# %% [markdown]
# **Why $P$ stays symmetric positive definite.** Symmetric: $FPF^\top$ is an element-wise
# product with the symmetric $ff^\top$ ($F = \mathrm{diag}(f)$), $Q_d$ is diagonal, and the
# subtracted $\mathrm{sym}(\cdot)$ is symmetric bit for bit, so $P$ stays *exactly* symmetric,
# never just nearly. Positive definite: in exact arithmetic the corrected
# $P = \big((P^-)^{-1} + \Phi^\top R_d^{-1}\Phi\big)^{-1}$ is the inverse of a positive
# definite matrix. In floating point the subtraction can only go wrong where it cancels
# $P^-$ down to rounding, about $10^{-16}\lVert P^-\rVert$, in some direction. But the
# prediction adds $Q_d$ every step, so $P^- \succeq Q_d$ and the corrected $P$ never falls
# below $(Q_d^{-1} + \Phi^\top R_d^{-1}\Phi)^{-1}$, whose smallest eigenvalue is at least
# $(1/q_{d,\min} + \lVert\Phi\rVert^2/R_d)^{-1}$: a floor set by the smallest $q_d$, the
# block with the smaller $Q$ (chapter 6 derives the same bound), many orders of magnitude
# above rounding with the book's gains. The Joseph form
# $(I - G\Phi)P^-(I - G\Phi)^\top + GR_dG^\top$ would guarantee it for any data, at the
# price of four more $n\times n$ products per step; the tests check positive definiteness
# over long random runs instead. One limit holds for every
# covariance form, the Joseph form included: with $Q = 0$ (pure least squares) $P$ shrinks
# like $1/N$ in the excited directions only, and a long, very informative run can push its
# condition number past $10^{16}$, where no float64 matrix is reliably positive definite.
# Keep $Q > 0$ in every block, as eq. 8 does, or use a square-root filter.
#
# The parameter vector is laid out block by block and, within a block, axis by axis:
# $\hat a = [\hat a_{m,x};\ \hat a_{m,z};\ \hat a_{r,x};\ \hat a_{r,z}]$, the same feature row
# $\phi_b(x)$ serving both axes of block $b$ (eq. 14's block-diagonal regressor).
# `CompositeAdaptation.block_slices()` says where each block lies, `blocks()` and
# `block_forces()` split a coefficient history by block.
#
# The prediction step is the exact solution of the derived $\dot P$ without the
# measurement term, entry by entry $P_{ij} e^{-(\lambda_i+\lambda_j)\Delta t}$ plus $Q_d$ on
# the diagonal:

# %%
hmac_filter.P[0] = P  # the filter's P (it holds one flight: a batch of one)
hmac_filter.predict()
decay = np.exp(-np.add.outer(hmac_filter.forgetting, hmac_filter.forgetting) * dt)
exact = P * decay + hmac_filter.discrete_model()["Q"]
prediction_error = float(np.abs(hmac_filter.P[0] - exact).max())
print(f"library prediction vs the exact solution: max difference {prediction_error:.1e}")

# %% [markdown]
# And the claim that the steps tend to eqs. 7-8 as $\Delta t \to 0$: one predict and correct
# from the same $\hat a$, $P$, regressor and label, at the book's $\Delta t$ and at smaller
# ones (with the same continuous $R$, so $R_d = R/\Delta t$ grows), against the right-hand
# sides of eqs. 7-8. The difference should shrink in proportion to $\Delta t$:

# %%
R_book = ADAPTIVE_GAINS.label_variance() * dt  # the continuous intensity R of eqs. 7-8
phi_rows = [rng.standard_normal(3), rng.standard_normal(2)]
a0, y0 = 0.01 * rng.standard_normal(10), 0.01 * rng.standard_normal(2)
limit_error = {}
for step_dt in (dt, dt / 10, dt / 100):
    f = CompositeAdaptation((3, 2), [b.forgetting for b in blocks],
                            [b.process_noise for b in blocks], [b.prior_variance for b in blocks],
                            R_book / step_dt, step_dt)
    Phi = f.regressor(phi_rows)
    f.a[0], f.P[0] = a0, P * (1e-5 / np.linalg.eigvalsh(P).max())  # the size a flight leaves
    rhs_a = -lam @ a0 - f.P[0] @ Phi.T @ ((Phi @ a0 - y0) / R_book)            # eq. 7, no s
    rhs_P = (-lam @ f.P[0] - f.P[0] @ lam.T + np.diag(f.process_noise)          # eq. 8
             - f.P[0] @ Phi.T @ np.diag(1 / R_book) @ Phi @ f.P[0])
    P_before = f.P[0].copy()
    f.step(Phi[None], y0[None])
    relative = lambda rate, rhs: float(np.abs(rate - rhs).max() / np.abs(rhs).max())  # noqa: E731
    limit_error[step_dt] = (relative((f.a[0] - a0) / step_dt, rhs_a),
                            relative((f.P[0] - P_before) / step_dt, rhs_P))
    print(f"dt = {1e3 * step_dt:5.2f} ms: relative difference from eqs. 7-8: "
          f"a^' {limit_error[step_dt][0]:.1e}, P' {limit_error[step_dt][1]:.1e}")

# %% tags=["remove-input"]
book_step, fine_step = limit_error[dt], limit_error[dt / 100]
views.say(f"""The difference falls with $\\Delta t$, about tenfold per tenfold (from
{book_step[1]:.0e} to {fine_step[1]:.0e} for $\\dot P$ over a hundredfold): the steps do tend to
eqs. 7-8. At the book's $\\Delta t$ it is not small ({100 * book_step[0]:.0f} % for
$\\dot{{\\hat a}}$, {100 * book_step[1]:.0f} % for $\\dot P$, with a $P$ of the size a flight
leaves): what flies is the discrete law, and chapter 6 proves its stability as it runs.""")
views.claim("the steps tend to eqs. 7-8 as dt -> 0",
            all(fine < 0.05 * book for fine, book in zip(fine_step, book_step)))

# %% [markdown]
# ## $P$ tunes the gain by itself
#
# The correction in eq. 7 moves $\hat a$ by $P\Phi^\top R^{-1}$ times the prediction
# error: nobody chooses that gain, $P$ sets it. Take the simplest case, NF-C's constant
# feature, 1 on each axis ($\Phi = I$). Eq. 8 becomes the scalar Riccati equation
# $\dot p = -2\lambda p + Q - p^2/R$, whose steady state is
#
# $$ p_\infty = R\left(-\lambda + \sqrt{\lambda^2 + Q/R}\right), \qquad
#    \omega_a = \lambda + \frac{p_\infty}{R} = \sqrt{\lambda^2 + Q/R} , $$
#
# where $\omega_a$ is the bandwidth of the estimate: linearise eq. 7 without the
# tracking term, $\dot{\hat a} = -\lambda\hat a - (p/R)(\hat a - y)$, a first-order
# low-pass from $y$ to $\hat a$ with pole $-\omega_a$. So the gain ends where process noise
# $Q$ (how fast the truth may change) and label noise $R$ balance. It *starts* much
# higher: $p(0) = P_0$ is the prior variance, large, so the first labels move $\hat a$
# fast, and $p$ shrinks as evidence accumulates. Fly NF-C and record $P$ at every tick
# (`RecordCovariance` keeps a copy after each control step; `.P()` returns them, one per tick):

# %%
nfc = RecordCovariance(make_controller("NF-C"))
nfc_log = Simulator(Scenario("wind3", "type1")).fly(nfc, make_trajectory("figure8"), 10.0,
                                                    seed=SEED)
p_nfc = nfc.P()[:, 0, 0]  # the x axis' variance per tick (the axes are independent for NF-C)

R_d = ADAPTIVE_GAINS.label_variance()[0]  # per-sample label variance [N^2] (control.gains)
R = R_d * dt  # the continuous-time intensity of eqs. 7-8 [N^2 s]
lam_m, Q_m = MANAGEABLE.forgetting, MANAGEABLE.process_noise
p_inf = R * (-lam_m + np.sqrt(lam_m**2 + Q_m / R))
omega_a = np.sqrt(lam_m**2 + Q_m / R)
# The discrete filter: its steady gain g moves a^ by a fraction g of the innovation each
# tick, i.e. a first-order filter with pole -ln(1 - g) / dt.
model = make_controller("NF-C").adaptation.discrete_model()
p_prior = model["F"][0, 0] ** 2 * p_nfc[-1] + model["Q"][0, 0]
g = p_prior / (p_prior + R_d)
omega_discrete = -np.log(1.0 - g) / dt
settle = nfc_log.t[np.argmax(np.abs(p_nfc / p_nfc[-1] - 1.0) < 0.01)]
print(f"P starts at P0 = {MANAGEABLE.prior_variance:.2e} N^2 and settles (within 1 %) "
      f"after {settle:.2f} s "
      f"at {p_nfc[-1]:.3e} N^2")
print(f"continuous steady state: p_inf = {p_inf:.3e} N^2, "
      f"bandwidth sqrt(lambda^2 + Q/R) = {omega_a:.1f} rad/s "
      f"({omega_a / (2 * np.pi):.1f} Hz); the flown P / p_inf = {p_nfc[-1] / p_inf:.2f}")
print(f"the discrete filter flown: gain {g:.3f} per tick, "
      f"i.e. a pole at {omega_discrete:.1f} rad/s "
      f"({omega_discrete / (2 * np.pi):.1f} Hz)")

# %% tags=["remove-input"]
views.say(f"""$P$ falls from its prior to its steady state within {1000 * settle:.0f} ms, and the
steady state sets an estimate bandwidth of {omega_a:.0f} rad/s, {omega_a / (2 * np.pi):.0f} Hz
(the formula; the flown filter's pole is at {omega_discrete:.0f} rad/s). The continuous
$p_\\infty$ and the flown $P$ differ by {abs(100 * (p_nfc[-1] / p_inf - 1)):.0f} %, because
$\\omega_a\\Delta t$ = {omega_a * dt:.2f} is not small and the flown $P$ is the one *after* each
correction; the bandwidths, the quantity that matters, agree to
{abs(100 * (omega_discrete / omega_a - 1)):.0f} %. For NF-C this is fast: faster than the 5 Hz
filter that makes the label $y$, so NF-C's estimate is close to "the filtered label, a little
later". INDI (`hmac_mini/control/indi.py`) cancels the filtered label itself, without the extra
lag: it commands $u = u_f + m(a_\\text{{cmd}} - a_f)$ from the filtered acceleration $a_f$ and the
filtered rotor force $u_f$ that produced it, and since $m a = u_\\text{{rotor}} + m\\bar g + f$ with
$\\bar g = (0, -9.81)$ m/s², that is $u = m(a_\\text{{cmd}} - \\bar g) - y_f$: the filtered label,
cancelled directly. In this simulator, where the label's noise is small, that makes INDI the
better of the two; chapter 7 measures it.""")
views.claim("the discrete and continuous bandwidths agree within 5 %",
            abs(omega_discrete / omega_a - 1) < 0.05)

# %% [markdown]
# "Automatic" means this: if the sensors were noisier, $R$ would grow and the gain would
# fall, without anyone retuning it. $R$ is computed from the sensor noise
# (`hmac_mini/control/gains.py`), so four times the velocity noise gives:

# %%
noisy = SensorParams(velocity_noise=4 * SensorParams().velocity_noise)
R_noisy = label_noise_std(sensors=noisy)[0] ** 2 * dt
omega_noisy = np.sqrt(lam_m**2 + Q_m / R_noisy)
print(f"label noise {1e3 * label_noise_std()[0]:.1f} mN -> "
      f"{1e3 * label_noise_std(sensors=noisy)[0]:.1f} mN: "
      f"bandwidth {omega_a:.1f} -> {omega_noisy:.1f} rad/s")

# %% [markdown]
# ## The two blocks
#
# HMAC's $\hat a$ has two blocks with their own $\lambda$ and $Q$ (Sec. III-D:
# $\Lambda = \mathrm{diag}(\lambda_m, \lambda_r)$, $Q = \mathrm{diag}(Q_m, Q_r)$). The paper
# gives only the reason for their ratio: "$w_m$ exerts a more substantial influence and more
# frequent changes". The book's gains (`hmac_mini/control/gains.py`, fixed from the simulator's
# physics before any flight) turn that into three physical numbers per block: the size of
# the coefficient (its prior standard deviation), how much it changes, and over what time.
# Then $Q = \text{change}^2/\text{time}$ and $\lambda = Q/(2\,\text{size}^2)$, so that the
# filter's stationary variance $Q/(2\lambda)$ is the size squared.

# %%
for label, b in (("manageable (phi_m)", MANAGEABLE), ("latent (phi_r)", LATENT)):
    bandwidth = np.sqrt(b.forgetting**2 + b.process_noise / R)
    print(f"{label:19s} size {1e3 * b.level:4.0f} mN, changes {1e3 * b.change:4.0f} mN "
          f"in {b.time_scale:4.0f} s: "
          f"Q = {b.process_noise:.1e} N^2/s, lambda = {b.forgetting:.4f} 1/s, "
          f"bandwidth for a unit feature {bandwidth:5.1f} rad/s")
print(f"ratios: Q_m/Q_r = {MANAGEABLE.process_noise / LATENT.process_noise:.0f}, "
      f"lambda_m/lambda_r = {MANAGEABLE.forgetting / LATENT.forgetting:.0f}")

# %% [markdown]
# Note a tension the paper leaves open. *Offline*, $a_m$ is one constant per wind
# condition and $a_r$ is refitted in every 2 s window (chapter 4): there the latent
# coefficient is the one that moves. *Online*, the paper gives the manageable block the
# faster gains. The reason is the features' input: $x$ holds velocity, attitude and
# thrust but not position, so as the vehicle crosses the fans' jets the wind it meets
# changes and only $\hat a_m$ can follow that. Whether the latent block then does
# anything is an empirical question; the rest of this chapter and chapter 7 ask it.
#
# ## HMAC in flight
#
# Now the real thing: HMAC with the trained features of chapter 4 (`book_features("HMAC")`,
# trained on the three training winds with air plate type 1) on the figure-8 in the
# unseen wind3. We keep $\hat a$ at every tick and $P$ too.

# %%
features = book_features("HMAC", QUICK, OUT)
hmac = RecordCovariance(make_controller("HMAC", features=features, record=True))
sim = Simulator(Scenario("wind3", "type1"))
log = sim.fly(hmac, make_trajectory("figure8"), DURATION, seed=SEED)
history = hmac.controller.history()
adaptation = hmac.controller.adaptation
a_hat = history["a"]  # (N, 10), laid out [a_m,x; a_m,z; a_r,x; a_r,z]
m_part, r_part = adaptation.block_slices()  # where a_m and a_r lie in a^ (and in P)
a_m, a_r = a_hat[:, m_part], a_hat[:, r_part]
keep = log.t >= TRANSIENT

# The two blocks' contributions phi_m a^_m and phi_r a^_r to the cancelled force, per axis.
x_in = network_input(log.v_meas, log.theta_meas, log.thrust_prev)  # what the features saw
phi_m, phi_r = features["phi_m"].batch(x_in), features["phi_r"].batch(x_in)
force_m, force_r = adaptation.block_forces([phi_m, phi_r], a_hat)
assert np.allclose(force_m + force_r, history["force"], atol=1e-12), "the split must add up"

# %% [markdown]
# How well the estimate follows the true force, how its two parts line up with the
# simulator's two forces, and what $P$ holds at the end of the flight:

# %%
tracking_rmse_mm = 1e3 * float(rms(log.position_error()[keep]))
estimate_error = rms((history["force"] - log.f_true)[keep], axis=0)
print(f"{log.status}; tracking RMSE {tracking_rmse_mm:.2f} mm")
print(f"true force: std {1e3 * log.f_true[keep].std(0).round(4)} mN (x, z); "
      f"estimate error RMS {1e3 * estimate_error.round(4)} mN")
split_corr = {part: [float(np.corrcoef(est[keep, i], true[keep, i])[0, 1]) for i in range(2)]
              for part, est, true in (("manageable", force_m, log.f_m),
                                      ("latent", force_r, log.f_r))}
for part, c in split_corr.items():
    print(f"correlation of the {part:10s} part of the estimate with the simulator's {part} "
          "force (x, z): "
          f"{np.round(c, 2)}")
P_end = hmac.P()[-1]
coupling = P_end / np.sqrt(np.outer(np.diag(P_end), np.diag(P_end)))
print(f"largest |correlation| between an a_m and an a_r coefficient in P at the end: "
      f"{np.abs(coupling[m_part, r_part]).max():.2f}")
P_eigenvalues = np.linalg.eigvalsh(P_end)
print(f"eigenvalues of P at the end [N^2]: {np.array2string(P_eigenvalues, precision=1)} "
      f"(priors: {MANAGEABLE.prior_variance:.1e} for a_m, {LATENT.prior_variance:.1e} for a_r)")

# %% [markdown]
# ### Your step in this flight
#
# The exercise `composite_step` asks for the same step for one flight, as a
# function. Set `HMAC_YOUR_CODE` to the folder of your exercise files and run this chapter
# again: the next cell flies this flight once more with your function in place of the
# library's step, and shows both (the recording gets your flight's path too). The right step
# flies the same flight to rounding; a wrong sign in the correction runs away from the
# labels; a wrong sign in the tracking term changes $\hat a$ only a little, since
# $\Delta t\,P\Phi^\top s$ is small here (chapter 6 asks what that term buys).

# %%
your_step = your_function("composite_step")
your_log = None
if your_step is None:
    print(f"To fly your composite_step here: {HOW}.")
else:
    yours = fly_with_step(RecordCovariance(make_controller("HMAC", features=features, record=True)),
                          your_step)
    try:
        your_log = sim.fly(yours, make_trajectory("figure8"), DURATION, seed=SEED)
    except NotImplementedError:
        print("your composite_step is not written yet (it raises NotImplementedError)")
if your_log is not None:
    your_a = yours.controller.history()["a"]
    common = min(len(your_a), len(a_hat))
    your_a_difference = float(np.abs(your_a[:common] - a_hat[:common]).max() / np.abs(a_hat).max())
    your_rmse_mm = 1e3 * float(rms(your_log.position_error()[your_log.t >= TRANSIENT]))
    views.show_table([["the library's", f"{tracking_rmse_mm:.2f}", "0"],
                      ["yours", f"{your_rmse_mm:.2f}", f"{your_a_difference:.1e}"]],
                     ["composite step", "tracking RMSE [mm]",
                      "max |a^ - a^ (library)| / max |a^ (library)|"])
    print(f"your flight: {your_log.status}")

# %% [markdown]
# The exercise `control_law` asks for eq. 6's force on one tick. With `HMAC_YOUR_CODE` set,
# the next cell flies this flight once more with your `control_force` in place of the
# library's law (the library's adaptation runs under it and hands it $\Phi\hat a$) and shows
# where your flight's path leaves the library's, if it does.

# %%
from hmac_mini.control.step_function import YourControlLaw
from hmac_mini.your_code import compare_yours

law_flight = {}


def fly_your_law(control_force):
    """This flight again, with control_force as eq. 6; its path, NaN after a crash."""
    law_flight["controller"] = YourControlLaw(make_controller("HMAC", features=features),
                                              control_force)
    law_flight["log"] = sim.fly(law_flight["controller"], make_trajectory("figure8"), DURATION,
                                seed=SEED)
    path = np.full_like(log.p, np.nan)
    path[:len(law_flight["log"].p)] = law_flight["log"].p
    return path


your_law = compare_yours("control_law", "control_force", log.p, fly_your_law,
                         "this flight, flown with your law: its path p [m]")
if "log" in law_flight:
    law_log = law_flight["log"]
    law_rmse_mm = 1e3 * float(rms(law_log.position_error()[law_log.t >= TRANSIENT]))
    print(f"  tracking RMSE {law_rmse_mm:.2f} mm with your law, {tracking_rmse_mm:.2f} mm with the "
          f"library's; largest |u (yours) - u (library's)| on one tick "
          f"{law_flight['controller'].largest_difference:.1e} N; your flight: {law_log.status}")

# %% tags=["remove-input"]
eig_sorted = np.sort(P_eigenvalues)
views.say(f"""The estimate $\\Phi\\hat a$ follows the force to {1e3 * estimate_error.max():.1f} mN
(RMS, worst axis). How the estimate splits between the blocks is another matter: the
correlations above say how much of the simulator's manageable (latent) force the manageable
(latent) block carries. The two blocks are fitted to *one* measured force, so only their sum is
pinned down by the data. $P$ says so itself. Its off-diagonal block, zero at the start, couples
$a_m$ and $a_r$ (the largest correlation between an $a_m$ and an $a_r$ coefficient is
{np.abs(coupling[m_part, r_part]).max():.2f}). Its ten eigenvalues come in pairs, one per axis:
the two axes see the same features and nearly the same label noise. The smallest pair, the
direction of the force the flight keeps measuring, lies
{MANAGEABLE.prior_variance / eig_sorted[1]:.0f} times below the manageable prior and
{eig_sorted[2] / eig_sorted[1]:.0f} times below the next pair. Along the directions the flight
hardly excites $P$ stays within an order of magnitude of its prior (the largest eigenvalue is
{eig_sorted[-1] / MANAGEABLE.prior_variance:.2f} of it), so there the gain stays high and the
coefficients move freely with little effect on $\\Phi\\hat a$. For learned features, "$P$ tunes
the gain" happens direction by direction.""")
views.claim("the eigenvalues of P come in pairs, one per axis",
            np.allclose(eig_sorted[0::2], eig_sorted[1::2], rtol=0.05))

# %% [markdown]
# ## $\hat a_m$ and $\hat a_r$ in frequency (the paper's Fig. 8)
#
# The paper's Fig. 8 shows $\hat a$ over time and its power spectral density, and reads it
# as support for the SSML assumption: "$\hat a_r$ has a lower frequency compared to
# $\hat a_m$". We measure the same thing. For each coefficient: Welch's PSD estimate (Hann
# windows of 2048 samples in quick mode, 4096 in full mode, half overlapping, linear trend
# removed) after the transient; each coefficient's PSD is normalised to unit total power
# (the features have arbitrary scale, so only the *shape* of a spectrum is comparable),
# averaged over the block's coefficients, and summarised by its **median frequency**
# $f_{50}$, below which half the power lies.

# %%
NPERSEG = 2048 if QUICK else 4096


def block_spectrum(coefficients):
    """(frequencies [Hz], mean normalised PSD) of a block of coefficient series (N, k)."""
    f, psd = signal.welch(coefficients, fs=1.0 / dt, nperseg=NPERSEG, detrend="linear", axis=0)
    psd = psd / psd.sum(axis=0, keepdims=True)
    return f, psd.mean(axis=1)


def median_frequency(f, psd):
    cumulative = np.cumsum(psd)
    return float(f[np.searchsorted(cumulative, 0.5 * cumulative[-1])])


f, psd_m = block_spectrum(a_m[keep])
_, psd_r = block_spectrum(a_r[keep])
f50 = {"a_m": median_frequency(f, psd_m), "a_r": median_frequency(f, psd_r)}
size = {"a_m": float(a_m[keep].std(0).mean()), "a_r": float(a_r[keep].std(0).mean())}
print(f"frequency resolution {f[1]:.3f} Hz; the figure-8 repeats at {1 / 6:.3f} Hz")
for block in ("a_m", "a_r"):
    print(f"{block}: median frequency {f50[block]:.3f} Hz, "
          f"mean standard deviation {1e3 * size[block]:.2f} mN")

# %% [markdown]
# With the book's gains, $\hat a_r$ is the slower of the two, as in the paper's Fig. 8.
# (Their sizes are not comparable the way the paper's figure suggests: each coefficient is
# in newtons per unit of its own feature.) $\hat a_m$ carries power at the path's own frequency and
# its harmonic
# (1/6 and 1/3 Hz): the wind the vehicle meets repeats with every loop, and only the
# manageable block is allowed to follow it that fast.
#
# But we *set* $Q_r$ 360 times smaller than $Q_m$. A slow $\hat a_r$ may say nothing about
# the data; it may only repeat the gains. Two checks tell them apart.
#
# First, the ground truth, which only a simulator has: how fast do the hidden states
# behind each part of the force change? The wind the vehicle meets stands for $w_m$; the
# draft and the battery efficiency for $w_r$.

# %%
truth_f50 = {}
for label, series in (("wind met (x)", log.wind[:, 0]), ("draft (x)", log.draft[:, 0]),
                      ("battery kappa", log.kappa)):
    fq, p = signal.welch(series[keep], fs=1.0 / dt, nperseg=NPERSEG, detrend="linear")
    truth_f50[label] = median_frequency(fq, p)
    print(f"{label:14s}: median frequency {truth_f50[label]:.3f} Hz")

# %% [markdown]
# The simulator's latent states do change more slowly than the wind met, so the paper's
# assumption holds in this world. (After removing its linear trend the battery has almost
# no power left; its median frequency is that of what remains.)
#
# Second, the decisive check: fly the *same* flight (same seed: same wind, same latent
# realisation, same noise) with the latent block given the manageable block's gains,
# $Q_r = Q_m$ and $\lambda_r = \lambda_m$. If $\hat a_r$ stays slow, its slowness comes from
# the data; if it speeds up to $\hat a_m$'s pace, Fig. 8 only shows the gains.

# %%
equal_gains = dataclasses.replace(ADAPTIVE_GAINS, latent=MANAGEABLE)
equal = make_controller("HMAC", features=features, gains=equal_gains, record=True)
equal_log = Simulator(Scenario("wind3", "type1")).fly(equal, make_trajectory("figure8"), DURATION,
                                                      seed=SEED)
a_equal = equal.history()["a"]
_, psd_m_equal = block_spectrum(a_equal[keep, m_part])
_, psd_r_equal = block_spectrum(a_equal[keep, r_part])
f50_equal = {"a_m": median_frequency(f, psd_m_equal), "a_r": median_frequency(f, psd_r_equal)}
print(f"equal gains: a_m median frequency {f50_equal['a_m']:.3f} Hz, a_r {f50_equal['a_r']:.3f} Hz")
print(f"book gains:  a_m median frequency {f50['a_m']:.3f} Hz, a_r {f50['a_r']:.3f} Hz")
pace_equal = f50_equal["a_r"] / f50_equal["a_m"]  # a_r's median frequency over a_m's, equal gains
speedup_equal = f50_equal["a_r"] / f50["a_r"]  # how much faster a_r is with a_m's gains
slow_because_of_gains = pace_equal >= 0.8
print(f"with equal gains a_r is {speedup_equal:.1f} times faster, at {pace_equal:.2f} of a_m's "
      f"median frequency (book gains: {f50['a_r'] / f50['a_m']:.2f})")
if slow_because_of_gains:
    verdict = "disappears with equal gains: Fig. 8 shows the gains, not the data"
elif speedup_equal >= 2.0:
    verdict = "mostly goes with equal gains: most of Fig. 8's gap is the gains'"
else:
    verdict = "survives equal gains: it comes from the data"
print("verdict: a_r's slowness " + verdict)
x_equal = network_input(equal_log.v_meas, equal_log.theta_meas, equal_log.thrust_prev)
rows_equal = [features["phi_m"].batch(x_equal), features["phi_r"].batch(x_equal)]
_, force_r_equal = equal.adaptation.block_forces(rows_equal, a_equal)
latent_corr_equal = [float(np.corrcoef(force_r_equal[keep, i], equal_log.f_r[keep, i])[0, 1])
                     for i in range(2)]
print(f"correlation of the latent part with the simulator's latent force (x, z): book gains "
      f"{np.round(split_corr['latent'], 2)}, equal gains {np.round(latent_corr_equal, 2)}")

# %% tags=["remove-input"]
views.say(f"""With equal gains $\\hat a_r$ speeds up: its median frequency goes from
{f50['a_r']:.3f} to {f50_equal['a_r']:.3f} Hz ({speedup_equal:.1f} times), while $\\hat a_m$'s
goes from {f50['a_m']:.3f} to {f50_equal['a_m']:.3f} Hz, so $\\hat a_r$ goes from
{f50['a_r'] / f50['a_m']:.2f} of $\\hat a_m$'s pace to {pace_equal:.2f} of it: its slowness
{verdict.split(':')[0]}. The spectra are coarse (the bins are {f[1]:.3f} Hz wide, and
{f50_equal['a_r']:.3f} Hz is {f50_equal['a_r'] / f[1]:.0f} bins), and the verdict's threshold,
0.8 of $\\hat a_m$'s pace, lies within a bin of what is measured: different features (quick or
full mode's) can fall on either side of it. What holds either way is that most of the gap between
the blocks in Fig. 8 is what the gains were told to produce. The figure cannot serve as evidence
for the SSML assumption: the gains make most of what it shows. The simulator's ground truth
above is the evidence, and no real flight has that. (The figure does show that the filter obeys
its gains.)""")
views.claim("with equal gains a_r speeds up at least 1.5-fold, to at least half of a_m's pace",
            speedup_equal >= 1.5 and pace_equal >= 0.5)

# %% [markdown]
# Does the latent block's prior of slowness pay off in tracking, then? Compare the two
# gain choices on paired seeds: each seed gives both the same wind, latent realisation
# and noise. All the flights fly in one lockstep batch (chapter 1), one HMAC object per
# gain choice; no flight keeps its log, only its summary (the sums behind its MSE).

# %%
pair = {"book": make_controller("HMAC", features=features),
        "equal": make_controller("HMAC", features=features, gains=equal_gains)}
pair_flights = {(gains, seed): Flight(controller, make_trajectory("figure8"), 60.0, seed,
                                      Scenario("wind3", "type1"))
                for seed in PAIRED_SEEDS for gains, controller in pair.items()}
results = Simulator().fly_batch(pair_flights.values(), transient=TRANSIENT)
# the MSE after the transient, per flight
pair_mse = {key: result.summary.mse for key, result in zip(pair_flights, results)}
paired = np.array([pair_mse[("equal", seed)] / pair_mse[("book", seed)] for seed in PAIRED_SEEDS])
equal_over_book = float(np.exp(np.log(paired).mean()))
print(f"MSE with equal gains / with the book's gains, {len(paired)} seeds x 60 s: "
      f"per seed {paired.round(3)}, "
      f"geometric mean {equal_over_book:.3f}")

# %% tags=["remove-input"]
latent_corr_book = split_corr["latent"]  # (x, z), the book's gains
moves = ["lower" if e < b else "raise" for e, b in zip(latent_corr_equal, latent_corr_book)]
by_axis = "depends on the axis" if moves[0] != moves[1] else "does not depend on the axis here"
views.say(f"""Read the ratio: below one, the equal gains track better. They do on
{prose.count_of(int(np.sum(paired < 1)), len(paired))} seeds, by
{100 * (1 - paired.max()):.1f} to {100 * (1 - paired.min()):.1f} per cent on this path. Why is less
clear than that. With equal gains both blocks follow the force quickly, and more fast
coefficients can help by themselves (chapter 7's NF5, five DAIML features in one fast block,
tracks better than NF's three, and than HMAC); and whether the latent block then carries the
*latent* force {by_axis}: the equal gains {moves[0]} the horizontal correlation printed
above, from {latent_corr_book[0]:.2f} to {latent_corr_equal[0]:.2f}, and {moves[1]} the vertical
one, from {latent_corr_book[1]:.2f} to {latent_corr_equal[1]:.2f}. What is measured is the
effect on tracking. The book does **not** adopt the equal gains. Its gains were fixed from the
physics before any flight; switching after seeing the result would be tuning to the test.
Chapter 7 flies the book's gains in Table I and comes back to this.""")
views.claim("the equal gains track better on every seed", bool(np.all(paired < 1)))

# %% [markdown]
# ## The picture
#
# The recording shows the HMAC flight in the room; the true force, the estimate and its
# two parts; $\hat a_m$ and $\hat a_r$ over time for the book's gains and for equal gains;
# their block spectra (on a log scale, with *frequency in hertz on the time axis*: rerun's
# plots have only time axes); and the trace of each block of $P$ over time, the gain
# tuning itself.

# %%
def log_spectra_and_gains(rec):
    """The coefficients' block spectra (frequency on the time axis) and the trace of each block
    of P over time, with NF-C's p beside them."""
    band = f > 0  # log10 of the zero-frequency bin is meaningless after detrending
    for name, psd in (("a_m_book", psd_m), ("a_r_book", psd_r), ("a_m_equal", psd_m_equal),
                      ("a_r_equal", psd_r_equal)):
        views.log_series(rec, f"psd/{name}", f[band], np.log10(psd[band]),
                         names=[f"log10 PSD {name}"])
    P_all = hmac.P()  # P after every tick (N, 10, 10)
    for part, name in ((m_part, "m"), (r_part, "r")):
        views.log_series(rec, f"gain/trace_P_{name}", log.t,
                         np.trace(P_all[:, part, part], axis1=1, axis2=2),
                         names=[f"trace P_{name}{name} [N^2]"])
    views.log_series(rec, "gain/nfc_p", nfc_log.t, p_nfc, names=["NF-C p (x) [N^2]"])

# %%
with views.open_recording("05_online_adaptation", OUT) as rec:
    trajectory = make_trajectory("figure8")
    views.log_reference(rec, "figure8", trajectory.sample(np.linspace(0.0, DURATION, 3000)))
    views.log_flight_path(rec, "HMAC", log)
    if your_log is not None:
        views.log_flight_path(rec, "HMAC, your composite_step", your_log, index=1)
    views.log_vehicle_animation(rec, "HMAC", log, every=10)
    views.log_series(rec, "force/true", log.t, log.f_true, names=["true f_x", "true f_z"])
    views.log_series(rec, "force/estimate", log.t, history["force"], names=["Phi a^ x", "Phi a^ z"])
    views.log_series(rec, "force/manageable_part", log.t, force_m,
                     names=["phi_m a^_m x", "phi_m a^_m z"])
    views.log_series(rec, "force/latent_part", log.t, force_r,
                     names=["phi_r a^_r x", "phi_r a^_r z"])
    views.log_series(rec, "a_m/book_gains", log.t, a_m,
                     names=[f"a_m,{ax}{i}" for ax in "xz" for i in range(1, 4)])
    views.log_series(rec, "a_r/book_gains", log.t, a_r,
                     names=[f"a_r,{ax}{i}" for ax in "xz" for i in range(1, 3)])
    views.log_series(rec, "a_m/equal_gains", equal_log.t, a_equal[:, m_part],
                     names=[f"a_m,{ax}{i} (equal gains)" for ax in "xz" for i in range(1, 4)])
    views.log_series(rec, "a_r/equal_gains", equal_log.t, a_equal[:, r_part],
                     names=[f"a_r,{ax}{i} (equal gains)" for ax in "xz" for i in range(1, 3)])
    log_spectra_and_gains(rec)
    rec.blueprint(blueprints.chapter5())
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
views.figure(rec.path, view="force: true vs Phi a^ and its two blocks [N]",
             caption="In flight, the estimate Phi a^ against the true force, and its two blocks: "
                     "the sum tracks the force closely; how it splits between the blocks is only "
                     "loosely tied to the simulator's split.",
             alt="True force, total estimate and the manageable and latent blocks over time.")
views.figure(rec.path, view="a^_m: manageable coefficients",
             caption="The manageable coefficients a^_m over the flight, with the book's gains.",
             alt="Six coefficient curves of a^_m over time.")
views.figure(rec.path, view="a^_r: latent coefficients",
             caption="The latent coefficients a^_r over the same flight, with the book's gains: "
                     "they drift slower than a^_m, as in the paper's Fig. 8.",
             alt="Four coefficient curves of a^_r over time, drifting slowly.")
views.figure(rec.path, view="a^_r, equal gains",
             caption=f"The same flight's a^_r with its gains set equal to a^_m's: now its "
                     f"median frequency is {speedup_equal:.1f} times higher, at "
                     f"{pace_equal:.2f} of a^_m's pace. The gains make most of a^_r's slowness.",
             alt="Four coefficient curves of a^_r over time, faster than with the book's gains.")
views.figure(rec.path, view="P: adaptation gain over time",
             caption="The gain P: large at first, then settled where Q and R balance.",
             alt="Gain curves that start high and settle.")

# %% [markdown]
# Chapter 8 flies these adaptation laws with *ideal* features, to measure what the hierarchy
# could buy at all.

# %% [markdown]
# ## Summary
#
# * Eq. 6 needs $\dot q_r = \dot q_d - \Lambda(q - q_d)$; the printed sign puts a pole at
#   $+\Lambda$. With it, the closed loop is $m\dot s + Ks = -\Phi\tilde a + d$.
# * For block-diagonal forgetting, eq. 8 is $\dot P = -\lambda P - P\lambda^\top + Q -
#   P\Phi^\top R^{-1}\Phi P$; the coupling block decays at $\lambda_m + \lambda_r$. The
#   library discretises it exactly, as a Kalman filter, and keeps $P$ symmetric.
# * $P$ is the gain: large at first, then settled where $Q$ and $R$ balance, and lower by
#   itself when the sensors get noisier. NF-C's estimate runs faster than the 5 Hz label filter.
# * In flight, $\Phi\hat a$ tracks the force to a few millinewtons; how it splits between
#   the blocks is only loosely tied to the simulator's own split.
# * $\hat a_r$ is slower than $\hat a_m$, as in the paper's Fig. 8, mostly because the
#   gains say so: with equal gains it runs several times faster, near $\hat a_m$'s pace. The
#   simulator's hidden states confirm the assumption behind the gains; the figure does not.
# * The law is *composite adaptation*: a prediction term and a tracking term; chapter 6
#   proves the loop stable with and without the tracking term.
#
# ## Exercises
#
# **Graded** (in `exercises/`, with points, public checks you can run and hidden checks your
# instructor runs; the book's Exercises page tells how):
#
# * `control_law` (7 points): eq. 6's control force with $\dot q_r = \dot q_d - \Lambda \tilde
#   q$ (the sign this book derives). Check your work with `python -m exercises check
#   control_law`.
# * `composite_step` (10 points): one predict/correct/track step of eqs. 7-8 with block-diagonal
#   $\lambda$ and $Q$, $P$ kept symmetric positive definite. Check your work with `python -m
#   exercises check composite_step`.
#
# **To think about** (not graded):
#
# 1. Fly the latent block with `tracking=False` (build `CompositeAdaptiveController`
#    yourself, see `hmac_mini/control/adaptive_controller.py`). How much does the tracking term
#    change $\hat a$? Compare with the size chapter 6's stability argument gives it.
# 2. Quadruple the velocity noise (`Simulator(..., sensors=noisy)` and
#    `make_controller(..., sensors=noisy)`). Predict NF-C's new bandwidth from the formula,
#    then measure it from the recorded $P$.
# 3. Give the latent block a *faster* change than the manageable one (swap the two
#    `BlockGains`). What happens to the spectra, and to the split correlations?

# %% tags=["remove-cell"]
RESULTS = {
    "poles": {label: p.tolist() for label, p in poles.items()},
    "printed_rate_asymmetry": float(np.abs(printed - printed.T).max()),
    "derived_rate_asymmetry": float(np.abs(derived - derived.T).max()),
    "cross_block_rate": float(np.unique((-derived[cross] / P[cross]).round(9))[0]),
    "prediction_error": prediction_error,
    "limit_error": {str(k): v for k, v in limit_error.items()},
    "nfc": {"p_end": float(p_nfc[-1]), "p_inf_continuous": float(p_inf), "settle_s": float(settle),
            "bandwidth_continuous": float(omega_a), "bandwidth_discrete": float(omega_discrete),
            "bandwidth_noisy": float(omega_noisy), "p0": MANAGEABLE.prior_variance},
    "hmac_flight": {"crashed": log.status.crashed, "tracking_rmse_mm": tracking_rmse_mm,
                    "estimate_error_rms_N": estimate_error.tolist(),
                    "force_std_N": log.f_true[keep].std(0).tolist(), "split_corr": split_corr,
                    "max_block_coupling": float(np.abs(coupling[m_part, r_part]).max()),
                    "P_end_eigenvalues": P_eigenvalues.tolist()},
    "f50": f50, "f50_equal_gains": f50_equal, "coefficient_std": size, "truth_f50": truth_f50,
    "slow_because_of_gains": bool(slow_because_of_gains),
    "latent_corr_equal_gains": latent_corr_equal,
    "a_r_pace_equal_gains": float(pace_equal), "a_r_speedup_equal_gains": float(speedup_equal),
    "equal_over_book_mse": equal_over_book, "equal_over_book_per_seed": paired.tolist(),
    "q_ratio": MANAGEABLE.process_noise / LATENT.process_noise,
    "recording": str(rec.path),
}
