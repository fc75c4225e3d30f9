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
# # 6. Why it is safe to fly: the stability argument
#
# An adaptive controller changes itself while it flies. Before trusting it with a vehicle
# one wants a guarantee that this cannot run away: that the tracking error and the error
# of the learned coefficients stay bounded, whatever the wind does, as long as the wind's
# force is bounded and changes at a bounded rate. The HMAC paper states such a guarantee
# in one sentence (Sec. III-D: "$[s;\tilde a]$ exponentially converges toward a bounded
# region") and points to the supplement of Neural-Fly for the proof.
#
# This chapter derives it, step by step, with the paper's own equations 6-8, and checks
# each step against the simulator: the simulator knows the true force, so every term of
# the proof can be computed along a flight and compared with what the proof says.
#
# **You will:** write the closed loop in the composite error $s$; derive how the error of
# the estimate moves; differentiate the Lyapunov function and read off the conditions,
# the rate and the size of the ball; derive the same for the discrete law the code runs,
# from the gains alone; state the theorem once, with every assumption; check it along HMAC
# flights, each check labelled for what it is and each shown to fail on a counterexample
# built for it; find the Kalman filter inside the adaptation law and see that the loop is
# stable without the tracking term too; and analyse the frozen-estimate loop with
# python-control.

# %%
import dataclasses
import math
import os
import warnings

os.environ.setdefault("MPLBACKEND", "Agg")  # python-control imports matplotlib; keep it headless

import control
import numpy as np
import sympy as sp
from filterpy.kalman import KalmanFilter

from hmac_mini.studies.stability import lyapunov as st
from hmac_mini.studies.stability import bounds, discrete
from hmac_mini.studies.stability.analysis import (StabilitySummary, analyse_flight, analyse_flights,
                                                 stated_assumptions)
from hmac_mini import views
from hmac_mini.views import prose
from hmac_mini.control.adaptive_controller import CompositeAdaptiveController, StartedAt
from hmac_mini.studies.book.models import book_features
from hmac_mini.control.factory import make_controller
from hmac_mini.world.environment import Scenario
from hmac_mini.flight.metrics import rms
from hmac_mini.flight.simulator import Flight, Simulator
from hmac_mini.control.gains import ADAPTIVE_GAINS, AdaptiveGains, BlockGains
from hmac_mini.world.params import SensorParams, VehicleParams
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.views import blueprints

# %%
QUICK = quick_mode()
OUT = output_dir()  # recordings and cached data go here
DURATION = 6.0 if QUICK else 30.0  # seconds per flight
SEEDS = (1, 2) if QUICK else (1, 2, 3, 4, 5)
PLATES = ("type1", "type2")
vehicle = VehicleParams()
features = book_features("HMAC", QUICK, OUT)  # chapters 3-4's trained phi_m and phi_r (cached)
print(f"{'quick' if QUICK else 'full'} mode: {DURATION:.0f} s flights, seeds {SEEDS}, "
      f"plates {PLATES}")

# %% [markdown]
# ## The setting, and one sign convention
#
# The position loop of the paper (eq. 1 with Sec. IV-A's $M = mI$, $C = 0$) is
# $m\ddot q + g(q) = u + f$, and the controller of eq. 6 is
#
# $$ u = m\ddot q_r + g(q) - K s - \Phi(x)\hat a, \qquad
#    \dot q_r = \dot q_d - \Lambda \tilde q,\qquad \tilde q = q - q_d, $$
#
# with the regressor $\Phi = [\Phi_m\ \Phi_r]$ of both feature blocks (eq. 14). The paper
# prints $\dot q_r = \dot q_d - \Lambda(q_d - q)$; with its own definition of $\tilde q$
# that is a sign slip (chapter 5 derives the right sign, and we fly the
# printed version below to see what it does). Throughout this chapter
#
# $$ \tilde q = q - q_d, \qquad s = \dot{\tilde q} + \Lambda\tilde q, \qquad
#    \tilde a = \hat a - a, \tag{6.1}$$
#
# the same $\tilde a$ as in chapter 5 and in the code, and the same symbols: $\Phi$ is the
# stacked regressor of both blocks (the paper's $\phi$ of eq. 9, laid out per axis as in its
# eq. 14), $\lambda$ the diagonal matrix of forgetting rates ($\lambda^\top = \lambda$; the
# paper's $\Lambda$ of eqs. 7-8), $\Lambda$ the tracking gain (the notation page maps them). The
# gains are the book's
# (`hmac_mini/control/gains.py`): $K = m\Lambda$ with $\Lambda = 4.5$ rad/s, and for each feature
# block a forgetting $\lambda$, a process noise $Q$ and a prior $P_0$; the label noise $R$
# comes from the sensors.

# %%
hmac = make_controller("HMAC", features=features)
nfc = make_controller("NF-C")
g_hmac, g_nfc = bounds.loop_gains(hmac), bounds.loop_gains(nfc)
print(f"m = {g_hmac.mass} kg, K = {g_hmac.K:.4f} N s/m, Lambda = {g_hmac.Lambda} 1/s, "
      f"K/m = {g_hmac.K / g_hmac.mass} 1/s")
for name, g in (("NF-C", g_nfc), ("HMAC", g_hmac)):
    blocks = sorted(set(zip(g.forgetting, g.process_noise, g.prior_variance)), reverse=True)
    for lam, q, p0 in blocks:
        print(f"{name:5s} block: lambda = {lam:.4g} 1/s, Q = {q:.3g} N^2/s, P0 = {p0:.3g} N^2")
print(f"label noise: R_d = {g_hmac.label_variance} N^2 per sample, "
      f"R = R_d dt = {g_hmac.label_intensity} N^2 s")

# %% [markdown]
# ## Step 1: the closed loop in $s$
#
# The first step is pure algebra. Split the true force into what the features can say and
# what they cannot,
#
# $$ f = \Phi(x)\,a + d, \tag{6.2}$$
#
# put eq. 6 into $m\ddot q + g = u + f$ and use $m\ddot q - m\ddot q_r = m\dot s$:
#
# $$ m\dot s + K s = -\Phi\tilde a + d. \tag{6.3}$$
#
# Intuition: with a perfect estimate ($\tilde a = 0$) and perfect features ($d = 0$), $s$
# decays at $K/m$, and $s = 0$ means $\dot{\tilde q} = -\Lambda\tilde q$: the position error
# decays at $\Lambda$. The force the estimate gets wrong, $d - \Phi\tilde a = f - \Phi\hat a$, is
# the only
# thing that pushes $s$ away from zero.
#
# Eq. 6.3 assumes what the paper's model assumes: the rotors deliver exactly the $u$ that
# eq. 6 asks for, and the controller knows the state exactly. The simulator does neither:
# the attitude loop needs time to turn the thrust, and motion capture is noisy. So we
# *measure* what eq. 6.3 leaves over along a flight,
# $\bar d_k = m(s_{k+1}-s_k)/\Delta t + K s_k + \Phi_k\tilde a_k$, and take it apart: the
# representation error $d$ of eq. 6.2, the inner loop's error $e_u$ (the force the rotors
# did not deliver), and the sensor noise that the feedback feeds into the force,
# $n_u = -(K + m\Lambda)\,\delta v - K\Lambda\,\delta p$ with $\delta v, \delta p$ the
# motion-capture errors. (For $d$ we need the true $a$; the next step defines it.)

# %%
sim1 = Simulator(Scenario("wind3", "type1"))
hmac = make_controller("HMAC", features=features, record=True)
log = sim1.fly(hmac, make_trajectory("figure8"), DURATION, seed=SEEDS[0])
first = analyse_flight(hmac, log)
e_u = st.inner_loop_error(log, vehicle.mass)
n_u = st.sensor_noise_force(log, hmac.K, hmac.Lambda, vehicle.mass)
rest = first.d_bar - first.d[:-1] - e_u - n_u[:-1]


sensors = SensorParams()
n_u_predicted = math.hypot((hmac.K + vehicle.mass * hmac.Lambda) * sensors.velocity_noise,
                           hmac.K * hmac.Lambda * sensors.position_noise)
closed_loop = {name: (1000 * rms(x, axis=0)).round(2).tolist() for name, x in
               (("d_bar", first.d_bar), ("d", first.d), ("e_u", e_u), ("n_u", n_u), ("rest", rest))}
for name, value in closed_loop.items():
    print(f"RMS of {name:6s} (x, z): {value} mN")
print(f"n_u predicted from the sensor noise: {1000 * n_u_predicted:.2f} mN per axis")
e_u_rms, d_rms = closed_loop["e_u"], closed_loop["d"]  # (x, z) [mN]
views.claim("on the horizontal axis the inner loop's error is larger than the representation error",
            e_u_rms[0] > d_rms[0])

# %% [markdown]
# The three parts add up to $\bar d$ up to a rest of a few tenths of a millinewton (the
# 10 ms sampling: the reference and the velocity are taken at the tick, the differences
# over the interval).
# The sensor-noise part is what the sensor specification predicts. The surprise is
# $e_u$: on the horizontal axis **the inner loop's error is larger than the
# representation error**. Horizontal force needs the vehicle to tilt first; the paper's
# model ($u = R f_u$) has no such delay. For the stability argument this is harmless (it
# is one more bounded term in $d$) but it is a reminder that "$d$" in the theorem is
# everything the model of eq. 6.3 leaves out, not only what the features miss.
#
# ## Step 2: what is "the true $a$"?
#
# The simulator knows the force $f = f_m + f_r$; it does not know $a$. A force is a shape
# times coefficients only once somebody chooses the coefficients, and **every choice
# $a(t)$ gives a valid split 6.2**, with its own $d$ and its own $\dot a$. The argument
# below holds for each. We choose the coefficients an ideal smoother would report if it saw
# the true force, with the filter's own weights, in a centred window $W$ of 1 s:
#
# $$ a(t) = \arg\min_a \sum_{k\in W(t)} \lVert f_k - \Phi_k a\rVert^2_{R_d^{-1}}
#    + a^\top P_0^{-1} a . $$
#
# The prior term keeps directions that the flight does not excite at 0 instead of
# extrapolating them. The window trades the two disturbances of the theorem: a short
# window makes $d$ small and $\dot a$ large, a long one the opposite. Why 1 s: the book's
# manageable block must follow the wind the vehicle meets, which changes as the paths cross
# the jets within a few seconds; a 1 s window resolves that and leaves the fans' sub-second
# turbulence in $d$, where the gains (`hmac_mini/control/gains.py`) already count it as
# every method's floor. The true force used is the
# simulator's $f = f_m + f_r$, the very force the oracle controller is handed. Here is the
# trade on one flight:

# %%
window_table = {}
for window in (0.5, 1.0, 2.0):
    an = analyse_flight(hmac, log, window=window)
    decay = np.exp(-an.gains.forgetting * an.gains.dt)
    drift = (an.a[1:] - decay * an.a[:-1]) / an.gains.dt  # a' + lambda a
    window_table[window] = {"d_rms_mN": float(1000 * np.sqrt(np.mean(np.sum(an.d**2, axis=1)))),
                            "drift_rms": float(np.sqrt(np.mean(np.sum(drift**2, axis=1)))),
                            "V_mean": float(an.V.mean())}
    print(f"window {window:3.1f} s: RMS |d| = {window_table[window]['d_rms_mN']:.2f} mN, "
          f"RMS |a' + lambda a| = {window_table[window]['drift_rms']:.3f} N/s, "
          f"mean V = {an.V.mean():.1f}")
d_trend, drift_trend = ([window_table[w][k] for w in sorted(window_table)]
                        for k in ("d_rms_mN", "drift_rms"))
views.claim("a longer window gives a larger d and a slower drift",
            d_trend == sorted(d_trend) and drift_trend == sorted(drift_trend, reverse=True))

# %% [markdown]
# ## Step 3: how the error of the estimate moves
#
# The adaptation law (eqs. 7-8, with the block-diagonal $\lambda$ and $Q$ of Sec. III-D and
# the symmetric form of eq. 8, see below) is
#
# $$ \dot{\hat a} = -\lambda\hat a - P\Phi_f^\top R^{-1}(\Phi_f\hat a - y) + P\Phi^\top s,
#    \qquad \dot P = -\lambda P - P\lambda^\top + Q - P\Phi_f^\top R^{-1}\Phi_f P .$$
#
# Two regressors appear because the label is a filtered measurement: $y$ is the low-passed
# residual force of the last interval, and $\Phi_f$ is the regressor filtered the same way
# (`hmac_mini/control/adaptive_controller.py`): for a constant $a$, filtering $f = \Phi a$
# gives exactly $\Phi_f a$, so the pair stays consistent (the "filtered regressor" of Slotine
# and Li's composite adaptation). The control law and the tracking term use the current $\Phi$.
# Write the
# label's error against the true $a$ as
#
# $$ y = \Phi_f a + \varepsilon, \tag{6.4}$$
#
# ($\varepsilon$: sensor noise, the filtered representation error, and the mismatch of
# filtering a changing $a$). Then $\dot{\tilde a} = \dot{\hat a} - \dot a$, and with
# $-\lambda\hat a = -\lambda a - \lambda\tilde a$:
#
# $$ \dot{\tilde a} = -(\lambda + P\Phi_f^\top R^{-1}\Phi_f)\,\tilde a + P\Phi^\top s
#    - (\dot a + \lambda a) + P\Phi_f^\top R^{-1}\varepsilon . \tag{6.5}$$
#
# **The change of the true $a$ enters as $\dot a + \lambda a$**: the drift of $a$ itself,
# and the forgetting, which pulls $\hat a$ toward 0 rather than toward $a$. A filter that
# forgets fast follows a changing $a$ but is biased toward 0; one that forgets slowly is
# unbiased but slow. The Lyapunov function will need $P^{-1}$, whose derivative follows
# from $\frac{d}{dt}P^{-1} = -P^{-1}\dot P P^{-1}$:
#
# $$ \tfrac{d}{dt}P^{-1} = P^{-1}\lambda + \lambda P^{-1} - P^{-1}QP^{-1}
#    + \Phi_f^\top R^{-1}\Phi_f . \tag{6.6}$$
#
# **The paper's $\dot P = -2\Lambda P + \dots$** is the scalar form. With a block-diagonal
# $\lambda$ the product $\lambda P$ is not symmetric once $P$ couples the blocks, so
# $-2\lambda P$ would make $P$ non-symmetric and $P^{-1}$ no longer a valid weight; the
# covariance of $e' = -\lambda e + w$ obeys $-\lambda P - P\lambda^\top$. The two have the
# same symmetric part, so at any single instant they give the same $\dot V$: the slip
# shows in what $P$ becomes, not in one evaluation of $\dot V$. We check both statements
# below.
#
# ## Step 4: the Lyapunov function and its derivative
#
# Take
#
# $$ V = s^\top M s + \tilde a^\top P^{-1}\tilde a , \tag{6.7}$$
#
# the kinetic energy of the composite error plus the estimation error measured in units of
# its own covariance. Differentiate, use 6.3, 6.5 and 6.6, and two things happen. The
# cross terms $-2 s^\top\Phi\tilde a$ (from 6.3) and $2\tilde a^\top\Phi^\top s$ (from the
# tracking term in 6.5) **cancel**: that is what the tracking term $P\Phi^\top s$ is for.
# And the forgetting terms $-2\tilde a^\top P^{-1}\lambda\tilde a$ (from 6.5) and
# $\tilde a^\top(P^{-1}\lambda + \lambda P^{-1})\tilde a$ (from 6.6) cancel too. What is left:
#
# $$ \dot V = -2 s^\top K s
#    - \tilde a^\top\left(P^{-1}QP^{-1} + \Phi_f^\top R^{-1}\Phi_f\right)\tilde a
#    + 2 s^\top d - 2\tilde a^\top P^{-1}(\dot a + \lambda a)
#    + 2\tilde a^\top\Phi_f^\top R^{-1}\varepsilon . \tag{6.8}$$
#
# The first two terms are negative: the feedback $K$ damps $s$, the process noise $Q$ and
# the data $\Phi_f^\top R^{-1}\Phi_f$ damp $\tilde a$. The last three are the disturbances:
# what the features miss, how fast the truth moves, and how wrong the labels are. First a
# symbolic check with one axis and one coefficient (sympy does the algebra):

# %%
m_, K_, phi_, phif_, lam_, Q_, R_, P_ = sp.symbols("m K phi phi_f lambda Q R P", positive=True)
s_, at_, a_, adot_, d_, eps_ = sp.symbols("s atilde a adot d epsilon", real=True)
ahat_ = a_ + at_
y_ = phif_ * a_ + eps_                                                     # (6.4)
sdot_ = (-K_ * s_ - phi_ * at_ + d_) / m_                                  # (6.3)
ahatdot_ = -lam_ * ahat_ - P_ * phif_ / R_ * (phif_ * ahat_ - y_) + P_ * phi_ * s_   # eq. 7
Pdot_ = -2 * lam_ * P_ + Q_ - P_ * phif_**2 / R_ * P_                      # eq. 8 (scalar)
Vdot_ = 2 * m_ * s_ * sdot_ + 2 * at_ * (ahatdot_ - adot_) / P_ - at_**2 * Pdot_ / P_**2
claimed_ = (-2 * K_ * s_**2 - at_**2 * (Q_ / P_**2 + phif_**2 / R_) + 2 * s_ * d_
            - 2 * at_ * (adot_ + lam_ * a_) / P_ + 2 * at_ * phif_ * eps_ / R_)  # (6.8)
symbolic_residual = sp.simplify(sp.expand(Vdot_ - claimed_))
print("dV/dt - (6.8) =", symbolic_residual)

# %% [markdown]
# And with the full matrices: random positive definite $P$, HMAC's block structure
# (two axes, 3 + 2 features, two different forgetting rates), random everything else. We
# evaluate $\dot V = 2s^\top M\dot s + 2\tilde a^\top P^{-1}\dot{\tilde a} - \tilde a^\top
# P^{-1}\dot P P^{-1}\tilde a$
# from the laws themselves and compare with 6.8, once with the symmetric eq. 8 and once with
# the paper's printed $-2\lambda P$.

# %%
rng = np.random.default_rng(6)
filt = st.clone_adaptation(hmac.adaptation)  # HMAC's blocks and gains
n_par = filt.n
lam_mat, Q_mat = np.diag(filt.forgetting), np.diag(filt.process_noise)
R_mat = np.diag(filt.label_variance * filt.dt)
random_states = []  # 20 draws of (Phi, Phi_f, P, s, a~, a, a', d, eps)
for _ in range(20):
    Phi = filt.regressor([rng.standard_normal(3), rng.standard_normal(2)])
    Phi_f = filt.regressor([rng.standard_normal(3), rng.standard_normal(2)])
    root = rng.standard_normal((n_par, n_par)) * 0.01
    P = root @ root.T + 1e-5 * np.eye(n_par)  # couples the blocks, as P does after one measurement
    sizes = (2, n_par, n_par, n_par, 2, 2)
    random_states.append((Phi, Phi_f, P, *(rng.standard_normal(k) for k in sizes)))

# %% [markdown]
# For each draw, the laws (6.3), (6.4), eq. 7 and eq. 8 give $\dot s$, $\dot{\hat a}$ and
# $\dot P$, and $\dot V$ follows from them:

# %%
matrix_check = {"residual": 0.0, "paper_vdot_difference": 0.0, "paper_asymmetry": 0.0}
for Phi, Phi_f, P, s_vec, at, a_true, adot, d_vec, eps in random_states:
    Rinv, Pinv = np.linalg.inv(R_mat), np.linalg.inv(P)
    ahat = a_true + at
    y_vec = Phi_f @ a_true + eps                                                           # (6.4)
    sdot = (-g_hmac.K * s_vec - Phi @ at + d_vec) / g_hmac.mass                            # (6.3)
    ahatdot = (-lam_mat @ ahat - P @ Phi_f.T @ Rinv @ (Phi_f @ ahat - y_vec)
               + P @ Phi.T @ s_vec)                                                        # eq. 7
    Pdot = -lam_mat @ P - P @ lam_mat.T + Q_mat - P @ Phi_f.T @ Rinv @ Phi_f @ P          # eq. 8
    Pdot_paper = -2 * lam_mat @ P + Q_mat - P @ Phi_f.T @ Rinv @ Phi_f @ P          # as printed
    atdot = ahatdot - adot

    def vdot(Pd):
        return 2 * g_hmac.mass * s_vec @ sdot + 2 * at @ Pinv @ atdot - at @ Pinv @ Pd @ Pinv @ at

    claimed = (-2 * g_hmac.K * s_vec @ s_vec                                          # (6.8)
               - at @ (Pinv @ Q_mat @ Pinv + Phi_f.T @ Rinv @ Phi_f) @ at
               + 2 * s_vec @ d_vec - 2 * at @ Pinv @ (adot + lam_mat @ a_true)
               + 2 * at @ Phi_f.T @ Rinv @ eps)
    scale = abs(claimed) + abs(vdot(Pdot))
    matrix_check["residual"] = max(matrix_check["residual"], abs(vdot(Pdot) - claimed) / scale)
    matrix_check["paper_vdot_difference"] = max(matrix_check["paper_vdot_difference"],
                                                abs(vdot(Pdot_paper) - claimed) / scale)
    decay = -lam_mat @ P - P @ lam_mat.T  # the forgetting part of eq. 8, the part the slip changes
    matrix_check["paper_asymmetry"] = max(matrix_check["paper_asymmetry"],
                                          np.linalg.norm(Pdot_paper - Pdot_paper.T)
                                          / np.linalg.norm(decay))
print(f"(6.8) with eq. 8 as symmetric: largest relative residual {matrix_check['residual']:.1e}")
print(f"with the printed -2 lambda P: the same V' to "
      f"{matrix_check['paper_vdot_difference']:.1e}, but P' is not "
      f"symmetric: |P' - P'^T| up to {matrix_check['paper_asymmetry']:.2f} x |lambda P + P lambda|")

# %% [markdown]
# ## Step 5: conditions, rate and ball
#
# To turn 6.8 into a guarantee we need $P$ to stay between two bounds. Above: without the
# data term, eq. 8 is a linear equation whose solution from a diagonal $P_0$ stays diagonal,
# between $P_{0,i}$ and $Q_i/(2\lambda_i)$; the data term only makes $P$ smaller. Below:
# the largest eigenvalue $w$ of $P^{-1}$ obeys, from 6.6,
# $\dot w \le 2\lambda_{\max}w - q_{\min}w^2 + \bar\phi^2/r_{\min}$, so it cannot pass the
# positive root $w^\ast$ of the right-hand side:
#
# $$ P(t) \preceq \bar P = \operatorname{diag}\!\Big(\max\big(P_{0,i},
# \tfrac{Q_i}{2\lambda_i}\big)\Big),\qquad
#    P(t) \succeq p_{\min} I,\ \ p_{\min} = \min\!\big(\min_i P_{0,i},\ 1/w^\ast\big). \tag{6.9}$$
#
# (The code's $P$ is discrete: it drops at every correction, and the continuous bound need
# not hold for it. Its own bound is simpler: the prediction adds $Q_d$, so
# $P^- \succeq Q_d$ and the corrected $P \succeq (1/q_{d,\min} + \bar\phi^2/r_{d,\min})^{-1}$.
# We check both along the flights.)
#
# Then $P^{-1}QP^{-1} \succeq c\,P^{-1}$ with $c = \min_i Q_i/\bar P_i$ (because
# $Q \succeq c\bar P \succeq cP$), and $2s^\top Ks = 2(K/m)\,s^\top Ms$. Dropping the
# (non-negative) data term, the negative part of 6.8 is at most $-2\alpha V$ with
#
# $$ \alpha = \min\Big(\frac{K}{m},\ \min_i \frac{Q_i}{2\bar P_i}\Big) . \tag{6.10}$$
#
# For the disturbance terms use Cauchy-Schwarz in the right norms
# ($\lVert s\rVert \le \sqrt{V/m}$, $\lVert P^{-1/2}\tilde a\rVert \le \sqrt V$):
#
# $$ \dot V \le -2\alpha V + 2\beta\sqrt V,\qquad
#    \beta = \frac{\lVert d\rVert}{\sqrt m} + \frac{\lVert\dot a + \lambda a\rVert}{\sqrt{p_{\min}}}
#          + \frac{\sqrt{p_{\max}}\,\bar\phi\,\lVert\varepsilon\rVert}{r_{\min}} . \tag{6.11}$$
#
# With $W = \sqrt V$ this is $\dot W \le -\alpha W + \beta$, so (comparison lemma)
#
# $$ \sqrt{V(t)} \le e^{-\alpha t}\sqrt{V(0)} + \frac{\bar\beta}{\alpha}\big(1 - e^{-\alpha
# t}\big),\qquad
#    \limsup\lVert s\rVert \le \frac{\bar\beta}{\alpha\sqrt m},\quad
#    \limsup\lVert\tilde a\rVert \le \frac{\sqrt{p_{\max}}\,\bar\beta}{\alpha} . \tag{6.12}$$
#
# **Conditions:** $K \succ 0$; $Q \succ 0$ and $\lambda \succ 0$ in every block (else
# $\bar P$ is unbounded or $c = 0$, and no rate is guaranteed without persistent
# excitation); $R \succ 0$, $P_0 \succ 0$; and $\Lambda \succ 0$, which the argument about
# $V$ never uses but which is needed to conclude anything about the position from $s$.
# With the book's gains $P_0 = Q/(2\lambda)$ in each block (gains.py chose it so), so
# $\alpha = \min(K/m, \lambda_{\min})$:

# %%
gain_rates = {}
for name, g in (("NF-C", g_nfc), ("HMAC", g_hmac)):
    rate = bounds.rate_from_gains(g)
    gain_rates[name] = {"alpha": rate.alpha, "alpha_s": rate.alpha_s, "alpha_a": rate.alpha_a,
                        "p_max": rate.p_max, "conditions_hold": rate.holds}
    print(f"{name:5s}: alpha = min(K/m = {rate.alpha_s:.2f}, {rate.alpha_a:.4g}) = "
          f"{rate.alpha:.4g} 1/s "
          f"(time constant {1 / rate.alpha:.0f} s); conditions hold: {rate.holds}")

# %% tags=["remove-input"]
views.say(f"""Read this carefully. The guaranteed rate is set by the **slowest forgetting**, not
by the feedback: NF-C's wind block forgets in {1 / gain_rates['NF-C']['alpha']:.1f} s, HMAC's
latent block in {1 / gain_rates['HMAC']['alpha']:.0f} s, longer than a flight. That is the
price of memory: a block designed to remember the whole flight (gains.py) is one whose error
the proof can only promise to forget on that time scale. The excitation of a real flight
makes $P$ much smaller than $\\bar P$ in the directions it excites, and there the error decays
far faster; the proof must hold in every direction, including the ones no flight excites.""")

# %% [markdown]
# ## Step 6: the code takes steps
#
# `composite.py` does not integrate eqs. 7-8; it runs their exact discretisation once per
# control period (chapter 5): predict $\hat a^- = F\hat a$, $P^- = FPF^\top + Q_d$, correct
# with the gain $G = P^-\Phi_f^\top(\Phi_f P^-\Phi_f^\top + R_d)^{-1}$, then track. With
# $\omega_a\Delta t \approx 0.5$ for NF-C (chapter 5) the step is not small, so the
# continuous eqs. 7-8 are not what flies, and the statement that matters for the code is
# the discrete one. It follows from the gains alone, in four steps.
#
# Without the tracking term and the disturbances the estimate's error moves as
# $\tilde a_{k+1} = (I - G\Phi_f)F\tilde a_k$, so in the norm of $V$, with
# $\zeta_k = P_k^{-1/2}\tilde a_k$, one step multiplies $\zeta$ by
# $M_k = P_{k+1}^{-1/2}(I - G\Phi_f)FP_k^{1/2}$. How large can $\lVert M_k\rVert$ be?
#
# 1. **Information form.** The corrected covariance is
#    $P^+ = \big((P^-)^{-1} + \Phi_f^\top R_d^{-1}\Phi_f\big)^{-1}$ and the gain is
#    $G = P^+\Phi_f^\top R_d^{-1}$ (multiply out to see it equals the form above). Then
#    $I - G\Phi_f = P^+\big((P^+)^{-1} - \Phi_f^\top R_d^{-1}\Phi_f\big) = P^+(P^-)^{-1}$,
#    and $M_k = (P^+)^{1/2}(P^-)^{-1}FP_k^{1/2}$.
# 2. **The correction only shrinks.** $P^+ \preceq P^-$, so
#    $\lVert M_kx\rVert^2 = x^\top P_k^{1/2}F(P^-)^{-1}P^+(P^-)^{-1}FP_k^{1/2}x
#    \le \lVert N_kx\rVert^2$ with $N_k = (P^-)^{-1/2}FP_k^{1/2}$: the data can only help.
# 3. **The prediction.** $FP_kF = P^- - Q_d$, so $N_kN_k^\top = I - (P^-)^{-1/2}Q_d(P^-)^{-1/2}$
#    and $\lVert N_k\rVert^2 = 1 - 1/\lambda_{\max}(Q_d^{-1/2}P^-Q_d^{-1/2})$.
# 4. **The bound on $P$.** If $P_k \preceq \bar P$, then
#    $Q_d^{-1/2}P^-Q_d^{-1/2} \preceq I + \mathrm{diag}(f_i^2\bar P_i/q_{d,i})$, and
#
# $$ \big\lVert P_{k+1}^{-1/2}(I - G\Phi_f)FP_k^{1/2}\big\rVert^2 \le \rho^2
#    = \frac{1}{1 + \min_i q_{d,i}/(f_i^2\bar P_i)} . \tag{6.18}$$
#
# $P_k \preceq \bar P$ does hold at every tick of the discrete filter: $P_0 \preceq \bar P$,
# the prediction keeps it, $f_i^2\bar P_i + q_{d,i} \le \bar P_i$, because
# $q_{d,i}/(1 - f_i^2) = Q_i/(2\lambda_i) \le \bar P_i$, and the correction only lowers $P$.
# With the book's gains $\bar P_i = Q_i/(2\lambda_i)$ and $q_{d,i}/(f_i^2\bar P_i) =
# e^{2\lambda_i\Delta t} - 1$, so $\rho^2 = e^{-2\lambda_{\min}\Delta t}$: **the discrete
# rate $-\ln\rho/\Delta t$ is exactly $\lambda_{\min}$**, the $\alpha$ of 6.10, at the
# $\Delta t$ that flies; no limit $\Delta t \to 0$ is needed. The bound is reached: with
# $P = \bar P$ and a regressor that excites nothing, $M_k$ is the prediction alone. A check
# on random steps of HMAC's filter (`stability.discrete.random_steps`: random $P \preceq \bar P$,
# random regressors, a tenth of them zero), and the same check with $P = 4\bar P$, where the
# assumption $P \preceq \bar P$ is broken:

# %%
random_check = {}
for name, controller in (("NF-C", nfc), ("HMAC", hmac)):
    g = bounds.loop_gains(controller)
    steps = {scale: discrete.random_steps(st.clone_adaptation(controller.adaptation), g, 1000,
                                          np.random.default_rng(18), scale=scale)
             for scale in (1.0, 4.0)}
    random_check[name] = {"rho2": steps[1.0].bound,
                          "exp_2_lambda_dt": math.exp(-2 * g.forgetting.min() * g.dt),
                          "worst": float(steps[1.0].contraction.max()),
                          "information_form_error": steps[1.0].information_form_error,
                          "beyond_fails": float(np.mean(steps[4.0].contraction > steps[4.0].bound)),
                          "beyond_worst": float(steps[4.0].contraction.max())}
    c = random_check[name]
    print(f"{name:5s}: rho^2 = {c['rho2']:.6f} "
          f"(exp(-2 lambda_min dt) = {c['exp_2_lambda_dt']:.6f}); "
          f"worst of 1000 steps {c['worst']:.6f}; |I - G Phi - P+ (P-)^-1| "
          f"{c['information_form_error']:.0e}")
    print(f"       with P = 4 P_bar: {100 * c['beyond_fails']:.0f} % of the steps exceed rho^2 "
          f"(worst {c['beyond_worst']:.6f})")

# %% [markdown]
# With the tracking term, one tick of the whole loop is **exactly** linear in
# $z_k = (\sqrt m\, s_k,\ P_k^{-1/2}\tilde a_k)$, so that $V_k = \lVert z_k\rVert^2$:
#
# $$ z_{k+1} = T_k z_k + w_k , \tag{6.13}$$
#
# where $T_k$ holds the gains (the decay $1 - \Delta t K/m$ of $s$, the filter's
# contraction $M_k$ of 6.18, and off-diagonal blocks $\pm\frac{\Delta t}{\sqrt m}\Phi P^{1/2}$
# that are each other's negative transpose up to $O(\Delta t^2)$: the discrete image of the
# cancellation in 6.8) and $w_k$ the disturbances ($\bar d$, the drift of $a$, the label
# error, the sensor noise in the tracking term). `stability.step_maps` writes both out. Hence
#
# $$ \sqrt{V_{k+1}} \le \lVert T_k\rVert\sqrt{V_k} + \lVert w_k\rVert, \tag{6.14}$$
#
# the discrete $\dot W \le -\alpha W + \beta$. `stability.StepMaps.block_envelope` runs it
# for the $s$-rows and the $\tilde a$-rows separately (they contract at very different
# rates), which gives a tighter envelope $E_k \ge \sqrt{V_k}$.
#
# **What checking 6.13 along a flight can and cannot show.** $\bar d$, the drift
# $\delta_k = a_{k+1} - Fa_k$ and the label error $\varepsilon$ are *defined* as what is left
# over (step 1, step 2, eq. 6.4), so 6.13 holds by construction for any numbers put into
# it: checking it along a flight is an **algebra check** of $T_k$ and $w_k$ against the
# code's predict, correct and track, not a check of stability, and the envelope $E_k$, built
# from the same measured $w_k$, inherits that status. It fails when the map misdescribes
# the code (below: the map written without the tracking term the filter ran), and it cannot
# fail for wrong physics (below: the map written with $K$ of the wrong sign still holds,
# because $\bar d$ absorbs the difference):

# %%
def map_error(**wrong):
    """eq. 6.13's identity error along the first flight, its map written with ``wrong`` gains"""
    gains = dataclasses.replace(first.gains, **wrong)
    return st.step_maps(log, first.replay, first.a, gains).identity_error()


algebra = {"identity_error": first.maps.identity_error(),
           "V_agreement": float(np.max(np.abs(first.V - first.maps.V) / first.V)),
           "K_flipped": map_error(K=-first.gains.K), "tracking_dropped": map_error(tracking=False)}
print(f"max |z_k+1 - T_k z_k - w_k| / |z_k+1| along the flight: {algebra['identity_error']:.1e}; "
      f"V from eq. 6.7 and |z|^2 agree to {algebra['V_agreement']:.1e}")
print(f"the map with K of the wrong sign: {algebra['K_flipped']:.1e} (d_bar absorbs it); "
      f"the map without the tracking term: {algebra['tracking_dropped']:.1e}")

# %% [markdown]
# ## The theorem, stated once
#
# **Setting.** The control law of eq. 6 with $\dot q_r = \dot q_d - \Lambda\tilde q$, the
# adaptation law of eqs. 7-8 with the symmetric eq. 8, the position loop
# $m\ddot q + g = u + f$ ($M = mI$, $C = 0$), any split $f = \Phi a + d$ (6.2) and the label
# $y = \Phi_f a + \varepsilon$ (6.4). The rotors' error and the state's noise are part of $d$
# (step 1).
#
# **Assumptions.**
#
# * (A1) *Gains:* $m, K, \Lambda > 0$; in every block $\lambda_i > 0$, $Q_i > 0$,
#   $P_{0,i} > 0$; $R_d \succ 0$ ($R = R_d\Delta t$).
# * (A2) *Regressor:* $\lVert\Phi(x)\rVert \le \bar\phi$ and $\lVert\Phi_f\rVert \le \bar\phi$
#   along the flight. Spectral normalisation (chapters 3-4) makes $\phi_m$ and $\phi_r$
#   Lipschitz, $\lVert\Phi(x) - \Phi(x')\rVert \le L\lVert x - x'\rVert$, **not bounded**:
#   it gives $\lVert\Phi(x)\rVert \le \lVert\Phi(x_0)\rVert + L\lVert x - x_0\rVert$, a bound
#   only on a bounded set of inputs $x$ (velocity, attitude, thrust). So the result is
#   **local**: it holds while the flight stays in a set where $\bar\phi$ holds, and since
#   staying there is what the theorem would have to prove, the honest reading is "on the set
#   of states the flights visit, with $\bar\phi$ measured there". For NF-C, $\Phi = I$ and
#   $\bar\phi = 1$ everywhere: its result is global.
# * (A3) *Disturbances:* $\lVert d\rVert \le \bar d$,
#   $\lVert\dot a + \lambda a\rVert \le \bar\delta$ (in discrete time
#   $\lVert a_{k+1} - Fa_k\rVert \le \bar\delta\Delta t$),
#   $\lVert\varepsilon\rVert \le \bar\varepsilon$, and for the discrete tracking term
#   $\lVert s_{\text{meas}} - s\rVert \le \bar\nu$.
# * (A4) *For the mean-square statement:* $\varepsilon_k$ white, zero-mean, of variance $R_d$,
#   independent of the past, in place of $\bar\varepsilon$ (Gaussian noise has no finite sup).
#
# **Continuous time** (eqs. 7-8 as written). Under A1-A3,
# $\sqrt{V(t)} \le e^{-\alpha t}\sqrt{V(0)} + \frac{\bar\beta}{\alpha}(1 - e^{-\alpha t})$
# with $\alpha$ of 6.10 and $\bar\beta$ of 6.11:
# $s$ and $\tilde a$ converge exponentially to a ball (6.12). Without the tracking term the
# same holds for $V_\gamma = s^\top Ms + \gamma\tilde a^\top P^{-1}\tilde a$ for every weight
# above the $\gamma^\ast$ of 6.19 (derived below, with the Kalman filter), at any rate below
# $\alpha$.
#
# **Discrete time** (what `composite.py` runs, at its $\Delta t$). Under A1-A3:
# (i) one filter step contracts $P^{-1/2}\tilde a$ by at least $\rho$ of 6.18, from the gains
# alone; (ii) with the tracking term off the loop is a cascade,
# $\lVert\zeta_k\rVert \le \rho^k\lVert\zeta_0\rVert + \bar w_a(1 - \rho^k)/(1 - \rho)$, and
# $s$ follows from its own row; (iii) with the tracking term, bounding every block of $T_k$
# and $w_k$ in 6.13 by the gains and A2-A3 gives the a priori envelope
#
# $$ e_{k+1} = N e_k + \bar w,\qquad
#    N = \begin{pmatrix} |1 - \Delta tK/m| & b \cr |1 - \Delta tK/m|\,b & \rho +
#    b^2\end{pmatrix},\quad
#    b = \tfrac{\Delta t}{\sqrt m}\bar\phi\sqrt{p_{\max}},\qquad \sqrt{V_k} \le \lVert e_k\rVert ,
#    \tag{6.20}$$
#
# with $\bar w_s = \frac{\Delta t}{\sqrt m}\bar d$ and
# $\bar w_a = \bar\delta\Delta t/\sqrt{q_{d,\min}} + \bar\varepsilon/\sqrt{r_{d,\min}} +
# \sqrt{p_{\max}}\,\bar\phi\,(\Delta t^2\bar d/m + \Delta t\,\bar\nu)$ (the drift through
# $\lVert P^{+1/2}(P^-)^{-1}\rVert \le q_{d,\min}^{-1/2}$, the labels through
# $R_d^{-1/2}\Phi_fP^+\Phi_f^\top R_d^{-1/2} \prec I$; `stability.discrete.a_priori_envelope`).
# It bounds every finite flight; it has a ball only if $N$'s spectral radius is below 1,
# which the norms decide without seeing the cancellation of 6.8 (the run below says for which
# controller it is).
#
# **Mean square.** Under A1 and A4, if the truth is the filter's own model
# ($a_{k+1} = Fa_k + w_k$, $w_k$ of variance $Q_d$, $a_0$ of variance $P_0$) and the tracking
# term is off, then $\mathrm E[\tilde a_k\tilde a_k^\top] = P_k$ at every tick, so
# $\mathrm E[\tilde a^\top P^{-1}\tilde a] = n$, the number of parameters (the Kalman filter's
# normalised estimation error squared, NEES). For any other truth, the white labels add at
# most $\mathrm{tr}(R_d^{-1/2}\Phi_fP^+\Phi_f^\top R_d^{-1/2}) < n_{\text{axes}}$ to
# $\mathrm E\,\lVert\zeta_{k+1}\rVert^2$ per tick, in place of $\bar\varepsilon^2/r_{d,\min}$.
# What the flights can show is the measured NEES per parameter: near 1 where the model fits.
#
# The checks below test these statements along flights; each is labelled for what it is,
# and each is shown to fail where its assumption is broken on purpose.

# %% [markdown]
# The two functions the check below rests on, as the library runs them
# (`hmac_mini/studies/stability/lyapunov.py`): eq. 6.7's two parts of $V$ at every tick, and
# the realized rate, the worst-direction rate $-\ln\lVert T_{k-1}\cdots T_0\rVert / t_k$ at
# which the loop of 6.13 forgot its initial state (the product is renormalised at every step,
# its logarithm summed, so that it never underflows).

# %%
check_sources = views.show_source(st.lyapunov_parts, st.StepMaps.realized_rate)

# %% [markdown]
# ## The checks along flights, each for what it is
#
# HMAC flies the figure-8 in the test wind with both air plates, several seeds each; NF-C
# (the constant feature: adaptation without learning) flies the same seeds for contrast.
# Along every flight we compute, from the true $a$:
#
# * *algebra checks:* eq. 6.13 and the envelope $E_k$ of 6.14 built from the measured $w_k$,
#   and the cascade bound on $s$ driven by the measured force error (below);
# * *checks of the theorem:* the realized rate $-\ln\lVert T_{k-1}\cdots T_0\rVert/t_k$ (how
#   fast the loop forgot its initial state, in the worst direction) against $\alpha$; the
#   filter's contraction $\lVert M_k\rVert^2$ at every tick against $\rho^2$ of 6.18; $P$
#   between the bounds of 6.9 and the discrete floor; the a priori envelope 6.20 from the
#   gains and bounds **stated from the other flights** of the same controller (the largest
#   of their suprema, never this flight's), with the factor by which those bounds could
#   shrink before it fails; and the mean-square statement, the NEES per parameter.
#
# The flights fly at once, in lockstep (`Simulator.fly_batch`, chapter 1): one HMAC and one
# NF-C controller, each flying all its flights with one row per flight, and
# `analyse_flights` replays each controller's flights together, every flight exactly as it
# would fly and replay alone.


# %%
def check_flight(analysis, log):
    """Every number of the checks for one flight that needs only this flight (text above)."""
    rate = bounds.rate_from_gains(analysis.gains)
    V, E, P, dt = analysis.V, analysis.envelope, analysis.replay.P, analysis.gains.dt
    s_norm, cascade = np.linalg.norm(analysis.s, axis=1), analysis.cascade_bound()
    ramp = int(round(2.0 / dt))  # the trajectories ramp in over 2 s
    contraction = analysis.filter_contraction()
    phi_max = analysis.disturbance_bounds()["phi_max"]
    return {
        "crashed": log.status.crashed,
        "rmse_mm": float(1000 * np.sqrt(np.mean(np.sum(analysis.q_err[ramp:] ** 2, axis=1)))),
        "identity_error": analysis.maps.identity_error(),
        "V_mean": float(V.mean()), "V_max": float(V.max()),
        "nees_per_parameter": float(analysis.V_a.mean() / analysis.a.shape[1]),
        "envelope_holds": bool(np.all(np.sqrt(V) <= E * (1 + 1e-12))),
        "envelope_max": float(np.max(E**2)),
        "V_max_over_envelope_max": float(V.max() / np.max(E**2)),
        "realized_rate": float(analysis.maps.realized_rate()[-1]), "alpha": rate.alpha,
        "rho2": discrete.contraction_bound(analysis.gains),
        "contraction_max": float(contraction.max()),
        "contraction_max_after_1s": float(contraction[int(round(1.0 / dt)):].max()),
        "P_below_P_bar": float(np.max(np.linalg.eigvalsh(P - np.diag(rate.p_bar)))),
        "P_min_eig": float(np.min(np.linalg.eigvalsh(P))),
        "p_min_bound": bounds.p_min_bound(analysis.gains, phi_max),
        "p_min_continuous": bounds.p_min_bound(analysis.gains, phi_max, discrete=False),
        "s_max": float(s_norm.max()), "s_cascade_max": float(cascade.max()),
        "cascade_over_s_after_ramp": float(cascade[ramp:].max() / s_norm[ramp:].max()),
        "cascade_holds": bool(np.all(s_norm <= cascade * (1 + 1e-12))),
        "q_max_mm": float(1000 * np.linalg.norm(analysis.q_err, axis=1).max()),
    }


# %%
def a_priori_bound(key):
    """Eq. 6.20 for flight ``key``, its bounds stated from the controller's other flights."""
    analysis = analyses[key][0]
    assumed = stated_assumptions([an for other, (an, _) in analyses.items()
                                  if other[0] == key[0] and other != key])  # never its own
    envelope = discrete.a_priori_envelope(analysis.gains, assumed)
    z0 = np.linalg.norm(analysis.maps.z[0, :2]), np.linalg.norm(analysis.maps.z[0, 2:])
    return envelope, z0, envelope.run(*z0, len(analysis.V) - 1), assumed


def a_priori_check(key):
    analysis = analyses[key][0]
    envelope, z0, bound, assumed = a_priori_bound(key)
    root_v, own = np.sqrt(analysis.V), analysis.disturbance_bounds()
    return {"a_priori_holds": bool(np.all(root_v <= bound)),
            "a_priori_max": float(np.max(bound**2)),
            "a_priori_over_V_max": float(np.max(bound**2) / analysis.V.max()),
            "a_priori_looseness": envelope.looseness(root_v, *z0),
            "a_priori_radius": envelope.spectral_radius,
            "assumptions_held": bool(all(own[k] <= getattr(assumed, k) for k in own))}


# %%
controllers = {"HMAC": make_controller("HMAC", features=features), "NF-C": make_controller("NF-C")}
batch = {(name, plate, seed): Flight(controller, make_trajectory("figure8"), DURATION, seed,
                                     Scenario("wind3", plate), keep_log=True)
         for plate in PLATES for seed in SEEDS for name, controller in controllers.items()}
results = Simulator().fly_batch(batch.values())  # in lockstep, one row per flight
logs = {key: result.log for key, result in zip(batch, results)}
analyses = {}  # (name, plate, seed) -> (analysis, log); each controller's flights replayed together
for name, controller in controllers.items():
    keys = [key for key in batch if key[0] == name]
    for key, analysis in zip(keys, analyse_flights(controller, [logs[key] for key in keys])):
        analyses[key] = (analysis, logs[key])
flights = [{"controller": key[0], "plate": key[1], "seed": key[2], **check_flight(*analyses[key]),
            **a_priori_check(key)} for key in batch]
print(f"{'':15s} {'RMSE':>6s} {'max V':>7s} {'max E^2':>9s} {'a priori':>9s} {'shrink':>6s} "
      f"{'realized':>9s} {'alpha':>7s} {'max|M|^2':>9s} {'rho^2':>9s}")
for f in flights:
    print(f"{f['controller']:5s} {f['plate']} s{f['seed']} {f['rmse_mm']:5.1f}mm {f['V_max']:7.1f} "
          f"{f['envelope_max']:9.3g} {f['a_priori_max']:9.2e} {f['a_priori_looseness']:6.2f} "
          f"{f['realized_rate']:9.4f} {f['alpha']:7.4f} {f['contraction_max']:9.6f} "
          f"{f['rho2']:9.6f}")

# %% [markdown]
# The exercise `lyapunov` asks for $V$ along a flight. Set `HMAC_YOUR_CODE` to the folder of
# your exercise files and run this chapter again: the next cell gives your `lyapunov_value`
# the $s$, $\tilde a$ and $P$ of the first HMAC and NF-C flights above and shows where your
# $V$ differs from the library's, if it does.

# %%
from hmac_mini.your_code import compare_yours

your_V = {name: compare_yours("lyapunov", "lyapunov_value", an.V,
                              (an.s, an.a_tilde, an.replay.P, an.gains.mass),
                              f"V along {name}'s first flight (type1, seed {SEEDS[0]})")
          for name in controllers for an in [analyses[(name, "type1", SEEDS[0])][0]]}

# %%
def spread(rows, key):
    return [min(f[key] for f in rows), max(f[key] for f in rows)]


def summary(name):
    rows = [f for f in flights if f["controller"] == name]
    every = {k: all(f[k] for f in rows)
             for k in ("envelope_holds", "a_priori_holds", "cascade_holds", "assumptions_held")}
    ranges = {k: spread(rows, k)
              for k in ("V_max_over_envelope_max", "nees_per_parameter",
                        "cascade_over_s_after_ramp", "a_priori_looseness", "a_priori_over_V_max",
                        "realized_rate",
                        "contraction_max", "contraction_max_after_1s", "a_priori_radius")}
    return {"flights": len(rows), "crashed": sum(f["crashed"] for f in rows), **every, **ranges,
            "identity_error_max": max(f["identity_error"] for f in rows),
            "V_max": max(f["V_max"] for f in rows),
            "alpha": rows[0]["alpha"], "rho2": rows[0]["rho2"],
            "P_below_P_bar_max": max(f["P_below_P_bar"] for f in rows),
            "P_min_eig_min": min(f["P_min_eig"] for f in rows),
            "p_min_bound": max(f["p_min_bound"] for f in rows),
            "p_min_continuous": max(f["p_min_continuous"] for f in rows),
            "s_max": max(f["s_max"] for f in rows), "q_max_mm": max(f["q_max_mm"] for f in rows)}


summaries = {name: summary(name) for name in ("HMAC", "NF-C")}
summary_of = {name: StabilitySummary.from_record(s) for name, s in summaries.items()}
for name, sm in summary_of.items():
    print(f"{name}: 6.13 to {sm.identity_error_max:.0e}; V <= E^2 {sm.envelope_holds}; "
          f"a priori {sm.a_priori_holds} (assumptions held: {sm.assumptions_held}); "
          f"realized rate >= {sm.realized_rate.low:.4f} 1/s, alpha {sm.alpha:.4f} 1/s")

# %% tags=["remove-input"]
def span(values, fmt):
    """ "lo to hi" of a measured range, or one number where the two agree at that precision."""
    lo, hi = (format(float(v), fmt) for v in (min(values), max(values)))
    return lo if lo == hi else f"{lo} to {hi}"


nfc_s, hmac_s = summary_of["NF-C"], summary_of["HMAC"]
views.say(f"""What the numbers say, from the checks of the theorem to the algebra:


* **The realized rate is never slower than the rate from the gains** ({prose.count_of(
  sum(f['realized_rate'] >= f['alpha'] for f in flights), len(flights))} flights). For NF-C the
  loop forgets its initial state at about $K/m$ ({span(nfc_s.realized_rate, '.2f')} 1/s
  against $K/m$ = {g_nfc.K / g_nfc.mass:.1f} 1/s: the constant
  feature is excited all the time, so the estimate is fast); for HMAC it is
  {span(np.array(hmac_s.realized_rate) / hmac_s.alpha, '.1f')} times $\\lambda_r$, set
  by the directions the flights hardly excite.

* **The filter step never exceeds its bound 6.18.** NF-C's worst step,
  {nfc_s.contraction_max.high:.3f}, is far below $\\rho^2$ = {nfc_s.rho2:.4f} (every direction
  is measured at every tick). HMAC's worst step equals $\\rho^2$ = {hmac_s.rho2:.6f} to
  {abs(hmac_s.contraction_max.high / hmac_s.rho2 - 1):.0e}: at the start, $P = \\bar P$ in
  the latent directions and nothing excites them, where the bound is exact; after the first
  second the worst step is still {hmac_s.contraction_max_after_1s.high:.6f}. The margin of the
  discrete bound along the book's flights is therefore zero for HMAC (the bound is tight) and
  {100 * (1 - nfc_s.contraction_max.high / nfc_s.rho2):.0f} % for NF-C.

* **$P$ stays inside $\\bar P$**
  (to {max(hmac_s.P_below_P_bar_max, nfc_s.P_below_P_bar_max):.0e})
  and above the discrete floor. The continuous-time $p_{{\\min}}$ of 6.9 does
  {'not ' if nfc_s.P_min_eig_min < nfc_s.p_min_continuous else ''}hold for NF-C's $P$:
  the discrete filter's $P$ drops at every correction, below where the continuous $P$ would
  settle: a true difference between eqs. 7-8 and their discretisation.""")

# %% tags=["remove-input"]
views.say(f"""* **The a priori envelope 6.20** holds on every flight, with bounds
  stated from the other flights (the flight checked stayed within all of them on
  {prose.count_of(sum(f['assumptions_held'] for f in flights), len(flights))} flights: a bound
  stated from other flights is a forecast, and a flight may exceed it). Its largest value is
  {nfc_s.a_priori_over_V_max.low:.0e} to {nfc_s.a_priori_over_V_max.high:.0e} times the largest
  $V$ for NF-C and {hmac_s.a_priori_over_V_max.low:.0e} to {hmac_s.a_priori_over_V_max.high:.0e}
  for HMAC, yet the stated bounds could shrink only by a factor of
  {nfc_s.a_priori_looseness.low:.2f} to {nfc_s.a_priori_looseness.high:.2f} (NF-C) and
  {hmac_s.a_priori_looseness.low:.0f} to {hmac_s.a_priori_looseness.high:.0f} (HMAC) before
  it fails: it is tight at the first ticks, where one label's worst error is a large step in
  $V$, and loose later, where it lets every label's error add up in the worst direction. Its
  matrix $N$ has spectral radius {nfc_s.a_priori_radius.high:.5f} for NF-C and
  {hmac_s.a_priori_radius.high:.5f} for HMAC: {'only NF-C has' if hmac_s.a_priori_radius.high >= 1
  else 'both have'} an a priori ball in discrete time.

* **The mean-square statement:** $\\tilde a^\\top P^{{-1}}\\tilde a$ per parameter averages
  {nfc_s.nees_per_parameter.low:.1f} to {nfc_s.nees_per_parameter.high:.1f} for NF-C and
  {hmac_s.nees_per_parameter.low:.1f} to {hmac_s.nees_per_parameter.high:.1f} for HMAC, of the
  order of 1: the filter is somewhat overconfident, because the labels' noise is low-passed
  (not white) and the true $a$ is not a random walk.""")

# %% tags=["remove-input"]
views.say(f"""* **The algebra checks** hold to rounding ({max(hmac_s.identity_error_max,
  nfc_s.identity_error_max):.0e}), and with them $V \\le E^2$: NF-C's largest $V$ is
  {nfc_s.V_max_over_envelope_max.low:.2f} to {nfc_s.V_max_over_envelope_max.high:.2f} of its
  envelope's, HMAC's {hmac_s.V_max_over_envelope_max.low:.0e} to
  {hmac_s.V_max_over_envelope_max.high:.0e} (the label noise enters every direction of
  $\\tilde a$, and a norm bound lets it decay only as fast as the slowest).

* **The bound on $s$ that is worth having** comes from eq. 6.3 alone: $s$ is a first-order
  filter of the force error, so
  $\\lVert s\\rVert \\le \\sup\\lVert\\bar d - \\Phi\\tilde a\\rVert / K$ and
  $\\lVert\\tilde q\\rVert \\le \\sup\\lVert s\\rVert/\\Lambda$, and
  $d - \\Phi\\tilde a = f - \\Phi\\hat a$
  does not depend on how we chose the true $a$. Driven by the measured force error
  (`FlightAnalysis.cascade_bound`, an algebra check of 6.3's recursion) it lies after the
  ramp within a factor {span(hmac_s.cascade_over_s_after_ramp
                              + nfc_s.cascade_over_s_after_ramp, '.1f')} of the
  largest $\\lVert s\\rVert$. The $V$-based bound on $s$ is useless here, for a reason of units:
  $s^\\top Ms$ is in joules, $\\tilde a^\\top P^{{-1}}\\tilde a$ a pure number of the order of the
  number of parameters, so $V$ is nearly all estimation error and $\\sqrt{{V/m}}$ says little
  about $s$.""")
views.claim("the realized rate is never below alpha",
            all(f["realized_rate"] >= f["alpha"] for f in flights))
views.claim("the filter step never exceeds rho^2",
            all(f["contraction_max"] <= f["rho2"] * (1 + 1e-12) for f in flights))
views.claim("V stays under the a priori envelope 6.20 on every flight",
            all(f["a_priori_holds"] for f in flights))

# %% [markdown]
# ## Reaching the ball from far away
#
# The flights above start with $\hat a = 0$ and the broad prior $P_0$, which is already
# inside the band where $V$ lives: measured against $P_0$, even a wrong estimate is not far.
# The case that tests the exponential part of 6.12 and 6.14 is a *confident* wrong
# estimate. Carry the estimate and its $P$ over from a previous flight, as one would between
# flights, but flip the sign of the estimate ("the wind now blows the other way").
# (`StartedAt`, in `hmac_mini/control/adaptive_controller.py`, starts every flight's
# adaptation at a given $(\hat a, P)$.)

# %%
# Each controller starts from the end of its type-1 flight above: that a^, flipped, and that P.
normal = {name: analyses[(name, "type1", SEEDS[0])][0] for name in controllers}  # from (0, P0)
start_at = {name: (-an.replay.a_hat[-1], an.replay.P[-1]) for name, an in normal.items()}
start_flights = {name: Flight(StartedAt(controllers[name], *start_at[name]),
                              make_trajectory("figure8"), DURATION, SEEDS[0], keep_log=True)
                 for name in controllers}
results = sim1.fly_batch(start_flights.values())
start_logs = {name: result.log for name, result in zip(start_flights, results)}

# %%
start = {}
for name, start_log in start_logs.items():
    base, (a0, P0) = normal[name], start_at[name]
    an = analyse_flight(controllers[name], start_log, a0=a0, P0=P0)
    k_half = int(round(0.5 / an.gains.dt))

    def excess(t0, t1):
        """median V over [t0, t1) s of this flight / the same of the one started at (0, P0)"""
        k0, k1 = int(round(t0 / an.gains.dt)), int(round(t1 / an.gains.dt))
        return float(np.median(an.V[k0:k1]) / np.median(base.V[k0:k1]))

    start[name] = {"analysis": an, "V0": float(an.V[0]), "V_half_s": float(an.V[k_half]),
                   "V0_over_normal_median": float(an.V[0] / np.median(base.V)),
                   "excess_1_2s": excess(1.0, 2.0),
                   "excess_last_s": excess(DURATION - 1.0, DURATION),
                   "envelope_holds": bool(np.all(np.sqrt(an.V) <= an.envelope * (1 + 1e-12))),
                   "envelope_half_s": float(an.envelope[k_half] ** 2),
                   "crashed": start_log.status.crashed,
                   "q_max_mm": float(1000 * np.linalg.norm(an.q_err, axis=1).max())}
    item = start[name]
    print(f"{name:5s}: V(0) = {an.V[0]:5.0f} ({item['V0_over_normal_median']:.0f} x the normal "
          f"flight's median), V(0.5 s) = {an.V[k_half]:5.1f}; median V over 1-2 s: "
          f"{item['excess_1_2s']:.1f} x the normal flight's, over the last second: "
          f"{item['excess_last_s']:.1f} x")
    print(f"       envelope E^2(0.5 s) = {item['envelope_half_s']:.3g}, V under it throughout: "
          f"{item['envelope_holds']}; max |q~| {item['q_max_mm']:.0f} mm")

# %% tags=["remove-input"]
h_start, n_start = start["HMAC"], start["NF-C"]
hmac_excess = ("HMAC keeps an excess that has not faded by the end of the flight"
               if h_start["excess_last_s"] >= 2.0 else "HMAC's excess fades far more slowly")
views.say(f"""$V$ starts {h_start['V0_over_normal_median']:.0f} (HMAC) and
{n_start['V0_over_normal_median']:.0f} (NF-C) times above the normal flight's median, and within
half a second NF-C's has dropped {n_start['V0'] / n_start['V_half_s']:.0f}-fold, HMAC's
{h_start['V0'] / h_start['V_half_s']:.1f}-fold: the labels correct the part of the error that the
flight excites, fast, and the confident $P$ lets them. How much of HMAC's wrong estimate lies in
the excited directions depends on the features (quick mode's models, trained in seconds, leave
more of it in the unexcited ones than the book's full models).

After that the two controllers differ. NF-C (two parameters, both excited all the time) is back
at the normal flight's level (its median $V$ over the last second is
{n_start['excess_last_s']:.1f} times the normal flight's). {hmac_excess}: its median $V$ is
{h_start['excess_1_2s']:.1f} times the normal
flight's from 1 to 2 s and {h_start['excess_last_s']:.1f} times over the last second. The part of
the wrong estimate that lies in the directions the flight hardly excites is forgotten at the slow
rate, with a time constant of {1 / gain_rates['HMAC']['alpha']:.0f} s. **Here the slow rate of
the theorem is not only a bound: one can watch it.** The vehicle hardly notices (its largest
position error, {h_start['q_max_mm']:.0f} mm, is no larger than the start-up transient of the
flights that begin at zero, {summary_of['HMAC'].q_max_mm:.0f} mm), because those directions are
exactly the ones that change the force little along the flight.

The envelopes say the same, more pessimistically: NF-C's comes down with $V$ and sits just above
it; HMAC's does not come down at all, it *rises* (to {h_start['envelope_half_s']:.0f} at 0.5 s,
from {h_start['V0']:.0f}), because it accumulates the label noise at the latent block's
forgetting rate.""")
views.claim("NF-C is back at the normal level and HMAC's excess fades more slowly",
            n_start["excess_last_s"] < 2.0 and h_start["excess_1_2s"] > n_start["excess_1_2s"]
            and h_start["excess_last_s"] > n_start["excess_last_s"])

# %% [markdown]
# ## When a condition fails
#
# Two deliberately bad choices. First the **sign of the feedback flipped**, $K \to -K$:
# condition $K \succ 0$ fails, $\alpha < 0$, and 6.8 now has $+2|K|\,s^\top s$: $V$ must grow.
# Second **the paper's printed reference velocity**, $\dot q_r = \dot q_d - \Lambda(q_d - q)$,
# which is $\Lambda \to -\Lambda$ in our formulas: $K$ is fine, every step of the argument
# about $V$ still goes through, and only the last link, from $s$ to $\tilde q$, is broken.


# %%
bad = {}
good_an = analyses[("HMAC", "type1", SEEDS[0])][0]
flip_K, printed_q_r = (make_controller("HMAC", features=features) for _ in range(2))
flip_K.K, printed_q_r.Lambda = -flip_K.K, -printed_q_r.Lambda
bad_controllers = {"K<0": flip_K, "paper q_r": printed_q_r}
bad_flights = {label: Flight(ctrl, make_trajectory("figure8"), DURATION, SEEDS[0], keep_log=True)
               for label, ctrl in bad_controllers.items()}
results = sim1.fly_batch(bad_flights.values())
bad_logs = {label: result.log for label, result in zip(bad_flights, results)}

# %%
for label, bad_log in bad_logs.items():
    an = analyse_flight(bad_controllers[label], bad_log)
    rate = bounds.rate_from_gains(an.gains)
    q_norm = np.linalg.norm(an.q_err, axis=1)
    k10 = int(np.argmax(q_norm > 0.1))  # the first tick with |q~| > 10 cm
    bad[label] = {"analysis": an, "log": bad_log,
                  "conditions": {k: bool(v) for k, v in rate.conditions.items()},
                  "alpha": rate.alpha, "crashed": bad_log.status.crashed,
                  "crash_time": bad_log.status.time,
                  "realized_rate": float(an.maps.realized_rate()[-1]),
                  "t_10cm": float(an.t[k10]),
                  "V_s_at_10cm_over_good_max": float(an.V_s[k10] / good_an.V_s.max()),
                  "envelope_holds": bool(np.all(np.sqrt(an.V) <= an.envelope * (1 + 1e-12)))}
    failed = [k for k, v in rate.conditions.items() if not v]
    print(f"{label:9s}: {bad_log.status}; failed condition(s): {failed}; "
          f"alpha = {rate.alpha:.4g} 1/s; "
          f"realized rate {bad[label]['realized_rate']:+.2f} 1/s")
    print(f"           when |q~| passes 10 cm (t = {an.t[k10]:.2f} s), s^T M s is "
          f"{bad[label]['V_s_at_10cm_over_good_max']:.1f} x its largest value in the flight "
          "with the book's gains")
n_same = min(len(bad["K<0"]["log"]), len(bad["paper q_r"]["log"]))
same_flight_mm = float(1000 * np.max(np.abs(bad["K<0"]["log"].p[:n_same]
                                            - bad["paper q_r"]["log"].p[:n_same])))
print(f"the two bad flights differ by at most {same_flight_mm:.3f} mm in position")

# %% tags=["remove-input"]
k_neg, printed = bad["K<0"], bad["paper q_r"]
views.say(f"""Both crash, at {k_neg['crash_time']:.2f} s and {printed['crash_time']:.2f} s, and they
are **the same flight** (to {same_flight_mm:.3f} mm): with $K = m\\Lambda$, eq. 6 is the PD law
$k_d = K + m\\Lambda$, $k_p = K\\Lambda$ on $\\tilde q$, and flipping either $K$ or $\\Lambda$ gives
$k_d = 0$ and a negative stiffness. The stories $V$ tells differ completely:

* with $K < 0$, $s^\\top Ms$ grows like $e^{{2|K|t/m}}$, as 6.8 says, and the realized rate is
  negative ({k_neg['realized_rate']:+.2f} 1/s, against $-|K|/m$ = {-g_hmac.K / g_hmac.mass:.1f}
  1/s): when $\\lVert\\tilde q\\rVert$ passes 10 cm, $s^\\top Ms$ is
  {k_neg['V_s_at_10cm_over_good_max']:.0f} times its largest value in the flight with the book's
  gains. **$V$ sees the failure**, in its $s$-part (in the sum the $\\tilde a$-part, a pure number,
  dominates to the end: another face of the units remark above);

* with the printed $\\dot q_r$, $s = \\dot{{\\tilde q}} - \\Lambda\\tilde q$, and the unstable mode
  $\\tilde q \\propto e^{{\\Lambda t}}$ has $s = 0$: when $\\lVert\\tilde q\\rVert$ passes 10 cm,
  $s^\\top Ms$ is {printed['V_s_at_10cm_over_good_max']:.1f} times its largest value in the good
  flight. **$V$ is blind to it**: the condition that failed, $\\Lambda \\succ 0$, is the one the
  argument about $V$ never uses. A Lyapunov function only guarantees what it measures.""")
views.claim("V sees the flipped K and is blind to the printed q_r",
            k_neg["V_s_at_10cm_over_good_max"] > 10 and printed["V_s_at_10cm_over_good_max"] < 1)

# %% [markdown]
# ## The Kalman filter inside the adaptation law
#
# Switch the tracking term $P\Phi^\top s$ off and eqs. 7-8 are the Kalman-Bucy filter for
# the model $\dot a = -\lambda a + w$ ($w$ white, intensity $Q$) observed as $y = \Phi_f a + v$
# ($v$ white, intensity $R$): $\hat a$ is the conditional mean and $P$ the covariance.
# composite.py discretises that model exactly over one control period, so a textbook
# discrete Kalman filter, `filterpy.kalman.KalmanFilter` with $F = e^{-\lambda\Delta t}$,
# $Q_d$ and $R_d$ from `discrete_model()`, should reproduce it step for step, on the
# flight's own regressors and labels:

# %%
# eqs. 7-8 without P Phi^T s, on the flight's own data
replay_off = st.replay_adaptation(hmac, log, tracking=False)
model = hmac.adaptation.discrete_model()  # composite.py's exact discretisation: F, Q_d, R_d
kf = KalmanFilter(dim_x=hmac.adaptation.n, dim_z=2)  # (bounds.kalman_filter_like does the same)
kf.x, kf.P = np.zeros(hmac.adaptation.n), np.diag(hmac.adaptation.prior_variance)
kf.F, kf.Q, kf.R = model["F"], model["Q"], model["R"]
kf_a, kf_P = np.zeros_like(replay_off.a_hat), np.zeros_like(replay_off.P)
kf_a[0], kf_P[0] = kf.x, kf.P
for k in range(1, len(log)):
    kf.predict()
    kf.update(replay_off.label[k], H=replay_off.phi_f[k])
    kf_a[k], kf_P[k] = kf.x, kf.P
kalman = {
    "a_max_abs_difference": float(np.max(np.abs(kf_a - replay_off.a_hat))),
    "a_max_abs": float(np.max(np.abs(replay_off.a_hat))),
    "P_max_relative_difference": float(np.max(np.abs(kf_P - replay_off.P))
                                       / np.max(np.abs(replay_off.P))),
}
print(f"filterpy vs hmac_mini over {len(log) - 1} steps: "
      f"max |a^ difference| = {kalman['a_max_abs_difference']:.1e} "
      f"(|a^| up to {kalman['a_max_abs']:.2f}), "
      f"max |P difference| / max |P| = {kalman['P_max_relative_difference']:.1e}")

# %% [markdown]
# The same numbers to rounding (filterpy writes the covariance update in the Joseph form,
# composite.py in the short form; they are equal in exact arithmetic).
#
# **Without the tracking term the loop is still stable: a cascade.** Drop $P\Phi^\top s$
# from eq. 7 and eq. 6.5 contains no $s$ at all: the estimate's error is driven only by the
# drift and the labels, and decays at the filter's rate whatever the vehicle does; eq. 6.3
# then filters the force error $-\Phi\tilde a + d$ at $K/m$. A cascade of two exponentially
# stable systems, the second driven by the first's bounded output, is exponentially stable,
# for any positive gains. The equal-weight $V$ cannot show it: without the tracking term the
# cross term $-2s^\top\Phi\tilde a$ stays in 6.8, and $\dot V < 0$ then asks for the
# small-gain condition
#
# $$ 2K\,c > \lVert\Phi P^{1/2}\rVert^2,\qquad c = \min_i Q_i/\bar P_i , \tag{6.15}$$
#
# which only reflects that the two parts of $V$ weigh the same. Weight them,
# $V_\gamma = s^\top Ms + \gamma\,\tilde a^\top P^{-1}\tilde a$. Without disturbances
# $-\dot V_\gamma = 2Ks^\top s + 2s^\top\Phi\tilde a + \gamma\,\tilde a^\top(P^{-1}QP^{-1} +
# \Phi_f^\top R^{-1}\Phi_f)\tilde a$ (the forgetting terms cancel as in 6.8). With
# $\zeta = P^{-1/2}\tilde a$, $\lvert 2s^\top\Phi\tilde a\rvert \le 2\lVert\Phi P^{1/2}\rVert
# \lVert s\rVert\lVert\zeta\rVert$ and $P^{-1}QP^{-1} \succeq cP^{-1}$ (from $Q \succeq c\bar P
# \succeq cP$), so $-\dot V_\gamma \ge 2K\lVert s\rVert^2 - 2\lVert\Phi P^{1/2}\rVert\lVert
# s\rVert\lVert\zeta\rVert + \gamma c\lVert\zeta\rVert^2$, positive definite exactly when
#
# $$ \gamma > \gamma^\ast = \frac{\lVert\Phi P^{1/2}\rVert^2}{2Kc} . \tag{6.19}$$
#
# A large enough weight exists for any positive gains (and, with $\gamma$ larger still, any
# rate below $\alpha$); 6.15 is 6.19 at $\gamma = 1$. `stability.discrete.no_tracking_form`
# writes the exact quadratic form $H$ of $-\dot V_\gamma$; we check $H \succ 0$ just above
# $\gamma^\ast$ on random $P \preceq \bar P$ and regressors, and break it just below
# $\gamma^\ast$ with the worst case: $P = \bar P$, no data, $\Phi$ along a coefficient of the
# slowest block, where 6.19 is exact.

# %%
def weight_check(controller, n_samples=200, seed=19):
    """(smallest eigenvalue of H at 1.01 gamma* over random cases, at 0.99 and 1.01 gamma* in the
    worst case, the uniform gamma* = 1 / eq. 6.15's margin at phi_max = 1)"""
    g, ad, rng = bounds.loop_gains(controller), controller.adaptation, np.random.default_rng(seed)
    p_bar = bounds.rate_from_gains(g).p_bar
    lowest = np.inf
    for _ in range(n_samples):
        q, _ = np.linalg.qr(rng.standard_normal((ad.n, ad.n)))
        P = np.sqrt(p_bar)[:, None] * (q * rng.uniform(0.01, 1.0, ad.n)) @ q.T * np.sqrt(p_bar)
        Phi, Phi_f = (ad.regressor([rng.standard_normal(d) for d in ad.block_dims])
                      for _ in range(2))
        weight = 1.01 * float(discrete.cascade_weight(P, Phi, g))
        H = discrete.no_tracking_form(P, Phi, Phi_f, g, weight)
        lowest = min(lowest, float(np.linalg.eigvalsh(H).min()))
    Phi = np.zeros((2, ad.n))
    Phi[0, int(np.argmin(g.process_noise / p_bar))] = 1.0  # a coefficient of the slowest block
    star = float(discrete.cascade_weight(np.diag(p_bar), Phi, g))
    worst = [float(np.linalg.eigvalsh(
        discrete.no_tracking_form(np.diag(p_bar), Phi, 0 * Phi, g, f * star)).min())
        for f in (0.99, 1.01)]
    return {"random_lowest": lowest, "worst_below": worst[0], "worst_above": worst[1],
            "gamma_star_phi1": 1.0 / bounds.small_gain_margin(g, 1.0)}


weights = {name: weight_check(c) for name, c in (("NF-C", nfc), ("HMAC", hmac))}
for name, w in weights.items():
    print(f"{name:5s}: min eig of H at 1.01 gamma*, 200 random cases: "
          f"{w['random_lowest']:.2e}; worst "
          f"case at 0.99 / 1.01 gamma*: {w['worst_below']:.2e} / {w['worst_above']:.2e}; "
          f"gamma* (phi_max = 1) = {w['gamma_star_phi1']:.3g}")

# %% [markdown]
# **What the tracking term buys, measured.** In the proof it buys the cancellation: with it,
# $\gamma = 1$ works whatever the gains. In the flight, we measure: the same flight with and
# without the term, the largest change it makes in the force estimate $\Phi\hat a$, and the
# equal-weight margin of 6.15 on the flight's $\bar\phi$:

# %%
replay_on = st.replay_adaptation(hmac, log)
phi_now = replay_on.phi
tracking_effect = np.linalg.norm(
    np.einsum("kij,kj->ki", phi_now, replay_on.a_hat - replay_off.a_hat), axis=1)
no_track = CompositeAdaptiveController([features["phi_m"], features["phi_r"]],
                                       [ADAPTIVE_GAINS.manageable, ADAPTIVE_GAINS.latent],
                                       name="HMAC, tracking off", tracking=False)
log_off = sim1.fly(no_track, make_trajectory("figure8"), DURATION, seed=SEEDS[0])
skip = int(2.0 / g_hmac.dt)
rmse_on = float(1000 * np.sqrt(np.mean(log.position_error()[skip:] ** 2)))
rmse_off = float(1000 * np.sqrt(np.mean(log_off.position_error()[skip:] ** 2)))
phi_max = {name: analyses[(name, "type1", SEEDS[0])][0].disturbance_bounds()["phi_max"]
           for name in ("HMAC", "NF-C")}
margins = {name: bounds.small_gain_margin(g, phi_max[name])
           for name, g in (("HMAC", g_hmac), ("NF-C", g_nfc))}
kalman.update({"tracking_effect_max_N": float(tracking_effect.max()),
               "rmse_on_mm": rmse_on, "rmse_off_mm": rmse_off,
               "small_gain_margin": margins})
print(f"largest change of Phi a^ the tracking term makes: {tracking_effect.max():.1e} N")
print(f"RMSE with the tracking term {rmse_on:.3f} mm, without {rmse_off:.3f} mm")
for name, margin in margins.items():
    print(f"equal-weight margin 2 K c / (phi_max^2 p_max) for {name}: {margin:.3g} "
          f"(so gamma* <= {1 / margin:.3g})")

# %% tags=["remove-input"]
views.say(f"""The equal-weight margin is {margins['NF-C']:.0f} for NF-C and
{margins['HMAC']:.2f} for HMAC: with $\\gamma = 1$, NF-C's plain Kalman filter is certified and
HMAC's is not, because its
slow latent block makes $c$ small; any $\\gamma$ above {1 / margins['HMAC']:.2g} certifies HMAC's
too. The flights cannot tell the difference: the term moves the force estimate by at most
{1e6 * tracking_effect.max():.2f} µN, and the RMSE changes from {rmse_on:.3f} mm to
{rmse_off:.3f} mm without it. What the tracking term buys here is a shorter proof, not a
better flight: its weight is fixed by the relative weight of the two parts of $V$, one joule
per unit of $\\tilde a^\\top P^{{-1}}\\tilde a$, and in SI units that makes it tiny. (With
$V_\\gamma$ the proof asks for the tracking term $P\\Phi^\\top s/\\gamma$; exercise 3.)""")
views.claim("the tracking term changes the RMSE by less than 1 %",
            abs(rmse_off / rmse_on - 1) < 0.01)

# %% [markdown]
# ## Appendix: the Kalman-Bucy filter, $Q_d$ and $R_d$, step by step
#
# *Why eqs. 7-8 without the tracking term are the Kalman-Bucy filter.* Take the model
# $\dot a = -\lambda a + w$, $y = \Phi_f a + v$, with $w$ and $v$ white, of intensities $Q$
# and $R$. The Kalman-Bucy filter of that model is $\dot{\hat a} = -\lambda\hat a +
# P\Phi_f^\top R^{-1}(y - \Phi_f\hat a)$ with $\dot P = -\lambda P - P\lambda^\top + Q -
# P\Phi_f^\top R^{-1}\Phi_fP$: eq. 7 without $P\Phi^\top s$, and eq. 8. $\hat a$ is then the
# conditional mean of $a$ given the labels so far and $P$ its covariance.
#
# *$Q_d$.* Over one period the model's solution is
# $a_{k+1} = e^{-\lambda\Delta t}a_k + \int_0^{\Delta t}e^{-\lambda(\Delta t - \tau)}w\,d\tau$.
# The integral has mean zero and, $w$ being white, variance
# $\int_0^{\Delta t}e^{-2\lambda(\Delta t - \tau)}Q\,d\tau = Q(1 - e^{-2\lambda\Delta
# t})/(2\lambda)$
# per parameter: that is $Q_d$ ($F = e^{-\lambda\Delta t}$), exact at any $\Delta t$, and
# $Q\Delta t$ for $\Delta t \to 0$.
#
# *$R_d$.* A label is a sample of $y$ over one period. White noise of intensity $R$ has
# infinite variance at a point; what a sampler sees is its average over the period,
# $\frac{1}{\Delta t}\int_0^{\Delta t}v\,d\tau$, of variance $R\Delta t/\Delta t^2 = R/\Delta t$.
# So $R_d = R/\Delta t$, and the book states the per-sample $R_d$ from the sensors
# (`gains.label_noise_std`) and uses $R = R_d\Delta t$ in the continuous formulas.
#
# *The floor of the discrete $P$ (eq. 6.9's discrete bound), for a first-year graduate
# student.* We want a number $p$ with $P_k \succeq pI$ at every tick.
#
# 1. The prediction adds $Q_d$: $P^- = FP_kF + Q_d \succeq Q_d$, because $FP_kF \succeq 0$.
# 2. For positive definite matrices, $A \succeq B$ implies $A^{-1} \preceq B^{-1}$ (inversion
#    reverses the order). So $(P^-)^{-1} \preceq Q_d^{-1}$.
# 3. The correction in information form: $P_{k+1}^{-1} = (P^-)^{-1} + \Phi_f^\top R_d^{-1}\Phi_f
#    \preceq Q_d^{-1} + \Phi_f^\top R_d^{-1}\Phi_f$.
# 4. Bound each term by its largest eigenvalue: $Q_d^{-1} \preceq I/q_{d,\min}$, and
#    $x^\top\Phi_f^\top R_d^{-1}\Phi_fx \le \lVert\Phi_fx\rVert^2/r_{d,\min} \le
#    \bar\phi^2\lVert x\rVert^2/r_{d,\min}$. So $P_{k+1}^{-1} \preceq (1/q_{d,\min} +
#    \bar\phi^2/r_{d,\min})I$.
# 5. Invert again (step 2 once more): $P_{k+1} \succeq (1/q_{d,\min} +
#    \bar\phi^2/r_{d,\min})^{-1}I$.
#    With $P_0$ for the first tick, $p_{\min} = \min\big(\min_iP_{0,i},\ (1/q_{d,\min} +
#    \bar\phi^2/r_{d,\min})^{-1}\big)$.
#
# The floor is set by the smallest $q_d$, the latent block's, not by the label noise: a block
# that is allowed to change little per tick is one whose $P$ the data can push low. The
# continuous-time floor of 6.9 is a different number (the continuous $P$ never jumps), and
# the flights above show the discrete $P$ below it.
#
# ## The frozen-estimate tracking loop, with python-control
#
# What python-control can certify is a linear system, and the adaptive loop is not one. Freeze
# $\hat a$ and eq. 6.3 with 6.1 is a linear system driven by the force error
# $u = d - \Phi\tilde a = f - \Phi\hat a$, one per axis:
#
# \begin{equation}
# \frac{d}{dt}\begin{pmatrix}\tilde q\\ s\end{pmatrix} =
#    \underbrace{\begin{pmatrix}-\Lambda & 1\\ 0 & -K/m\end{pmatrix}}_{A}\begin{pmatrix}\tilde q\\
#    s\end{pmatrix}
#    + \begin{pmatrix}0\\ 1/m\end{pmatrix} u . \tag{6.16}
# \end{equation}
#
# Its eigenvalues are $-\Lambda$ and $-K/m$ (a double pole at $-4.5$ with the book's gains),
# and a constant force error $u$ leaves $\tilde q = u/(K\Lambda)$. A quadratic certificate
# $V = x^\top X x$ with $V' \le -2\sigma V$ exists exactly when $A + \sigma I$ is Hurwitz:
#
# $$ (A + \sigma I)^\top X + X(A + \sigma I) = -I,\qquad X \succ 0 \iff \sigma < \min(\Lambda, K/m)
# . \tag{6.17}$$

# %%
lin = bounds.frozen_estimate_system(g_hmac.K, g_hmac.Lambda, g_hmac.mass)
poles = np.sort(control.poles(lin).real)
eigen_rate = float(-poles.max())
step = control.step_response(lin, T=np.linspace(0.0, 3.0, 301))
step_q = 0.01 * step.outputs[0, 0]  # the response of q~ to a 10 mN force error step
certificate = bounds.decay_certificate(lin.A, 0.99 * eigen_rate)
above = bounds.decay_certificate(lin.A, 1.01 * eigen_rate)


def certified(sigma):
    """Is there an X > 0 for this sigma (eq. 6.17)? (scipy warns as sigma nears the pole: X
    blows up there.)"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        X = bounds.decay_certificate(lin.A, sigma)
    return bool(np.all(np.linalg.eigvalsh(0.5 * (X + X.T)) > 0))


lo, hi = 0.0, 2.0 * eigen_rate  # bisection for the best certified rate
for _ in range(60):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if certified(mid) else (lo, mid)

# %% [markdown]
# The certificate's envelope against the free response from a 1 cm error, and the numbers:

# %%
free = control.initial_response(lin, T=np.linspace(0.0, 3.0, 301), X0=[0.01, 0.0])
x_norm = np.linalg.norm(free.states, axis=0)
eig_X = np.linalg.eigvalsh(certificate)
certificate_envelope = (math.sqrt(eig_X[-1] / eig_X[0]) * np.exp(-0.99 * eigen_rate * free.time)
                        * 0.01)
linear = {
    "poles": poles.tolist(), "eigen_rate": eigen_rate, "certified_rate": lo,
    "certificate_eigs": eig_X.tolist(),
    "above_rate_eigs": np.linalg.eigvalsh(0.5 * (above + above.T)).tolist(),
    "step_final_mm": float(1000 * step_q[-1]),
    "step_predicted_mm": float(1000 * 0.01 / (g_hmac.K * g_hmac.Lambda)),
    "certificate_envelope_holds": bool(np.all(x_norm <= certificate_envelope * (1 + 1e-9))),
}
print(f"poles {poles}; the certificate X of (6.17) at sigma = 0.99 x {eigen_rate}: "
      f"eigenvalues {eig_X.round(3)}")
print(f"at sigma = 1.01 x {eigen_rate}: eigenvalues {np.round(linear['above_rate_eigs'], 3)} "
      "(not a certificate)")
print(f"best certified rate by bisection: {lo:.6f} 1/s (eigenvalue rate {eigen_rate})")
print(f"10 mN step: q~ settles at {linear['step_final_mm']:.2f} mm "
      f"(predicted u/(K Lambda) = {linear['step_predicted_mm']:.2f} mm)")

# %% [markdown]
# This certificate is for the $2\times2$ tracking-error loop with $\hat a$ frozen, **not** for
# the adaptive $(s, \tilde a)$ loop: it says how fast the feedback forgets a tracking error
# when the estimate stands still, nothing about the estimate. It can fail, and does, just
# above the eigenvalue rate. The certificate exists right up to the eigenvalue rate and not
# beyond: the Lyapunov equation and the eigenvalues tell the same story. (With the double
# pole the certificate's
# $X$ grows without bound as $\sigma \to 4.5$, so its envelope $\sqrt{\kappa(X)}\,e^{-\sigma t}$
# loosens: the $t\,e^{-4.5t}$ of a Jordan block is slower than any $e^{-4.5t}$.)
#
# **A certificate of the adaptive loop itself**, where one exists in this form: NF-C's regressor
# is constant ($\Phi = I$) and its $P$ settles within a fraction of a second (chapter 5), so with
# $P$ held at its settled value $p$ the adaptive loop of one axis, eqs. 6.3 and 6.5 without
# disturbances, is linear in $(s, \tilde a)$:
# $A_a = \begin{pmatrix}-K/m & -1/m\\ p & -(\lambda + p/R)\end{pmatrix}$. HMAC's is not (its
# $\Phi$ changes with the state), which is why the chapter's checks of HMAC are along flights.

# %%
p_settled = float(analyses[("NF-C", "type1", SEEDS[0])][0].replay.P[-1, 0, 0])
A_adaptive = bounds.adaptive_loop_at_settled_gain(g_nfc, p_settled)
adaptive_rate = float(-np.max(np.linalg.eigvals(A_adaptive).real))
X_of = {f: bounds.decay_certificate(A_adaptive, f * adaptive_rate) for f in (0.99, 1.01)}
adaptive_certificate = {f: bool(np.all(np.linalg.eigvalsh(0.5 * (X + X.T)) > 0))
                        for f, X in X_of.items()}
linear.update({"adaptive_rate": adaptive_rate,
               "adaptive_certified_below": adaptive_certificate[0.99],
               "adaptive_certified_above": adaptive_certificate[1.01]})
print(f"NF-C's adaptive loop at the settled p = {p_settled:.2e}: eigenvalues "
      f"{np.sort(np.linalg.eigvals(A_adaptive).real).round(2)} 1/s; certified at 0.99 x "
      f"{adaptive_rate:.2f} 1/s: {adaptive_certificate[0.99]}, "
      f"at 1.01 x: {adaptive_certificate[1.01]}")

# %% tags=["remove-input"]
views.say(f"""At the settled $p$ NF-C's adaptive loop decays at {adaptive_rate:.2f} 1/s, the rate
the flights realized ({summary_of['NF-C'].realized_rate.low:.2f} 1/s, from the step maps), and
`control.lyap` certifies it up to that rate and not beyond. The certificate holds only while
$P$ stays at $p$ (after the first fraction of a second); the guarantee for every $P$ is the
theorem's $\\alpha$.""")

# %% [markdown]
# **How $K$ and $\Lambda$ move the rate.** The linear loop decays at $\min(\Lambda, K/m)$; the
# adaptive loop's guaranteed rate 6.10 is the smaller of that and the estimator's
# $\min_i Q_i/(2\bar P_i)$:

# %%
rate_table = []
for lam_gain in (2.25, 4.5, 9.0):
    for k_over_m in (2.25, 4.5, 9.0):
        system = bounds.frozen_estimate_system(k_over_m * g_hmac.mass, lam_gain, g_hmac.mass)
        linear_rate = float(-np.max(control.poles(system).real))
        adaptive = {name: min(k_over_m, bounds.rate_from_gains(g).alpha_a)  # eq. 6.10 with this K
                    for name, g in (("NF-C", g_nfc), ("HMAC", g_hmac))}
        rate_table.append({"Lambda": lam_gain, "K/m": k_over_m, "linear": linear_rate, **adaptive})
        print(f"Lambda = {lam_gain:4.2f}, K/m = {k_over_m:4.2f}: linear rate {linear_rate:4.2f} "
              f"1/s; guaranteed adaptive rate NF-C {adaptive['NF-C']:.3f}, "
              f"HMAC {adaptive['HMAC']:.4f} 1/s")

# %% [markdown]
# Faster feedback speeds up the linear part, and does nothing for the guarantee of the
# adaptive loop, which the estimator caps. (Nor can $K$ and $\Lambda$ grow freely: the linear
# model ignores the 25 rad/s attitude loop that gains.py keeps five times faster; exercise 4.)
#
# Does the linear part describe the real vehicle? Fly with the adaptation frozen at
# $\hat a = 0$ (a prior of $10^{-9}$ N) so that the force error is the whole disturbance, and
# feed the simulator's true force through 6.16 with `control.forced_response`:

# %%
frozen_gains = AdaptiveGains(manageable=BlockGains(level=1e-9, change=1e-12, time_scale=1.0))
frozen = make_controller("NF-C", gains=frozen_gains, record=True)
frozen_log = sim1.fly(frozen, make_trajectory("figure8"), DURATION, seed=SEEDS[0])
q_frozen, s_frozen = st.tracking_errors(frozen_log, frozen.Lambda)
# q~ per axis from eq. 6.16 driven by the true force
predicted = np.stack([control.forced_response(lin, T=frozen_log.t, U=frozen_log.f_true[:, i],
                                              X0=[q_frozen[0, i], s_frozen[0, i]]).outputs[0]
                      for i in range(2)], axis=1)
linear["frozen_a_hat_max"] = float(np.max(np.abs(frozen.history()["a"])))
linear["frozen_correlation"] = [float(np.corrcoef(q_frozen[:, i], predicted[:, i])[0, 1])
                                for i in range(2)]
linear["frozen_rms_mm"] = (1000 * rms(q_frozen, axis=0)).tolist()
linear["frozen_prediction_error_mm"] = (1000 * rms(q_frozen - predicted, axis=0)).tolist()
print(f"frozen estimate: max |a^| = {linear['frozen_a_hat_max']:.1e}; "
      f"tracking error RMS {np.round(linear['frozen_rms_mm'], 1)} mm")
print(f"python-control's prediction from the true force: "
      f"error RMS {np.round(linear['frozen_prediction_error_mm'], 2)} mm, "
      f"correlation {np.round(linear['frozen_correlation'], 4)}")
views.claim("the frozen flight's error is predicted to within a tenth of its size",
            all(e < 0.1 * q for e, q in zip(linear["frozen_prediction_error_mm"],
                                            linear["frozen_rms_mm"])))

# %% [markdown]
# Centimetres of error, predicted to within a couple of millimetres: what is left over is
# the inner loop's $e_u$ of step 1, which the linear model does not know about.
#
# ## Every check, and the counterexample that breaks it
#
# A check that cannot fail shows nothing. For each check of this chapter, a case built to
# break its assumption: for the a priori envelope a real flight, NF-C with four times the
# book's velocity noise, checked against bounds stated from the book's flights (its labels are
# noisier than the bound says); for the mean-square statement the filter run on data of its
# own model, once told the right $R_d$ and once a hundred times too small a one.

# %%
noisy_sensors = SensorParams(velocity_noise=4 * SensorParams().velocity_noise)
noisy_log = Simulator(Scenario("wind3", "type1"), sensors=noisy_sensors).fly(
    controllers["NF-C"], make_trajectory("figure8"), DURATION, seed=SEEDS[0])
noisy = analyse_flight(controllers["NF-C"], noisy_log)
stated = stated_assumptions([an for key, (an, _) in analyses.items() if key[0] == "NF-C"])
noisy_envelope = discrete.a_priori_envelope(noisy.gains, stated).run(
    np.linalg.norm(noisy.maps.z[0, :2]), np.linalg.norm(noisy.maps.z[0, 2:]), len(noisy.V) - 1)
plain_filter = st.clone_adaptation(hmac.adaptation, tracking=False)
nees_model = {told: float(discrete.model_matched_nees(plain_filter, 200, 100,
                                                       np.random.default_rng(20), told).mean())
              for told in (1.0, 0.01)}
counter = {
    "a_priori_noisy_holds": bool(np.all(np.sqrt(noisy.V) <= noisy_envelope)),
    "noisy_label_error_over_stated": (noisy.disturbance_bounds()["label_error_max"]
                                      / stated.label_error_max),
    "nees_model_matched": nees_model[1.0] / hmac.adaptation.n,
    "nees_R_told_100x_small": nees_model[0.01] / hmac.adaptation.n,
}

# %% tags=["remove-input"]
theorem_rows = [  # the theorem's identity and bounds along the book's flights
    ["6.13 along the flights", "algebra",
     f"exact to {max(f['identity_error'] for f in flights):.0e}",
     "map without the tracking term", f"off by {algebra['tracking_dropped']:.0e}"],
    ["E^2 >= V (6.14, measured w)", "algebra (from 6.13)", "holds" if all(
        f["envelope_holds"] for f in flights) else "fails", "as 6.13", "-"],
    ["realized rate >= alpha", "theorem",
     f"min ratio {min(f['realized_rate'] / f['alpha'] for f in flights):.2f}",
     "K < 0", f"rate {bad['K<0']['realized_rate']:+.2f} 1/s"],
    ["filter step <= rho^2 (6.18)", "theorem, discrete",
     f"max ratio {max(f['contraction_max'] / f['rho2'] for f in flights):.6f}",
     "P = 4 P_bar", f"{100 * random_check['HMAC']['beyond_fails']:.0f} % of steps above"],
    ["P_min >= discrete floor (6.9)", "theorem, discrete",
     "holds" if all(f["P_min_eig"] >= f["p_min_bound"] for f in flights) else "fails",
     "continuous floor, NF-C",
     "fails" if nfc_s.P_min_eig_min < nfc_s.p_min_continuous else "holds"],
    ["V <= a priori envelope (6.20)", "theorem, gains + stated bounds",
     "holds" if all(f["a_priori_holds"] for f in flights) else "fails",
     f"labels {counter['noisy_label_error_over_stated']:.1f} x the stated bound",
     "holds" if counter["a_priori_noisy_holds"] else "fails"],
]

# %% tags=["remove-input"]
# the loop without the tracking term, the filter's model and the linear loops
filter_and_linear_rows = [
    ["H > 0 above gamma* (6.19)", "theorem, no tracking term",
     "holds" if min(w["random_lowest"] for w in weights.values()) > 0 else "fails",
     "gamma = 0.99 gamma*",
     "fails" if max(w["worst_below"] for w in weights.values()) < 0 else "holds"],
    ["NEES = n (model holds)", "mean square", f"{counter['nees_model_matched']:.2f} n",
     "R_d told 100 x too small", f"{counter['nees_R_told_100x_small']:.0f} n"],
    ["NF-C adaptive loop, settled P", "certificate of (s, a~), P fixed",
     "holds" if linear["adaptive_certified_below"] else "fails", "1.01 x its eigen rate",
     "fails" if not linear["adaptive_certified_above"] else "holds"],
    ["X > 0 at 0.99 x eigen rate (6.17)", "frozen-estimate loop only", "holds" if min(
        linear["certificate_eigs"]) > 0 else "fails", "1.01 x eigen rate",
     "fails" if max(linear["above_rate_eigs"]) < 0 else "holds"],
]
checks_table = theorem_rows + filter_and_linear_rows
views.show_table(checks_table, ["check", "what it is", "book's flights", "counterexample", "there"])

# %% [markdown]
# ## The picture
#
# The recording shows the HMAC flights and the two bad flights in the room; for each air
# plate $\log_{10}V$ of every seed with the envelope 6.14 and the a priori envelope 6.20
# of the first seed; the two parts of $V$; the start from the wrong estimate; the realized
# rates against $\alpha$; the parts of $\bar d$; the bad flights' $V$ and position error;
# the Kalman comparison and the tracking term's effect; and the linear part (step
# response, certificate, the frozen flight against its prediction).

# %%
def log10(x):
    return np.log10(np.asarray(x, dtype=float))


GREENS = [(27, 158, 119), (102, 194, 165), (0, 109, 44), (161, 217, 155), (65, 171, 93)]
ENVELOPE, A_PRIORI, NFC = (215, 48, 39), (150, 150, 150), (117, 112, 179)


def series(rec, path, t, values, name, color=None):
    """one curve of the recording (log_series with one name and an optional colour)"""
    views.log_series(rec, path, t, values, names=[name], colors=None if color is None else [color])


def log_lyapunov(rec):
    """V of every HMAC seed per plate, with the envelopes of the first seed, and NF-C's"""
    for plate in PLATES:
        for i, seed in enumerate(SEEDS):
            an, flight_log = analyses[("HMAC", plate, seed)]
            color = GREENS[i % len(GREENS)]
            if plate == "type1":
                views.log_flight_path(rec, f"HMAC_{plate}_s{seed}", flight_log, color=color)
            series(rec, f"V/{plate}/seed{seed}", an.t, log10(an.V), f"log10 V, seed {seed}", color)
        an = analyses[("HMAC", plate, SEEDS[0])][0]
        series(rec, f"V/{plate}/envelope", an.t, log10(an.envelope**2),
               f"log10 E^2 (6.14), seed {SEEDS[0]}", ENVELOPE)
        a_priori = a_priori_bound(("HMAC", plate, SEEDS[0]))[2]
        series(rec, f"V/{plate}/a_priori", an.t, log10(a_priori**2),
               f"log10 a priori (6.20), seed {SEEDS[0]}", A_PRIORI)
        nfc_an = analyses[("NF-C", plate, SEEDS[0])][0]
        series(rec, f"V_nfc/{plate}/V", nfc_an.t, log10(nfc_an.V), f"log10 V, NF-C, {plate}", NFC)
        series(rec, f"V_nfc/{plate}/envelope", nfc_an.t, log10(nfc_an.envelope**2),
               f"log10 E^2, NF-C, {plate}", ENVELOPE)
    # s = 0 at t = 0 (the flights start on the reference at rest): log s^T M s starts at tick 1.
    series(rec, "parts/V_s", first.t[1:], log10(first.V_s[1:]), "log10 s^T M s [J]")
    series(rec, "parts/V_a", first.t, log10(first.V_a), "log10 a~^T P^-1 a~")


# %%
def log_checks(rec):
    """the start from the wrong estimate, the realized rates, the parts of d_bar"""
    for name, item in start.items():
        an, color = item["analysis"], GREENS[0] if name == "HMAC" else NFC
        series(rec, f"start/{name}/V", an.t, log10(an.V), f"log10 V, {name}", color)
        series(rec, f"start/{name}/envelope", an.t, log10(an.envelope**2), f"log10 E^2, {name}",
               ENVELOPE if name == "HMAC" else (252, 141, 89))
    for name in ("HMAC", "NF-C"):
        an = analyses[(name, "type1", SEEDS[0])][0]
        series(rec, f"rate/{name}/realized", an.t[1:], log10(an.maps.realized_rate()[1:]),
               f"log10 realized rate, {name} [1/s]")
        alpha = bounds.rate_from_gains(an.gains).alpha
        series(rec, f"rate/{name}/alpha", an.t, np.full(len(an.t), math.log10(alpha)),
               f"log10 alpha from the gains, {name}")
    t_int = first.t[:-1]
    series(rec, "closed_loop/d_bar", t_int, first.d_bar[:, 0], "d_bar x [N]")
    series(rec, "closed_loop/d", t_int, first.d[:-1, 0], "d (features miss) x")
    series(rec, "closed_loop/e_u", t_int, e_u[:, 0], "e_u (inner loop) x")
    series(rec, "closed_loop/n_u", t_int, n_u[:-1, 0], "n_u (sensor noise) x")


# %%
def log_bad_kalman_linear(rec):
    """the bad flights, the Kalman comparison and the frozen-estimate loop"""
    for label, item in bad.items():
        an, bad_log = item["analysis"], item["log"]
        key = {"K<0": "K_negative", "paper q_r": "paper_q_r"}[label]
        color = (200, 30, 30) if label == "K<0" else (240, 140, 0)
        views.log_flight_path(rec, f"bad_{key}", bad_log, color=color)
        series(rec, f"bad/{key}/V_s", an.t[1:], log10(an.V_s[1:]), f"log10 s^T M s, {label}", color)
        series(rec, f"bad/{key}/q_err", an.t[1:], log10(np.linalg.norm(an.q_err[1:], axis=1)),
               f"log10 |q~| [m], {label}", tuple(int(0.6 * c) for c in color))
    series(rec, "bad/good/V_s", good_an.t[1:], log10(good_an.V_s[1:]),
           "log10 s^T M s, book gains", GREENS[0])
    series(rec, "kalman/a_difference", log.t, np.max(np.abs(kf_a - replay_off.a_hat), axis=1),
           "max |a^ (hmac_mini) - x (filterpy)|")
    series(rec, "kalman/tracking_effect", log.t, tracking_effect, "|Phi (a^ on - a^ off)| [N]")
    series(rec, "linear/step", step.time, 1000 * step_q, "q~ after a 10 mN step [mm]")
    views.log_series(rec, "linear/free", free.time,
                     np.stack([x_norm, certificate_envelope], axis=1),
                     names=["|x(t)| from q~(0) = 1 cm", "certificate bound (6.17)"])
    views.log_series(rec, "linear/frozen", frozen_log.t,
                     1000 * np.stack([q_frozen[:, 0], predicted[:, 0]], axis=1),
                     names=["q~_x flown, a^ frozen [mm]", "q~_x predicted by (6.16) [mm]"])


# %%
with views.open_recording("06_stability", OUT) as rec:
    reference = make_trajectory("figure8").sample(np.arange(0.0, DURATION, 0.02))
    views.log_reference(rec, "figure8", reference)
    log_lyapunov(rec)
    log_checks(rec)
    log_bad_kalman_linear(rec)
    rec.blueprint(blueprints.chapter6())
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
views.figure(rec.path, view="HMAC, plate type 1: log10 V, E^2 (6.14), a priori (6.20)",
             caption="Along an HMAC flight, V stays under its envelope E^2 (6.14, from the "
                     "measured disturbances), and both stay far under the a priori envelope (6.20, "
                     "from the gains and bounds stated on other flights).",
             alt="log10 of V, of its envelope and of the a priori bound over time, in that order "
                 "upward.")
views.figure(rec.path, view="log10 realized rate vs log10 alpha from the gains [1/s]",
             caption="The realized rate, -ln|T_{k-1}...T_0| / t_k (how fast the loop of 6.13 "
                     "forgot its initial state in the worst direction), against alpha from the "
                     "gains: it is never below alpha.",
             alt="A realized-rate curve lying above the constant alpha line.")
views.figure(rec.path, view="bad gains: log10 s^T M s [J] and log10 |q~| [m]",
             caption="Break a condition and the flight fails, seen differently by V: flip K "
                     "and s^T M s grows with the tracking error; fly the paper's printed q-dot_r "
                     "and the tracking error grows while s^T M s stays small (the unstable mode "
                     "has s = 0).",
             alt="The tracking error grows in both bad-gain flights; s^T M s grows fast with K "
                 "flipped and stays small with the printed q-dot_r.")

# %% [markdown]
# ## Summary
#
# * With $\tilde a = \hat a - a$ and any split $f = \Phi a + d$, eq. 6 gives the closed loop
#   $m\dot s + Ks = -\Phi\tilde a + d$; the adaptation law gives 6.5, in which the change of
#   the true $a$ and the forgetting enter as $\dot a + \lambda a$.
# * In $\dot V$ the tracking term cancels the coupling and the symmetric eq. 8 cancels the
#   forgetting terms; what is left is 6.8. The paper's $-2\Lambda P$ has the same symmetric
#   part but does not keep $P$ symmetric.
# * Conditions $K \succ 0$, $Q, \lambda \succ 0$ per block, $R, P_0 \succ 0$ (and
#   $\Lambda \succ 0$ to reach $\tilde q$) give $\alpha = \min(K/m, \min_i Q_i/(2\bar P_i))$ and
#   the ball $\bar\beta/\alpha$: with the book's gains $\alpha$ is the slowest forgetting.
# * The discrete law the code runs has its own bound from the gains alone: in information form
#   $I - G\Phi_f = P^+(P^-)^{-1}$, and one filter step contracts $P^{-1/2}\tilde a$ by
#   $\rho^2 = 1/(1 + \min_i q_{d,i}/(f_i^2\bar P_i))$, which with the book's gains is
#   $e^{-2\lambda_{\min}\Delta t}$ (6.18). It holds on random steps and along every flight,
#   and is reached where nothing is excited.
# * The theorem needs bounds on $\Phi$, $d$, $\dot a + \lambda a$ and $\varepsilon$; spectral
#   normalisation makes $\Phi$ Lipschitz, not bounded, so for learned features it is local,
#   on the states the flights visit; for white label noise the honest statement is in mean
#   square, $\mathrm E[\tilde a^\top P^{-1}\tilde a] = n$ where the model holds.
# * Checks are labelled for what they are: 6.13 and the envelope 6.14 are algebra checks (their
#   disturbances are remainders); the realized rate, the filter's contraction, the bounds on
#   $P$, the a priori envelope 6.20 from bounds stated on other flights and the NEES test the
#   theorem; each fails on a counterexample built for it.
# * Flip $K$ and $V$ grows; fly the paper's printed $\dot q_r$ and the vehicle leaves the
#   room while $V$ stays small: the same flight, two different failures of a condition.
# * Without the tracking term the law is a Kalman filter (filterpy agrees to rounding), and
#   the loop is a cascade of two exponentially stable systems, stable for any positive gains
#   ($V_\gamma$ with $\gamma > \gamma^\ast$, 6.19). The tracking term buys the equal weight
#   in the proof; in the flights it changes the force estimate by micronewtons.
# * The frozen-estimate tracking loop decays at $\min(\Lambda, K/m)$, which `control.lyap`
#   certifies exactly up to the eigenvalue rate (a certificate of that $2\times2$ loop, not
#   of the adaptive one), and it predicts a non-adaptive flight's error to millimetres.
#
# ## Exercises
#
# **Graded** (in `exercises/`, with points, public checks you can run and hidden checks your
# instructor runs; the book's Exercises page tells how):
#
# * `lyapunov` (9 points): $V = s^\top M s + \tilde a^\top P^{-1} \tilde a$ along a logged
#   flight, the eq. 6.12 envelope and its first violation. Check your work with `python -m
#   exercises check lyapunov`.
#
# **To think about** (not graded):
#
# 1. Define the true $a$ with a 0.2 s and a 5 s window (`analyse_flight(..., window=...)`).
#    Which of the three parts of $\beta$ grows in each case? Does $V$ still stay under its
#    envelope, and why must it?
# 2. Make the latent block forget ten times faster (`BlockGains` with a larger `change`).
#    Predict $\alpha$ from 6.10 before you fly; then compare the realized rate and the RMSE.
#    What did the guarantee cost?
# 3. Redo step 4 with $V_\gamma = s^\top Ms + \gamma\,\tilde a^\top P^{-1}\tilde a$ and show that
#    the tracking term must become $P\Phi^\top s/\gamma$. Which $\gamma$ would make the term move
#    $\Phi\hat a$ by a millinewton per second in these flights? Would you want that?
# 4. Add the attitude loop to 6.16 as a second-order lag (25 rad/s, damping 0.8) on the
#    horizontal force with `control.tf` and `control.feedback`. At what $K/m = \Lambda$ does
#    the linear loop lose its damping? Compare with gains.py's cascade rule.
# 5. With the tracking term off, find the $K$ at which the equal-weight condition 6.15 fails
#    for NF-C, and fly it. Does the vehicle care? Which weight $\gamma$ of 6.19 still proves
#    it stable there?

# %% tags=["remove-cell"]
RESULTS = {
    "quick": QUICK, "seeds": list(SEEDS), "duration": DURATION,
    "closed_loop_rms_mN": closed_loop, "n_u_predicted_mN": 1000 * n_u_predicted,
    "window_table": window_table,
    "symbolic_residual": str(symbolic_residual), "matrix_check": matrix_check,
    "gain_rates": gain_rates, "flights": flights, "summaries": summaries,
    "start": {name: {k: v for k, v in item.items() if k != "analysis"}
              for name, item in start.items()},
    "bad": {label: {k: v for k, v in item.items() if k not in ("analysis", "log")}
            for label, item in bad.items()},
    "bad_same_flight_mm": same_flight_mm,
    "kalman": kalman, "linear": linear, "rate_table": rate_table, "random_check": random_check,
    "algebra": algebra, "weights": weights, "counter": counter, "checks_table": checks_table,
    "recording": str(rec.path),
}
