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
# # 7. Experiments: Table I in simulation
#
# The paper's claim rests on one table (Table I) and one figure (Fig. 7): the tracking
# errors of PID, INDI, Neural-Fly (NF) and HMAC in four scenarios, with HMAC best
# everywhere, 26 % below NF on average and 21 % in the transfer. This chapter repeats that
# experiment in the simulator, with everything a single real flight cannot give: many
# seeds, the same wind and latent realisation for every controller (common random
# numbers), an oracle that knows the true force, and intervals on every number. Then it
# compares, honestly, what agrees with the paper and what does not, and why.
#
# It does so in two worlds (chapter 2). The **crooked-plate** world was designed to hold the
# paper's phenomenon, a latent force that is different on every flight and whose shape is not
# the wind's; chapter 8 measures, with ideal features and before any learned controller flew
# there, how much a perfect hierarchy could gain in it (its *headroom*). Its Table I is the
# book's main table. The **benign** world, the book's original, whose latent force lies in the
# manageable features' span, is the contrast, and most of the dissection below is done there.
# Each learned model is then trained from several seeds in each world, so that a difference
# between two networks can be told from the draw of one training run.
#
# **You will:** run the protocol (`hmac_mini/studies/experiment/protocol.py`), read our Table I
# beside the paper's in both worlds, look at the flights (the paper's Fig. 7) in rerun, take apart
# the result (the absolute scale, INDI, NF-C, the learned features, HMAC against NF, the
# transfer), put intervals over training seeds on it, and measure how much of the headroom
# learning takes (chapter 8 maps where a hierarchy could pay at all).

# %%
import dataclasses
import json

import numpy as np

from hmac_mini.machine import describe
from hmac_mini import views
from hmac_mini.studies.experiment import protocol as experiment
from hmac_mini.studies.experiment import training_seed_results, training_seeds
from hmac_mini.control.factory import CONTROLLER_NAMES
from hmac_mini.world.params import SensorParams
from hmac_mini.parallel import default_jobs
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.views import prose, study_blueprints
from hmac_mini.studies.experiment import wording
from hmac_mini.studies.headroom.results import HeadroomResults
from hmac_mini.studies.seed_statistics import geometric_mean

QUICK = quick_mode()
OUT = output_dir()  # recordings, cached data and the experiment's folders go here
# Flights run in lockstep batches, one batch per worker process and core; the numbers do not
# depend on it. The workers are fresh interpreters that import only the library, never this script.
JOBS = default_jobs()
config = experiment.default_config(QUICK)
print(f"{'quick' if QUICK else 'full'} mode: {len(config.seeds)} seeds, "
      f"{config.duration:g} s flights, the first {config.transient:g} s skipped; "
      f"{JOBS} worker process(es)")

# %% [markdown]
# ## The protocol
#
# As in the paper (Sec. IV-C/D): the features were trained by chapters 3 and 4 on PID
# flights in *no wind*, *wind 1* and *wind 2* with air plate type 1; they are not retrained
# here. Every controller flies in the unseen *wind 3*:
#
# | scenario | path | air plate | new to the models |
# |---|---|---|---|
# | Figure 8 | figure-8, 1.0 m x 0.5 m | type 1 | the wind |
# | Wave | wave, 0.8 m x 0.8 m | type 1 | the wind, the path |
# | Figure8-transfer | figure-8 | type 2 | the wind, the plate |
# | Wave-transfer | wave | type 2 | the wind, the path, the plate |
#
# In each world the plates are that world's (the crooked-plate world flies plate type 2, re-fitted
# before every flight, and transfers to a re-fitted type 1), the models are those trained on
# that world's training flights (chapters 3-4), and the adaptive controllers fly that world's
# gains (chapter 5). The controllers are chapter 5's (`hmac_mini/control/factory.py`), on one
# harness with one set of gains fixed from physics before any flight: **PID**; **INDI**, which
# cancels the filtered measured residual directly; **NF-C**, eqs. 6-8 with a constant feature
# (adaptation without learning); **NF**, eqs. 6-8 with DAIML's $\phi_m$; **HMAC**, with
# $\phi_m$ and $\phi_r$; and the **oracle**, eq. 6 handed the simulator's true force, the
# limit of this controller structure. Two *diagnostic* controllers, not in Table I, help
# take the HMAC-NF comparison apart later: **NF5** (one block of five DAIML features, as
# many as HMAC's 3 + 2) and **HMAC-phi_m** (HMAC's own $\phi_m$ without its $\phi_r$).
#
# The measure is Table I's mean-square error of the position, $\text{MSE} =
# \overline{\|p - p_d\|^2}$, over each flight after the start-up transient, and its root
# (RMSE). Each cell is a mean over seeds with a 95 % Student-t interval. Because a seed
# gives every controller the same wind gusts, battery, draft and sensor noise, two
# controllers are compared *per seed*: the ratio of their MSEs, summarised by its
# geometric mean with a t-interval on the logarithms.

# %% [markdown]
# ## Table I in the crooked-plate world
#
# The six controllers of Table I and NF5, over the same seeds, in the world designed for the
# hierarchy:

# %%
MAIN_WORLD = experiment.TABLE_I_WORLD  # "crooked-plate"
MAIN_CONTROLLERS = CONTROLLER_NAMES + ("NF5",)
main = experiment.run_experiment(
    config, controllers=MAIN_CONTROLLERS, jobs=JOBS, world=MAIN_WORLD,
    out_dir=OUT / "07_experiments_crooked_plate", overwrite=True,  # the chapter's own folder
    recording_prefix="07_experiments_crooked_plate", recording_dir=OUT, models_dir=OUT)
views.show_markdown(main.table)
print(f"wall time {main.wall_s:.0f} s for {len(main.records)} flights")

# %%
scenarios = list(experiment.SCENARIO_NAMES)
main_ratios = {pair: main.ratios(pair) for pair in ("HMAC/NF", "NF5/NF")}
main_nf5_hmac = {s: experiment.paired_ratio(main.records, "NF5", "HMAC", s) for s in scenarios}
for s in scenarios:
    r, n5, p = main_ratios["HMAC/NF"][s], main_nf5_hmac[s], experiment.paper_ratio(s)
    paper = "NF crashed" if p is None else f"{p:.3f}"
    print(f"  {s:17s} HMAC / NF = {r['geometric_mean']:.3f} [{r['low']:.3f}, {r['high']:.3f}] "
          f"({r['wins']}/{r['n']} seeds better), paper {paper}; "
          f"NF5 / HMAC = {n5['geometric_mean']:.3f} [{n5['low']:.3f}, {n5['high']:.3f}]")
main_mse = {c: {s: main.mse(c, s) for s in scenarios} for c in MAIN_CONTROLLERS}
main_crashes = sum(main.crashes(c, s) for c in MAIN_CONTROLLERS for s in scenarios)
main_oracle_best = all(main.mse("oracle", s) == min(main.mse(c, s) for c in CONTROLLER_NAMES)
                       for s in scenarios)
main_pid_worst = all(main.mse("PID", s) == max(main.mse(c, s) for c in CONTROLLER_NAMES)
                     for s in scenarios)
main_indi_ahead = {s: main.mse("INDI", s) < min(main.mse("NF", s), main.mse("HMAC", s))
                   for s in scenarios}
print(f"crashes: {main_crashes}; oracle best everywhere: {main_oracle_best}; "
      f"PID worst everywhere: {main_pid_worst}")

# %% tags=["remove-input"]
views.say(f"""
Every learned controller in this table flies **one training draw** of its networks (training
seed 0); its intervals hold the spread over the {len(config.seeds)} flight seeds, not over
training, which the training-seed study below measures.
{prose.count_of(main_crashes, len(main.records)).capitalize()} flights crash; the oracle is best
in {'every scenario' if main_oracle_best else 'not every scenario'} and PID worst in
{'every scenario' if main_pid_worst else 'not every scenario'}. With this draw HMAC/NF is
{wording.listed(main_ratios['HMAC/NF'], 'HMAC')}: HMAC
{wording.verdict(main_ratios['HMAC/NF'], 'beats NF', 'loses to NF', 'is level with NF')}. The
paper's ratios are {', '.join(prose.number(experiment.paper_ratio(s)) for s in scenarios[:3])},
NF crashing on the wave-transfer. NF5, five DAIML features in one fast block, against HMAC:
NF5/HMAC {wording.value_span([r['geometric_mean'] for r in main_nf5_hmac.values()])}, NF5
{wording.verdict(main_nf5_hmac, 'better', 'worse', 'level with HMAC')}. INDI, with no learning at
all, has a lower mean MSE than both NF and HMAC in {wording.count_where(main_indi_ahead)}
({prose.number(1e6 * main.mse('INDI', 'figure8'), 2)} against HMAC's
{prose.number(1e6 * main.mse('HMAC', 'figure8'), 2)} mm² on the figure-8).
""")
views.claim("nothing crashes in the crooked-plate world", main_crashes == 0)
views.claim("the oracle is best and PID worst in every scenario of the crooked-plate world",
            main_oracle_best and main_pid_worst)

# %% tags=["remove-input"]
main_headroom = {p: HeadroomResults.frozen(MAIN_WORLD).summary.headroom(p)
                 for p in ("figure8", "wave")}
views.say(f"""
This world's headroom (chapter 8, frozen) is about 1:
{'; '.join(f'{p} {prose.ratio_interval(h)}' for p, h in main_headroom.items())}. A hierarchy
with perfect features could not gain much here, so whatever lead one learned controller has
over another here cannot be the hierarchy's structure. Whether it is the method or the draw of
one training run, the training seeds below tell.
""")
views.claim("the crooked-plate world's frozen ideal headroom is within 5 % of 1 on both paths",
            all(abs(h["geometric_mean"] - 1) < 0.05 for h in main_headroom.values()))

# %% [markdown]
# ## The contrast: the benign world
#
# The same protocol in the book's original world, with both diagnostic controllers. Most of
# this chapter's dissection is done here, where the models were first trained.

# %%
CONTROLLERS = CONTROLLER_NAMES + tuple(experiment.DIAGNOSTIC_CONTROLLERS)
result = experiment.run_experiment(
    config, controllers=CONTROLLERS, jobs=JOBS, world="benign",
    # the chapter's own folder, rewritten on every run
    out_dir=OUT / "07_experiments", overwrite=True,
    recording_prefix="07_experiments", recording_dir=OUT, models_dir=OUT)
views.show_markdown(result.table)
print(f"wall time {result.wall_s:.0f} s for {len(result.records)} flights")

# %% [markdown]
# ## What agrees with the paper
#
# Collect the facts the discussion needs, in the benign world: the mean MSE of every cell, the
# crashes, and the paired ratios.

# %%
mse = {c: {s: result.mse(c, s) for s in scenarios} for c in CONTROLLERS}
crashes = sum(result.crashes(c, s) for c in CONTROLLERS for s in scenarios)
ratio = {pair: {s: result.ratios(pair)[s]["geometric_mean"] for s in scenarios}
         for pair in result.pairs}
table_rows = [c for c in CONTROLLERS if c not in experiment.DIAGNOSTIC_CONTROLLERS]
oracle_best = all(result.mse("oracle", s) == min(result.mse(c, s) for c in table_rows)
                  for s in scenarios)
pid_worst = all(result.mse("PID", s) == max(result.mse(c, s) for c in table_rows)
                for s in scenarios)
pid_factor = min(result.mse("PID", s) / max(result.mse(c, s) for c in table_rows if c != "PID")
                 for s in scenarios)
learned_beat_nfc = all(result.mse(c, s) < result.mse("NF-C", s) for c in ("NF", "HMAC")
                       for s in scenarios)
print(f"crashes: {crashes} of {len(result.records)} flights")
print(f"the oracle is best in every scenario: {oracle_best}; "
      f"PID is worst in every scenario: {pid_worst}, "
      f"by a factor of at least {pid_factor:.0f} over the next worst")
print("NF and HMAC both beat NF-C (adaptation without learning) in every scenario: "
      f"{learned_beat_nfc}")
for s in scenarios:
    print(f"  {s:17s} NF / NF-C = {result.mse('NF', s) / result.mse('NF-C', s):.2f}, "
          f"HMAC / NF-C = {result.mse('HMAC', s) / result.mse('NF-C', s):.2f}")
views.claim("NF and HMAC beat NF-C in every scenario (learning pays)", learned_beat_nfc)
views.claim("PID is worst in every scenario, by more than an order of magnitude in MSE",
            pid_worst and pid_factor > 10)
views.claim("the oracle is best in every scenario", oracle_best)
views.claim("nothing crashes in the benign world", crashes == 0)

# %% [markdown]
# Three things agree with the paper. **Learning pays**: NF and HMAC, which adapt the
# coefficients of learned features, beat NF-C, which adapts a constant force, in every
# scenario (though INDI, below, does about as well without learning). **PID is far
# behind** everything that models the disturbance. And the simulator adds what the paper
# cannot have, the **oracle**: best everywhere, and by a clear margin, so there is room
# left between the learned controllers and what this controller structure could do with
# a perfect force estimate.
#
# ## Where we differ, and why
#
# **The absolute scale.** Our errors are millimetres; the paper's numbers are 0.027 to
# 0.312 "mean-square error" without a unit. In m$^2$ they would be RMS errors of 16 to
# 56 cm, far larger than the few centimetres Neural-Fly reports for the same kind of
# vehicle, so they are more likely errors in metres. Then our simulated quadrotor tracks
# about ten times better than the real one: its state estimate is perfect but for white
# noise, its rotors have no dynamics unless asked for, there is no vibration, no radio
# latency, no flexible frame. Only orderings and ratios can be compared, and even those
# with care. For the same reason **nothing crashes** here, while on the real vehicle PID and
# INDI crashed on the wave: the simulated wind's force (a few tens of millinewtons on a
# 0.4 N vehicle) never comes near the thrust margin.
#
# **INDI.** In the paper INDI is the worst controller on the figure-8 (0.312, worse than
# PID's 0.251) and crashes on the wave, which the paper puts down to the IMU's noisy
# acceleration and the low-pass filter it forces. Here INDI beats NF-C in every scenario,
# and NF too. Paired by seed, INDI's MSE over the adaptive controllers':

# %%
indi_beats_nfc = all(result.mse("INDI", s) < result.mse("NF-C", s) for s in scenarios)
indi_pairs = {c: {s: experiment.paired_ratio(result.records, "INDI", c, s) for s in scenarios}
              for c in ("NF-C", "NF", "HMAC")}
for s in scenarios:
    print(f"  {s:17s} " + ", ".join(f"INDI / {c} = {r[s]['geometric_mean']:.2f} "
                                    f"[{r[s]['low']:.2f}, {r[s]['high']:.2f}]"
                                    for c, r in indi_pairs.items()))
print(f"INDI beats NF-C in every scenario: {indi_beats_nfc}")

# %% tags=["remove-input"]
indi_clear = all(r[s]["high"] < 1.0 for r in indi_pairs.values() for s in scenarios)
views.say(f"""
In this run INDI's MSE is {wording.change_span(indi_pairs['NF-C'])}
{wording.side(indi_pairs['NF-C'], 'below', 'above', 'either side of')} NF-C's,
{wording.change_span(indi_pairs['NF'])}
{wording.side(indi_pairs['NF'], 'below', 'above', 'either side of')}
NF's and {wording.change_span(indi_pairs['HMAC'])}
{wording.side(indi_pairs['HMAC'], 'below', 'above', 'either side of')} HMAC's,
{'every interval below 1' if indi_clear else 'not every interval clear of 1'}.
""")
views.claim("INDI beats NF-C in every scenario", indi_beats_nfc)
views.claim("INDI beats NF in every scenario", wording.side(indi_pairs["NF"], True, False, False))

# %% [markdown]
# The simulator has no accelerometer and so no IMU vibration: the acceleration comes from
# differencing the motion-capture velocity, whose 5 mm/s white noise leaves the filtered
# label with 6 mN of noise. With so clean a label, cancelling it directly (INDI) is hard to
# beat, and NF-C is INDI with one more lag: chapter 5 showed that its estimate is a
# first-order filter of the same label at about 50 rad/s. The learned features win back
# part of what that lag costs, not all of it. The
# paper's explanation may well be right for its vehicle; this simulator cannot test it,
# because it does not model the noise that hurts INDI alone. What it *can* vary is the
# noise that reaches every controller: the velocity noise, which enters both the feedback
# and the label. The adaptive controllers are told the noise (their $R$ is computed from
# it, chapter 5), INDI keeps its 5 Hz filter:

# %%
NOISE_FACTORS = (1, 3, 10)
base = SensorParams()
noise_specs = [experiment.ExperimentScenario(
                   f"velocity-noise-x{k}", "figure8", "type1", label=f"noise x{k}",
                   sensors=dataclasses.replace(base, velocity_noise=k * base.velocity_noise))
               for k in NOISE_FACTORS]
noise_config = experiment.default_config(QUICK, n_seeds=3 if QUICK else 10,
                                         duration=12.0 if QUICK else 30.0)
noise_controllers = ("INDI", "NF-C", "NF", "HMAC", "oracle")
noise = experiment.run_experiment(noise_config, controllers=noise_controllers,
                                  scenarios=noise_specs, jobs=JOBS,
                                  out_dir=OUT / "07_experiments_noise", overwrite=True,
                                  recordings=False, models_dir=OUT)
noise_mse = {c: [noise.mse(c, spec.name) for spec in noise_specs] for c in noise_controllers}
print(f"figure-8 MSE [mm^2], mean over {len(noise_config.seeds)} seeds "
      f"of {noise_config.duration:g} s:")
print("           " + "".join(f"{'x' + str(k):>10s}" for k in NOISE_FACTORS))
for c, values in noise_mse.items():
    print(f"  {c:8s} " + "".join(f"{1e6 * v:10.2f}" for v in values))
indi_best_at_high_noise = (noise_mse["INDI"][-1]
                           < min(noise_mse[c][-1] for c in ("NF-C", "NF", "HMAC")))
noise_growth = {c: v[-1] / v[0] for c, v in noise_mse.items()}
views.claim("with more velocity noise INDI falls behind less than the adaptive controllers",
            all(noise_growth["INDI"] < noise_growth[c] for c in ("NF-C", "NF", "HMAC")))

# %% [markdown]
# More velocity noise does *not* make INDI fall behind; it falls behind less than the
# adaptive controllers. Their gain tuning does what chapter 5 said: a larger $R$ lowers
# their adaptation bandwidth, their estimates lag the changing force, and the lag costs
# more tracking than INDI's noise does. So in this simulator the paper's INDI result is not
# reproduced, in either direction of the noise. That is a limit of the simulator (no IMU),
# and a warning about reading Table I's INDI row as a property of the method.
#
# **NF in the non-uniform wind.** The paper finds NF struggling on the wave along the axis
# across the fans, "because in DAIML the wind condition remains constant" while the fans'
# wind is not. Our planar analogue is the vertical axis, across the three jets. Per axis:

# %%
axis_rmse = {c: {s: (1e3 * result.mean(c, s, "rmse_x_m"), 1e3 * result.mean(c, s, "rmse_z_m"))
                 for s in scenarios} for c in CONTROLLERS if c != "PID"}  # [mm], (x, z)
for c in ("NF-C", "NF", "HMAC", "oracle"):
    print(f"  {c:7s} " + "  ".join(f"{s}: x {x:.2f} / z {z:.2f} mm"
                                   for s, (x, z) in axis_rmse[c].items() if "wave" in s))
print("vertical over horizontal RMSE, z / x:")
for c, per in axis_rmse.items():
    print(f"  {c:10s} " + "  ".join(f"{s}: {z / x:.2f}" for s, (x, z) in per.items()))
nf_z_over_hmac_z = {s: axis_rmse["NF"][s][1] / axis_rmse["HMAC"][s][1] for s in scenarios}

# %% tags=["remove-input"]
z_over_x = {c: {s: z / x for s, (x, z) in per.items()} for c, per in axis_rmse.items()}
wave_z_over_x = [z_over_x[c][s] for c in z_over_x for s in scenarios if "wave" in s]
learned_under_half = all(z_over_x[c][s] < 0.5 for c in ("NF", "HMAC", "NF5", "HMAC-phi_m")
                         for s in ("figure8", "figure8-transfer"))
mm = {c: [prose.number(v, 2) for v in axis_rmse[c]["wave"]] for c in ("NF", "HMAC", "NF5")}
nf_alike = all(abs(z_over_x["NF"][s] - z_over_x["HMAC"][s]) < 0.05
               for s in ("wave", "wave-transfer"))
nf_direction = "larger" if z_over_x["NF"]["wave"] > z_over_x["HMAC"]["wave"] else "smaller"
nf_vs_hmac = ("NF's and HMAC's alike" if nf_alike
              else f"NF's relatively {nf_direction} than HMAC's")
views.say(f"""
On the figure-8s every learned controller's vertical error is
{'under' if learned_under_half else 'not everywhere under'} half its error along the wind. On
the waves, which cross the jets, every controller's vertical error is relatively larger: in this
run {wording.value_span(wave_z_over_x)} of its horizontal error for every controller but PID,
{nf_vs_hmac} ({mm['NF'][1]} and {mm['HMAC'][1]} mm against {mm['NF'][0]} and
{mm['HMAC'][0]} mm on the wave), NF5's {mm['NF5'][1]} against {mm['NF5'][0]} mm.
""")
views.claim("on the figure-8s every learned controller's vertical error is under half its "
            "horizontal one", learned_under_half)
views.claim("on each wave every controller's z/x error ratio is larger than on its figure-8",
            all(per["wave"] > per["figure8"] and per["wave-transfer"] > per["figure8-transfer"]
                for per in z_over_x.values()))

# %% tags=["remove-input"]
fast_a_m = ("$\\hat a_m$ is adapted in flight at a bandwidth near 8 Hz for a unit feature "
            "(chapter 5), fast enough to follow the wind the vehicle meets as it crosses the jets")
draw_note = ("the training-seed study below shows how much such a property of one trained "
             "network is the draw")
if nf_alike:
    views.say(f"""The paper's NF that struggles across the fans does not show here: {fast_a_m},
so DAIML's constant condition in training does not bind online. (An earlier build of this book,
on another machine, drew an NF network that did struggle vertically on the waves while NF5's and
HMAC's did not; {draw_note}.)""")
else:
    views.say(f"""In this run's draw NF's vertical error on the waves is {nf_direction}
than HMAC's, relative to the horizontal one ({prose.number(z_over_x['NF']['wave'], 2)} against
{prose.number(z_over_x['HMAC']['wave'], 2)}), although {fast_a_m}. Other builds of this book
drew NF networks with no such difference; {draw_note}.""")

# %% [markdown]
# **HMAC against NF.** The paper's headline. The current run:

# %%
hmac_nf = result.ratios("HMAC/NF")
for s in scenarios:
    r, p = hmac_nf[s], experiment.paper_ratio(s)
    paper = "NF crashed" if p is None else f"{p:.3f}"
    print(f"  {s:17s} HMAC / NF MSE = {r['geometric_mean']:.3f} [{r['low']:.3f}, {r['high']:.3f}] "
          f"({r['wins']}/{r['n']} seeds better), paper {paper}")
hmac_wins = [s for s in scenarios if hmac_nf[s]["high"] < 1.0]
nf_wins = [s for s in scenarios if hmac_nf[s]["low"] > 1.0]
print(f"HMAC better than NF (interval below 1) in: {hmac_wins or 'none'}; "
      f"NF better (interval above 1) in: {nf_wins or 'none'}")

# %% tags=["remove-input"]
views.say(f"""
With the book's networks, one training draw, HMAC is
{wording.side(hmac_nf, '**better** than', '**worse** than', 'on either side of')} NF in the benign
world (by its intervals: {wording.verdict(hmac_nf, 'better', 'worse', 'level with NF')}), by
{wording.change_span(hmac_nf)} in MSE ({wording.listed(hmac_nf, 'HMAC')}). The paper has HMAC 25 %
(figure-8), 29 % (wave) and 21 % (figure8-transfer) below NF.
""")

# %% [markdown]
# A warning before any reading: an earlier build of this book, with the same code on another
# machine, trained networks with which HMAC beat NF on the waves by far more than the flight
# seeds' intervals allow. Training amplifies the last bits in which two CPUs' floating-point
# kernels differ into different networks, as another training seed does; so the tight
# intervals above hold the flights' spread, not the training's. The training-seed study below
# measures the latter. (Quick mode, with models trained in seconds on short flights and 3 short
# test flights, gives other networks again: the sentences here say what this run's give.)
#
# What makes the difference? The diagnostic controllers split the ratio HMAC/NF into two
# factors, seed by seed: HMAC-phi_m/NF (HMAC's manageable network against NF's, both flown
# alone) and HMAC/HMAC-phi_m (what adding HMAC's latent block does to HMAC's own $\phi_m$);
# and NF5/NF asks whether five features in one block would have done better than three, and
# NF5/HMAC whether they would have done better than HMAC's 3 + 2.

# %%
for pair in ("HMAC-phi_m/NF", "HMAC/HMAC-phi_m", "NF5/NF"):
    print(f"{pair:16s} " + "  ".join(
        f"{s}: {result.ratios(pair)[s]['geometric_mean']:.3f}" for s in scenarios))
nf5_hmac = {s: experiment.paired_ratio(result.records, "NF5", "HMAC", s) for s in scenarios}
print(f"{'NF5/HMAC':16s} " + "  ".join(
    f"{s}: {r['geometric_mean']:.3f} ({r['wins']}/{r['n']} seeds better)"
    for s, r in nf5_hmac.items()))
effect = {c: {s: 1e3 * result.mean(c, s, "estimate_error_effect_m") for s in scenarios}
          for c in ("NF-C", "NF", "HMAC", "NF5", "HMAC-phi_m")}
print("position error caused by the force-estimate error alone [mm] "
      "(experiment.estimate_error_effect):")
for c, per in effect.items():
    print(f"  {c:10s} " + "  ".join(f"{s}: {v:.2f}" for s, v in per.items()))

# %% tags=["remove-input"]
ratios_of = {pair: result.ratios(pair)
             for pair in ("HMAC-phi_m/NF", "HMAC/HMAC-phi_m", "NF5/NF")}
latent_more_on_waves = all(ratios_of["HMAC/HMAC-phi_m"][w]["geometric_mean"]
                           < ratios_of["HMAC/HMAC-phi_m"][f]["geometric_mean"]
                           for w, f in (("wave", "figure8"), ("wave-transfer", "figure8-transfer")))
views.say(f"""
With this draw HMAC's $\\phi_m$ flown alone is
{wording.side(ratios_of['HMAC-phi_m/NF'], 'better than', 'worse than', 'on either side of')} NF's
(by its intervals: {wording.verdict(ratios_of['HMAC-phi_m/NF'], 'better', 'worse', 'level')}, by
{wording.change_span(ratios_of['HMAC-phi_m/NF'])}), and adding HMAC's latent block to it gives
HMAC/HMAC-phi_m {wording.listed(ratios_of['HMAC/HMAC-phi_m'])}. The latent block
does {'more' if latent_more_on_waves else 'not everywhere more'} on each wave than on its
figure-8, as in the paper. NF5, DAIML alone with five features in one block, is
{wording.side(ratios_of['NF5/NF'], 'better than', 'worse than', 'on either side of')} NF
({wording.change_span(ratios_of['NF5/NF'])}) and
{wording.side(nf5_hmac, 'better than', 'worse than', 'on either side of')} HMAC
({wording.change_span(nf5_hmac)};
{wording.verdict(nf5_hmac, 'better', 'worse', 'level with HMAC')}).
""")
views.claim("the latent block does more on each wave than on its figure-8", latent_more_on_waves)
ends = {s: [(max(effect, key=lambda c: by[c][s]), min(effect, key=lambda c: by[c][s]))
            for by in (effect, mse)] for s in scenarios}  # (worst, best) of the adaptive five
views.claim("the force-estimate error's effect on the position puts NF-C last and NF5 first, as "
            "the tracking errors do", all(e == m == ("NF-C", "NF5") for e, m in ends.values()))

# %% [markdown]
# Caution with every factor: each method was trained once, from one seed, so a difference
# between two networks here is the method *or* the draw of one training run; the
# training-seed study below says which of these orders survive another draw. Where NF5 beats
# both NF and HMAC, five DAIML features in one fast block do what HMAC's 3 + 2 could do: the
# hierarchy is not what helps, the number of features is, and Table I's comparison of HMAC
# (five features) with NF (three) mixes the two. (Chapter 4 compares the networks offline, on
# held-out flights.) The
# experiment's table of force estimates shows the mechanism, and one subtlety: the
# position error that each controller's force-estimate error alone causes through the
# feedback (`experiment.estimate_error_effect`) orders NF-C, NF, HMAC and NF5 as their
# tracking errors do (it does not resolve every difference of a few per cent: the
# attitude loop's lag and the noise add their own share), while the plain RMS of the
# force-estimate error does not. With more coefficients, HMAC's and NF5's estimates are
# noisier sample by sample, but that extra error is fast, where the feedback filters it
# out; what they gain is in the slow part that moves the vehicle.
#
# Why would the latent block not help, where two more DAIML features do? One explanation
# fits the book's runs: what $\phi_r$ could add is two more feature shapes, not
# information of another kind. The latent force drifts over tens of seconds, and
# $\hat a_m$, adapted within about a second, already follows such slow changes; what extra
# coefficients buy is a better fit of the force along the path, and NF5's two extra DAIML
# features buy it without the slow prior. Chapter 5 found that prior to be a handicap
# rather than the source of any gain: with the latent block given the manageable block's
# gains, HMAC tracks the figure-8 better. In the paper's real flights the balance may differ
# (their latent effects, their noise, their networks); in this simulator, with the book's
# fixed gains, the training-seed study below says whether a five-feature DAIML network pays
# where the second network does not.
#
# **The transfer.** Air plate type 2 (more download, a tilted mount that pushes sideways)
# was never seen in training. How much does each controller lose? Per seed, the MSE on the
# type-2 plate over the MSE on the type-1 plate, same path:

# %%
by_key = {(r["controller"], r["scenario"], r["seed"]): r["mse_m2"] for r in result.records}
transfer_loss = {}
for c in CONTROLLERS:
    losses = [by_key[(c, f"{path}-transfer", seed)] / by_key[(c, path, seed)]
              for path in ("figure8", "wave") for seed in config.seeds]
    transfer_loss[c] = geometric_mean(losses)
    print(f"  {c:10s} transfer / training plate: MSE x {transfer_loss[c]:.3f}")
transfer_hurts_all = all(v > 1.0 for v in transfer_loss.values())
views.claim("every controller, the oracle included, does worse with the new plate",
            transfer_hurts_all)
views.claim("NF and HMAC lose within 3 % of INDI's loss, less than NF-C, more than the oracle",
            all(abs(transfer_loss[c] / transfer_loss["INDI"] - 1) < 0.03
                and transfer_loss["oracle"] < transfer_loss[c] < transfer_loss["NF-C"]
                for c in ("NF", "HMAC")))

# %% tags=["remove-input"]
views.say(f"""
Every controller, the oracle included, does worse with the new plate: its force is larger and
partly sideways. NF and HMAC lose about as much as INDI (MSE × {prose.number(transfer_loss['NF'])}
and × {prose.number(transfer_loss['HMAC'])} against INDI's
× {prose.number(transfer_loss['INDI'])}),
less than NF-C (× {prose.number(transfer_loss['NF-C'])}) and far less than PID
(× {prose.number(transfer_loss['PID'])}), and more than the oracle
(× {prose.number(transfer_loss['oracle'])}).
""")

# %% [markdown]
# Neither network was trained on the new plate, and neither breaks on it: what absorbs the
# new force is the online estimate, and INDI's direct cancellation of the measured residual
# absorbs it as well; the learned features bring no advantage that is specific to the new
# plate. The paper's NF crash on the wave-transfer has no counterpart here (nothing crashes),
# so the transfer column says the same as the others.
#
# ## Training seeds: one network is one draw
#
# Every number so far flew one trained network per method, each from one training seed. A
# network is a draw: another seed gives other weights, and a difference between NF and HMAC of
# a few per cent may be the method or the draw. So each world's three models are trained from
# several seeds (seed 0 is the book's; `hmac_mini/studies/experiment/training_seeds.py`), and each
# set flies the figure-8 and the wave over the same paired flight seeds. For a ratio such as HMAC/NF
# there are then two intervals:
#
# * *flight seeds only*: the book's models, the per-flight-seed ratios, as in Table I above;
# * *training seeds*: per training seed, the geometric mean over the flight seeds of the paired
#   ratio $r_s$; then the t-interval of $\log r_s$ over the training seeds, mapped back through
#   exp. It holds the spread of training, which the first does not.
#
# The world's ideal features fly the same flights, so each learned controller is also compared
# with its ideal counterpart: HMAC/HMAC-ideal says how far learning is from the features that
# hold the true force's shapes.

# %%
seed_settings = training_seeds.study_settings(QUICK)
seed_results = training_seeds.training_seed_study(seed_settings, OUT, jobs=JOBS)
# the records, for your own analysis
seed_json = output_dir("07_training_seeds") / "training_seeds.json"
seed_json.write_text(json.dumps(seed_results, indent=1) + "\n")
seed_study = training_seed_results.TrainingSeedStudy.from_record(seed_results)
print(f"this study ran on {describe(seed_study.machine)} (its records say so: `machine`)")
print(f"{len(seed_study.training_seeds)} training seeds "
      f"x {len(seed_study.flight_seeds)} flight seeds "
      f"x {seed_study.duration_s:g} s per world")


def interval(r):
    """A paired ratio with its 95 % interval, as text ("crash" where none could be formed)."""
    if r is None or r["geometric_mean"] is None:
        return "crash"
    if r["low"] is None:
        return f"{r['geometric_mean']:.3f}"
    return f"{r['geometric_mean']:.3f} [{r['low']:.3f}, {r['high']:.3f}]"

# %%
seed_rows = []
for w in seed_study.worlds:
    summary = seed_study.summary(w)
    for path in summary.paths:
        for pair in ("HMAC/NF", "NF5/NF", "HMAC/NF5"):
            over_seeds = summary.over_training_seeds(path, pair)
            seed_rows.append([w, path, pair, interval(over_seeds),
                              f"{over_seeds['wins']}/{over_seeds['n']}",
                              interval(summary.book_model(path, pair))])
views.show_table(seed_rows, ["world", "path", "ratio", "over training seeds", "seeds below 1",
                             "flight seeds, book model"],
                 caption="Paired MSE ratios with both intervals (95 %, geometric means).")

ideal_rows = []
for w in seed_study.worlds:
    summary = seed_study.summary(w)
    for path in summary.paths:
        ideal_rows.append([w, path]
                          + [interval(summary.over_training_seeds(path, f"{c}/{c}-ideal"))
                             for c in training_seeds.CONTROLLERS]
                          + [interval(summary.ideal(path, "HMAC-ideal/NF-ideal")),
                             interval(summary.ideal(path, "HMAC-ideal/NF5-ideal"))])
views.show_table(ideal_rows, ["world", "path", "NF / NF-ideal", "NF5 / NF5-ideal",
                              "HMAC / HMAC-ideal", "HMAC-ideal / NF-ideal",
                              "HMAC-ideal / NF5-ideal"],
                 caption="Learned over ideal (over training seeds) and the ideal structures' own "
                         "ratios.")

# %%
rep_rows = []
for w in seed_study.worlds:
    rep = seed_study.representation(w)
    for name in rep.learned_names:
        values, manageable = rep.learned_r2(name, "latent"), rep.learned_r2(name, "manageable")
        rep_rows.append([w, name,
                         f"{np.mean(manageable):.2f} ({min(manageable):.2f}-{max(manageable):.2f})",
                         f"{np.mean(values):.2f} ({min(values):.2f}-{max(values):.2f})"])
    for name in rep.ideal_names:
        rep_rows.append([w, name, f"{rep.ideal_r2(name, 'manageable'):.2f}",
                         f"{rep.ideal_r2(name, 'latent'):.2f}"])
views.show_table(rep_rows, ["world", "features", "R² manageable", "R² latent"],
                 caption="Whole-flight R² of the true forces by each feature set on the world's "
                         "held-out flights (chapter 4): mean over training seeds (range).")

# %%
with views.open_recording("07_training_seeds", OUT) as seeds_rec:
    for w in seed_study.worlds:
        for i, other in enumerate(("NF", "NF5")):  # one bar per path and training seed
            changes, labels = [], []
            for path in training_seeds.PATHS:
                over_seeds = seed_study.summary(w).over_training_seeds(path, f"HMAC/{other}")
                per_seed = over_seeds["per_training_seed"]
                changes += [100.0 * (r - 1.0) for r in per_seed]
                labels += [f"{path}, training seed {k}"
                           for k in seed_study.training_seeds[:len(per_seed)]]
            views.log_bars(seeds_rec, f"seeds/{w}/HMAC_{other}", changes, labels=labels,
                           color=views.flight_colors(other, i), value_format="{:+.1f} %")
    seeds_rec.blueprint(study_blueprints.training_seeds(seed_study.worlds))
print(f"Recording saved: {seeds_rec.path}")

# %% tags=["remove-input"]
views.figure(seeds_rec.path, view=study_blueprints.training_seeds_view("crooked-plate", "NF"),
             caption="Crooked-plate world: HMAC's MSE against NF's for each training seed, the "
                     "figure-8's from the top, then the wave's (per-cent change; below zero HMAC "
                     "is better).",
             alt="Bars of HMAC over NF, one per path and training seed.", world="crooked-plate")

# %% [markdown]
# What the study found, read off the tables above (the numbers are this run's):

# %% tags=["remove-input"]
found = training_seed_results.findings(seed_results)
n_seeds, cells = found["training_seeds"], found["cells"]


def span(r, percent=False):
    """A ratio's range over the worlds and paths, as 'a to b' (per-cent changes if asked)."""
    if percent:
        return f"{100 * (r['low'] - 1):+.0f} to {100 * (r['high'] - 1):+.0f} %"
    return f"{r['low']:.2f} to {r['high']:.2f}"


def verdict(r):
    """Where the intervals of a ratio lie, over the worlds and paths."""
    if r["above_1"] == cells:
        return "every interval above 1"
    if r["below_1"] == cells:
        return "every interval below 1"
    if r["above_1"] == r["below_1"] == 0:
        return "every interval reaching 1"
    return (f"{r['above_1']} of {cells} intervals above 1, {r['below_1']} below, "
            "the others reaching 1")


def won(r):
    """On how many training seeds the numerator won, as a range over the worlds and paths."""
    low, high = min(r["wins"]), max(r["wins"])
    return f"{low} of {n_seeds}" if low == high else f"{low} to {high} of {n_seeds}"

# %% tags=["remove-input"]
seeds_hmac_nf, seeds_nf5_nf, seeds_hmac_nf5 = found["HMAC/NF"], found["NF5/NF"], found["HMAC/NF5"]
book_model = ", ".join(f"{w} {p} {r:.2f}"
                       for (w, p), r in zip(found["cell_names"], found["book_model_HMAC/NF"]))
wide = found["width_over_flight_seeds"]
views.show_markdown(
    f"Over the {n_seeds} training seeds per world, HMAC/NF runs from {span(seeds_hmac_nf)} on the "
    f"{cells} world-and-path cells ({verdict(seeds_hmac_nf)}), "
    f"and HMAC beats NF on {won(seeds_hmac_nf)} "
    f"training seeds per cell. The book's own networks (training seed 0) give {book_model}. "
    + (f"The interval over training seeds is {wide[0]:.0f} to {wide[1]:.0f} times as wide (in log) "
       "as the book model's over flight seeds: Table I's intervals say how well one pair of "
       "networks was measured, not what another training run would give.\n\n" if wide else "\n\n")
    + f"HMAC/NF5 runs from {span(seeds_hmac_nf5)} ({verdict(seeds_hmac_nf5)}; HMAC wins on "
    f"{won(seeds_hmac_nf5)} "
    f"seeds per cell) and NF5/NF from {span(seeds_nf5_nf)} ({verdict(seeds_nf5_nf)}; NF5 wins on "
    f"{won(seeds_nf5_nf)}).\n\n"
    "**Learned against ideal.** Over the training seeds HMAC is "
    f"{span(found['HMAC/HMAC-ideal'], True)} "
    f"against HMAC-ideal, NF {span(found['NF/NF-ideal'], True)} against NF-ideal and NF5 "
    f"{span(found['NF5/NF5-ideal'], True)} against NF5-ideal; on the same flights HMAC-ideal is "
    f"{span(found['HMAC-ideal/NF-ideal'])} of NF-ideal and "
    f"{span(found['HMAC-ideal/NF5-ideal'])} of "
    "NF5-ideal (chapter 8's headroom).")

# %% tags=["remove-input"]
def mean_r2(world, name, force):
    """A learned feature set's whole-flight R² of a true force, mean over the training seeds."""
    return float(np.mean(seed_study.representation(world).learned_r2(name, force)))


def ideal_r2(world, name, force):
    return seed_study.representation(world).ideal_r2(name, force)


worlds = seed_study.worlds


def both(value):
    """One number per world, as text ('a and b')."""
    return " and ".join(f"{100 * value(w):.0f}" for w in worlds)


views.show_markdown(
    "**Representation** (the last table; chapter 4 defines it and shows the book's networks). Over "
    "whole flights, averaged over the training seeds, HMAC's $\\phi_r$ spans "
    f"{both(lambda w: mean_r2(w, 'HMAC phi_r', 'latent'))} % "
    f"of the latent force ({' and '.join(worlds)}), where $\\phi_r^*$ spans "
    f"{both(lambda w: ideal_r2(w, 'phi_r*', 'latent'))} %. "
    "Of the manageable force HMAC's $\\phi_m$ spans "
    f"{both(lambda w: mean_r2(w, 'HMAC phi_m', 'manageable'))} %, "
    f"NF's {both(lambda w: mean_r2(w, 'NF phi_m', 'manageable'))} % "
    f"($\\phi_m^*$: {both(lambda w: ideal_r2(w, 'phi_m*', 'manageable'))} %). "
    "HMAC's two networks together span "
    f"{both(lambda w: mean_r2(w, 'HMAC [phi_m, phi_r]', 'latent'))} % "
    "of the latent force and NF5's one "
    f"{both(lambda w: mean_r2(w, 'NF5 phi_m', 'latent'))} %.")

# %% [markdown]
# ## The flights (the paper's Fig. 7)
#
# One recording per scenario holds every controller's flight of seed 0, side by side:
# the paths in the room (and, since millimetres do not show on a metre-sized path, each
# error drawn 50 times larger around the reference), the position error over time, per
# axis, and each adaptive controller's force estimate against the true force. A summary
# recording shows every seed's MSE per controller (on a log scale, on the timeline `seed`),
# the HMAC/NF ratio per seed, and the noise study as bars (a group at each noise factor).

# %%
for s in scenarios:
    print(f"Recording saved: {result.paths['recording:' + s]}")
with views.open_recording("07_experiments_summary", OUT) as rec:
    seeds = np.array(config.seeds)
    log_mse = {}
    for s in scenarios:
        for i, c in enumerate(CONTROLLERS):
            mse_m2 = np.array([by_key[(c, s, seed)] for seed in config.seeds])
            log_mse[(s, c)] = np.log10(1e6 * mse_m2)
            views.log_sequence(rec, f"mse/{s}/{c}", log_mse[(s, c)], "seed", steps=seeds,
                               names=[f"{c} log10 MSE [mm^2]"], colors=[views.flight_colors(c, i)])
        views.log_sequence(rec, f"ratio/{s}", hmac_nf[s]["per_seed"], "seed", steps=seeds,
                           names=[f"HMAC/NF {s}"],
                           colors=[views.flight_colors(s, experiment.SCENARIO_NAMES.index(s))])
    width = 0.3  # one group of bars at each noise factor on the x axis, a controller per bar
    for i, c in enumerate(noise_controllers):
        left_edges = np.array(NOISE_FACTORS) + (i - len(noise_controllers) / 2) * width
        views.log_bars(rec, f"noise/{c}", np.log10(1e6 * np.array(noise_mse[c])),
                       abscissa=left_edges,
                       widths=np.full(len(NOISE_FACTORS), width), color=views.flight_colors(c, i),
                       labels=[f"{c}, noise x{f}" for f in NOISE_FACTORS], value_format="{:.2f}")
    mse_range = study_blueprints.legend_room(log_mse.values(), len(CONTROLLERS))
    ratio_range = study_blueprints.legend_room([hmac_nf[s]["per_seed"] for s in scenarios],
                                         len(scenarios))
    rec.blueprint(study_blueprints.chapter7(mse_range=mse_range, ratio_range=ratio_range),
                  timeline="seed")
print(f"Recording saved: {rec.path}")

# %% tags=["remove-input"]
for s in scenarios[:2]:
    views.figure(result.paths["recording:" + s], view="position error ||p - p_d|| [mm]",
                 caption=f"{s}, seed 0: every controller's position error over the flight. "
                         "PID's is the largest by far; every controller that models the force "
                         "stays far below it (Table I above tells them apart).",
                 alt=f"Position error curves of every controller over time in the {s} scenario.",
                 world="benign")
views.figure(result.paths["recording:" + scenarios[0]], view="paths of every controller (one seed)",
             caption=f"{scenarios[0]}, seed 0: every controller's path in the room at true scale; "
                     "millimetre errors do not show on a metre-sized path.",
             alt="Overlapping figure-8 paths of all controllers in the room.", world="benign")

# %% [markdown]
# ## The worlds' points: learned against ideal
#
# Chapter 8 maps, with ideal features, where the hierarchy's structure could pay at all. The
# two worlds are points on that map: their ideal headroom is frozen
# (`hmac_mini/studies/headroom/frozen_headroom/`, 10 seeds of 60 s in full mode), and the
# training-seed study above flew the learned controllers in both. Learned HMAC over
# the better of the learned NF and NF5, with its interval over training seeds, beside the
# world's ideal headroom and HMAC over HMAC-ideal:

# %%
from hmac_mini.studies.regime import regime_map as regime

PATHS = ("figure8", "wave")
ideal_points = {w: regime.frozen_headroom(w) for w in training_seeds.WORLD_NAMES}
learned_points = {w: regime.learned_headroom(seed_study.summary(w).record)
                  for w in training_seeds.WORLD_NAMES}
learned_rows = []
for w, learned_at in learned_points.items():
    for p in PATHS:
        ideal, learned = ideal_points[w][p], learned_at[p]
        learned_rows.append([w, p, f"{interval(ideal)} vs {ideal['better']}",
                             f"{interval(learned)} vs {learned['better']}",
                             interval(learned["hmac_over_ideal"])])
views.show_table(learned_rows, ["world", "path", "ideal headroom (frozen)",
                                "learned HMAC / better learned", "HMAC / HMAC-ideal"],
                 caption="Learned controllers at the worlds' points "
                         "(intervals over training seeds)")

# %% tags=["remove-input"]
ideal_values = " and ".join(
    " and ".join(prose.number(per[p]["geometric_mean"], 2) for p in PATHS) + f" ({w})"
    for w, per in ideal_points.items())
against = sorted({h["better"] for per in ideal_points.values() for h in per.values()})
views.say(f"""
Both worlds sit where chapter 8's map says "about 1": in the frozen full-mode run their ideal
headroom is {ideal_values}, against {' or '.join(against)}
{'every time' if len(against) == 1 else 'as the table says'}. Neither world is at a point where
the structure of the adaptation alone could pay, so a learned HMAC cannot be expected to beat the
better learned one-block network there by its hierarchy. Where the learned ratio departs from the
ideal headroom, learning made the difference, not the structure; HMAC/HMAC-ideal says how far the
learned HMAC is from its ideal. The learned points of this run:
""")
views.claim("both worlds' frozen ideal headroom is within 5 % of 1 on both paths",
            all(abs(h["geometric_mean"] - 1) < 0.05 for per in ideal_points.values()
                for h in per.values()))
views.claim("no interval of the worlds' frozen ideal headroom lies below 1",
            all(h["high"] >= 1.0 for per in ideal_points.values() for h in per.values()))

# %% tags=["remove-input"]
def learned_point(world_name, path):
    """One learned point, against the world's ideal headroom, as text."""
    learned, ideal = learned_points[world_name][path], ideal_points[world_name][path]
    side = "above" if learned["geometric_mean"] > ideal["geometric_mean"] else "below"
    return (f"{world_name} {path}: {interval(learned)} against learned {learned['better']}, {side} "
            f"the ideal headroom {ideal['geometric_mean']:.2f}")


views.show_markdown("The learned HMAC over the better learned one-block network: "
                    + "; ".join(learned_point(w, p) for w in learned_points for p in PATHS)
                    + f"; HMAC is {span(found['HMAC/HMAC-ideal'], True)} against HMAC-ideal. "
                    "(The frozen headroom flew 10 seeds of 60 s, the learned controllers the "
                    "training-seed study's flights. In quick mode the networks are trained in "
                    "seconds on short flights and the learned columns are not the book's "
                    "numbers.)")


# %% [markdown]
# ## Summary
#
# * In simulation, learned features beat adaptation without learning (NF, HMAC < NF-C)
#   and everything that models the force beats PID by more than an order of magnitude in
#   MSE; the oracle shows how much room is left.
# * Nothing crashes and the errors are millimetres: the simulator is a cleaner world than
#   a real Crazyflie, so compare orderings and ratios, not values.

# %% tags=["remove-input"]
benign_indi_ahead = {s: result.mse("INDI", s)
                     < min(result.mse(c, s) for c in ("NF-C", "NF", "HMAC"))
                     for s in scenarios}
views.say(f"""
* INDI does well here, unlike in the paper (in the benign world better than NF-C, NF and HMAC
  in {wording.count_where(benign_indi_ahead)}; in the crooked-plate world better than NF and
  HMAC in {wording.count_where(main_indi_ahead)}): the simulator has no IMU noise, and more
  velocity noise hurts the adaptive controllers more than INDI.

* Table I with the book's networks, one training draw: HMAC/NF is
  {wording.value_span([r['geometric_mean'] for r in main_ratios['HMAC/NF'].values()], 3)} in the
  crooked-plate world
  ({wording.verdict(main_ratios['HMAC/NF'], 'HMAC better', 'HMAC worse', 'level')})
  and {wording.value_span([r['geometric_mean'] for r in hmac_nf.values()], 3)} in the benign
  world ({wording.verdict(hmac_nf, 'HMAC better', 'HMAC worse', 'level')}); the paper's ratios are
  {wording.value_span([experiment.paper_ratio(s) for s in scenarios[:3]])}. Over several
  training seeds per world that comparison is a draw of one training run: a one-seed
  comparison of two trained networks measures the draw as much as the method, and the flight
  seeds' intervals do not show it.
""")
views.show_markdown(
    f"* Over the {n_seeds} training seeds per world (this run): HMAC/NF {span(seeds_hmac_nf)} "
    f"({verdict(seeds_hmac_nf)}); HMAC/NF5 {span(seeds_hmac_nf5)} ({verdict(seeds_hmac_nf5)}), "
    "NF5 being five DAIML "
    f"features in one fast block against HMAC's 3 + 2; learning costs HMAC "
    f"{span(found['HMAC/HMAC-ideal'], True)} against its ideal features, NF "
    f"{span(found['NF/NF-ideal'], True)} and NF5 {span(found['NF5/NF5-ideal'], True)}.")

# %% [markdown]
# * The new air plate costs every controller something; the learned ones lose about as
#   much as INDI, less than NF-C and PID, more than the oracle.
# * Both worlds sit where chapter 8's map says about 1 (their frozen ideal headroom); where the
#   learned HMAC departs from it, learning made the difference, not the hierarchy's structure.
#
# ## Exercises
#
# **Graded** (in `exercises/`, with points, public checks you can run and hidden checks your
# instructor runs; the book's Exercises page tells how):
#
# * `table_mse` (4 points): Table I's mean-square tracking error. Check your work with `python
#   -m exercises check table_mse`.
# * `open_adaptive_flight` (10 points): open: your own adaptive controller through the Table I
#   protocol, graded on its tracking error against PID and a threshold of twice NF-C's. Check
#   your work with `python -m exercises check open_adaptive_flight`.
#
# **To think about** (not graded):
#
# 1. Run `python -m hmac_mini.experiment --seeds 5 --scenarios wave --controllers NF HMAC`
#    and check that its numbers equal this chapter's for those seeds. Why must they?
# 2. Fly HMAC with the equal gains of chapter 5 through the whole protocol (build the
#    controllers yourself with `make_controller(..., gains=...)` and `Simulator`). Does the
#    sign of HMAC/NF change? If it does, is the book allowed to report that as HMAC's result?
# 3. Lower INDI's filter cut-off to 2 Hz (`IndiGains(filter_cutoff_hz=2.0)`) and fly it
#    at ten times the velocity noise. Which effect of the filter does the paper describe?

# %% tags=["remove-cell"]
RESULTS = {
    "claims": [c for c in prose.claims_made() if c["chapter"] in ("", "07_experiments")],
    "main_world": MAIN_WORLD,
    "main_config": main.results["config"],
    "main_mse_m2": main_mse,
    "main_crashes": main_crashes,
    "main_oracle_best": main_oracle_best,
    "main_pid_worst": main_pid_worst,
    "main_ratios": {pair: {s: {k: r[s][k] for k in ("geometric_mean", "low", "high", "wins", "n")}
                           for s in scenarios}
                    for pair, r in main_ratios.items()},
    "main_nf5_over_hmac": {s: {k: r[k] for k in ("geometric_mean", "low", "high", "wins", "n")}
                           for s, r in main_nf5_hmac.items()},
    "main_indi_ahead": main_indi_ahead,
    "benign_indi_ahead": benign_indi_ahead,
    "main_results_json": str(main.paths["results"]),
    "seed_records": seed_results["records"],
    "seed_results_json": str(seed_json),
    "seed_recording": str(seeds_rec.path),
    "seed_summary": seed_results["summary"],
    "seed_representation": seed_results["representation"],
    "seed_settings": {k: seed_results[k]
                      for k in ("worlds", "training_seeds", "flight_seeds", "duration_s")},
}

# %% tags=["remove-cell"]
RESULTS.update({  # the benign world: Table I, INDI and the noise study
    "config": result.results["config"],
    "mse_m2": mse,
    "crashes": crashes,
    "oracle_best": oracle_best,
    "pid_worst": pid_worst,
    "pid_factor": pid_factor,
    "learned_beat_nfc": learned_beat_nfc,
    "indi_beats_nfc": indi_beats_nfc,
    "indi_over_nf": {s: result.mse("INDI", s) / result.mse("NF", s) for s in scenarios},
    "indi_paired": {c: {s: {k: r[s][k] for k in ("geometric_mean", "low", "high")}
                        for s in scenarios}
                    for c, r in indi_pairs.items()},
    "nf5_over_hmac": {s: {k: r[k] for k in ("geometric_mean", "low", "high", "wins", "n")}
                      for s, r in nf5_hmac.items()},
    "noise_mse_m2": noise_mse,
    "indi_best_at_high_noise": indi_best_at_high_noise,
})

# %% tags=["remove-cell"]
RESULTS.update({  # the benign world: HMAC against NF taken apart, the transfer, the recordings
    "hmac_over_nf": {s: {k: hmac_nf[s][k] for k in ("geometric_mean", "low", "high", "wins", "n")}
                     for s in scenarios},
    "hmac_better_in": hmac_wins,
    "nf_better_in": nf_wins,
    "ratios": ratio,
    "nf_z_over_hmac_z": nf_z_over_hmac_z,
    "axis_rmse_mm": axis_rmse,
    "nf_vs_hmac": nf_vs_hmac,
    "estimate_error_effect_mm": effect,
    "transfer_loss": transfer_loss,
    "transfer_hurts_all": transfer_hurts_all,
    "results_json": str(result.paths["results"]),
    "recordings": [str(result.paths["recording:" + s]) for s in scenarios] + [str(rec.path)],
    "wall_s": result.wall_s,
    "regime": {
        "learned": {w: {"ideal": ideal_points[w], "learned": learned_points[w]}
                    for w in learned_points},
    },
})
