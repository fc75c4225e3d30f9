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
# the rate and the size of the ball; check all of it along HMAC flights; break a
# condition and watch what fails; find the Kalman filter inside the adaptation law; and
# analyse the linear part with python-control.

# %%
import math
import os
import warnings

os.environ.setdefault("MPLBACKEND", "Agg")  # python-control imports matplotlib; keep it headless

import control
import numpy as np
import sympy as sp
from filterpy.kalman import KalmanFilter

from hmac_mini.studies.stability import lyapunov as st
from hmac_mini.studies.stability import bounds
from hmac_mini.studies.stability.analysis import analyse_flight, analyse_flights
from hmac_mini import views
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

QUICK = quick_mode()
OUT = output_dir()  # recordings and cached data go here
DURATION = 6.0 if QUICK else 30.0  # seconds per flight
SEEDS = (1, 2) if QUICK else (1, 2, 3, 4, 5)
PLATES = ("type1", "type2")
vehicle = VehicleParams()
features = book_features("HMAC", QUICK, OUT)  # chapters 3-4's trained phi_m and phi_r (cached)
print(f"{'quick' if QUICK else 'full'} mode: {DURATION:.0f} s flights, seeds {SEEDS}, plates {PLATES}")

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
# $$ \tilde q = p - p_d, \qquad s = \dot{\tilde q} + \Lambda\tilde q, \qquad \tilde a = \hat a - a, \tag{6.1}$$
#
# the same $\tilde a$ as in chapter 5 and in the code. The gains are the book's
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
print(f"label noise: R_d = {g_hmac.label_variance} N^2 per sample, R = R_d dt = {g_hmac.label_intensity} N^2 s")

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
# decays at $\Lambda$. The force the estimate gets wrong, $d - \Phi\tilde a = f - \Phi\hat a$, is the only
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
# $$ a(t) = \arg\min_a \sum_{k\in W(t)} \lVert f_k - \Phi_k a\rVert^2_{R_d^{-1}} + a^\top P_0^{-1} a . $$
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
    drift = (an.a[1:] - np.exp(-an.gains.forgetting * an.gains.dt) * an.a[:-1]) / an.gains.dt  # a' + lambda a
    window_table[window] = {"d_rms_mN": float(1000 * np.sqrt(np.mean(np.sum(an.d**2, axis=1)))),
                            "drift_rms": float(np.sqrt(np.mean(np.sum(drift**2, axis=1)))),
                            "V_mean": float(an.V.mean())}
    print(f"window {window:3.1f} s: RMS |d| = {window_table[window]['d_rms_mN']:.2f} mN, "
          f"RMS |a' + lambda a| = {window_table[window]['drift_rms']:.3f} N/s, mean V = {an.V.mean():.1f}")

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
# and Li's composite adaptation). The control law and the tracking term use the current $\Phi$. Write the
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
# $$ \tfrac{d}{dt}P^{-1} = P^{-1}\lambda + \lambda P^{-1} - P^{-1}QP^{-1} + \Phi_f^\top R^{-1}\Phi_f . \tag{6.6}$$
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
# $$ \dot V = -2 s^\top K s - \tilde a^\top\left(P^{-1}QP^{-1} + \Phi_f^\top R^{-1}\Phi_f\right)\tilde a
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
# evaluate $\dot V = 2s^\top M\dot s + 2\tilde a^\top P^{-1}\dot{\tilde a} - \tilde a^\top P^{-1}\dot P P^{-1}\tilde a$
# from the laws themselves and compare with 6.8, once with the symmetric eq. 8 and once with
# the paper's printed $-2\lambda P$.

# %%
rng = np.random.default_rng(6)
filt = st.clone_adaptation(hmac.adaptation)  # HMAC's blocks and gains
n_par = filt.n
lam_mat, Q_mat = np.diag(filt.forgetting), np.diag(filt.process_noise)
R_mat = np.diag(filt.label_variance * filt.dt)
matrix_check = {"residual": 0.0, "paper_vdot_difference": 0.0, "paper_asymmetry": 0.0}
for _ in range(20):
    Phi = filt.regressor([rng.standard_normal(3), rng.standard_normal(2)])
    Phi_f = filt.regressor([rng.standard_normal(3), rng.standard_normal(2)])
    root = rng.standard_normal((n_par, n_par)) * 0.01
    P = root @ root.T + 1e-5 * np.eye(n_par)  # couples the blocks, as P does after one measurement
    s_vec, at, a_true, adot, d_vec, eps = (rng.standard_normal(k) for k in (2, n_par, n_par, n_par, 2, 2))
    Rinv, Pinv = np.linalg.inv(R_mat), np.linalg.inv(P)
    ahat = a_true + at
    y_vec = Phi_f @ a_true + eps                                                           # (6.4)
    sdot = (-g_hmac.K * s_vec - Phi @ at + d_vec) / g_hmac.mass                            # (6.3)
    ahatdot = -lam_mat @ ahat - P @ Phi_f.T @ Rinv @ (Phi_f @ ahat - y_vec) + P @ Phi.T @ s_vec   # eq. 7
    Pdot = -lam_mat @ P - P @ lam_mat.T + Q_mat - P @ Phi_f.T @ Rinv @ Phi_f @ P          # eq. 8
    Pdot_paper = -2 * lam_mat @ P + Q_mat - P @ Phi_f.T @ Rinv @ Phi_f @ P                # as printed
    atdot = ahatdot - adot

    def vdot(Pd):
        return 2 * g_hmac.mass * s_vec @ sdot + 2 * at @ Pinv @ atdot - at @ Pinv @ Pd @ Pinv @ at

    claimed = (-2 * g_hmac.K * s_vec @ s_vec - at @ (Pinv @ Q_mat @ Pinv + Phi_f.T @ Rinv @ Phi_f) @ at
               + 2 * s_vec @ d_vec - 2 * at @ Pinv @ (adot + lam_mat @ a_true) + 2 * at @ Phi_f.T @ Rinv @ eps)  # (6.8)
    scale = abs(claimed) + abs(vdot(Pdot))
    matrix_check["residual"] = max(matrix_check["residual"], abs(vdot(Pdot) - claimed) / scale)
    matrix_check["paper_vdot_difference"] = max(matrix_check["paper_vdot_difference"],
                                                abs(vdot(Pdot_paper) - claimed) / scale)
    decay = -lam_mat @ P - P @ lam_mat.T  # the forgetting part of eq. 8, the part the slip changes
    matrix_check["paper_asymmetry"] = max(matrix_check["paper_asymmetry"],
                                          np.linalg.norm(Pdot_paper - Pdot_paper.T) / np.linalg.norm(decay))
print(f"(6.8) with eq. 8 as symmetric: largest relative residual {matrix_check['residual']:.1e}")
print(f"with the printed -2 lambda P: the same V' to {matrix_check['paper_vdot_difference']:.1e}, but P' is not "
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
# $$ P(t) \preceq \bar P = \operatorname{diag}\!\Big(\max\big(P_{0,i}, \tfrac{Q_i}{2\lambda_i}\big)\Big),\qquad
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
# $$ \sqrt{V(t)} \le e^{-\alpha t}\sqrt{V(0)} + \frac{\bar\beta}{\alpha}\big(1 - e^{-\alpha t}\big),\qquad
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
    print(f"{name:5s}: alpha = min(K/m = {rate.alpha_s:.2f}, {rate.alpha_a:.4g}) = {rate.alpha:.4g} 1/s "
          f"(time constant {1 / rate.alpha:.0f} s); conditions hold: {rate.holds}")

# %% [markdown]
# Read this carefully. The guaranteed rate is set by the **slowest forgetting**, not by
# the feedback: NF-C's wind block forgets in 5.6 s, HMAC's latent block in 320 s, longer
# than a flight. That is the price of memory: a block designed to remember the whole flight
# (gains.py) is one whose error the proof can only promise to forget on that time scale.
# The excitation of a real flight makes $P$ much smaller than $\bar P$ in the directions it
# excites, and there the error decays far faster; the proof must hold in every direction,
# including the ones no flight excites.
#
# ## Step 6: the code takes steps
#
# `composite.py` does not integrate eqs. 7-8; it runs their exact discretisation once per
# control period (predict, correct, track). So the statement that matters for the code is
# the discrete one. With $z_k = (\sqrt m\, s_k,\ P_k^{-1/2}\tilde a_k)$, so that $V_k = \lVert z_k\rVert^2$,
# one tick of the closed loop is **exactly** linear in $z$:
#
# $$ z_{k+1} = T_k z_k + w_k , \tag{6.13}$$
#
# where $T_k$ holds the gains (the decay $1 - \Delta t K/m$ of $s$, the filter's
# contraction $P_{k+1}^{-1/2}(I - G\Phi_f)F P_k^{1/2}$, and off-diagonal blocks
# $\pm\frac{\Delta t}{\sqrt m}\Phi P^{1/2}$ that are each other's negative transpose up to
# $O(\Delta t^2)$: the discrete image of the cancellation in 6.8) and $w_k$ the
# disturbances ($\bar d$, the drift of $a$, the label error, the sensor noise in the
# tracking term). `stability.step_maps` writes both out. Hence
#
# $$ \sqrt{V_{k+1}} \le \lVert T_k\rVert\sqrt{V_k} + \lVert w_k\rVert, \tag{6.14}$$
#
# the discrete $\dot W \le -\alpha W + \beta$. `stability.StepMaps.block_envelope` runs it
# for the $s$-rows and the $\tilde a$-rows separately (they contract at very different
# rates), which gives a tighter, still rigorous, envelope $E_k \ge \sqrt{V_k}$. First,
# is 6.13 right? Along the flight above:

# %%
print(f"max |z_k+1 - T_k z_k - w_k| / |z_k+1| along the flight: {first.maps.identity_error():.1e}")
print(f"V from eq. 6.7 and |z|^2 agree to {np.max(np.abs(first.V - first.maps.V) / first.V):.1e}")

# %% [markdown]
# The two functions the check below rests on, as the library runs them
# (`hmac_mini/studies/stability/lyapunov.py`): eq. 6.7's two parts of $V$ at every tick, and
# the realized rate, the worst-direction rate $-\ln\lVert T_{k-1}\cdots T_0\rVert / t_k$ at
# which the loop of 6.13 forgot its initial state (the product is renormalised at every step,
# its logarithm summed, so that it never underflows).

# %%
check_sources = views.show_source(st.lyapunov_parts, st.StepMaps.realized_rate)

# %% [markdown]
# ## The check along flights
#
# Now the claim itself. HMAC flies the figure-8 in the test wind with both air plates,
# several seeds each; NF-C (the constant feature: adaptation without learning) flies the same
# seeds for contrast. Along every flight we compute $V$ from the true $a$, the envelope of
# 6.14, the a priori envelope of 6.12 (gains, plus the largest $\lVert\bar d\rVert$,
# $\lVert\dot a + \lambda a\rVert$, $\lVert\varepsilon\rVert$ and $\lVert\Phi\rVert$ the flight
# met), the realized rate $-\ln\lVert T_{k-1}\cdots T_0\rVert / t_k$ (how fast the loop
# forgot its initial state, in the worst direction), and the bounds 6.9 on $P$.
#
# The flights fly at once, in lockstep (`Simulator.fly_batch`, chapter 1): one HMAC and one
# NF-C controller, each flying all its flights with one row per flight, and
# `analyse_flights` replays each controller's flights together, every flight exactly as it
# would fly and replay alone.


# %%
def check_flight(analysis, log):
    """Every number of the numerical check for one flight (see the text above)."""
    ub = analysis.ultimate_bound()
    rate = bounds.rate_from_gains(analysis.gains)
    V, E = analysis.V, analysis.envelope
    a_priori = ub.envelope(analysis.t, V[0])
    P = analysis.replay.P
    s_norm = np.linalg.norm(analysis.s, axis=1)
    cascade = analysis.cascade_bound()
    ramp = int(round(2.0 / analysis.gains.dt))  # the trajectories ramp in over 2 s
    return {
        "crashed": log.status.crashed,
        "rmse_mm": float(1000 * np.sqrt(np.mean(np.sum(analysis.q_err[int(2 / analysis.gains.dt):] ** 2, axis=1)))),
        "identity_error": analysis.maps.identity_error(),
        "V_mean": float(V.mean()), "V_max": float(V.max()),
        "nees_per_parameter": float(analysis.V_a.mean() / analysis.a.shape[1]),
        "V_s_max": float(analysis.V_s.max()),
        "envelope_holds": bool(np.all(np.sqrt(V) <= E * (1 + 1e-12))),
        "envelope_final": float(E[-1] ** 2), "envelope_max": float(np.max(E**2)),
        "V_over_envelope_max": float(np.max(V / E**2)),
        "V_max_over_envelope_max": float(V.max() / np.max(E**2)),
        "a_priori_holds": bool(np.all(np.sqrt(V) <= a_priori * (1 + 1e-12))),
        "a_priori_ball_V": float(ub.sqrt_v_ball**2), "a_priori_beta": [ub.beta_d, ub.beta_drift, ub.beta_label],
        "a_priori_s_ball": ub.s_ball, "a_priori_a_ball": ub.a_ball,
        "realized_rate": float(analysis.maps.realized_rate()[-1]), "alpha": rate.alpha,
        "P_below_P_bar": float(np.max(np.linalg.eigvalsh(P - np.diag(rate.p_bar)))),
        "P_min_eig": float(np.min(np.linalg.eigvalsh(P))), "p_min_bound": ub.p_min,
        "p_min_continuous": bounds.p_min_bound(analysis.gains, analysis.disturbance_bounds()["phi_max"], discrete=False),
        "s_max": float(s_norm.max()), "s_cascade_max": float(cascade.max()),
        "cascade_over_s_after_ramp": float(cascade[ramp:].max() / s_norm[ramp:].max()),
        "cascade_holds": bool(np.all(s_norm <= cascade * (1 + 1e-12))),
        "q_max_mm": float(1000 * np.linalg.norm(analysis.q_err, axis=1).max()),
    }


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
flights = [{"controller": name, "plate": plate, "seed": seed, **check_flight(*analyses[name, plate, seed])}
           for name, plate, seed in batch]

print(f"{'':15s} {'RMSE':>6s} {'max V':>7s} {'max E^2':>9s} {'a priori ball':>13s} "
      f"{'realized':>9s} {'alpha':>7s}  holds")
for f in flights:
    print(f"{f['controller']:5s} {f['plate']} s{f['seed']} {f['rmse_mm']:5.1f}mm {f['V_max']:7.1f} "
          f"{f['envelope_max']:9.3g} {f['a_priori_ball_V']:13.2e} {f['realized_rate']:9.4f} {f['alpha']:7.4f}  "
          f"{f['envelope_holds'] and f['a_priori_holds'] and f['cascade_holds']}")


def summary(name):
    rows = [f for f in flights if f["controller"] == name]
    return {
        "flights": len(rows), "crashed": sum(f["crashed"] for f in rows),
        "identity_error_max": max(f["identity_error"] for f in rows),
        "envelope_holds": all(f["envelope_holds"] for f in rows),
        "a_priori_holds": all(f["a_priori_holds"] for f in rows),
        "cascade_holds": all(f["cascade_holds"] for f in rows),
        "V_max": max(f["V_max"] for f in rows),
        "V_max_over_envelope_max": [min(f["V_max_over_envelope_max"] for f in rows),
                                    max(f["V_max_over_envelope_max"] for f in rows)],
        "a_priori_ball_V_min": min(f["a_priori_ball_V"] for f in rows),
        "realized_rate_min": min(f["realized_rate"] for f in rows),
        "alpha": rows[0]["alpha"],
        "nees_per_parameter": [min(f["nees_per_parameter"] for f in rows), max(f["nees_per_parameter"] for f in rows)],
        "P_below_P_bar_max": max(f["P_below_P_bar"] for f in rows),
        "P_min_eig_min": min(f["P_min_eig"] for f in rows), "p_min_bound": max(f["p_min_bound"] for f in rows),
        "p_min_continuous": max(f["p_min_continuous"] for f in rows),
        "s_max": max(f["s_max"] for f in rows), "s_cascade_max": max(f["s_cascade_max"] for f in rows),
        "cascade_over_s_after_ramp": [min(f["cascade_over_s_after_ramp"] for f in rows),
                                      max(f["cascade_over_s_after_ramp"] for f in rows)],
        "q_max_mm": max(f["q_max_mm"] for f in rows),
    }


summaries = {name: summary(name) for name in ("HMAC", "NF-C")}
for name, sm in summaries.items():
    print(f"\n{name}: eq. 6.13 holds to {sm['identity_error_max']:.0e}; "
          f"V <= E^2 on every tick: {sm['envelope_holds']}; V under the a priori envelope: {sm['a_priori_holds']}")
    print(f"  max V / max E^2 = {sm['V_max_over_envelope_max'][0]:.2g} .. {sm['V_max_over_envelope_max'][1]:.2g}; "
          f"a priori ball {sm['a_priori_ball_V_min']:.1e} against max V {sm['V_max']:.0f}")
    print(f"  realized rate >= {sm['realized_rate_min']:.4f} 1/s against alpha = {sm['alpha']:.4f} 1/s from the gains")
    print(f"  P <= P_bar to {sm['P_below_P_bar_max']:.0e}; smallest eigenvalue of P {sm['P_min_eig_min']:.1e}; "
          f"discrete p_min {sm['p_min_bound']:.1e}, continuous p_min {sm['p_min_continuous']:.1e}")
    print(f"  mean a~^T P^-1 a~ per parameter: {np.round(sm['nees_per_parameter'], 2)}")
    print(f"  max |s| = {sm['s_max']:.3f} m/s under the cascade bound {sm['s_cascade_max']:.3f} m/s "
          f"(after the 2 s ramp: bound / measured peak = {np.round(sm['cascade_over_s_after_ramp'], 2)}); "
          f"max |q~| = {sm['q_max_mm']:.1f} mm")

# %% [markdown]
# What the numbers say, from the most to the least useful:
#
# * **Eq. 6.13 holds to rounding on every flight**, and with it the envelope 6.14: $V$
#   never leaves it. The derivation is right for the code as it runs, discretisation
#   included.
# * **The realized rate is never slower than the rate from the gains.** For NF-C the loop
#   forgets its initial state at about $K/m$ (the feedback is the slowest part: the
#   constant feature is excited all the time, so the estimate is fast); for HMAC it is
#   faster than $\lambda_r$, by a factor of about 1.6 in the book's full-mode run (the
#   table prints it), set by the directions the flights hardly excite.
# * **The envelope is tight for NF-C and very loose for HMAC.** NF-C's largest $V$ is
#   within about ten per cent of its envelope's largest value. HMAC's envelope is four to five
#   orders of magnitude above $V$: the noise of every label enters the $\tilde a$-rows, and a
#   norm bound can only let it decay as fast as the slowest direction of $\tilde a$ (mostly
#   a direction of the latent block, which forgets at $\lambda_r$ and which the flights excite
#   weakly). A bound is a promise about the worst direction, not a prediction of the
#   typical one.
# * **$P$ stays inside $\bar P$**, to rounding, and above the discrete $p_{\min}$. The
#   continuous-time $p_{\min}$ of 6.9 does *not* hold for NF-C's $P$: the discrete filter's
#   $P$ drops at every correction, below where the continuous $P$ would settle (for NF-C,
#   $\sqrt{QR}$). That is a true difference between eqs. 7-8 and their discretisation, and
#   the reason 6.11 is evaluated here with the discrete bound.
# * **The a priori ball of 6.12 is astronomically conservative**, $10^{8}$ to $10^{14}$
#   against $V$ of at most a few hundred: it treats every label error as if it were aligned
#   with the worst direction forever, and $R$ is small (the filter trusts each label). It is
#   a guarantee, not an estimate.
# * **What $V$ actually is:** $\tilde a^\top P^{-1}\tilde a$ is the Kalman filter's
#   normalised estimation error squared; if the filter's model (random-walk $a$, white label
#   noise of variance $R_d$) were exact, its mean would be 1 per parameter. It comes out of
#   order one, between about 1 and 4 (the run prints the range for each controller; in the
#   book's full-mode run HMAC's is the higher one): the filter is somewhat overconfident,
#   because the labels' noise is low-passed (not white) and the true $a$ is not a random
#   walk.
# * **The bound on $s$ that is worth having** comes from eq. 6.3 alone: $s$ is a
#   first-order filter of the force error, so $\lVert s\rVert \le \sup\lVert\bar d - \Phi\tilde a\rVert / K$
#   and $\lVert\tilde q\rVert \le \sup\lVert s\rVert/\Lambda$. Note that
#   $d - \Phi\tilde a = f - \Phi\hat a$ does not depend on how we chose the true $a$.
#   `FlightAnalysis.cascade_bound` runs it along the flight: at the start-up peak it is
#   within a few per cent of $\lVert s\rVert$, after the ramp within a factor of 1.3 to 2 of
#   the largest $\lVert s\rVert$. The $V$-based bound on $s$ is useless here, for a reason of
#   units: $s^\top Ms$ is in joules (about $10^{-5}$ after the ramp),
#   $\tilde a^\top P^{-1}\tilde a$ a pure number (of the order of the number of parameters, ten
#   for HMAC; its mean is 19 to 38 over HMAC's flights in the book's full-mode run), so $V$ is
#   nearly all estimation error and $\sqrt{V/m}$ says nothing useful about $s$.
#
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
normal = {name: analyses[(name, "type1", SEEDS[0])][0] for name in controllers}  # started at (0, P0)
start_at = {name: (-an.replay.a_hat[-1], an.replay.P[-1]) for name, an in normal.items()}
start_flights = {name: Flight(StartedAt(controllers[name], *start_at[name]), make_trajectory("figure8"),
                              DURATION, SEEDS[0], keep_log=True) for name in controllers}
results = sim1.fly_batch(start_flights.values())
start_logs = {name: result.log for name, result in zip(start_flights, results)}
start = {}
for name, start_log in start_logs.items():
    base, (a0, P0) = normal[name], start_at[name]
    an = analyse_flight(controllers[name], start_log, a0=a0, P0=P0)
    k_half = int(round(0.5 / an.gains.dt))

    def excess(t0, t1):
        """median V over [t0, t1) s of this flight / the same of the flight that started at (0, P0)"""
        k0, k1 = int(round(t0 / an.gains.dt)), int(round(t1 / an.gains.dt))
        return float(np.median(an.V[k0:k1]) / np.median(base.V[k0:k1]))

    start[name] = {"analysis": an, "V0": float(an.V[0]), "V_half_s": float(an.V[k_half]),
                   "V0_over_normal_median": float(an.V[0] / np.median(base.V)),
                   "excess_1_2s": excess(1.0, 2.0), "excess_last_s": excess(DURATION - 1.0, DURATION),
                   "envelope_holds": bool(np.all(np.sqrt(an.V) <= an.envelope * (1 + 1e-12))),
                   "envelope_half_s": float(an.envelope[k_half] ** 2),
                   "crashed": start_log.status.crashed,
                   "q_max_mm": float(1000 * np.linalg.norm(an.q_err, axis=1).max())}
    print(f"{name:5s}: V(0) = {an.V[0]:5.0f} ({start[name]['V0_over_normal_median']:.0f} x the normal flight's "
          f"median), V(0.5 s) = {an.V[k_half]:5.1f}; median V over 1-2 s: {start[name]['excess_1_2s']:.1f} x "
          f"the normal flight's, over the last second: {start[name]['excess_last_s']:.1f} x")
    print(f"       envelope E^2(0.5 s) = {start[name]['envelope_half_s']:.3g}, V under it throughout: "
          f"{start[name]['envelope_holds']}; max |q~| {start[name]['q_max_mm']:.0f} mm")

# %% [markdown]
# $V$ starts tens (HMAC) to hundreds (NF-C) of times above the normal flight's level, and
# within half a second it has dropped by more than an order of magnitude in the book's
# full-mode run (HMAC's about 15-fold, NF-C's by a factor of hundreds): the labels correct
# the part of the error that the flight excites, fast, and the confident $P$ lets them.
# How much of HMAC's wrong estimate lies in the excited directions depends on the
# features: with quick mode's models, trained in seconds, its $V$ falls only a few-fold in
# that half second.
# After that the two controllers differ. NF-C (two parameters, both excited all the time)
# is back at the normal flight's level. HMAC keeps an excess that has not faded by the end
# of the flight (in the book's full-mode run its median $V$ is 2.6 times the normal
# flight's from 1 to 2 s, and still 2.6 times over the last second of the 30 s flight):
# the part of the wrong estimate that lies in the directions the flight hardly excites is
# forgotten at the slow rate, with a time constant of 320 s. **Here the slow rate of the
# theorem is not only a bound: one can watch it.** The vehicle hardly notices (its largest
# position error is no larger than the start-up transient of the flights that begin at
# zero), because those directions are exactly the ones that change the force little along
# the flight.
#
# The envelopes say the same, more pessimistically: NF-C's comes down with $V$ and sits just
# above it; HMAC's does not come down at all, it *rises*, because it accumulates the label
# noise at the latent block's forgetting rate.
#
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
for label, bad_log in bad_logs.items():
    an = analyse_flight(bad_controllers[label], bad_log)
    rate = bounds.rate_from_gains(an.gains)
    q_norm = np.linalg.norm(an.q_err, axis=1)
    k10 = int(np.argmax(q_norm > 0.1))  # the first tick with |q~| > 10 cm
    bad[label] = {"analysis": an, "log": bad_log, "conditions": {k: bool(v) for k, v in rate.conditions.items()},
                  "alpha": rate.alpha, "crashed": bad_log.status.crashed, "crash_time": bad_log.status.time,
                  "realized_rate": float(an.maps.realized_rate()[-1]),
                  "t_10cm": float(an.t[k10]),
                  "V_s_at_10cm_over_good_max": float(an.V_s[k10] / good_an.V_s.max()),
                  "envelope_holds": bool(np.all(np.sqrt(an.V) <= an.envelope * (1 + 1e-12)))}
    failed = [k for k, v in rate.conditions.items() if not v]
    print(f"{label:9s}: {bad_log.status}; failed condition(s): {failed}; alpha = {rate.alpha:.4g} 1/s; "
          f"realized rate {bad[label]['realized_rate']:+.2f} 1/s")
    print(f"           when |q~| passes 10 cm (t = {an.t[k10]:.2f} s), s^T M s is "
          f"{bad[label]['V_s_at_10cm_over_good_max']:.1f} x its largest value in the flight with the book's gains")
n_same = min(len(bad["K<0"]["log"]), len(bad["paper q_r"]["log"]))
same_flight_mm = float(1000 * np.max(np.abs(bad["K<0"]["log"].p[:n_same] - bad["paper q_r"]["log"].p[:n_same])))
print(f"the two bad flights differ by at most {same_flight_mm:.3f} mm in position")

# %% [markdown]
# Both crash within two seconds, and they are **the same flight** (to a fraction of a
# millimetre): with $K = m\Lambda$, eq. 6 is the PD law $k_d = K + m\Lambda$,
# $k_p = K\Lambda$ on $\tilde q$, and flipping either $K$ or $\Lambda$ gives $k_d = 0$ and a
# negative stiffness. The stories $V$ tells differ completely:
#
# * with $K < 0$, $s^\top Ms$ grows like $e^{2|K|t/m}$, as 6.8 says, and the realized rate is
#   negative (about $-|K|/m$): when $\lVert\tilde q\rVert$ passes 10 cm, $s^\top Ms$ is about a
#   hundred times its largest value in the flight with the book's gains. **$V$ sees the
#   failure**, in its $s$-part (in the sum the $\tilde a$-part, a pure number of tens to a
#   hundred, dominates to the end: another face of the units remark above);
# * with the printed $\dot q_r$, $s = \dot{\tilde q} - \Lambda\tilde q$, and the unstable mode
#   $\tilde q \propto e^{\Lambda t}$ has $s = 0$: when $\lVert\tilde q\rVert$ passes 10 cm,
#   $s^\top Ms$ is still *below* its largest value in the good flight. **$V$ is blind to it**:
#   the condition that failed, $\Lambda \succ 0$, is the one the argument about $V$ never
#   uses. A Lyapunov function only guarantees what it measures.
#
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
replay_off = st.replay_adaptation(hmac, log, tracking=False)  # eqs. 7-8 without P Phi^T s, on the flight's data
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
    "P_max_relative_difference": float(np.max(np.abs(kf_P - replay_off.P)) / np.max(np.abs(replay_off.P))),
}
print(f"filterpy vs hmac_mini over {len(log) - 1} steps: max |a^ difference| = {kalman['a_max_abs_difference']:.1e} "
      f"(|a^| up to {kalman['a_max_abs']:.2f}), "
      f"max |P difference| / max |P| = {kalman['P_max_relative_difference']:.1e}")

# %% [markdown]
# The same numbers to rounding (filterpy writes the covariance update in the Joseph form,
# composite.py in the short form; they are equal in exact arithmetic).
#
# **What the tracking term adds.** In the proof, everything: without it the cross term
# $-2s^\top\Phi\tilde a$ stays in 6.8, and $\dot V < 0$ then needs a small-gain condition,
# which in the coordinates of $V$ reads
#
# $$ 2K\,c > \lVert\Phi P^{1/2}\rVert^2,\qquad c = \min_i Q_i/\bar P_i . \tag{6.15}$$
#
# With the tracking term the cross term cancels whatever the gains: no condition at all.
# In the flight, almost nothing: the term's weight is fixed by the relative weight of the two
# parts of $V$, one joule per unit of $\tilde a^\top P^{-1}\tilde a$, and in SI units that makes
# it tiny. Both facts, measured:

# %%
replay_on = st.replay_adaptation(hmac, log)
phi_now = replay_on.phi
tracking_effect = np.linalg.norm(np.einsum("kij,kj->ki", phi_now, replay_on.a_hat - replay_off.a_hat), axis=1)
no_track = CompositeAdaptiveController([features["phi_m"], features["phi_r"]],
                                       [ADAPTIVE_GAINS.manageable, ADAPTIVE_GAINS.latent],
                                       name="HMAC, tracking off", tracking=False)
log_off = sim1.fly(no_track, make_trajectory("figure8"), DURATION, seed=SEEDS[0])
skip = int(2.0 / g_hmac.dt)
rmse_on = float(1000 * np.sqrt(np.mean(log.position_error()[skip:] ** 2)))
rmse_off = float(1000 * np.sqrt(np.mean(log_off.position_error()[skip:] ** 2)))
phi_max = {name: analyses[(name, "type1", SEEDS[0])][0].disturbance_bounds()["phi_max"] for name in ("HMAC", "NF-C")}
margins = {name: bounds.small_gain_margin(g, phi_max[name]) for name, g in (("HMAC", g_hmac), ("NF-C", g_nfc))}
kalman.update({"tracking_effect_max_N": float(tracking_effect.max()), "rmse_on_mm": rmse_on, "rmse_off_mm": rmse_off,
               "small_gain_margin": margins})
print(f"largest change of Phi a^ the tracking term makes over the flight: {tracking_effect.max():.1e} N")
print(f"RMSE with the tracking term {rmse_on:.3f} mm, without {rmse_off:.3f} mm")
for name, margin in margins.items():
    print(f"small-gain margin 2 K c / (phi_max^2 p_max) for {name}: {margin:.2f} "
          f"({'the Kalman filter alone is certified' if margin > 1 else 'not certified without the tracking term'})")

# %% [markdown]
# So NF-C would be provably stable with a plain Kalman filter (by a factor of about fifty),
# while HMAC's slow latent block makes $c$ so small that the a priori argument needs the
# tracking term. The flights cannot tell the difference: the term moves the force estimate
# by a fraction of a micronewton. (A designer who wants it to matter can weight $V$
# differently, $V_\gamma = s^\top Ms + \gamma\,\tilde a^\top P^{-1}\tilde a$; the proof then
# asks for the tracking term $P\Phi^\top s/\gamma$. Exercise 3.)
#
# ## The linear part, with python-control
#
# Freeze $\hat a$ and eq. 6.3 with 6.1 is a linear system driven by the force error
# $u = d - \Phi\tilde a = f - \Phi\hat a$, one per axis:
#
# \begin{equation}
# \frac{d}{dt}\begin{pmatrix}\tilde q\\ s\end{pmatrix} =
#    \underbrace{\begin{pmatrix}-\Lambda & 1\\ 0 & -K/m\end{pmatrix}}_{A}\begin{pmatrix}\tilde q\\ s\end{pmatrix}
#    + \begin{pmatrix}0\\ 1/m\end{pmatrix} u . \tag{6.16}
# \end{equation}
#
# Its eigenvalues are $-\Lambda$ and $-K/m$ (a double pole at $-4.5$ with the book's gains),
# and a constant force error $u$ leaves $\tilde q = u/(K\Lambda)$. A quadratic certificate
# $V = x^\top X x$ with $V' \le -2\sigma V$ exists exactly when $A + \sigma I$ is Hurwitz:
#
# $$ (A + \sigma I)^\top X + X(A + \sigma I) = -I,\qquad X \succ 0 \iff \sigma < \min(\Lambda, K/m) . \tag{6.17}$$

# %%
lin = bounds.tracking_error_system(g_hmac.K, g_hmac.Lambda, g_hmac.mass)
poles = np.sort(control.poles(lin).real)
eigen_rate = float(-poles.max())
step = control.step_response(lin, T=np.linspace(0.0, 3.0, 301))
step_q = 0.01 * step.outputs[0, 0]  # the response of q~ to a 10 mN force error step
certificate = bounds.quadratic_certificate(lin.A, 0.99 * eigen_rate)
above = bounds.quadratic_certificate(lin.A, 1.01 * eigen_rate)


def certified(sigma):
    """Is there an X > 0 for this sigma (eq. 6.17)? (scipy warns as sigma nears the pole: X blows up there.)"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        X = bounds.quadratic_certificate(lin.A, sigma)
    return bool(np.all(np.linalg.eigvalsh(0.5 * (X + X.T)) > 0))


lo, hi = 0.0, 2.0 * eigen_rate  # bisection for the best certified rate
for _ in range(60):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if certified(mid) else (lo, mid)
free = control.initial_response(lin, T=np.linspace(0.0, 3.0, 301), X0=[0.01, 0.0])
x_norm = np.linalg.norm(free.states, axis=0)
eig_X = np.linalg.eigvalsh(certificate)
certificate_envelope = math.sqrt(eig_X[-1] / eig_X[0]) * np.exp(-0.99 * eigen_rate * free.time) * 0.01
linear = {
    "poles": poles.tolist(), "eigen_rate": eigen_rate, "certified_rate": lo,
    "certificate_eigs": eig_X.tolist(), "above_rate_eigs": np.linalg.eigvalsh(0.5 * (above + above.T)).tolist(),
    "step_final_mm": float(1000 * step_q[-1]), "step_predicted_mm": float(1000 * 0.01 / (g_hmac.K * g_hmac.Lambda)),
    "certificate_envelope_holds": bool(np.all(x_norm <= certificate_envelope * (1 + 1e-9))),
}
print(f"poles {poles}; the certificate X of (6.17) at sigma = 0.99 x {eigen_rate}: eigenvalues {eig_X.round(3)}")
print(f"at sigma = 1.01 x {eigen_rate}: eigenvalues {np.round(linear['above_rate_eigs'], 3)} (not a certificate)")
print(f"best certified rate by bisection: {lo:.6f} 1/s (eigenvalue rate {eigen_rate})")
print(f"10 mN step: q~ settles at {linear['step_final_mm']:.2f} mm "
      f"(predicted u/(K Lambda) = {linear['step_predicted_mm']:.2f} mm)")

# %% [markdown]
# The certificate exists right up to the eigenvalue rate and not beyond: the Lyapunov
# equation and the eigenvalues tell the same story. (With the double pole the certificate's
# $X$ grows without bound as $\sigma \to 4.5$, so its envelope $\sqrt{\kappa(X)}\,e^{-\sigma t}$
# loosens: the $t\,e^{-4.5t}$ of a Jordan block is slower than any $e^{-4.5t}$.)
#
# **How $K$ and $\Lambda$ move the rate.** The linear loop decays at $\min(\Lambda, K/m)$; the
# adaptive loop's guaranteed rate 6.10 is the smaller of that and the estimator's
# $\min_i Q_i/(2\bar P_i)$:

# %%
rate_table = []
for lam_gain in (2.25, 4.5, 9.0):
    for k_over_m in (2.25, 4.5, 9.0):
        system = bounds.tracking_error_system(k_over_m * g_hmac.mass, lam_gain, g_hmac.mass)
        linear_rate = float(-np.max(control.poles(system).real))
        adaptive = {name: min(k_over_m, bounds.rate_from_gains(g).alpha_a)  # eq. 6.10 with this K
                    for name, g in (("NF-C", g_nfc), ("HMAC", g_hmac))}
        rate_table.append({"Lambda": lam_gain, "K/m": k_over_m, "linear": linear_rate, **adaptive})
        print(f"Lambda = {lam_gain:4.2f}, K/m = {k_over_m:4.2f}: linear rate {linear_rate:4.2f} 1/s; "
              f"guaranteed adaptive rate NF-C {adaptive['NF-C']:.3f}, HMAC {adaptive['HMAC']:.4f} 1/s")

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
predicted = np.stack([control.forced_response(lin, T=frozen_log.t, U=frozen_log.f_true[:, i],
                                              X0=[q_frozen[0, i], s_frozen[0, i]]).outputs[0]
                      for i in range(2)], axis=1)  # q~ per axis from eq. 6.16 driven by the true force
linear["frozen_a_hat_max"] = float(np.max(np.abs(frozen.history()["a"])))
linear["frozen_correlation"] = [float(np.corrcoef(q_frozen[:, i], predicted[:, i])[0, 1]) for i in range(2)]
linear["frozen_rms_mm"] = (1000 * rms(q_frozen, axis=0)).tolist()
linear["frozen_prediction_error_mm"] = (1000 * rms(q_frozen - predicted, axis=0)).tolist()
print(f"frozen estimate: max |a^| = {linear['frozen_a_hat_max']:.1e}; "
      f"tracking error RMS {np.round(linear['frozen_rms_mm'], 1)} mm")
print(f"python-control's prediction from the true force: "
      f"error RMS {np.round(linear['frozen_prediction_error_mm'], 2)} mm, "
      f"correlation {np.round(linear['frozen_correlation'], 4)}")

# %% [markdown]
# Centimetres of error, predicted to within a couple of millimetres: what is left over is
# the inner loop's $e_u$ of step 1, which the linear model does not know about.
#
# ## The picture
#
# The recording shows the HMAC flights and the two bad flights in the room; for each air
# plate $\log_{10}V$ of every seed with the envelope 6.14 and the a priori envelope 6.12
# of the first seed; the two parts of $V$; the start from the wrong estimate; the realized
# rates against $\alpha$; the parts of $\bar d$; the bad flights' $V$ and position error;
# the Kalman comparison and the tracking term's effect; and the linear part (step
# response, certificate, the frozen flight against its prediction).

# %%
def log10(x):
    return np.log10(np.asarray(x, dtype=float))


GREENS = [(27, 158, 119), (102, 194, 165), (0, 109, 44), (161, 217, 155), (65, 171, 93)]
ENVELOPE, A_PRIORI, NFC = (215, 48, 39), (150, 150, 150), (117, 112, 179)

with views.open_recording("06_stability", OUT) as rec:
    views.log_reference(rec, "figure8", make_trajectory("figure8").sample(np.arange(0.0, DURATION, 0.02)))
    for plate in PLATES:
        for i, seed in enumerate(SEEDS):
            an, flight_log = analyses[("HMAC", plate, seed)]
            if plate == "type1":
                views.log_flight_path(rec, f"HMAC_{plate}_s{seed}", flight_log, color=GREENS[i % len(GREENS)])
            views.log_series(rec, f"V/{plate}/seed{seed}", an.t, log10(an.V), names=[f"log10 V, seed {seed}"],
                             colors=[GREENS[i % len(GREENS)]])
        an = analyses[("HMAC", plate, SEEDS[0])][0]
        views.log_series(rec, f"V/{plate}/envelope", an.t, log10(an.envelope**2),
                         names=[f"log10 E^2 (6.14), seed {SEEDS[0]}"], colors=[ENVELOPE])
        views.log_series(rec, f"V/{plate}/a_priori", an.t, log10(an.ultimate_bound().envelope(an.t, an.V[0]) ** 2),
                         names=[f"log10 a priori (6.12), seed {SEEDS[0]}"], colors=[A_PRIORI])
        nfc_an = analyses[("NF-C", plate, SEEDS[0])][0]
        views.log_series(rec, f"V_nfc/{plate}/V", nfc_an.t, log10(nfc_an.V), names=[f"log10 V, NF-C, {plate}"],
                         colors=[NFC])
        views.log_series(rec, f"V_nfc/{plate}/envelope", nfc_an.t, log10(nfc_an.envelope**2),
                         names=[f"log10 E^2, NF-C, {plate}"], colors=[ENVELOPE])
    # s = 0 at t = 0 (the flights start on the reference at rest): the log of s^T M s starts at tick 1.
    views.log_series(rec, "parts/V_s", first.t[1:], log10(first.V_s[1:]), names=["log10 s^T M s [J]"])
    views.log_series(rec, "parts/V_a", first.t, log10(first.V_a), names=["log10 a~^T P^-1 a~"])
    for name, item in start.items():
        an = item["analysis"]
        color = GREENS[0] if name == "HMAC" else NFC
        views.log_series(rec, f"start/{name}/V", an.t, log10(an.V), names=[f"log10 V, {name}"], colors=[color])
        views.log_series(rec, f"start/{name}/envelope", an.t, log10(an.envelope**2), names=[f"log10 E^2, {name}"],
                         colors=[ENVELOPE if name == "HMAC" else (252, 141, 89)])
    for name in ("HMAC", "NF-C"):
        an = analyses[(name, "type1", SEEDS[0])][0]
        views.log_series(rec, f"rate/{name}/realized", an.t[1:], log10(an.maps.realized_rate()[1:]),
                         names=[f"log10 realized rate, {name} [1/s]"])
        alpha = bounds.rate_from_gains(an.gains).alpha
        views.log_series(rec, f"rate/{name}/alpha", an.t, np.full(len(an.t), math.log10(alpha)),
                         names=[f"log10 alpha from the gains, {name}"])
    t_int = first.t[:-1]
    views.log_series(rec, "closed_loop/d_bar", t_int, first.d_bar[:, 0], names=["d_bar x [N]"])
    views.log_series(rec, "closed_loop/d", t_int, first.d[:-1, 0], names=["d (features miss) x"])
    views.log_series(rec, "closed_loop/e_u", t_int, e_u[:, 0], names=["e_u (inner loop) x"])
    views.log_series(rec, "closed_loop/n_u", t_int, n_u[:-1, 0], names=["n_u (sensor noise) x"])
    for label, item in bad.items():
        an, bad_log = item["analysis"], item["log"]
        key = {"K<0": "K_negative", "paper q_r": "paper_q_r"}[label]
        color = (200, 30, 30) if label == "K<0" else (240, 140, 0)
        views.log_flight_path(rec, f"bad_{key}", bad_log, color=color)
        views.log_series(rec, f"bad/{key}/V_s", an.t[1:], log10(an.V_s[1:]), names=[f"log10 s^T M s, {label}"],
                         colors=[color])
        views.log_series(rec, f"bad/{key}/q_err", an.t[1:], log10(np.linalg.norm(an.q_err[1:], axis=1)),
                         names=[f"log10 |q~| [m], {label}"], colors=[tuple(int(0.6 * c) for c in color)])
    views.log_series(rec, "bad/good/V_s", good_an.t[1:], log10(good_an.V_s[1:]), names=["log10 s^T M s, book gains"],
                     colors=[GREENS[0]])
    views.log_series(rec, "kalman/a_difference", log.t, np.max(np.abs(kf_a - replay_off.a_hat), axis=1),
                     names=["max |a^ (hmac_mini) - x (filterpy)|"])
    views.log_series(rec, "kalman/tracking_effect", log.t, tracking_effect, names=["|Phi (a^ on - a^ off)| [N]"])
    views.log_series(rec, "linear/step", step.time, 1000 * step_q, names=["q~ after a 10 mN step [mm]"])
    views.log_series(rec, "linear/free", free.time, np.stack([x_norm, certificate_envelope], axis=1),
                     names=["|x(t)| from q~(0) = 1 cm", "certificate bound (6.17)"])
    views.log_series(rec, "linear/frozen", frozen_log.t, 1000 * np.stack([q_frozen[:, 0], predicted[:, 0]], axis=1),
                     names=["q~_x flown, a^ frozen [mm]", "q~_x predicted by (6.16) [mm]"])
    rec.blueprint(blueprints.chapter6())
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
views.figure(rec.path, view="HMAC, plate type 1: log10 V, E^2 (6.14), a priori (6.12)",
             caption="Along an HMAC flight, V stays under its envelope E^2 (6.14), and both stay "
                     "far under the a priori bound (6.12): the bound is a guarantee, not an estimate.",
             alt="log10 of V, of its envelope and of the a priori bound over time, in that order upward.")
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
#   the ball $\bar\beta/\alpha$: with the book's gains $\alpha$ is the slowest forgetting, 0.18
#   1/s for NF-C and 0.003 1/s for HMAC.
# * The discrete closed loop is exactly $z_{k+1} = T_k z_k + w_k$; along every flight $V$
#   stays under its envelope, the realized rate is never below $\alpha$, NF-C's envelope is
#   tight and HMAC's is loose by orders of magnitude (the slow direction), and the a priori
#   ball is a guarantee, not an estimate. What bounds the tracking error usefully is the
#   cascade $\lVert s\rVert \le \sup\lVert\bar d - \Phi\tilde a\rVert/K$.
# * Flip $K$ and $V$ grows; fly the paper's printed $\dot q_r$ and the vehicle leaves the
#   room while $V$ stays small: the same flight, two different failures of a condition.
# * Without the tracking term the law is a Kalman filter (filterpy agrees to rounding); the
#   tracking term is what makes the proof free of a small-gain condition, and in SI units
#   it hardly changes the flight.
# * The linear part decays at $\min(\Lambda, K/m)$, which `control.lyap` certifies exactly up
#   to the eigenvalue rate, and it predicts a non-adaptive flight's error to millimetres.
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
# 5. With the tracking term off, find the $K$ at which the small-gain condition 6.15 fails
#    for NF-C, and fly it. Does the vehicle care? What does that say about 6.15?

# %% tags=["remove-cell"]
RESULTS = {
    "quick": QUICK, "seeds": list(SEEDS), "duration": DURATION,
    "closed_loop_rms_mN": closed_loop, "n_u_predicted_mN": 1000 * n_u_predicted,
    "window_table": window_table,
    "symbolic_residual": str(symbolic_residual), "matrix_check": matrix_check,
    "gain_rates": gain_rates, "flights": flights, "summaries": summaries,
    "start": {name: {k: v for k, v in item.items() if k != "analysis"} for name, item in start.items()},
    "bad": {label: {k: v for k, v in item.items() if k not in ("analysis", "log")} for label, item in bad.items()},
    "bad_same_flight_mm": same_flight_mm,
    "kalman": kalman, "linear": linear, "rate_table": rate_table,
    "recording": str(rec.path),
}
