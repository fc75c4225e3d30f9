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
# # 3. Learning the manageable part: DAIML
#
# Chapter 2 ended with hand-made features and one set of coefficients per wind condition.
# Neural-Fly, and the first half of HMAC, *learn* the features instead: a network
# $\phi_m(x)$ shared by every condition, and a few linear coefficients $a_m$ per condition
# that the controller can re-estimate in flight from a handful of samples. This chapter
# shows why that split is the right one, what goes wrong when a network is left to its own
# devices (it memorises the condition), what Domain Adversarial Invariant Meta-Learning
# (DAIML, the paper's eq. 3) does about it, and how well the learned features predict
# forces on flights they never saw.
#
# **You will:** see the domain-shift problem on a synthetic problem where it is obvious,
# then on the book's own flights; train DAIML with and without its discriminator; measure
# how much of the wind condition a trained $\phi_m$ still carries; and score adapt-then-predict
# errors on held-out flights, including the unseen condition wind3.

# %%
from dataclasses import replace

import numpy as np
import torch

from hmac_mini import views
from hmac_mini.studies.book import datasets as book_data
from hmac_mini.studies.book import models as bm
from hmac_mini.studies.book.recipe import read_daiml_history
from hmac_mini.learning.daiml import DAIMLConfig, daiml_step, train_daiml
from hmac_mini.learning.discriminator_probe import discriminator_on_frozen_features
from hmac_mini.learning.evaluation import FeatureModel, evaluate
from hmac_mini.learning.features import FeatureNet, NumpyFeatures
from hmac_mini.learning.lstsq import fit_coefficients
from hmac_mini.data.subdataset import SubDataset
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.data.synthetic import TwoSourceSpec, two_source_flights
from hmac_mini.views import blueprints, prose
from hmac_mini.studies.experiment import wording
from hmac_mini.world.wind import TEST_CONDITION, TRAINING_CONDITIONS

QUICK = quick_mode()
OUT = output_dir()  # the book's output folder: datasets, model cache, recordings
# the book's training configuration (hmac_mini/studies/book/models.py)
BOOK = bm.QUICK if QUICK else bm.FULL
# The networks are tiny: one torch thread is faster than several (`python -m hmac_mini.bench`
# measures it), and a fixed thread count keeps runs bit-identical.
torch.set_num_threads(1)
print(f"{'quick' if QUICK else 'full'} mode")

# %% [markdown]
# ## One representation, coefficients per condition
#
# A wind condition changes the *size* of the aerodynamic forces far more than their
# *shape*: drag grows with the air-relative speed, along the same directions, in every
# wind. Neural-Fly writes the residual as a shared shape times per-condition coefficients
# (the paper's eq. 2 with only the manageable part, and eq. 14 for the axes):
#
# $$ y \approx \phi_m(x)\, a_{m,k}, \qquad \phi_m(x) \in \mathbb{R}^{1\times 3},\;
#    a_{m,k} \in \mathbb{R}^{3\times 2} \text{ (one column per axis)}, $$
#
# with $k$ the condition. Everything that is common to all conditions goes into the
# network; everything that is specific to one condition goes into six numbers. Six numbers
# can be re-estimated online, from a second of flight, by a controller; a network cannot.
# Given $\phi_m$, the coefficients of a condition are a least-squares fit, shrunk back onto a
# ball if they leave it (Alg. 1 lines 11-13, used by DAIML and SSML alike):
#
# $$ a^*(\phi) = \arg\min_a \sum_i \lVert y_i - \phi(x_i)\, a \rVert^2, \qquad
#    a^* \leftarrow \gamma\, a^* / \lVert a^* \rVert_F
#    \ \text{ if } \lVert a^* \rVert_F > \gamma. $$
#
# The danger is in training. A network that fits $y$ well on every training condition can
# do so by *recognising the condition from $x$* and storing each condition's force in its
# weights, instead of leaving it to $a$. It then looks perfect on the training conditions and
# is lost on a new one: the paper's "domain shift" (Sec. III-B). Whether that can happen
# depends on the data: the condition must be readable from $x$.
#
# A synthetic problem makes that obvious (`hmac_mini/data/synthetic.py`): a true
# $\phi^*_m(x)$, a coefficient matrix $a_m(k)$ drawn per condition, label noise, and inputs
# shifted by a condition-specific offset, so that $x$ alone tells the conditions apart. We
# train on conditions 0-2 and keep condition 3 for testing.

# %%
SYNTH_SPEC = TwoSourceSpec(duration_s=10.0 if QUICK else 20.0,
                           flights_per_condition=1 if QUICK else 2,
                           condition_input_shift=3.0, latent_scale=0.0)
synth_train = two_source_flights(SYNTH_SPEC, seed=0, conditions=[0, 1, 2])
synth_test = two_source_flights(SYNTH_SPEC, seed=0, flight_seed=1, conditions=[0, 1, 2, 3])
print(f"synthetic: {len(synth_train)} training flights of {len(synth_train[0])} samples, "
      f"{len(synth_test)} test flights "
      f"(conditions {sorted({d.condition_index for d in synth_test})})")

# %% [markdown]
# ### How much of the condition does a representation carry?
#
# We need a measuring instrument. A *probe* is a fresh classifier, the same size as DAIML's
# discriminator (features → 20 → conditions), trained after the fact on frozen features to
# tell the condition, and scored on *other* flights of the same conditions. Its accuracy is
# how much condition information the features still hold; chance is 1/3. The probe on the raw
# input $x$ is the ceiling: a representation cannot know more about the condition than its
# input.

# %%
def probe_accuracy(phi, train_flights, test_flights, steps=600 if QUICK else 1500, seed=0):
    """Accuracy, on test_flights, of a classifier trained to read the condition from phi(x).

    phi is a FeatureNet, a NumpyFeatures, or None for the raw input x. The features are
    standardised first, so a network's output scale does not matter.
    """
    def features(flights):
        x = np.concatenate([d.x for d in flights])
        if phi is None:
            return x
        return phi.batch(x) if isinstance(phi, NumpyFeatures) else phi.features(x)

    def conditions(flights):
        return np.concatenate([np.full(len(d), labels.index(d.condition_index)) for d in flights])

    labels = sorted({d.condition_index for d in train_flights})
    f_train, f_test = features(train_flights), features(test_flights)
    k_train, k_test = conditions(train_flights), conditions(test_flights)
    mean, std = f_train.mean(0), f_train.std(0) + 1e-12
    f_train = torch.as_tensor((f_train - mean) / std)
    f_test = torch.as_tensor((f_test - mean) / std)
    probe = FeatureNet(f_train.shape[1], (20,), len(labels), seed=seed)
    optimizer = torch.optim.Adam(probe.parameters(), lr=1e-2)
    generator = torch.Generator().manual_seed(seed)
    target = torch.as_tensor(k_train)
    for _ in range(steps):
        batch = torch.randint(len(f_train), (512,), generator=generator)
        loss = torch.nn.functional.cross_entropy(probe(f_train[batch]), target[batch])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        return float((probe(f_test).argmax(1) == torch.as_tensor(k_test)).double().mean())

# %% [markdown]
# The first way of training below, *pooled*, needs two helpers: all flights as one flight of
# one condition, and a configuration that gives it as many steps of $\phi$ as the others get.

# %%
def pooled(flights):
    """All flights as one long flight of one condition: one a for everything."""
    x, y = np.concatenate([d.x for d in flights]), np.concatenate([d.y for d in flights])
    return [SubDataset("pooled", 0, np.arange(len(x), dtype=float), x, y)]


def pooled_config(config, n_flights):
    """As many steps of phi, and checks as often in steps, as the per-flight runs get."""
    return replace(config, alpha=0.0, epochs=n_flights * config.epochs,
                   validate_every=n_flights * config.validate_every)

# %% [markdown]
# ### Three ways to train a representation
#
# 1. **Pooled**: one coefficient matrix for all conditions, i.e. plain regression
#    $y \approx \phi(x)\, a$. Nothing stops $\phi$ from reading the condition out of $x$.
# 2. **Meta-learning, $\alpha = 0$**: for every step, one flight of condition $k$; $a$ is
#    the clipped least-squares fit on a small *adaptation* batch of that flight, and $\phi$
#    is trained so that this $a$ predicts a separate *training* batch of the same flight
#    (drawn from a disjoint pool of its samples). The condition-specific part now has a
#    better place to go than the weights: $a$.
# 3. **DAIML, $\alpha > 0$** (eq. 3): the same, plus a discriminator $h$ that tries to tell
#    $k$ from $\phi(x)$, and a reward for $\phi$ when it fails:
#
# $$ \max_h \min_{\phi_m, a_{m,1..K}} \sum_{k=1}^K \sum_{i=1}^{N_k}
#    \Big( \lVert y^{(i)}_{m,k} - \phi_m(x^{(i)}_k)\, a_{m,k} \rVert^2
#    - \alpha\, \mathrm{CE}\big(h(\phi_m(x^{(i)}_k)), k\big) \Big). \qquad (3) $$
#
# One step of that loop, on one flight, is the library's `daiml_step`
# (`hmac_mini/learning/daiml.py`), as Neural-Fly runs it: $a$ from the adaptation batch by
# clipped least squares (Alg. 1, lines 11-13), the force loss on the training batch, one Adam
# step of $\phi$ on the force loss *minus* $\alpha$ times $h$'s cross-entropy, one Adam step of
# $h$ on its cross-entropy (on the features of the updated $\phi$, in the steps a coin picks),
# and the spectral-norm projection of $\phi$'s layers (Sec. III-B):

# %%
daiml_step_source = views.show_source(daiml_step)

# %% [markdown]
# `train_daiml` runs that step for every flight in a random order, once per epoch, and every few
# epochs scores $\phi$ on the validation flights; $\alpha = 0$ switches the discriminator's
# influence off. For the
# synthetic problem the discriminator learns ten times faster than Neural-Fly's (Adam 5e-3
# instead of 5e-4), so that there is something for the adversary to oppose; the pooled
# network (all flights as one) gets as many updates of $\phi$ as the others. Every run stops
# on its own validation flights (other flights of the training conditions, never the test
# flights): a check every 5 epochs, the best check kept, a stop after 20 checks without gain.

# %%
SYNTH_DAIML = DAIMLConfig(epochs=300, lr_h=5e-3)
synth_validation = two_source_flights(SYNTH_SPEC, seed=0, flight_seed=2, conditions=[0, 1, 2])
synth_runs = {
    "pooled": train_daiml(pooled(synth_train), pooled_config(SYNTH_DAIML, len(synth_train)),
                          validation=synth_validation, seed=0, progress=False),
    "alpha=0": train_daiml(synth_train, replace(SYNTH_DAIML, alpha=0.0),
                           validation=synth_validation, seed=0, progress=False),
    "alpha=0.1": train_daiml(synth_train, replace(SYNTH_DAIML, alpha=0.1),
                             validation=synth_validation, seed=0, progress=False),
}

# %% [markdown]
# Each network is scored on held-out flights: the discriminator's accuracy over its last 50
# epochs, the probe, and the error of the force predicted with $a$ fitted once, on the seen
# conditions and on the unseen condition 3.

# %%
synth_seen = [d for d in synth_test if d.condition_index < 3]
synth_models = {name: FeatureModel(run.phi) for name, run in synth_runs.items()}
synth_report = evaluate(synth_test, synth_models, window=64)
synth_probe = {"input x": probe_accuracy(None, synth_train, synth_seen)}
synth_table = {}
synth_rows = []
for name, run in synth_runs.items():
    synth_probe[name] = probe_accuracy(run.phi, synth_train, synth_seen)
    synth_table[name] = {
        "discriminator_accuracy": float(np.mean(run.history.discriminator_accuracy[-50:])),
        "probe_accuracy": synth_probe[name],
        "rmse_seen": bm.pooled_rmse(synth_report, f"{name}, fixed", ["cond0", "cond1", "cond2"]),
        "rmse_unseen": synth_report.rmse(f"{name}, fixed", "cond3"),
    }
    row = synth_table[name]
    disc = "-" if name == "pooled" else f"{row['discriminator_accuracy']:.2f}"
    synth_rows.append([name, disc, f"{row['probe_accuracy']:.2f}", f"{row['rmse_seen']:.3f}",
                       f"{row['rmse_unseen']:.3f}"])
views.show_table(synth_rows, ["model", "disc. acc.", "probe acc.", "RMSE seen", "RMSE cond3"],
                 caption="Synthetic problem, held-out flights, fixed a")
print(f"probe on the raw input x: {synth_probe['input x']:.2f}   "
      f"(chance 0.33; label noise {SYNTH_SPEC.noise_std})")

# %% tags=["remove-input"]
pooled_row, meta_row, adversary_row = (synth_table[name]
                                       for name in ("pooled", "alpha=0", "alpha=0.1"))
views.say(f"""
Read the table by columns.

* The **pooled** network carries most of the condition that its input does (the probe:
  {prose.number(synth_probe['pooled'], 2)} against {prose.number(synth_probe['input x'], 2)}),
  {'more than any' if synth_probe['pooled'] > max(synth_probe['alpha=0'], synth_probe['alpha=0.1'])
   else 'not more than every'} meta-learned network, and its force predictions are poor even on
  the training conditions: one $a$ for three conditions whose coefficients really differ.
  Adapting $a$ on a new flight cannot repair a representation that baked three conditions'
  forces into its weights.

* **Meta-learning** alone ($\\alpha = 0$) is what fixes the errors, on the seen conditions
  ({prose.number(meta_row['rmse_seen'], 3)} against the pooled
  {prose.number(pooled_row['rmse_seen'], 3)}) and on the unseen condition 3
  ({prose.number(meta_row['rmse_unseen'], 3)} against
  {prose.number(pooled_row['rmse_unseen'], 3)}):
  the per-condition $a$ gives the condition a place to go. Its features still hold some of the
  condition (probe {prose.number(synth_probe['alpha=0'], 2)}, chance 0.33): nothing forbids it.

* The **discriminator** ($\\alpha = 0.1$) does what eq. (3) asks: the accuracy of $h$ during
  training is held down towards chance ({prose.number(adversary_row['discriminator_accuracy'], 2)}
  over the last 50 epochs, against {prose.number(meta_row['discriminator_accuracy'], 2)}
  without the adversary), and the probe finds {'less' if synth_probe['alpha=0.1']
  < synth_probe['alpha=0'] else 'no less'} of the condition. But it does *not* lower the error on
  the unseen condition: {prose.number(adversary_row['rmse_unseen'], 2)} against
  {prose.number(meta_row['rmse_unseen'], 2)}. Invariance is a means, not the goal: a feature
  that happens to correlate with the condition can still be a useful feature.
""")

# %% tags=["remove-input"]
views.claim("meta-learning (alpha = 0) beats the pooled network on the seen and the unseen "
            "conditions", meta_row["rmse_seen"] < pooled_row["rmse_seen"]
            and meta_row["rmse_unseen"] < pooled_row["rmse_unseen"])
views.claim("the adversary holds the discriminator's accuracy below its accuracy without it",
            adversary_row["discriminator_accuracy"] < meta_row["discriminator_accuracy"])
views.claim("the adversary does not lower the error on the unseen condition",
            adversary_row["rmse_unseen"] >= meta_row["rmse_unseen"])

# %% [markdown]
# ## The book's flights
#
# Now the real thing: the 12 training flights of chapter 2 (nowind, wind1, wind2; quick mode
# has 6). The book's $\phi_m$ is trained once, in `hmac_mini/studies/book/models.py`, and
# chapters 5-7 fly this very model (the "NF" controller).
#
# ### Neural-Fly's loop, and where we differ on purpose
#
# `train_daiml` follows Neural-Fly's released code (`mlmodel.py` and its training notebook;
# read, never copied: their licence), and tests in `tests/learning/test_daiml.py` pin each
# property below so that it cannot drift again:
#
# * **The network.** $\phi_m$ computes $\dim a - 1 = 2$ learned features and appends a
#   constant 1 as the third, as Neural-Fly's `Phi_Net` does. A constant force per condition
#   is the first thing a wind changes; with the constant in $\phi$ the network's two outputs
#   are free for the *shape* of the force. Hidden layers: the HMAC paper's 30-40-30, not
#   Neural-Fly's 50-60-50: this book reproduces the paper, and its sizes are the ones it
#   states for $\phi_m$ (Sec. IV-C); our planar vehicle has 6 inputs where Neural-Fly's has 11.
# * **The classes of $h$** are the conditions, eq. (3)'s $k$ (three classes here), not the
#   flights. Neural-Fly gives each flight its own class, but its training set has one flight
#   per condition, so there the two are the same; with four flights per condition, flight
#   classes would ask $\phi_m$ to hide *which path* was flown, which is not the domain shift
#   eq. (3) is about. (`DAIMLConfig(classes="flight")` is Neural-Fly's choice, for comparison.)
# * **One step per flight per epoch, from disjoint pools.** Each flight is split once, at
#   random, into an adaptation pool and a training pool (in the proportion 32 : 256); every
#   epoch visits the flights in a random order and makes one step of $\phi_m$ per flight,
#   with its $a$ fitted on 32 samples of the flight's adaptation pool and scored on 256 of
#   its training pool. The fit is per *flight* (as the controller adapts per flight), the
#   discriminator's label per condition.
# * **The solve.** Neural-Fly inverts $\Phi^\top\Phi$ plainly. A 32-sample batch of ReLU
#   features can be singular, so we add a small ridge, but one that is relative to *each
#   feature's own* mean square (`hmac_mini/learning/lstsq.py`). A ridge relative to the trace
#   of $\Phi^\top\Phi$ (what this book used before) is dominated by the constant feature,
#   whose mean square is 1 while the learned ones are much smaller: it shrank the learned
#   features' coefficients, the gradient that would have grown them shrank too, and on two
#   of three seeds a learned feature collapsed. The per-feature ridge is scale-free feature
#   by feature; a test trains five seeds with it and checks each against the plain solve.
# * **Targets divided by their RMS** (kept on purpose): our vehicle's forces are tens of
#   millinewtons, Neural-Fly's newtons. In raw units the clip $\gamma = 10$ would never act
#   and $\alpha = 0.01$ times a cross-entropy near 1 would outweigh the force loss; relative
#   to the labels' RMS both mean what they mean on Neural-Fly's data.
# * **Spectral norms projected once at the start**, besides after every step (kept): for
#   these sizes PyTorch's initial weights are already under the bound, so it changes nothing
#   here; it makes the bound hold for every iterate whatever the sizes.
# * **Epochs chosen on validation flights.** Neural-Fly trains 1,000 epochs and keeps the
#   epoch-200 checkpoint. We hold the last flight of each condition out of training as a
#   validation flight (never a test flight) and measure the loop's own loss on it every 5
#   epochs, with $\phi_m$ frozen: 8 fixed pairs of batches per flight, drawn once from its
#   two pools, $a$ fitted on the 32 and the error measured on the 256 (relative to the
#   labels' mean square). We keep the best check's weights and stop after 20 checks without
#   improvement; the same measure on the training flights is the training curve.
#   The other settings are Neural-Fly's: $\alpha = 0.01$, Adam 5e-4 for $\phi$ and $h$, $h$
#   updated on half of the steps, $\gamma = 10$, spectral norm ≤ 2.

# %%
training = book_data.book_dataset("training", QUICK, OUT)
heldout = book_data.book_dataset("heldout", QUICK, OUT)
fit_flights, validation_flights = bm.validation_split(training)  # what book_models trains on
models = bm.book_models(QUICK, OUT, jobs=2)  # trains the three side by side, in two processes
nf = models["NF"]
daiml_history = read_daiml_history(nf.history["daiml"])
print(f"{len(training)} training flights, {sum(len(d) for d in training)} samples: "
      f"{len(fit_flights)} train, {len(validation_flights)} validate (the last of each condition); "
      f"{len(heldout)} held-out test flights in {sorted({d.condition for d in heldout})}")

# %% [markdown]
# What the NF model's training did: how long it ran, its loss on the training and the
# validation flights against the floor that label noise sets, and what its discriminator
# learned.

# %%
nf_epochs = len(daiml_history.loss_f)
print(f"NF model: ran {nf_epochs} epochs ({nf_epochs * len(fit_flights)} steps of phi), "
      f"kept epoch {daiml_history.best_epoch} (lowest validation loss); training loss "
      f"{np.mean(daiml_history.loss_f[-20:]):.3f} (relative to the labels' mean square)")
best_check_index = int(np.argmin(daiml_history.validation_loss))
print("validation loss (the loop's loss, phi frozen, relative): "
      f"first check {daiml_history.validation_loss[0]:.4f}, "
      f"best {min(daiml_history.validation_loss):.4f}; the same on the training flights "
      f"{daiml_history.train_check_loss[0]:.4f} -> "
      f"{daiml_history.train_check_loss[best_check_index]:.4f}")
label_noise_square = np.concatenate([(d.y - d.truth_m - d.truth_r) ** 2 for d in training])
label_square = np.concatenate([d.y**2 for d in training])
label_noise_share = np.mean(label_noise_square) / np.mean(label_square)
print(f"share of the labels' mean square that is label noise: {label_noise_share:.3f} "
      "(a floor for that loss)")
ce = np.asarray(daiml_history.discriminator_ce)
print(f"discriminator cross-entropy: first 10 epochs {ce[:10].mean():.4f}, "
      f"last 50 {ce[-50:].mean():.4f}; ln 3 = {np.log(3):.4f} (a uniform guess)")
print(f"discriminator accuracy: mean {np.mean(daiml_history.discriminator_accuracy):.3f} "
      "over all epochs")

# %% tags=["remove-input"]
v_loss, train_loss = daiml_history.validation_loss, daiml_history.train_check_loss
best_check = int(np.argmin(v_loss))
epochs_run, cap = len(daiml_history.loss_f), BOOK.daiml_epochs
views.say(f"""
Training is slow but steady. The validation loss falls from {prose.number(v_loss[0], 2)} at the
first check to {prose.number(min(v_loss), 2)}, above the floor of
{prose.number(label_noise_share, 2)} that label noise sets (three features per axis cannot follow
everything: chapter 4 is about what is left);
{f"the cap of {cap} epochs ended the run" if epochs_run >= cap
 else f"the run stopped after {epochs_run} of at most {cap} epochs"}
({epochs_run * len(fit_flights):,} steps of $\\phi$), and the best check is epoch
{daiml_history.best_epoch}. The training flights' curve follows the validation curve
({prose.number(train_loss[0], 2)} to {prose.number(train_loss[best_check], 2)} at the best
check): {'no sign of overfitting' if train_loss[best_check] > 0.8 * min(v_loss)
 else 'the training loss ends well below the validation loss'}; the recording shows both.
""")
views.claim("training lowers the validation loss", min(v_loss) < 0.9 * v_loss[0])
views.claim("the discriminator's accuracy stays at 1/3 and its cross-entropy at ln 3",
            abs(np.mean(daiml_history.discriminator_accuracy) - 1 / 3) < 0.01
            and abs(ce[:10].mean() - np.log(3)) < 0.01 and abs(ce[-50:].mean() - np.log(3)) < 0.01)

# %% [markdown]
# The exercises `daiml_loss` and `spectral_projection` ask for eq. 3's loss on one batch and
# for the projection. Set `HMAC_YOUR_CODE` to the folder of your exercise files and run this
# chapter again: the next cell takes one more step of the loop on the first training flight,
# from the trained $\phi_m$ (a copy) and a fresh $h$, gives your functions what the step's
# own got (the features of both batches, the targets, $h$'s logits; the layers after the
# Adam step) and shows where yours differ from the library's, if they do.

# %% tags=["remove-input"]
import copy

from hmac_mini.learning.daiml import start_daiml
from hmac_mini.your_code import compare_yours


def one_more_step(config, flight=0):
    """One step of the loop on a fit flight from the trained phi_m (a copy) and a fresh h, its
    batches the first points of the flight's pools: the inputs of eq. 3's loss (features and
    targets of both batches, h's logits, the class), the step's losses, and phi_m's layers
    after the step, projected (the loop's) and not (the same Adam step without projection)."""
    start = start_daiml(fit_flights, config, phi=copy.deepcopy(nf.networks["phi_m"]), seed=0)
    x, y, k = start.xs_t[flight], start.ys_t[flight], start.flight_class[flight]
    adapt, train = (torch.as_tensor(pool[:size]) for pool, size in
                    zip(start.pools[flight], (config.adapt_batch, config.train_batch)))
    with torch.no_grad():
        f_adapt, f_train = start.phi(x[adapt]), start.phi(x[train])
        inputs = [t.numpy() for t in (f_adapt, y[adapt], f_train, y[train],
                                      start.discriminator(f_train))] + [k]
    layers = {}
    for bound in (config.spectral_bound, np.inf):
        phi, h = copy.deepcopy(start.phi), copy.deepcopy(start.discriminator)
        optimisers = (torch.optim.Adam(phi.parameters(), lr=config.lr_phi),
                      torch.optim.Adam(h.parameters(), lr=config.lr_h))
        losses = daiml_step(phi, h, *optimisers, x, y, adapt, train, torch.full((len(train),), k),
                            replace(config, spectral_bound=bound), True)
        layers[bound] = [w.detach().numpy() for w in phi.parameters() if w.ndim > 1]
    return inputs, losses, layers


# %%
step_config = BOOK.hierarchical.daiml
step_inputs, (loss_f, loss_c, _), step_layers = one_more_step(step_config)
your_daiml = {
    "daiml_loss": compare_yours(
        "daiml_loss", "daiml_loss", [loss_f, loss_c, loss_f - step_config.alpha * loss_c],
        (*step_inputs, step_config.alpha, step_config.gamma, step_config.ridge),
        "the step's batches: [prediction, discriminator, total]"),
    "spectral_projection": compare_yours(
        "spectral_projection", "project_layer", step_layers[step_config.spectral_bound],
        lambda yours: [yours(w, step_config.spectral_bound) for w in step_layers[np.inf]],
        "phi_m's layers after the step's Adam step"),
}

# %% [markdown]
# The discriminator tells a story the paper does not: **its accuracy stays at 1/3 and its
# cross-entropy at ln 3**, a uniform guess, from the first epoch to the last (the lines
# above). It is not that DAIML drove it down to chance; it never got off chance. Is $h$ able
# to learn at all? The next cell trains a fresh $h$ exactly as the loop does (the same
# batches, Adam at 5e-4 on half of the steps) on NF's *frozen* features with $\alpha = 0$,
# so that nothing opposes it, and a probe with mixed batches reads the condition from the
# same features. Neural-Fly's loop makes the discriminator's task harder still: every update
# of $h$ sees a batch of *one* condition only, so its bias chases the last condition it saw.
# And with $\alpha = 0.01$ and a cross-entropy of about $\ln 3 \approx 1.1$, the adversarial
# term is about $0.01 \cdot 1.1 \approx 0.011$, far smaller than the force loss (above). On
# this data the adversarial term cannot matter; the next cell checks that it does not.
#
# So does $\alpha$ matter at all on our data? Train the same DAIML with $\alpha = 0$ and with
# $\alpha = 0.1$, and a pooled network, and let the validation loss and the probe decide.

# %%
alpha_runs = {
    name: train_daiml(fit_flights, replace(BOOK.daiml_alone, alpha=alpha),
                      validation=validation_flights, seed=BOOK.seed, progress=False)
    for name, alpha in (("alpha=0", 0.0), ("alpha=0.1", 0.1))
}
pooled_run = train_daiml(pooled(fit_flights), pooled_config(BOOK.daiml_alone, len(fit_flights)),
                         validation=validation_flights, seed=BOOK.seed, progress=False)
seen_heldout = [d for d in heldout if d.condition in TRAINING_CONDITIONS]
probe = {
    "input x": probe_accuracy(None, training, seen_heldout),
    "pooled": probe_accuracy(pooled_run.phi, training, seen_heldout),
    "alpha=0": probe_accuracy(alpha_runs["alpha=0"].phi, training, seen_heldout),
    "NF (alpha=0.01)": probe_accuracy(nf.networks["phi_m"], training, seen_heldout),
    "alpha=0.1": probe_accuracy(alpha_runs["alpha=0.1"].phi, training, seen_heldout),
}
for name, accuracy in probe.items():
    print(f"probe accuracy from {name:16s}: {accuracy:.2f}")
print(f"pooled: kept epoch {pooled_run.history.best_epoch}, best validation loss "
      f"{min(pooled_run.history.validation_loss):.4f}; "
      f"NF: {min(daiml_history.validation_loss):.4f}")
for name, run in alpha_runs.items():
    print(f"{name}: discriminator accuracy during training "
          f"{np.mean(run.history.discriminator_accuracy):.3f}, "
          f"kept epoch {run.history.best_epoch}, "
          f"best validation loss {min(run.history.validation_loss):.4f}")

# %%
# Can h learn at all? A fresh h, trained exactly as in DAIML's loop (same batches, Adam 5e-4 on
# half the steps), on NF's frozen features and with alpha = 0: nothing opposes it.
H_EPOCHS = 200 if QUICK else 600
frozen_accuracy = {
    "Neural-Fly's h (Adam 5e-4)": discriminator_on_frozen_features(
        nf.networks["phi_m"], fit_flights, BOOK.daiml_alone, epochs=H_EPOCHS, seed=BOOK.seed),
    "10x faster h (Adam 5e-3)": discriminator_on_frozen_features(
        nf.networks["phi_m"], fit_flights, replace(BOOK.daiml_alone, lr_h=5e-3),
        epochs=H_EPOCHS, seed=BOOK.seed),
}
for name, accuracy in frozen_accuracy.items():
    print(f"{name} on frozen NF features, alpha = 0: accuracy over the last 50 of {H_EPOCHS} "
          f"epochs {np.mean(accuracy[-50:]):.3f} "
          f"(chance 1/3; probe on the same features {probe['NF (alpha=0.01)']:.2f})")

# %% tags=["remove-input"]
trained_probes = {k: v for k, v in probe.items() if k != "input x"}
daiml_probes = [v for k, v in trained_probes.items() if k != "pooled"]
frozen = {k: float(np.mean(v[-50:])) for k, v in frozen_accuracy.items()}
best_validation = {"alpha = 0": min(alpha_runs["alpha=0"].history.validation_loss),
                   "0.01 (NF)": min(v_loss),
                   "0.1": min(alpha_runs["alpha=0.1"].history.validation_loss)}
h_gets_most = max(frozen.values()) - 1 / 3 > 0.5 * (probe["NF (alpha=0.01)"] - 1 / 3)
h_verdict = ("So $h$ is not the weak link: it gets most of what the probe reads, and"
             if h_gets_most else "Here $h$ gets less than half of what the probe reads (the run"
             " is short), so $h$'s training is part of the story; but")
views.say(f"""
Over the last 50 of {H_EPOCHS} epochs the fresh $h$ on NF's frozen features gets to
{' and '.join(f'{prose.number(a, 3)} ({name})' for name, a in frozen.items())}, against chance
0.333, and the probe with mixed batches reads the condition from the same features at
{prose.number(probe['NF (alpha=0.01)'], 2)}. {h_verdict} NF's features hold little of the
condition to begin with, far less than the input $x$ does (its probe:
{prose.number(probe['input x'], 2)}; the vehicle leans into the wind and its rotors work
differently).
""")

# %% tags=["remove-input"]
views.say(f"""
Every trained $\\phi$ holds much less of the condition than $x$
({wording.value_span(list(trained_probes.values()))}), and the differences *between* the trained
networks are not systematic: the pooled network's probe ({prose.number(probe['pooled'], 2)})
{'lies between those of the three DAIML runs'
 if min(daiml_probes) < probe['pooled'] < max(daiml_probes)
 else "lies outside the three DAIML runs' range"}. The discriminator's weight
moves the probe in no one direction and does not lower the validation loss
({', '.join(f'{prose.number(v, 4)}' for v in best_validation.values())} for $\\alpha$ = 0, 0.01
and 0.1; the pooled network's is {prose.number(min(pooled_run.history.validation_loss), 4)}; the
differences are those of where each run's early stop fell): with a discriminator stuck at
chance, the adversarial gradient carries no information. Unlike
on the synthetic problem, on our flights the domain shift is not visible in the representation
beyond the probe's own noise, and the adversary of eq. (3) does nothing measurable.
""")
views.claim("the condition is readable from x, and every trained phi holds much less of it",
            all(v < probe["input x"] - 0.05 for v in trained_probes.values()))
views.claim("the adversary does not lower the validation loss (alpha = 0 within 2 % of the best)",
            best_validation["alpha = 0"] < 1.02 * min(best_validation.values()))

# %% [markdown]
# ## Adapt, then predict
#
# What matters for control is whether the features let a few coefficients, fitted on the
# recent past, predict the near future. `hmac_mini.learning.evaluation` does exactly that on
# held-out flights (new paths, new latent realisations, and the unseen wind3): fit on the
# first 40 % of each flight, predict the rest, and never score a fit on its own samples.
#
# * *fixed*: $a$ fitted once on the adaptation part (the clip is a training device and is
#   not used here);
# * *streaming*: before each sample, $a$ is refitted on a trailing window of labels that ends
#   two samples back (the stencil needs two samples ahead). The window is SSML's $b$ = 2 s,
#   the time over which chapter 4's latent coefficients are assumed constant;
# * baselines: no model (zero), a constant force, and least squares on the raw inputs with a
#   constant ("linear x"), each fixed and streaming, so that every learned row has a baseline
#   adapted the same way.
#
# Here is the fixed fit written out for one wind3 flight, which is all `evaluate` does per
# flight and method:

# %%
EVAL_WINDOW = BOOK.hierarchical.ssml.window  # b = 200 samples = 2 s at 100 Hz
flight = next(d for d in heldout if d.condition == TEST_CONDITION)
n_adapt = int(round(0.4 * len(flight)))
phi = nf.features()["phi_m"].batch(flight.x)
# Alg. 1 line 11 (the clip of lines 12-13 unused)
a = fit_coefficients(phi[:n_adapt], flight.y[:n_adapt])
prediction = phi[n_adapt:] @ a  # eq. (14): f = blockdiag(phi_m) [a_x; a_z] = phi_m a
truth = (flight.truth_m + flight.truth_r)[n_adapt:]
print(f"a (features x axes):\n{a.round(4)}   ||a||_F = {np.linalg.norm(a):.3f} N per unit feature")
print(f"one wind3 flight ({flight.meta['trajectory']}): RMSE of the prediction against the label "
      f"{1000 * np.sqrt(np.mean((prediction - flight.y[n_adapt:]) ** 2)):.1f} mN, "
      f"against the true force {1000 * np.sqrt(np.mean((prediction - truth) ** 2)):.1f} mN")

# %% [markdown]
# Two numbers for one prediction. The label carries the stencil's noise (chapter 2; the
# label noise $\sigma_y$ printed with the table below), which no model can predict; against
# the label every method scores about $\sqrt{\text{error}^2 + \sigma_y^2}$, and the
# differences between methods shrink to a few tenths of a mN.
# Worse, the inputs are not independent of that noise (they hold the *measured* attitude
# that the label's rotor-force term uses, and the PID's previous command, which reacted to
# the measured velocity), so a model can predict a little of the noise and look better than
# it is. A simulator knows the true force, so we score the same predictions, fitted on the
# same labels, against it (`book_models.evaluate_against_truth`). On real flights only the
# first kind of score exists; here we show both.

# %%
eval_models = {"NF": nf.feature_model(), "pooled": FeatureModel(pooled_run.phi)}
by_label = evaluate(heldout, eval_models, window=EVAL_WINDOW)
by_truth = bm.evaluate_against_truth(heldout, eval_models, window=EVAL_WINDOW)
METHODS = ["zero", "constant, fixed", "constant, streaming", "linear x, fixed",
           "linear x, streaming", "pooled, fixed", "pooled, streaming", "NF, fixed",
           "NF, streaming"]
groups = {"train": TRAINING_CONDITIONS, "test": (TEST_CONDITION,)}
# The labels' own noise on the scored samples (the last 60 % of each flight), per group.
label_noise = {g: float(np.sqrt(np.mean(np.concatenate(
    [(d.y - d.truth_m - d.truth_r)[int(round(0.4 * len(d))):] ** 2
     for d in heldout if d.condition in conds]))))
    for g, conds in groups.items()}
print("label noise on the scored samples: "
      f"{1000 * label_noise['train']:.1f} mN (train conditions), "
      f"{1000 * label_noise['test']:.1f} mN (wind3)")
print(f"streaming window {EVAL_WINDOW} samples ({EVAL_WINDOW / bm.SAMPLE_RATE_HZ:.0f} s); "
      "errors in mN")

# %% [markdown]
# The table: every method's held-out error against the labels and against the true force, on
# the training conditions and on wind3, and the gap between the two scores.

# %%
heldout_errors = {}
error_rows = []
for method in METHODS:
    heldout_errors[method] = {
        "train_label": bm.pooled_rmse(by_label, method, TRAINING_CONDITIONS),
        "train_truth": bm.pooled_rmse(by_truth, method, TRAINING_CONDITIONS),
        "test_label": by_label.rmse(method, TEST_CONDITION),
        "test_truth": by_truth.rmse(method, TEST_CONDITION),
    }
    for g in groups:  # label score minus what it would be if the errors ignored the noise
        errors = heldout_errors[method]
        noise_free = float(np.hypot(errors[f"{g}_truth"], label_noise[g]))
        errors[f"{g}_leak"] = errors[f"{g}_label"] - noise_free
    e = {k: 1000 * v for k, v in heldout_errors[method].items()}
    error_rows.append([method, f"{e['train_label']:.1f}", f"{e['train_truth']:.1f}",
                       f"{e['train_leak']:+.1f}", f"{e['test_label']:.1f}",
                       f"{e['test_truth']:.1f}", f"{e['test_leak']:+.1f}"])
views.show_table(error_rows, ["method", "train: vs label", "train: vs true f", "train: gap",
                              "wind3: vs label", "wind3: vs true f", "wind3: gap"],
                 caption="Held-out RMSE [mN]; "
                         "gap = vs label minus sqrt((vs true f)^2 + (label noise)^2)")

# %% [markdown]
# The streaming window is a choice, and it matters: too short and the fit follows the label
# noise, too long and it cannot follow the force. We fixed it at SSML's 2 s before scoring,
# but rather than trust one value, here is every streaming method over a range of windows
# (against the true force; quick mode's shorter flights stop at 2 s).

# %%
WINDOWS = (50, 100, 200) if QUICK else (50, 100, 200, 400)
STREAMING = ["constant, streaming", "linear x, streaming", "pooled, streaming", "NF, streaming"]
window_sweep = {method: {"train": [], "test": []} for method in STREAMING}
for window in WINDOWS:
    report = (by_truth if window == EVAL_WINDOW
              else bm.evaluate_against_truth(heldout, eval_models, window=window))
    for method in STREAMING:
        window_sweep[method]["train"].append(bm.pooled_rmse(report, method, TRAINING_CONDITIONS))
        window_sweep[method]["test"].append(report.rmse(method, TEST_CONDITION))
views.show_table(
    [[method] + [f"{1000 * a:.1f} / {1000 * b:.1f}"
                 for a, b in zip(window_sweep[method]["train"], window_sweep[method]["test"])]
     for method in STREAMING],
    ["method"] + [f"window {w / bm.SAMPLE_RATE_HZ:.1f} s" for w in WINDOWS],
    caption="RMSE against the true force [mN], train conditions / wind3, per streaming window")

# %% tags=["remove-input"]
def mN(value):
    return prose.number(1000 * value, 1)


def best_window(method, key):
    """A streaming method's lowest error over the windows, and that window [s]."""
    j = int(np.argmin(window_sweep[method][key]))
    return window_sweep[method][key][j], WINDOWS[j] / bm.SAMPLE_RATE_HZ


e = heldout_errors
nf_best = {k: best_window("NF, streaming", k) for k in ("train", "test")}
(nf_train, nf_window), (nf_test, _) = nf_best["train"], nf_best["test"]
rivals = {k: min(min(window_sweep[m][k]) for m in ("constant, streaming", "linear x, streaming"))
          for k in ("train", "test")}
margin = {k: 1 - nf_best[k][0] / rivals[k] for k in rivals}
fixed_vs_linear = [e["NF, fixed"][g] / e["linear x, fixed"][g]
                   for g in ("train_truth", "test_truth")]
views.say(f"""
What the tables say, in this run:

* Against the labels, every method from a constant to the network sits within a few mN of the
  noise floor (the label noise printed above); against the true force the differences are
  large. From here on we quote errors against the true force.

* Streaming beats fixed for every representation: the force's coefficients change within a
  flight (the wind the vehicle meets, the latent drift of chapter 2), so a fit from the start of
  the flight goes stale. Adapting once is not enough; adaptation must go on.

* **Adapted once (fixed), the learned $\\phi_m$ is
  {'no better than' if min(fixed_vs_linear) > 1 else 'better than' if max(fixed_vs_linear) < 1
   else 'about as good as'} least squares on the raw inputs**:
  {mN(e['NF, fixed']['train_truth'])} against {mN(e['linear x, fixed']['train_truth'])} mN on the
  training conditions and {mN(e['NF, fixed']['test_truth'])} against
  {mN(e['linear x, fixed']['test_truth'])} mN on wind3.
""")

# %% tags=["remove-input"]
views.say(f"""
* **At the {prose.number(EVAL_WINDOW / bm.SAMPLE_RATE_HZ, 0)} s window it
  {'loses' if e['NF, streaming']['train_truth'] > e['linear x, streaming']['train_truth']
   else 'wins'}
  streaming too**: {mN(e['NF, streaming']['train_truth'])} against
  {mN(e['linear x, streaming']['train_truth'])} mN (training conditions) and
  {mN(e['NF, streaming']['test_truth'])} against {mN(e['linear x, streaming']['test_truth'])} mN
  (wind3).

* Only at its best window does $\\phi_m$ win: refitted over {prose.number(nf_window, 1)}
  s it predicts the force to {mN(nf_train)} mN on the training conditions and
  {mN(nf_test)} mN on wind3, below the best a streaming constant or the streaming raw
  inputs reach at any window ({mN(rivals['train'])} / {mN(rivals['test'])} mN). The margin is
  {wording.value_span([100 * m for m in margin.values()], 0)} %, and it needs the window tuned
  for it; the wind met by the vehicle changes within a second (chapter 2), and three
  coefficients refitted over 2 s lag behind it, where six raw inputs and a constant can follow
  more of it.
""")

# %% tags=["remove-input"]
views.say(f"""
* The pooled network predicts nearly as well as DAIML's on our flights
  ({mN(min(window_sweep['pooled, streaming']['train']))} /
  {mN(min(window_sweep['pooled, streaming']['test']))} mN at its best window, against
  {mN(nf_train)} / {mN(nf_test)} mN): the per-condition fits of
  meta-learning buy little here, unlike on the synthetic problem, where the conditions differ
  much more in their coefficients.

* The noise leak, measured. If a method's errors had nothing to do with the label noise, its
  score against the labels would be $\\sqrt{{\\text{{truth score}}^2 + \\text{{noise}}^2}}$;
  the "gap" column is the label score minus that. It is near zero or positive for the learned
  features and constants and clearly negative for the raw inputs
  ({mN(e['linear x, fixed']['train_leak'])} mN fixed, {mN(e['linear x, streaming']['train_leak'])}
  mN streaming, training conditions): least squares on $x$ predicts part of the label *noise*,
  and against the labels alone it would look better than it is.
""")
views.claim("streaming beats fixed for every representation", all(
    e[f"{m}, streaming"][f"{g}_truth"] < e[f"{m}, fixed"][f"{g}_truth"]
    for m in ("constant", "linear x", "pooled", "NF") for g in ("train", "test")))
views.claim("adapted once, the learned phi_m is within 15 % of the raw inputs",
            all(abs(r - 1) < 0.15 for r in fixed_vs_linear))
views.claim("at its best window phi_m beats the best streaming constant and raw inputs",
            all(m > 0 for m in margin.values()))
views.claim("the raw inputs predict part of the label noise (a negative gap)",
            all(e["linear x, streaming"][f"{g}_leak"] < -0.0005 for g in ("train", "test")))

# %% [markdown]
# ## The picture
#
# The recording shows the discriminator's accuracy per epoch on the synthetic problem (with
# and without the adversary), the book's DAIML loss and discriminator cross-entropy next to
# ln 3, the NF model's learning curves (the loop's loss on the training and on the
# validation flights at every check, under `/plots/learning`), the probe accuracies, and the
# held-out errors against the true force for the training conditions and for wind3. Time
# series run on the `epoch` timeline.

# %%
BAR_METHODS = ["zero", "constant, streaming", "linear x, fixed", "linear x, streaming",
               "pooled, streaming", "NF, fixed", "NF, streaming"]
with views.open_recording("03_daiml", OUT) as rec:
    for name, entity in (("alpha=0", "alpha_0"), ("alpha=0.1", "alpha_0_1")):
        accuracy = synth_runs[name].history.discriminator_accuracy
        views.log_sequence(rec, f"synthetic/{entity}", accuracy, "epoch",
                           names=[f"h accuracy, {name}"])
    views.log_sequence(rec, "synthetic/chance", np.full(SYNTH_DAIML.epochs, 1 / 3), "epoch",
                       names=["chance"])
    views.log_sequence(rec, "daiml/loss_f", daiml_history.loss_f, "epoch",
                       names=["force loss (relative)"])
    views.log_sequence(rec, "daiml/discriminator_ce", daiml_history.discriminator_ce, "epoch",
                       names=["h cross-entropy"])
    views.log_sequence(rec, "daiml/ln3", np.full(len(ce), np.log(3)), "epoch",
                       names=["ln 3 (uniform guess)"])
    views.log_bars(rec, "probe", list(probe.values()), labels=list(probe))
    for entity, key in (("errors/train", "train_truth"), ("errors/wind3", "test_truth")):
        views.log_bars(rec, entity, [1000 * heldout_errors[m][key] for m in BAR_METHODS],
                       labels=BAR_METHODS)
    # Learning curves of the NF model: the adapt-then-predict loss on the training flights
    # and on the validation flights, at every check.
    views.log_sequence(rec, "learning/train", daiml_history.train_check_loss, "epoch",
                       steps=daiml_history.check_epochs, names=["training flights"])
    views.log_sequence(rec, "learning/validation", daiml_history.validation_loss, "epoch",
                       steps=daiml_history.check_epochs, names=["validation flights"])
    rec.blueprint(blueprints.chapter3())
print("probe bars:", "; ".join(probe))
print("error bars:", "; ".join(BAR_METHODS))
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
views.figure(rec.path, view="synthetic: discriminator accuracy per epoch",
             caption="Synthetic problem: the discriminator's accuracy per epoch with and without "
                     "its loss term (alpha), against chance: where it can learn, alpha pushes the "
                     "condition out of the features.",
             alt="Discriminator accuracy curves for alpha=0 and alpha=0.1 and a flat chance line.")
views.figure(rec.path, view="book data: DAIML loss and discriminator",
             caption="The book's flights: DAIML's force loss falls while the discriminator's "
                     "cross-entropy stays at ln 3, the uniform guess: it never leaves chance.",
             alt="A falling loss curve, a cross-entropy curve and a flat ln 3 line over epochs.")

# %% [markdown]
# ## Summary
#
# * A shared $\phi_m$ with a few coefficients per condition puts the condition where a
#   controller can re-estimate it: in $a$. The coefficients are a (clipped) least-squares fit.
# * Left alone (pooled), a network memorises the condition from $x$ where the conditions
#   differ enough (the synthetic problem); meta-learning's per-condition least squares fixes
#   the errors that causes. The discriminator of eq. (3) lowers the condition content
#   further where it can learn, without lowering the error on a new condition there.
# * On the book's flights, with Neural-Fly's loop (one condition per batch), the
#   discriminator never leaves chance, a fresh one on frozen features barely leaves it, and
#   $\alpha$ makes no measurable difference; the pooled network does nearly as well as DAIML's.
# * Scored honestly (adapt on the past, predict the future, against the true force),
#   adapting online beats adapting once for every representation. **Least squares on the
#   raw inputs is as good as the learned $\phi_m$** adapted once, and better streaming at
#   2 s; only refitted over its best, short window does $\phi_m$ predict the force better
#   than the best streaming raw inputs (by the margin above), on the training conditions and
#   on the unseen wind3.
# * Against the noisy labels all of this is nearly invisible, and partly inverted: a
#   simulator's true force is worth using while we have it.
#
# ## Exercises
#
# **Graded** (in `exercises/`, with points, public checks you can run and hidden checks your
# instructor runs; the book's Exercises page tells how):
#
# * `ridge_lstsq` (10 points): the clipped ridge least squares of Alg. 1 lines 11-13. Check your
#   work with `python -m exercises check ridge_lstsq`.
# * `spectral_projection` (6 points): the spectral-norm projection of one layer. Check your work
#   with `python -m exercises check spectral_projection`.
# * `daiml_loss` (9 points): eq. 3 for one batch: the prediction term and the discriminator
#   term. Check your work with `python -m exercises check daiml_loss`.
#
# **To think about** (not graded):
#
# 1. Give the book's discriminator Adam 5e-3 and update it on every step
#    (`DAIMLConfig(lr_h=5e-3, h_update_probability=1.0)`). Does its accuracy leave 1/3 now?
#    Does the probe change?
# 2. Set `condition_input_shift=0` in the synthetic problem. Which column of the first table
#    changes most, and why?
# 3. Score the NF model with streaming windows of 0.5 s, 1 s and 5 s. Which axis prefers a
#    short window, which a long one? Connect the answer to chapter 2's time scales.

# %% [markdown]
# ## Appendix: Neural-Fly's real flights
#
# Everything above is simulated. Neural-Fly published real flight logs of a 2.6 kg
# quadrotor in a wind tunnel (github.com/aerorobotics/neural-fly, folder `data/`): 50 Hz,
# inputs $x = [v, q, \text{pwm}/1000]$ (11 numbers) and the measured residual force `fa`,
# one CSV per flight with the wind condition in its name (`data/experiment` holds 30
# figure-8 flights: 5 conditions × 6 controllers). Their licence allows personal and
# educational use only, so this book never ships or downloads them: clone that repository
# yourself and set `NEURALFLY_DATA` to one of its data folders. Without it, this appendix
# runs on *synthetic* files written in the same format (`neuralfly.write_synthetic_csv`:
# drag in a wind along x, a slowly drifting offset, noise), so the numbers below are the
# synthetic files' unless you point it at the real flights.
#
# The comparison is like with like (`python -m hmac_mini.neuralfly --data DIR` runs the same
# from the command line): the same adapt-then-predict protocol for every row; a constant and
# least squares on the 11 raw inputs ("linear x"), each fixed *and* streaming, next to DAIML
# and HMAC fixed and streaming; the streaming window in samples (64 = 1.28 s at 50 Hz); the
# strongest wind held out whole (`--split condition`; `--split flight` holds out each
# condition's last flight instead); the epochs chosen on validation flights taken out of the
# training ones; several training seeds, with their spread.

# %%
import os
from pathlib import Path

from hmac_mini.studies.neuralfly import logs as neuralfly
from hmac_mini.studies.neuralfly import command as neuralfly_command

real_data = os.environ.get(neuralfly.ENV_VAR, "")
if real_data and Path(real_data).is_dir():
    nf_folder, nf_source = Path(real_data), "Neural-Fly's flights"
else:
    nf_folder, nf_source = OUT / "neuralfly_synthetic", "synthetic files in Neural-Fly's format"
    for i, condition in enumerate(["nowind", "20wind", "35wind", "50wind"]):
        for k in range(2):  # two flights per condition: one trains, one validates
            neuralfly.write_synthetic_csv(nf_folder, condition, n_samples=1500, seed=10 * i + k,
                                          name_prefix=f"synthetic_figure8_m{k}")
print(f"{nf_source} (quick: {QUICK})")
real_comparison = neuralfly_command.run(["--data", str(nf_folder), "--no-progress"]
                                        + (["--quick"] if QUICK else []))

# %% tags=["remove-input"]
def held_out(method):
    """Mean held-out RMSE [N] over the training seeds, with the spread if there are several."""
    values = np.array([r.rmse(method) for r in real_comparison.held_out])
    spread = f" ± {prose.number(values.std(), 3)}" if len(values) > 1 else ""
    return f"{prose.number(values.mean(), 3)}{spread} N"


ranked = sorted(real_comparison.held_out[0].methods, key=real_comparison.mean_rmse)
views.say(f"""
**Which method wins.** On {nf_source}, **{real_comparison.winner}**: {held_out(ranked[0])} held
out (mean over {len(real_comparison.held_out)} training seed(s)), ahead of
{'; '.join(f'{m} ({held_out(m)})' for m in ranked[1:4])}.
""")

# %% [markdown]
# The synthetic files are made of drag in the relative wind plus a drifting offset, which a
# linear model refitted on a 1.28 s window follows nearly exactly, so on them this is a fair
# test of the machinery and not of the learning. On Neural-Fly's own figure-8 flights, runs
# made while this book was written (with an earlier version of this code and a fixed linear
# baseline only) found least squares on the raw inputs ahead of DAIML and HMAC too. This
# version, with the streaming baseline beside it, has not been run on the real flights for
# this book (their licence keeps them out of it); point `NEURALFLY_DATA` at your clone, and the
# table above, with its last line naming the winner, is the answer for the real data.

# %% tags=["remove-cell"]
RESULTS = {
    "claims": [c for c in prose.claims_made() if c["chapter"] in ("", "03_daiml")],
    "synthetic": synth_table,
    "synthetic_probe_x": synth_probe["input x"],
    "probe": probe,
    "discriminator_ce": {"first10": float(ce[:10].mean()), "last50": float(ce[-50:].mean()),
                         "ln3": float(np.log(3))},
    "discriminator_accuracy_mean": float(np.mean(daiml_history.discriminator_accuracy)),
    "alpha_runs_accuracy": {k: float(np.mean(r.history.discriminator_accuracy))
                            for k, r in alpha_runs.items()},
    "heldout_errors": heldout_errors,
    "label_noise": label_noise,
    "eval_window": EVAL_WINDOW,
    "windows": list(WINDOWS),
    "window_sweep": window_sweep,
    "nf_epochs": len(daiml_history.loss_f),
    "nf_best_epoch": daiml_history.best_epoch,
    "nf_validation": {"epochs": daiml_history.check_epochs,
                      "validation": daiml_history.validation_loss,
                      "train": daiml_history.train_check_loss},
    "frozen_discriminator": {k: float(np.mean(v[-50:])) for k, v in frozen_accuracy.items()},
    "probe_names": list(probe),
    "bar_methods": BAR_METHODS,
    "recording": str(rec.path),
    "neuralfly_source": nf_source,
    "neuralfly_winner": real_comparison.winner,
    "neuralfly_rmse": {m: real_comparison.mean_rmse(m)
                       for m in real_comparison.held_out[0].methods},
}
