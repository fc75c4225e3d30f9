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
# # 4. Learning the latent part: SSML and hierarchical learning
#
# DAIML's $\phi_m$ is built for disturbances that come with a label: a wind condition the
# experimenter sets, one coefficient matrix per condition. Chapter 2 showed that the book's
# residual has a second part nobody labels (battery sag, the air plate, a background draft),
# which on the vertical axis is most of the force, differs from flight to flight and drifts
# within a flight. HMAC gives it its own representation: $\phi_r$, learned by Smoothed
# Streaming Meta-Learning (SSML, the paper's Alg. 1), with coefficients $a_r$ that are
# assumed constant only over a short window. The two networks are trained in turn
# (hierarchical iterative learning, Fig. 3).
#
# **You will:** look at what DAIML's features leave in the residual (the paper's Fig. 5),
# run one SSML step by hand, measure what the movement cost of eqs. (4)-(5) does, follow
# the hierarchical rounds, and compare the final $\phi_m + \phi_r$ with DAIML alone on
# held-out flights: with all coefficients refitted, with $a_m$ held, and against a DAIML
# with as many features; then ask the simulator's true forces how much of them each
# representation can hold at all, in the benign world and in the crooked-plate world.

# %%
from dataclasses import replace

import numpy as np
import torch

from hmac_mini import views
from hmac_mini.studies.book import datasets as book_data
from hmac_mini.studies.book import models as bm
from hmac_mini.studies.book.recipe import read_round_histories
from hmac_mini.learning.features import FeatureNet
from hmac_mini.learning.hierarchical import latent_parts, latent_residuals
from hmac_mini.learning.lstsq import fit_coefficients, rolling_fits
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.learning.ssml import ssml_window_step, train_ssml
from hmac_mini.views import blueprints, prose
from hmac_mini.studies.experiment import wording
from hmac_mini.studies.headroom.ideal_features import ideal_features
from hmac_mini.studies.headroom.representation import (WINDOWS as R2_WINDOWS, Joined,
                                                        representation_table)
from hmac_mini.world.worlds import world
from hmac_mini.world.wind import TEST_CONDITION, TRAINING_CONDITIONS

# %%
QUICK = quick_mode()
OUT = output_dir()  # the book's output folder: datasets, model cache, recordings
# the book's training configuration (hmac_mini/studies/book/models.py)
BOOK = bm.QUICK if QUICK else bm.FULL
SSML = BOOK.hierarchical.ssml
B, C = SSML.window, SSML.adapt_points  # Alg. 1's b and c
torch.set_num_threads(1)  # tiny networks: one thread is faster (book_models.single_thread)
print(f"{'quick' if QUICK else 'full'} mode; "
      f"SSML window b = {B} samples ({B / bm.SAMPLE_RATE_HZ:.0f} s), c = {C} adaptation points")

training = book_data.book_dataset("training", QUICK, OUT)
heldout = book_data.book_dataset("heldout", QUICK, OUT)
models = bm.book_models(QUICK, OUT, progress=not QUICK)  # the very models chapters 5-7 fly
nf, hmac, nf5 = models["NF"], models["HMAC"], models["NF5"]
print(f"models: {', '.join(f'{k} ({m.path.name})' for k, m in models.items())}")
# The same three models trained in the book's second world, crooked-plate (a plate re-fitted
# at its own angle every flight, hmac_mini/world/worlds.py), for the representation check.
crooked_models = bm.book_models(QUICK, OUT, world="crooked-plate", progress=not QUICK, jobs=2)
# chapter 2's label noise: the labels minus the true force on the training flights [N per axis]
label_errors = np.concatenate([d.y - d.truth_m - d.truth_r for d in training])
label_noise = float(np.sqrt(np.mean(label_errors ** 2)))
print("label noise of the training flights (labels minus the true force): "
      f"{1000 * label_noise:.1f} mN per axis")

# %% [markdown]
# ## What DAIML leaves behind
#
# Take HMAC's $\phi_m$ and one held-out flight. Fit $a_m$ once, on the first 40 % of the
# flight (as chapter 3's "fixed"), and look at what the manageable model misses on the rest
# of the flight, against the true force:
#
# $$ r_m = f - \phi_m(x)\, a_m. $$
#
# Then add the latent model, with $a_r$ refitted before every sample on the trailing window
# of $b$ labels of what $\phi_m a_m$ leaves, $y - \phi_m a_m$ (ending two samples back, as
# online):
#
# $$ r = f - \phi_m(x)\, a_m - \phi_r(x)\, a_r(t). $$
#
# A window can follow a lot on its own, so we also refit a plain constant on the same window
# instead of $\phi_r a_r$: the difference between the two is what $\phi_r$'s *shape* adds.
# The paper's Fig. 5 shows the distribution of the residual before and after $\phi_r$, per
# axis; so do we, on all held-out flights, with the counts on a log scale so that the tails
# show.

# %%
def split_residuals(model, flight, window=B, adapt_fraction=0.4, delay=2):
    """(r_m, r, r with a windowed constant instead of phi_r a_r) on the prediction part."""
    n = int(round(adapt_fraction * len(flight)))
    phi_m = model.networks["phi_m"].features(flight.x)
    phi_r = model.networks["phi_r"].features(flight.x)
    truth = flight.truth_m + flight.truth_r
    a_m = fit_coefficients(phi_m[:n], flight.y[:n])  # Alg. 1 line 11's least squares, then held
    left = flight.y - phi_m @ a_m  # y - phi_m a_m: what the manageable block of eq. (14) leaves

    def windowed(features):
        """features @ a(t), a(t) fitted on labels [t - delay - window + 1, t - delay]."""
        a = rolling_fits(features, left, window, "trailing")[n - delay + 1: len(flight) - delay + 1]
        return np.einsum("nd,nda->na", features[n:], a)  # phi_r a_r(t): eq. (14)'s latent block

    r_m = truth[n:] - (phi_m @ a_m)[n:]
    return r_m, r_m - windowed(phi_r), r_m - windowed(np.ones((len(flight), 1)))


parts = [split_residuals(hmac, d) for d in heldout]
before, after, after_constant = (np.concatenate([p[j] for p in parts]) for j in range(3))
fig5 = {}
for i, axis in enumerate("xz"):
    fig5[axis] = {"before_rms": float(np.sqrt(np.mean(before[:, i] ** 2))),
                  "after_rms": float(np.sqrt(np.mean(after[:, i] ** 2))),
                  "constant_rms": float(np.sqrt(np.mean(after_constant[:, i] ** 2))),
                  "before_p99": float(np.percentile(np.abs(before[:, i]), 99)),
                  "after_p99": float(np.percentile(np.abs(after[:, i]), 99))}
    f = fig5[axis]
    print(f"axis {axis}: RMS {1000 * f['before_rms']:5.1f} -> {1000 * f['after_rms']:5.1f} mN "
          f"with phi_r a_r ({1000 * f['constant_rms']:5.1f} mN with a windowed constant); "
          f"99th percentile of |r| {1000 * f['before_p99']:5.1f} -> "
          f"{1000 * f['after_p99']:5.1f} mN")

# %% tags=["remove-input"]
def mn(axis, key):
    return prose.number(1000 * fig5[axis][key], 1)


window_share = {a: (fig5[a]["before_rms"] - fig5[a]["constant_rms"])
                / (fig5[a]["before_rms"] - fig5[a]["after_rms"]) for a in "xz"}
if fig5["x"]["after_rms"] < min(fig5["x"]["before_rms"], fig5["x"]["constant_rms"]):
    on_x = (f"There $\\phi_r a_r$ helps too: the RMS falls from {mn('x', 'before_rms')} to "
            f"{mn('x', 'after_rms')} mN (a windowed constant: {mn('x', 'constant_rms')}) and "
            f"the tail from {mn('x', 'before_p99')} to {mn('x', 'after_p99')} mN, its shape adding "
            f"{'more' if window_share['x'] < window_share['z'] else 'less'} of the gain than on z.")
else:
    on_x = (f"There $\\phi_r a_r$ does not beat a windowed constant: the RMS goes from "
            f"{mn('x', 'before_rms')} to {mn('x', 'after_rms')} mN where a constant refitted on "
            f"the same window reaches {mn('x', 'constant_rms')} mN: on x the gain is the "
            "window's, not $\\phi_r$'s shape.")
views.say(f"""
Read the two axes separately (this run's numbers; the book's full mode flies longer flights,
which drift more). On **z**, $\\phi_m$ with $a_m$ held leaves {mn('z', 'before_rms')} mN RMS and
a {mn('z', 'before_p99')} mN tail (99th percentile); with $\\phi_r a_r$ it is
{mn('z', 'after_rms')} mN and a {mn('z', 'after_p99')} mN tail: the vertical residual is mostly
latent (chapter 2) and slow, and a windowed $a_r$ follows it. Be careful with the credit,
though: a plain constant refitted on the same window gets {mn('z', 'constant_rms')} mN, so
{prose.number(100 * window_share['z'], 0)} % of the gain on z is the window and the rest
$\\phi_r$'s shape. On **x**, much of what $\\phi_m$ misses is the wind the vehicle flies
through, which changes within a second and is not latent at all: the fans' jets are not uniform
and a held $a_m$ cannot follow them. {on_x} What is left on x is still large; fast
adaptation of $a_m$ is the other fix, which we come back to at the end.
""")
views.claim("phi_r with a windowed a_r narrows the vertical residual, more than a windowed "
            "constant", fig5["z"]["after_rms"] < min(fig5["z"]["before_rms"],
                                                     fig5["z"]["constant_rms"]))

# %% [markdown]
# ## SSML, one step by hand
#
# SSML (Alg. 1) trains $\phi_r$ on the residual the manageable model leaves on the
# training flights, $y_r = y - \phi_m a_{m,k}$ with one $a_{m,k}$ per condition (the first
# step of a hierarchical round, `hierarchical.manageable_coefficients`). A window of $b$
# samples slides over **all flights at once** (line 6). In each flight's window, $c$ random
# points are the adaptation set and the other $b - c$ the training set (line 10); $a^*_k$ is
# the clipped least squares on the adaptation points (lines 11-13); the loss is the error of
# $\phi_r a^*_k$ on the training points, averaged over the flights (lines 14-15), plus the
# movement cost (eq. 5):
#
# $$ L_t = \frac{1}{K}\sum_{k=1}^K \sum_{i \in b^a_k}
#    \lVert y^{(i)}_{r,k} - \phi_r(x^{(i)}_k)\, a^*_k \rVert^2
#    + (\theta - \theta_{\text{prev}})^\top W (\theta - \theta_{\text{prev}}). $$
#
# $\phi_r$ is the paper's network, $x \to 20 \to 10 \to 2$, and unlike $\phi_m$ (chapter 3)
# it has **no constant feature**. $\phi_m$ already carries Neural-Fly's constant 1; a second
# constant column in $\phi_r$ would put the same regressor twice into eq. (14), so a constant
# force could be explained by $a_m$ or by $a_r$ in any mix. The least squares would split it
# arbitrarily (only the ridge decides), and online the composite adaptation law would drift
# along that direction without any error to stop it. A constant *latent* force that drifts
# slowly is still representable: $\phi_r$'s last layer has a bias, and the constant of $\phi_m$,
# adapted online with $a_m$, takes up whatever is constant over a flight.
#
# That is one step of the library's `ssml_window_step` (`hmac_mini/learning/ssml.py`), which
# `train_ssml` runs at every window position, batched over the flights; it also takes line 16's
# step, SGD on $L_t$ and the projection of every weight matrix back to spectral norm ≤ 2:

# %%
ssml_step_source = views.show_source(ssml_window_step)

# %% [markdown]
# Run it on one window position with a fresh $\phi_r$, after the first step of a
# hierarchical round has made the targets $y_r$:

# %%
# DAIML clips a at gamma = 10 on targets divided by their RMS: the same clip in newtons (as
# hierarchical.py).
label_rms = float(np.sqrt(np.mean(np.concatenate([d.y for d in training]) ** 2)))
gamma_m = BOOK.hierarchical.daiml.gamma * label_rms
# Fig. 3, step (a) of a round: a_m,k per condition (clipped least squares), y_r = y - phi_m a_m,k
# (hierarchical.latent_residuals, shown with the rounds below).
y_r = latent_residuals(nf.networks["phi_m"], training, [d.y for d in training], gamma_m)
scale = float(np.sqrt(np.mean(np.concatenate(y_r) ** 2)))  # the data term is relative (ssml.py)
print(f"y_r = y - phi_m a_m on the training flights: RMS {1000 * scale:.1f} mN "
      f"(of which label noise {1000 * label_noise:.1f} mN per axis); "
      "the noise alone puts the relative data term's floor at (label noise / RMS)^2 = "
      f"{(label_noise / scale) ** 2:.2f}")

phi_r = FeatureNet(6, SSML.phi_hidden, SSML.dim_a, seed=1)
# One window position: samples t .. t + b - 1 of every flight (inside quick mode's short flights).
t = min(1000, min(len(d) for d in training) - B)
x_win = torch.as_tensor(np.stack([d.x[t:t + B] for d in training]))  # Alg. 1 line 6: B_t, (K, b, 6)
y_win = torch.as_tensor(np.stack([yr[t:t + B] for yr in y_r]) / scale)
draws = torch.rand(len(training), B, generator=torch.Generator().manual_seed(0))
order = draws.argsort(dim=1)[..., None]
adapt, train = order[:, :C], order[:, C:]  # line 10: c adaptation points, b - c training points
optimizer = torch.optim.SGD(phi_r.parameters(), lr=SSML.lr)
data_term, a_star = ssml_window_step(phi_r, optimizer, x_win, y_win, adapt, train, 0.0, [], SSML)
print(f"one window: {len(training)} flights, "
      f"a* of shape {tuple(a_star.shape)} (flight, feature, axis), "
      f"largest ||a*||_F {a_star.norm(dim=(1, 2)).max():.2f} (clip at {SSML.gamma}); "
      f"data term {data_term:.3f}")

# %% [markdown]
# The data term is relative to the targets' mean square: a $\phi_r$ that explains nothing
# scores about 1, and the label noise $\sigma_y$ alone puts a floor near
# $(\sigma_y / \text{RMS}(y_r))^2$ (printed above): most of $y_r$ is noise, which is why SSML
# needs every window of every flight.
# The fresh network's least squares is wild enough for the clip of lines 12-13 to bind.
# After line 16's step the window slides by one sample.
#
# The exercise `ssml_window` asks for this window's loss. Set `HMAC_YOUR_CODE` to the folder
# of your exercise files and run this chapter again: the next cell gives your
# `ssml_window_loss` this window (the fresh $\phi_r$'s features, the targets, the adaptation
# points, $w = 0$ as in the step above) and shows where it differs from the library's, if it
# does.

# %%
from hmac_mini.your_code import compare_yours

fresh_phi_r = FeatureNet(6, SSML.phi_hidden, SSML.dim_a, seed=1)  # phi_r before the step above
fresh_theta = np.concatenate([p.detach().numpy().ravel() for p in fresh_phi_r.parameters()])
with torch.no_grad():
    window_features = fresh_phi_r(x_win).numpy()
your_window = compare_yours(
    "ssml_window", "ssml_window_loss", [data_term, 0.0, data_term],
    (window_features, y_win.numpy(), adapt[..., 0].numpy(), fresh_theta, fresh_theta, 0.0,
     SSML.gamma, SSML.ridge),
    "the window above: [data, movement, total]")

# %% [markdown]
# ## The movement cost
#
# Sliding one sample at a time, SSML sees the flights in order: early windows first, late
# windows last. Without a brake, $\phi_r$ drifts towards whatever the latest windows
# need, and may forget the earlier ones. Eq. (5) charges each pass for moving the
# parameters away from where the previous pass ended, with a weight $W = wI$ that grows
# from pass to pass (`SSMLConfig.weight_at`: 0, then half, three quarters... of $w_{max}$ =
# 0.1). We measure it: the same SSML on the same $y_r$, with $W = 0$ and with the book's
# schedule, and after every pass the loss of the *fixed* windows of each third of the flights
# (early, middle, late), with a fixed random split, so that the numbers compare.

# %%
PASSES = 3 if QUICK else 4
STRIDE = 4  # every 4th window: four times faster, and every sample still lies in some window


def windowed_loss(phi, flights, targets, segment, seed=0):
    """Relative loss of Alg. 1 lines 10-15 on the non-overlapping windows of one third of
    every flight (segment 0, 1, 2), with a fixed random split: a fixed yardstick."""
    rng = np.random.default_rng(seed)
    errors, total = [], []
    for d, y in zip(flights, targets):
        third = len(d) // 3
        lo = segment * third
        starts = np.arange(lo, lo + third - B + 1, B)
        features = phi.features(d.x)
        for s in starts:
            order = rng.permutation(B) + s
            fa, fb = order[:C], order[C:]
            a = fit_coefficients(features[fa], y[fa], gamma=SSML.gamma * scale)
            errors.append(np.mean((features[fb] @ a - y[fb]) ** 2))
            total.append(np.mean(y[fb] ** 2))
    return float(np.sum(errors) / np.sum(total))

# %% [markdown]
# Each run makes its passes one after the other, every pass starting where the last ended, and
# after each pass the yardstick scores the three thirds:

# %%
movement_runs = {}
for label, weight in (("W = 0", 0.0), ("schedule", SSML.movement_weight)):
    config = replace(SSML, passes=1, stride=STRIDE, movement_weight=weight)
    phi = FeatureNet(6, SSML.phi_hidden, SSML.dim_a, seed=BOOK.seed + 1)
    record = {"step_loss": [], "pass_movement": [], "pass_weight": [], "segments": []}
    iteration = 0
    for p in range(PASSES):
        run = train_ssml(training, config, targets=y_r, phi=phi, seed=BOOK.seed + p,
                         first_iteration=iteration, progress=False)
        phi, iteration = run.phi, run.iterations
        record["step_loss"] += run.history.step_loss
        record["pass_movement"] += run.history.pass_movement
        record["pass_weight"] += run.history.pass_weight
        record["segments"].append([windowed_loss(phi, training, y_r, s) for s in range(3)])
    movement_runs[label] = record

free, held = movement_runs["W = 0"], movement_runs["schedule"]
print(f"{PASSES} passes at stride {STRIDE}; w per pass: {held['pass_weight']}")
for label, record in movement_runs.items():
    steps = np.asarray(record["step_loss"])
    jitter = np.std(np.diff(steps[len(steps) // PASSES:]))  # after the first pass
    print(f"{label:9s}: movement per pass {np.round(record['pass_movement'], 3)}, "
          f"step-to-step change of the loss (passes 2+) {jitter:.4f}")
    for p, seg in enumerate(record["segments"]):
        print(f"           after pass {p + 1}: windowed loss early/middle/late {np.round(seg, 4)}")
views.claim("from the second pass on, the movement cost shrinks how far each pass moves phi_r",
            all(h < f for h, f in zip(held["pass_movement"][1:], free["pass_movement"][1:])))
views.claim("the movement cost changes forgetting by no more than a few per cent", all(
    np.max(np.abs(np.asarray(a) / np.asarray(b) - 1)) < 0.03
    for a, b in zip(free["segments"][1:], held["segments"][1:])))

# %% [markdown]
# What the measurement shows:
#
# * On the **parameters** the cost does what it is built for: from the second pass on, the
#   network moves a fraction as far per pass as without it (the movement per pass is printed
#   above; the longer passes of full mode shrink it more than quick mode's short runs).
# * On the **training curve** it changes nothing visible: the step loss jumps from window to
#   window because the windows hold different data, not because the parameters jump, and
#   that jitter is the same with and without the cost.
# * On **forgetting** it changes nothing measurable either: after every pass the loss on the
#   early, middle and late thirds of the flights is the same with and without the cost to
#   within a few per cent (printed above). SSML does not forget much on our flights to begin
#   with: the latent shapes (thrust along the body axis, drag in the draft) are the same early
#   and late in a flight; only their coefficients drift, and those are refitted in every
#   window. The paper's second purpose of the cost is not visible here, and its price is as
#   small.
#
# ## Hierarchical iterative learning
#
# HMAC trains the two networks in turn (Fig. 3, `hmac_mini/learning/hierarchical.py`): DAIML
# first (at most 400 epochs in full mode, stopped on the validation flights as in chapter 3),
# then rounds of (a) $a_{m,k}$ per condition and $y_r = y - \phi_m
# a_{m,k}$; (b) one SSML pass on $y_r$; (c) $a_r$ per sample from the centred window of $b$
# samples and $y_m = y - \phi_r a_r$; (d) DAIML on $y_m$, stopped on the validation flights' own
# $y_m$ (made from them by steps (a) and (c), never trained on). Step (b) is `train_ssml` and
# step (d) chapter 3's `train_daiml` on the new targets; steps (a) and (c) are these two
# functions, which the training loop calls for the training flights and the validation
# flights alike:

# %%
round_step_sources = views.show_source(latent_residuals, latent_parts)

# %% [markdown]
# Once by hand, on the held-out flights (which training never saw), with the book's trained HMAC
# networks: step (a) makes their $y_r$, step (c) the part of it that $\phi_r$ explains with a
# windowed $a_r$, and what is left is what DAIML would see in step (d).

# %%
def rms(arrays):
    """Root mean square over a list of (samples, axes) arrays [N]."""
    return float(np.sqrt(np.mean(np.concatenate(arrays) ** 2)))


phi_m_h, phi_r_h = hmac.networks["phi_m"], hmac.networks["phi_r"]
y_r_train = latent_residuals(phi_m_h, training, [d.y for d in training], gamma_m)
gamma_r = SSML.gamma * rms(y_r_train)  # SSML's clip on relative targets, in newtons
y_r_held = latent_residuals(phi_m_h, heldout, [d.y for d in heldout], gamma_m)  # step (a)
part_held = latent_parts(phi_r_h, heldout, y_r_held, B, gamma_r)  # step (c)
left_held = [yr - part for yr, part in zip(y_r_held, part_held)]
print(f"held-out flights: y_r RMS {1000 * rms(y_r_held):.1f} mN; phi_r a_r (RMS "
      f"{1000 * rms(part_held):.1f} mN) leaves {1000 * rms(left_held):.1f} mN for step (d) "
      f"(label noise {1000 * label_noise:.1f} mN per axis)")

# %% [markdown]
# The book's HMAC model kept its record of every round:

# %%
rounds = read_round_histories(hmac.history)
for r, record in enumerate(rounds):
    ssml = record.ssml
    print(f"round {r + 1}: RMS of y_r {1000 * record.residual_rms_before:5.1f} mN -> "
          f"after phi_r a_r {1000 * record.residual_rms_after:5.1f} mN "
          f"(label noise {1000 * label_noise:.1f}); "
          f"SSML loss {ssml.pass_loss[0]:.3f}, movement {ssml.pass_movement[0]:.3f} "
          f"at w = {ssml.pass_weight[0]:.3f}; "
          f"DAIML loss {np.mean(record.daiml.loss_f[-10:]):.3f}")
excess = [np.sqrt(max(value**2 - label_noise**2, 0.0))
          for r in rounds for value in (r.residual_rms_before, r.residual_rms_after)]
print("above the noise (sqrt(RMS^2 - label noise^2)): "
      f"y_r {1000 * excess[0]:.1f} mN -> {1000 * excess[1]:.1f} mN in round 1, "
      f"{1000 * excess[-2]:.1f} -> {1000 * excess[-1]:.1f} mN in the last")

# %% tags=["remove-input"]
round1_share = 1 - (excess[1] / excess[0]) ** 2  # round 1's share of y_r's mean square above noise
views.say(f"""
The first round does {'most of' if round1_share > 0.5 else 'part of'} the work: $\\phi_r$ with a
windowed $a_r$ explains {prose.number(100 * round1_share, 0)} % of the mean square that $\\phi_m$
with per-condition coefficients leaves above the noise ({prose.number(1e3 * excess[0], 1)} mN
above the noise before, {prose.number(1e3 * excess[1], 1)} mN after, in round 1), and the later
rounds end at {prose.number(1e3 * excess[-1], 1)} mN (the movement cost keeps $\\phi_r$ close, and
DAIML's loss on $y_m$ barely moves).
""")
views.claim("phi_r explains most of what phi_m leaves above the noise in round 1",
            round1_share > 0.5)

# %% [markdown]
# ## DAIML alone against $\phi_m + \phi_r$, on held-out flights
#
# The decisive question: do HMAC's two representations predict the force on new flights
# better than DAIML's one? The same adapt-then-predict protocol as chapter 3, against the
# true force, with these variants:
#
# * **NF, streaming**: DAIML alone, its 3 coefficients per axis refitted on the window;
# * **HMAC, streaming a_m+a_r**: both networks, all 5 coefficients refitted on the window;
# * **HMAC, streaming**: $a_m$ fitted once on the adaptation part and **held**, only $a_r$
#   refitted (HMAC's slow-$a_r$/fast-$a_m$ split taken to its extreme: here it is $a_m$ that
#   is slow);
# * **NF5, streaming**: DAIML alone with 5 features, all refitted: is any gain HMAC's
#   structure, or just five features instead of three?
#
# One window decides a lot (chapter 3), so again every window from 0.5 s on.

# %%
final_models = {name: m.feature_model() for name, m in models.items()}
VARIANTS = ["NF, fixed", "HMAC, fixed", "NF, streaming", "NF5, streaming",
            "HMAC, streaming a_m+a_r", "HMAC, streaming"]
WINDOWS = (50, 100, 200) if QUICK else (50, 100, 200, 400)
final = {}
for window in WINDOWS:
    report = bm.evaluate_against_truth(heldout, final_models, window=window)
    for method in VARIANTS:
        for group, conditions in (("train", TRAINING_CONDITIONS), ("wind3", (TEST_CONDITION,))):
            rows = [r for r in report.rows if r.method == method and r.condition in conditions]
            n = sum(r.n_samples for r in rows)
            per_axis = np.sqrt(sum(r.n_samples * np.square(r.rmse_axes) for r in rows) / n)
            final.setdefault(method, {}).setdefault(group, []).append(
                {"window": window, "x": float(per_axis[0]), "z": float(per_axis[1]),
                 "total": bm.pooled_rmse(report, method, conditions)})

# %%
for group in ("train", "wind3"):
    views.show_table(
        [[method] + [f"{1000 * e['total']:.1f} ({1000 * e['x']:.1f}, {1000 * e['z']:.1f})"
                     for e in final[method][group]]
         for method in VARIANTS],
        ["method"] + [f"window {w / bm.SAMPLE_RATE_HZ:.1f} s" for w in WINDOWS],
        caption=f"{group}: RMSE against the true force [mN], total (x, z), per streaming window")


def best(method, group, key="total"):
    """The method's lowest error over the windows, and that window [samples]."""
    entry = min(final[method][group], key=lambda e: e[key])
    return entry[key], entry["window"]


for group in ("train", "wind3"):
    line = ", ".join(f"{m} {1000 * best(m, group)[0]:.1f} mN "
                     f"at {best(m, group)[1] / bm.SAMPLE_RATE_HZ:.1f} s"
                     for m in ("NF, streaming", "NF5, streaming", "HMAC, streaming a_m+a_r",
                               "HMAC, streaming"))
    print(f"best window, {group}: {line}")

# %%
z_axis = {group: [w for j, w in enumerate(WINDOWS)
                  if final["HMAC, streaming a_m+a_r"][group][j]["z"]
                  < final["NF, streaming"][group][j]["z"]]
          for group in ("train", "wind3")}
for group, windows in z_axis.items():
    print(f"z axis, {group}: HMAC (all refitted) beats NF at windows "
          f"{[w / bm.SAMPLE_RATE_HZ for w in windows]} s "
          f"of {[w / bm.SAMPLE_RATE_HZ for w in WINDOWS]}")

# %% tags=["remove-input"]
def at(method, group, window, key="total"):
    """A variant's error [mN] at one window."""
    return 1000 * final[method][group][WINDOWS.index(window)][key]


def err(method, group, window, key="total"):
    return prose.number(at(method, group, window, key), 1)


NF_S, NF5_S, HMAC_S = "NF, streaming", "NF5, streaming", "HMAC, streaming a_m+a_r"
HELD = "HMAC, streaming"
nf_best = {g: best(NF_S, g) for g in ("train", "wind3")}
hmac_best = {g: best(HMAC_S, g) for g in ("train", "wind3")}
daiml_ahead = all(nf_best[g][0] < hmac_best[g][0] for g in nf_best)
(_, w_nf), (nf_wind3, _) = nf_best["train"], nf_best["wind3"]
(hmac_train, _), (hmac_wind3, _) = hmac_best["train"], hmac_best["wind3"]
views.say(f"""
The held-out errors, in this run:

* **At each model's best window, DAIML alone
  {'beats' if daiml_ahead else 'does not beat'} HMAC in total.** NF refitted over
  {prose.number(w_nf / bm.SAMPLE_RATE_HZ, 1)} s predicts the held-out force to
  {err(NF_S, 'train', w_nf)} mN on the training conditions and
  {prose.number(1e3 * nf_wind3, 1)} mN on wind3; HMAC with all five coefficients
  refitted reaches {prose.number(1e3 * hmac_train, 1)} and
  {prose.number(1e3 * hmac_wind3, 1)} mN at its best windows. At
  {prose.number(w_nf / bm.SAMPLE_RATE_HZ, 1)} s on the training conditions HMAC's error is
  {err(HMAC_S, 'train', w_nf, 'x')} against NF's {err(NF_S, 'train', w_nf, 'x')} mN on **x** and
  {err(HMAC_S, 'train', w_nf, 'z')} against {err(NF_S, 'train', w_nf, 'z')} on z.

* **At SSML's own window, {prose.number(B / bm.SAMPLE_RATE_HZ, 0)} s** (training conditions, then
  wind3): NF {err(NF_S, 'train', B)} and {err(NF_S, 'wind3', B)} mN, NF5 {err(NF5_S, 'train', B)}
  and {err(NF5_S, 'wind3', B)} mN, HMAC's two networks {err(HMAC_S, 'train', B)} and
  {err(HMAC_S, 'wind3', B)} mN. A longer window averages the noise of more coefficients, and with
  three coefficients NF can no longer follow the wind.
""")

# %% tags=["remove-input"]
views.say(f"""
* **On the z axis HMAC's features beat NF's** at the windows
  {', '.join(prose.number(w / bm.SAMPLE_RATE_HZ, 1) for w in z_axis['train']) or 'none'} s on the
  training conditions and
  {', '.join(prose.number(w / bm.SAMPLE_RATE_HZ, 1) for w in z_axis['wind3']) or 'none'} s on wind3
  (of {', '.join(prose.number(w / bm.SAMPLE_RATE_HZ, 1) for w in WINDOWS)} s): the paper's
  Fig. 5 claim, "particularly along the z-axis". The vertical residual is latent and slow and
  $\\phi_r$ has its shape.

* **Holding $a_m$ and refitting only $a_r$** reaches {prose.number(1e3 * best(HELD, 'train')[0], 1)}
  mN at its best window on the training conditions, against NF's {err(NF_S, 'train', w_nf)}; at
  {prose.number(B / bm.SAMPLE_RATE_HZ, 0)} s it is {err(HELD, 'train', B)} mN, against
  {err(HMAC_S, 'train', B)} with all refitted.
""")
views.claim("at SSML's window five DAIML features beat three, on the training conditions and on "
            "wind3", all(at(NF5_S, g, B) < at(NF_S, g, B) for g in ("train", "wind3")))
views.claim("streaming beats fixed, for NF and for HMAC", all(
    best(f"{m}, streaming", g)[0] < final[f"{m}, fixed"][g][0]["total"]
    for m in ("NF", "HMAC") for g in ("train", "wind3")))

# %% [markdown]
# Where HMAC loses on x, why? One reading, not tested here: step (c) subtracts $\phi_r a_r$
# fitted on *centred* windows, which also soaks up the fast wind on x; DAIML's $\phi_m$ in the
# rounds is then trained on a $y_m$ that no longer holds it, and at test time nothing else
# follows it.
#
# The variants bracket what the adaptive controller does: eqs. (7)-(8) adapt $a_m$ and $a_r$
# *both*, at different speeds (`hmac_mini/control/gains.py`: $a_m$ forgets within seconds, $a_r$
# over minutes; chapter 5 prints each block's $\lambda$). Whether that beats NF's single
# block in closed loop is chapter 7's question; this chapter says what to expect: a gain on
# z, where the latent force lives, and a loss on x, small where $a_m$ stays free to follow the
# wind and large where it is held.
#
# ## Do the features hold the true forces? A representation check
#
# Prediction errors mix two things: whether the features *can* represent the force, and how
# well the coefficients are found from noisy labels. A simulator can separate them, because it
# knows the true manageable and latent forces (`truth_m`, `truth_r`). So ask the first
# question alone: if an adaptation law knew the true force and could choose the coefficients
# freely, once per window, how much of the force would the features rebuild?
#
# The window decides what the question means. Over **2 s**, anything slower than 2 s looks
# constant, and any feature set that holds a constant (every $\phi_m$ does: Neural-Fly's 1)
# already captures it: a high score there says as much about the force being slow as about
# the features. Over the **whole flight**, one coefficient matrix for the whole flight, the
# constant takes only the flight's mean, and what the features rebuild beyond it is the
# force's *shape*: its dependence on the state along the path, which is what a learned
# representation is for. The row "constant 1" measures the difference: its 2 s score is the
# share of the force that is slower than 2 s, and at the flight window it scores 0 by
# construction.
#
# For features $\phi$ and a true force $f$ on a flight cut into windows $w$ (the last one
# shorter), the best fit per window and the score, pooled over the held-out flights and both
# axes, are (`hmac_mini/studies/headroom/representation.py`)
#
# $$ a_w = \arg\min_a \sum_{k \in w} \lVert f_k - \phi(x_k)\, a \rVert^2, \qquad
#    R^2 = 1 - \frac{\sum_k \lVert f_k - \phi(x_k)\, a_{w(k)} \rVert^2}
#                    {\sum_k \lVert f_k - \bar f_{\text{flight}} \rVert^2}, $$
#
# one coefficient column per axis, exact least squares (not the book's ridge: the module says
# why). $R^2 = 1$: the span holds all of the
# force's variation about the flight's mean; 0: no more than that mean. Two properties follow
# from the definition and hold for every feature set: a 2 s window lies inside its flight, so
# the 2 s score is at least the flight's; and joining two feature sets never lowers the score
# (the span only grows). A set without a constant can score below 0 over a flight (it may
# not even hold the mean): HMAC's $\phi_r$ has none by design (above), and $\phi_r^*$'s
# $\tau\cos\theta$ is only nearly constant.
#
# The rows: the world's **ideal features** (`hmac_mini/studies/headroom/ideal_features.py`, derived
# from the simulator's force laws: $\phi_m^*$, eight shapes of the rotor and body drag in the
# wind; $\phi_r^*$, the thrust error's $\tau(\sin\theta, \cos\theta)$ and the air plate's
# drag shapes, with the tilted plate's two extra shapes in the crooked-plate world), then the
# book's trained models: NF's and NF5's $\phi_m$ (DAIML alone, 3 and 5 features), HMAC's
# $\phi_m$ and $\phi_r$ and the two together. Both worlds, benign and crooked-plate, each with
# its own models (training seed 0; chapter 7 repeats the check over its training seeds) and
# its own held-out flights (all four conditions, the random path, the figure-8 and the wave).

# %%
class Constant:
    """The feature 1 alone: the yardstick of the windows."""

    def __call__(self, x):
        return np.ones(1)

    def batch(self, x):
        return np.ones((len(x), 1))


def feature_sets(world_name, trained):
    """The table's rows: the world's ideal features, then the book's models trained in it."""
    ideal = ideal_features(world(world_name))
    nf_f, nf5_f, hmac_f = (trained[name].features() for name in ("NF", "NF5", "HMAC"))
    return {"constant 1": Constant(), "phi_m*": ideal["phi_m"], "phi_r*": ideal["phi_r"],
            "[phi_m*, phi_r*]": Joined(ideal["phi_m"], ideal["phi_r"]),
            "NF phi_m": nf_f["phi_m"], "NF5 phi_m": nf5_f["phi_m"], "HMAC phi_m": hmac_f["phi_m"],
            "HMAC phi_r": hmac_f["phi_r"],
            "HMAC [phi_m, phi_r]": Joined(hmac_f["phi_m"], hmac_f["phi_r"])}


R2_WORLDS = {"benign": models, "crooked-plate": crooked_models}
representation = {}
for world_name, trained in R2_WORLDS.items():
    flights = book_data.book_dataset("heldout", QUICK, OUT, world=world_name)  # benign: `heldout`
    representation[world_name] = representation_table(flights, feature_sets(world_name, trained))
R2_SETS = list(representation["benign"])


def r2(world_name, name, window, target):
    """One entry of the representation tables."""
    return representation[world_name][name][window][target]


for target, force in (("latent", "truth_r"), ("manageable", "truth_m")):
    views.show_table(
        [[name] + [f"{r2(w, name, window, target):.3f}".replace("-0.000", "0.000")
                   for w in R2_WORLDS for window in R2_WINDOWS] for name in R2_SETS],
        ["features"] + [f"{w}, {window}" for w in R2_WORLDS for window in R2_WINDOWS],
        caption=f"R² of the true {target} force ({force}) by each feature set, per world, window")

# %%
for world_name in R2_WORLDS:
    for window in R2_WINDOWS:
        latent = ", ".join(f"{name} {r2(world_name, name, window, 'latent'):.3f}"
                           for name in ("HMAC phi_r", "HMAC phi_m", "phi_r*"))
        manageable = ", ".join(f"{name} {r2(world_name, name, window, 'manageable'):.3f}"
                               for name in ("HMAC phi_m", "NF phi_m", "phi_m*"))
        print(f"{world_name}, {window}: latent by {latent}; manageable by {manageable}")

# %% [markdown]
# What the numbers say, in this run (the book's full mode flies 40 s held-out flights; quick
# mode's 10-second flights and models trained on 12-second flights give other numbers, and the
# sentences below take their words from the run). The learned rows are one training draw of
# each network; the comparisons between learned sets that a draw can flip are marked so, and
# chapter 7 repeats this table over the training seeds.

# %% tags=["remove-input"]
R2_WORLD_NAMES = tuple(R2_WORLDS)
SEED_SPREAD = 0.03
"""Standard deviation over training seeds of the difference between two learned sets'
whole-flight R² (HMAC's phi_m against NF's), measured in quick mode over 6 training seeds per
world: a difference smaller than this reads "about as much"."""


def both(name, window, target, digits=2):
    """One feature set's score in the two worlds, 'a (benign) and b (crooked-plate)'."""
    values = [prose.number(r2(w, name, window, target), digits) for w in R2_WORLD_NAMES]
    return " and ".join(v.replace("-0.00", "0.00") for v in values)


def holds_more(a, b, window, target, world_name):
    """How set a's score compares with set b's, in words, within the training seeds' spread."""
    d = r2(world_name, a, window, target) - r2(world_name, b, window, target)
    return "about as much as" if abs(d) < SEED_SPREAD else "more than" if d > 0 else "less than"



# %% tags=["remove-input"]
SETS = [n for n in R2_SETS if n != "constant 1"]
slow_2s = min(r2(w, n, "2 s", "latent") for w in R2_WORLD_NAMES for n in SETS)
ideal_pair_flight = [r2(w, "[phi_m*, phi_r*]", "flight", "latent") for w in R2_WORLD_NAMES]
views.say(f"""
* **The latent force is slow, the manageable one is not.** Over 2 s the constant alone holds
  {both('constant 1', '2 s', 'latent')} (benign, crooked-plate) of the latent force's variation,
  but only {both('constant 1', '2 s', 'manageable')} of the manageable force's, which changes
  within seconds as the vehicle crosses the fans' jets. So at 2 s every ideal or learned feature
  set scores at least {prose.number(slow_2s, 2)} on the latent force and the scores say little;
  the flight window is the one that separates the features.

* **Even the ideal features hold {'under half' if max(ideal_pair_flight) < 0.5 else 'less'} of
  the latent force over a flight** than of the manageable one:
  {both('[phi_m*, phi_r*]', 'flight', 'latent')} for $[\\phi_m^*, \\phi_r^*]$, against
  {both('[phi_m*, phi_r*]', 'flight', 'manageable')} of the manageable force. The rest is not
  shape but drift: the latent coefficients (battery, draft, the plate's drag in a changing wind)
  change within a flight, and no fixed coefficient follows that. And **$\\phi_m^*$ alone holds
  more of the latent force than $\\phi_r^*$** ({both('phi_m*', 'flight', 'latent', 3)} against
  {both('phi_r*', 'flight', 'latent', 3)}; the crooked-plate world was designed to have a latent
  shape outside $\\phi_m^*$'s span): much of the latent force's shape lies in the manageable
  features' span. The draft's drag is the same law as the wind's, and at the small tilts of the
  book's paths the thrust error's $\\tau(\\sin\\theta, \\cos\\theta)$ is close to $\\phi_m^*$'s
  $\\tau$-shapes.
""")

# %% tags=["remove-input"]
for w in R2_WORLD_NAMES:
    views.claim(f"over 2 s the constant holds more of the latent force than of the manageable "
                f"({w})",
                r2(w, "constant 1", "2 s", "latent") > r2(w, "constant 1", "2 s", "manageable"))
    views.claim(f"even the ideal pair holds less of the latent force over a flight than of the "
                f"manageable ({w})", r2(w, "[phi_m*, phi_r*]", "flight", "latent")
                < r2(w, "[phi_m*, phi_r*]", "flight", "manageable"))
    views.claim(f"phi_m* holds more of the latent force than phi_r*, at both windows ({w})",
                all(r2(w, "phi_m*", k, "latent") > r2(w, "phi_r*", k, "latent")
                    for k in R2_WINDOWS))

# %% tags=["remove-input"]
def per_world(sentence):
    """A sentence per world, 'in the benign world ...; in the crooked-plate world ...'."""
    return "; ".join(f"in the {w} world {sentence(w)}" for w in R2_WORLD_NAMES)


def phi_r_against_phi_m(w):
    """phi_r against HMAC's phi_m on the latent force over a flight, in words."""
    more = holds_more("HMAC phi_r", "HMAC phi_m", "flight", "latent", w)
    return f"$\\phi_r$ holds {more} $\\phi_m$"


phi_r_share = {w: r2(w, "HMAC [phi_m, phi_r]", "flight", "latent")
               / r2(w, "[phi_m*, phi_r*]", "flight", "latent") for w in R2_WORLD_NAMES}
views.say(f"""
* **Does SSML find the latent structure?** Partly: over a flight the learned $\\phi_r$ holds
  {both('HMAC phi_r', 'flight', 'latent')} of the latent force, $\\phi_r^*$
  {both('phi_r*', 'flight', 'latent')}. Against HMAC's own $\\phi_m$ (one training draw):
  {per_world(phi_r_against_phi_m)}. Together, HMAC's two networks hold
  {both('HMAC [phi_m, phi_r]', 'flight', 'latent')} of the latent force,
  {wording.value_span([100 * v for v in phi_r_share.values()], 0)} % of the ideal pair's; NF5's
  five DAIML features hold {both('NF5 phi_m', 'flight', 'latent')}.
""")

# %% tags=["remove-input"]
views.say(f"""
* **Does hierarchical learning make $\\phi_m$ cleaner?** Not clearly in what it spans: over a
  flight HMAC's $\\phi_m$ holds {both('HMAC phi_m', 'flight', 'manageable')} of the manageable
  force, NF's {both('NF phi_m', 'flight', 'manageable')}
  ({per_world(lambda w: holds_more('HMAC phi_m', 'NF phi_m', 'flight', 'manageable', w) + ' NF')};
  a difference under {prose.number(SEED_SPREAD, 2)} is within the spread over training seeds),
  and both hold far less than $\\phi_m^*$ ({both('phi_m*', 'flight', 'manageable', 3)}). Of the
  latent force, HMAC's $\\phi_m$ holds
  {per_world(lambda w: holds_more('HMAC phi_m', 'NF phi_m', 'flight', 'latent', w) + ' NF')}.
""")
for w in R2_WORLD_NAMES:
    views.claim(f"HMAC's phi_m spans the manageable force no better than NF's beyond four times "
                f"the training seeds' spread ({w})",
                r2(w, "HMAC phi_m", "flight", "manageable")
                < r2(w, "NF phi_m", "flight", "manageable") + 4 * SEED_SPREAD)

# %% tags=["remove-input"]
COUNTERPART = {"NF phi_m": ("phi_m*", "manageable"), "NF5 phi_m": ("phi_m*", "manageable"),
               "HMAC phi_m": ("phi_m*", "manageable"), "HMAC phi_r": ("phi_r*", "latent"),
               "HMAC [phi_m, phi_r]": ("[phi_m*, phi_r*]", "latent")}
shares = {(n, w): r2(w, n, "flight", t) / r2(w, ideal, "flight", t)
          for n, (ideal, t) in COUNTERPART.items() for w in R2_WORLD_NAMES}
low, high = min(shares, key=shares.get), max(shares, key=shares.get)
ideal_above = all(r2(w, n, k, t) < min(r2(w, COUNTERPART[n][0], k, t),
                                       r2(w, "[phi_m*, phi_r*]", k, t))
                  for w in R2_WORLD_NAMES for n in COUNTERPART for k in R2_WINDOWS
                  for t in ("latent", "manageable"))
views.say(f"""
* **The ideal features beat the learned ones everywhere**: on both forces, in both worlds and at
  both windows, $[\\phi_m^*, \\phi_r^*]$ scores above every learned set, and each learned set below
  its ideal counterpart. Over a flight, on the force it is meant for, a learned set holds
  {prose.number(100 * shares[low], 0)} % ({low[0]}, {low[1]}) to
  {prose.number(100 * shares[high], 0)} % ({high[0]}, {high[1]}) of what its ideal counterpart
  holds.

Does the crooked-plate world make the learned $\\phi_r$ find the latent shape the ideal
$\\phi_r^*$ has? With the book's one training seed its $\\phi_r$ holds
{'more' if r2('crooked-plate', 'HMAC phi_r', 'flight', 'latent')
 > r2('benign', 'HMAC phi_r', 'flight', 'latent') else 'less'} of the latent force there than in
the benign world ({both('HMAC phi_r', 'flight', 'latent')}, benign and crooked-plate), and in
both worlds less than $\\phi_r^*$. Whether that is the method or the draw of one training run
is chapter 7's question.
""")
views.claim("the ideal features score above every learned set, and each learned set below its "
            "ideal counterpart, on both forces, in both worlds, at both windows", ideal_above)

# %% [markdown]
# ## The picture
#
# The recording shows the residual histograms before and after $\phi_r$ per axis
# (log counts, the paper's Fig. 5), the SSML step loss with $W = 0$ and with the schedule
# (timeline `ssml_step`), the windowed loss per flight segment after training, and the
# held-out errors at SSML's window for the training conditions and wind3, and the
# representation check's whole-flight R² per feature set, the benign world (orange) beside
# the crooked-plate world (green), for the latent and for the manageable force.

# %%
ORANGE, GREEN = (230, 85, 13), (27, 158, 119)
R2_BARS = R2_SETS[1:]  # the constant scores 0 over a flight by construction


def log_residual_histograms(rec):
    """Fig. 5: per axis, the residual before and after phi_r a_r as log counts per bin."""
    for i, axis in enumerate("xz"):
        limit = float(np.percentile(np.abs(before[:, i]), 99.9))
        edges = np.linspace(-limit, limit, 61)
        # Before and after side by side in each bin: each bar half the bin wide (abscissa: a
        # bar's left edge), "before" in the bin's left half.
        for side, (part, values, color) in enumerate((("before", before, ORANGE),
                                                      ("after", after, GREEN))):
            counts, _ = np.histogram(values[:, i], bins=edges)  # log10(1 + count) per bin
            views.log_bars(rec, f"residual/{axis}/{part}", np.log10(1 + counts),
                           abscissa=edges[:-1] + side * np.diff(edges) / 2,
                           widths=np.diff(edges) / 2, color=color)


def log_representation_bars(rec):
    """The representation check's whole-flight R² per feature set, the two worlds side by side."""
    for target in ("latent", "manageable"):
        for side, (world_name, color) in enumerate((("benign", ORANGE), ("crooked-plate", GREEN))):
            views.log_bars(rec, f"representation/{target}/{world_name.replace('-', '_')}",
                           [r2(world_name, name, "flight", target) for name in R2_BARS],
                           abscissa=np.arange(len(R2_BARS)) - 0.4 + 0.4 * side,
                           widths=np.full(len(R2_BARS), 0.4), color=color,
                           labels=[f"{world_name}: {name}" for name in R2_BARS],
                           value_format="{:.3f}")

# %%
with views.open_recording("04_ssml", OUT) as rec:
    log_residual_histograms(rec)
    for side, (label, key, color) in enumerate((("W = 0", "W0", ORANGE),
                                                ("schedule", "schedule", GREEN))):
        run_record = movement_runs[label]
        steps = np.asarray(run_record["step_loss"])
        views.log_sequence(rec, f"ssml/{key}", steps, "ssml_step", names=[f"data loss, {label}"],
                           colors=[color])
        # One bar per flight segment (early, middle, late), the two runs side by side at each.
        views.log_bars(rec, f"forgetting/{key}", run_record["segments"][-1],
                       abscissa=np.arange(3) - 0.4 + 0.4 * side, widths=np.full(3, 0.4),
                       color=color, labels=[f"{label}, {segment} third"
                                            for segment in ("early", "middle", "late")])
    at_b = WINDOWS.index(B)
    bars = ["NF, streaming", "NF5, streaming", "HMAC, streaming a_m+a_r", "HMAC, streaming"]
    for group in ("train", "wind3"):
        views.log_bars(rec, f"errors/{group}",
                       [1000 * final[m][group][at_b]["total"] for m in bars], labels=bars)
    log_representation_bars(rec)
    rec.blueprint(blueprints.chapter4())
print("error bars:", "; ".join(bars))
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
views.figure(rec.path, view="SSML data loss per step: W = 0 vs schedule",
             caption="SSML's data loss per step without the movement cost (W = 0) and with the "
                     "schedule: the two training curves nearly coincide, as the text finds.",
             alt="Two training-loss curves over SSML steps.")
views.figure(rec.path, view=blueprints.CHAPTER4_LATENT_R2,
             caption="Whole-flight R² of the true latent force by each feature set, benign world "
                     "(orange) and crooked-plate world (green), as in the table above.",
             alt="Paired bars of R² per feature set in the two worlds.")

# %% [markdown]
# ## Summary
#
# * DAIML's $\phi_m$ with coefficients held for a flight leaves a residual that is wide on
#   z (latent: battery, plate, draft) and on x (the wind met, which changes fast); $\phi_r$
#   with a windowed $a_r$ narrows it on both axes (the numbers above).
# * SSML learns $\phi_r$ from windows of all flights at once: a clipped least squares on $c$
#   random points of each window, a loss on the others, a movement cost against the previous
#   pass. The cost shrinks how far each pass moves $\phi_r$; on our data it changes neither
#   the training curve nor forgetting measurably.
# * Hierarchical learning converges in one round here: $\phi_r$ explains most of what $\phi_m$
#   leaves above the noise.
# * On held-out flights, at a 2 s window five DAIML features beat three; how HMAC's two
#   networks compare with DAIML's, in total and on the latent-dominated z axis, the sentences
#   above say for this run's networks.
# * Representation (the true forces by exact least squares): over a whole flight even the ideal
#   features hold less of the latent force than of the manageable one (its coefficients drift),
#   and more of it lies in $\phi_m^*$'s span than in $\phi_r^*$'s; every learned set holds less
#   than its ideal counterpart. Hierarchical learning does not make $\phi_m$ span the manageable
#   force clearly better than DAIML alone; the orders between learned sets are one training
#   draw, which chapter 7 repeats over training seeds.
#
# ## Exercises
#
# **Graded** (in `exercises/`, with points, public checks you can run and hidden checks your
# instructor runs; the book's Exercises page tells how):
#
# * `ssml_window` (8 points): one window of Alg. 1 with the movement cost. Check your work with
#   `python -m exercises check ssml_window`.
#
# **To think about** (not graded):
#
# 1. Train SSML with `movement_anchor="step"` (the literal per-window reading of Alg. 1) and
#    compare the movement per pass and the step-to-step jitter of the loss with the table above.
# 2. Make $b$ ten times shorter (20 samples, c = 10). Which residual does $\phi_r$ learn now,
#    and what happens to the z-axis gain of "HMAC, streaming"?
# 3. Predict, before running it: would holding $a_m$ help on x in the `nowind` flights? Check
#    it in the per-condition table of `bm.evaluate_against_truth(...).table()`.

# %% tags=["remove-cell"]
RESULTS = {
    "claims": [c for c in prose.claims_made() if c["chapter"] in ("", "04_ssml")],
    "fig5": fig5,
    "movement": {label: {"pass_movement": r["pass_movement"], "pass_weight": r["pass_weight"],
                         "segments": r["segments"], "n_steps": len(r["step_loss"])}
                 for label, r in movement_runs.items()},
    "rounds": [{"residual_rms_before": r.residual_rms_before,
                "residual_rms_after": r.residual_rms_after} for r in rounds],
    "label_noise": label_noise,
    "y_r_rms": scale,
    "final": final,
    "z_axis_hmac_better_windows": z_axis,
    "windows": list(WINDOWS),
    "window_b": B,
    "bar_methods": bars,
    "model_paths": {k: str(m.path) for k, m in models.items()},
    "recording": str(rec.path),
    "representation": representation,
    "representation_sets": R2_SETS,
    "representation_windows": dict(R2_WINDOWS),
    "representation_bars": R2_BARS,
    "crooked_model_paths": {k: str(m.path) for k, m in crooked_models.items()},
}
