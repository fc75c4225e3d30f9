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
# # 8. Where the hierarchy pays
#
# Chapter 7 found that HMAC does not beat Neural-Fly with five features (NF5) in either of
# the book's worlds. Is that the learning, the worlds, or the hierarchy itself? This chapter
# asks the question with features that are exactly right, so that learning is out of it,
# and in four steps: what a perfect hierarchy could buy in the book's worlds (their
# *headroom*); a test of the premise that a world must pass before it can reward a second
# block at all; the linear-Gaussian theory of one block against two as the number of latent
# shapes grows, the axis along which a slow block should win if anywhere; and a map of that
# axis in flights. A world designed for the hierarchy would come last, and only where the
# theory and the map show a regime for it.
#
# **You will:** measure the headroom of every world with ideal features, test the premise
# (how much of the latent force the fast block's own features already hold over two
# seconds), extend chapter 7's Kalman theory to several latent shapes, fly the map along the
# latent dimension with constant, wandering and jumping coefficients and noisier labels, and
# read off where, if anywhere, the hierarchy's structure pays.

# %%
import dataclasses
import json
import time

import numpy as np

from hmac_mini import views
from hmac_mini.control.gains import MANAGEABLE
from hmac_mini.flight.simulator import Flight, Simulator
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.parallel import default_jobs
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.views import blueprints, prose, study_blueprints
from hmac_mini.world.params import RateParams, VehicleParams

QUICK = quick_mode()
OUT = output_dir()  # recordings and the studies' files go here
JOBS = default_jobs()  # worker processes for the flights; the numbers do not depend on it
vehicle, dt = VehicleParams(), RateParams().control_dt
print(f"{'quick' if QUICK else 'full'} mode, {JOBS} worker process(es)")


def interval(r):
    """A paired ratio with its 95 % interval, as text ("crash" where none could be formed)."""
    if r is None or r["geometric_mean"] is None:
        return "crash"
    if r["low"] is None:
        return f"{r['geometric_mean']:.3f}"
    return f"{r['geometric_mean']:.3f} [{r['low']:.3f}, {r['high']:.3f}]"


# %% [markdown]
# ## Ideal features: what the hierarchy could buy
#
# Every flight of chapters 5 and 7 used *learned* features, so every difference between
# Neural-Fly and HMAC mixes two questions: does the hierarchy's structure pay in this world at
# all, and did learning find the right shapes? A simulator can pull them apart.
# `hmac_mini/studies/headroom/ideal_features.py` writes features down from the simulator's own force
# laws, as functions of the network input $x$ alone (never of the hidden wind, draft, battery
# or plate): $\phi_m^*$, the eight shapes of the rotor and body drag in the fans' wind, and
# $\phi_r^*$, the thrust error $\tau(\sin\theta, \cos\theta)$, the plate's normal drag in still
# air and each world's own latent shapes (for a tilted plate, the first-order terms in its
# unknown angle). What no such shape holds, they leave out: the plate's drag from the air
# crossing it (the fans' jets and the draft), and the body drag beyond first order
# (`hmac_mini/studies/headroom/force_parts.py` measures both on these flights). Three
# structures fly them on the same composite law (eqs. 6-8), with the same gains:
#
# | structure | blocks | what it isolates |
# |---|---|---|
# | NF-ideal | $\phi_m^*$ in one fast block | Neural-Fly with perfect features |
# | NF5-ideal | $[\phi_m^*, \phi_r^*]$ in one fast block | the right shapes, no hierarchy |
# | HMAC-ideal | $\phi_m^*$ fast, $\phi_r^*$ slow (block-diagonal $\lambda$, $Q$) | the hierarchy |
#
# The **headroom** of a world on a path is HMAC-ideal's error over that of the better of
# the two one-block structures, paired by flight seed $i$ (each seed gives all three the same
# wind, latent realisation and noise):
#
# $$ H = \exp\Big(\frac1n \sum_{i=1}^{n} \log
#        \frac{\mathrm{MSE}_i(\text{HMAC-ideal})}{\mathrm{MSE}_i(B)}\Big), $$
#
# $B$ the one of NF-ideal and NF5-ideal with the smaller geometric-mean MSE, with the
# t-interval of the log-ratios (`hmac_mini/studies/headroom/results.py`). Below 1 the
# structure alone pays; about 1, no learning of $\phi_r$ could make HMAC beat Neural-Fly in
# that world. The
# comparison includes NF5-ideal on purpose: a slow block must beat the same shapes adapted
# fast, or what pays is the extra shapes, not the hierarchy.
#
# ### The latent block's gains, per world
#
# The gains are part of the question: headroom is measured with gains fixed from each
# world's physics, as the book's gains were. The manageable block, the feedback and the
# filter are the same in every world (the fans, the vehicle and the sensors are); the latent
# block follows the world's latent effects (`adaptive_gains(world)` in
# `hmac_mini/control/gains.py`). Its bandwidth for a unit feature is chapter 5's
# $\sqrt{\lambda^2 + Q/R}$:

# %%
from hmac_mini.control.gains import adaptive_gains
from hmac_mini.studies.headroom import headroom as headroom_study
from hmac_mini.studies.headroom.results import HeadroomResults
from hmac_mini.studies.headroom.ideal_features import ideal_features
from hmac_mini.world.latent import LatentParams, air_plate
from hmac_mini.world.worlds import world, world_names

R = adaptive_gains("benign").label_variance()[0] * dt  # eqs. 7-8's label-noise intensity [N^2 s]

GAIN_WORLDS = ("benign", "crooked-plate")
gain_rows, ingredients = [], []
for name in GAIN_WORLDS:
    b = adaptive_gains(name).latent
    gain_rows.append([name, f"{1e3 * b.level:.0f}", f"{1e3 * b.change:.0f}", f"{b.time_scale:.0f}",
                      f"{b.process_noise:.1e}", f"{b.forgetting:.4f}",
                      f"{np.sqrt(b.forgetting**2 + b.process_noise / R):.1f}"])
    plate, weight = air_plate(world(name).training_plate), vehicle.weight
    side = plate.side + plate.download * np.sin(plate.mount_tilt)
    ingredients.append([name, f"{1e3 * plate.download * weight:.0f}", f"{1e3 * side * weight:.0f}",
                        f"{1e3 * (LatentParams().kappa0_range[1] - 1.0) * weight:.0f}",
                        f"{1e3 * LatentParams().flutter_sigma * plate.download * weight:.0f}"])
views.show_table(gain_rows, ["world", "level [mN]", "change [mN]", "over [s]", "Q_r [N^2/s]",
                             "lambda_r [1/s]", "bandwidth [rad/s]"],
                 caption="The latent block's gains (unit feature; manageable block as above)")
views.show_table(ingredients, ["world", "download", "side push (max)", "battery offset (max)",
                               "flutter (1 sigma)"],
                 caption="Where they come from: the latent forces at hover [mN]")
assert all(adaptive_gains(n).manageable == MANAGEABLE for n in world_names()), "one manageable"

# %% [markdown]
# In the benign world the latent coefficient's size, 20 mN, is plate type 1's download (4 %
# of the weight), the battery's per-flight offset and the draft's drag, added in squares; it
# changes by 5 mN in 10 s through the plate's flutter, the draft and the battery's sag. With
# the crooked plate the larger plate's download (6 %), the side push of its tilted wash and
# its normal drag join in: 35 mN; its flutter, a quarter of a larger download, makes the
# change 7 mN in 10 s. The latent block stays the slow one: its bandwidth for a unit feature
# rises from 2.6 to 3.7 rad/s, against the manageable block's 50.
#
# ### What every world and candidate gave
#
# The second world (chapter 2) was designed against this number only, never against a
# learned controller's result: the target was a headroom at least the size of the effect the
# paper reports (HMAC 26 % better than Neural-Fly), i.e. $H \le 0.75$ on the figure-8 and the
# wave with the intervals clear of it. Each candidate was flown with 10 paired seeds of 60 s
# and frozen, with a fingerprint of its world and gains, before any learned controller flew
# in it (commit 32b85d5, `hmac_mini/studies/headroom/frozen_headroom/`). The chapter reads those
# files with `frozen_results`, which refuses a file whose fingerprint is no longer that of
# today's world and gains:

# %%
TARGET = 0.75
ROLES = {"benign": "original", "crooked-plate": "designed"}


def cell(summary, path):
    h = summary.headroom(path)
    better = summary.better_one_block(path).replace("-ideal", "")
    return f"{h['geometric_mean']:.3f} [{h['low']:.3f}, {h['high']:.3f}] vs {better}"


design = {name: HeadroomResults.frozen(name).summary for name in world_names()}
reaches_target = {name: all(s.headroom(p)["high"] <= TARGET for p in headroom_study.PATHS)
                  for name, s in design.items()}
views.show_table([[name, ROLES.get(name, "candidate"), cell(s, "figure8"), cell(s, "wave"),
                   "yes" if reaches_target[name] else "no"] for name, s in design.items()],
                 ["world", "role", "figure-8 headroom", "wave headroom", f"<= {TARGET}?"],
                 caption="Headroom, frozen (full mode: 10 seeds x 60 s, wind3; 95 % intervals)")

# %% tags=["remove-input"]
frozen_h = {n: {p: s.headroom(p) for p in headroom_study.PATHS} for n, s in design.items()}
lowest, lowest_world, lowest_path = min((h["geometric_mean"], n, p)
                                        for n, per in frozen_h.items() for p, h in per.items())
benign_h, crooked_h, aged_h = (frozen_h[n] for n in ("benign", "crooked-plate", "aged-cell"))
aged_against = design["aged-cell"].better_one_block("figure8")
benign_mean = {p: h["geometric_mean"] for p, h in benign_h.items()}


def sides(per):
    """Where a world's intervals on the two paths lie against 1, in words."""
    words = [prose.compare(h, "below 1", "above 1", "across 1") for h in per.values()]
    return f"both intervals {words[0]}" if len(set(words)) == 1 else " and ".join(words)


views.say(f"""
These are the book's full-mode numbers, whatever mode this page was built in. **No world
reaches the target**: the lowest of all {len(frozen_h) * len(headroom_study.PATHS)} numbers,
{prose.number(lowest)}, lies {prose.number(lowest - TARGET, 1)} above it. The benign world's
headroom is {prose.number(benign_mean['figure8'])} on the figure-8 and
{prose.number(benign_mean['wave'])} on the wave, {sides(benign_h)}: with perfect
features the hierarchy is slightly
*{prose.compare(benign_h['figure8'], 'better', 'worse', 'no different')}* than the same shapes in
one fast block, chapter 5's finding stated as a number. The designed world, crooked-plate, gives
{prose.ratio_interval(crooked_h['figure8'])} and {prose.ratio_interval(crooked_h['wave'])}:
about 1, {sides(crooked_h)}. With these gains even perfect features buy the hierarchy nothing
measurable there. The candidates tell the rest: plate type 1 re-fitted at $\\pm 10°$
(refitted-plate) changes nothing; the aged cell's bent thrust curve gives the lowest wave
headroom, {prose.ratio_interval(aged_h['wave'])}, but makes HMAC-ideal
{prose.percent(aged_h['figure8'], 0)} {prose.compare(aged_h['figure8'], 'better', 'worse')}
than {aged_against} on the figure-8, and with the re-fitted plate added it is no better.
Crooked-plate was kept as the best honest world: the only one not measurably worse than one
block on either path. No parameter was pushed beyond what its source supports to get further.
""")

# %% tags=["remove-input"]
views.claim("no world reaches the target", not any(reaches_target.values()))
views.claim("the benign world's intervals lie above 1 on both paths",
            all(h["low"] > 1.0 for h in benign_h.values()))
views.claim("both of crooked-plate's intervals contain 1",
            all(h["low"] <= 1.0 <= h["high"] for h in crooked_h.values()))
views.claim("re-fitting plate type 1 moves the headroom by under 0.01 on both paths",
            all(abs(design["refitted-plate"].headroom(p)["geometric_mean"] - h["geometric_mean"])
                < 0.01
                for p, h in benign_h.items()))
views.claim("the aged cell gives the lowest wave headroom of all worlds, and is worse than one "
            "block on the figure-8",
            (lowest_world, lowest_path) == ("aged-cell", "wave")
            and design["aged-cell"].headroom("figure8")["low"] > 1)
views.claim("with the re-fitted plate added the aged cell is no better on either path",
            all(design["refitted-aged"].headroom(p)["geometric_mean"] >= h["geometric_mean"]
                for p, h in aged_h.items()))
views.claim("crooked-plate is the only world not measurably worse than one block on either path",
            [n for n, per in frozen_h.items() if all(h["low"] < 1 for h in per.values())]
            == ["crooked-plate"])

# %% [markdown]
# A reading consistent with these numbers and with chapter 2's, not a proof: the fast
# block's estimate bandwidth, about 50 rad/s, lets it follow any coefficient that changes at
# the paths' own frequencies (the figure-8 repeats at 1 rad/s), so a slow block can only pay
# for a shape outside $\phi_m^*$'s span, and chapter 2 found only about 2 % of the crooked
# plate's latent force there. The premise test below measures this directly, and the regime
# maps put the reading to the test: a synthetic latent force swept in size, in how far its
# shape lies outside $\phi_m^*$'s span, in its time scale and in its number of shapes, and the
# label noise that limits the fast block, with the linear-Gaussian theory beside them.
#
# ### Flying the three structures here
#
# The frozen numbers are reproducible. The chapter flies the three structures in the
# crooked-plate world itself: 2 seeds of 12 s in quick mode (two seeds give wide intervals:
# a smoke test), 3 seeds of 60 s in full mode, whose records are the frozen records of those
# seeds. Quick mode also re-flies one frozen flight of 60 s. The study flies all its flights
# in lockstep; `jobs=1` keeps them in this process, one batch.

# %%
REPRODUCE = (headroom_study.HeadroomConfig.make(quick=True) if QUICK
             else headroom_study.HeadroomConfig.make(quick=False, n_seeds=3))
crooked = world("crooked-plate")
here = headroom_study.headroom(crooked.name, REPRODUCE, jobs=1)
print(f"crooked-plate, {len(REPRODUCE.seeds)} seeds x {REPRODUCE.duration:.0f} s; "
      f"MSE [mm^2] NF-ideal / NF5-ideal / HMAC-ideal, then the headroom:")
here_results = HeadroomResults.from_record(here)
here_summary = here_results.summary
for path in here_summary.paths:
    h, mse = here_summary.headroom(path), here_summary.mses(path)
    print(f"  {path:7s}: " + " / ".join(f"{1e6 * mse[k]:.3f}" for k in headroom_study.STRUCTURES)
          + f"; headroom {h['geometric_mean']:.3f} [{h['low']:.3f}, {h['high']:.3f}]"
          + f" vs {here_summary.better_one_block(path)}")

frozen_crooked = HeadroomResults.frozen(crooked.name)


def key(record):
    return record["controller"], record["scenario"], record["seed"]


frozen_mse = {key(r): r["mse_m2"] for r in frozen_crooked.records}
if QUICK:  # one frozen flight: HMAC-ideal, figure-8, seed 0, 60 s
    spot_config = headroom_study.HeadroomConfig.make(quick=False, n_seeds=2)
    checked = [headroom_study.fly_ideal("HMAC-ideal", crooked, "figure8", 0, spot_config)]
else:
    checked = here_results.records
frozen_difference = max(abs(r["mse_m2"] / frozen_mse[key(r)] - 1.0) for r in checked)
summed = round((frozen_crooked.duration_s - frozen_crooked.transient_s) / dt)  # ticks per MSE
frozen_tolerance = summed * np.finfo(float).eps  # what rounding a sum of that many squares can do
print(f"{len(checked)} flight(s) of 60 s against the frozen records: largest relative difference "
      f"{frozen_difference:.1e} (a sum of {summed} squares may round by {frozen_tolerance:.1e})")
assert frozen_difference < frozen_tolerance, "the frozen headroom no longer reproduces"

# %% tags=["remove-input"]
def power_of_ten(x):
    """A small positive number as math, "$m\\cdot 10^{k}$" (m with one decimal)."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"${mantissa}\\cdot 10^{{{int(exponent)}}}$"


refit_moves = (design["refitted-plate"].mse("figure8", "NF-ideal")
               / design["benign"].mse("figure8", "NF-ideal"))
checked_text = "The one flight" if len(checked) == 1 else f"All {len(checked)} flights"
views.say(f"""
{checked_text} of 60 s re-flown in this run {'agrees' if len(checked) == 1 else 'agree'} with
the frozen records to {power_of_ten(frozen_difference)} relative at most,
{'bit for bit' if frozen_difference == 0 else 'the last bits of a double, and not bit for bit'}.
The flights are the frozen flights; their MSEs are rounded differently. The frozen ones were
averaged over each flight's logged ticks at once, while the study now adds every tick's squared
error to its flight's sum as the flight goes on (the flight's `FlightSummary`), and a sum of $n$
positive terms added one at a time may round by up to about $n\\varepsilon$ relative: with the
$n$ = {summed:,} ticks after the transient, {power_of_ten(frozen_tolerance)}, the tolerance of
the check above (in practice the rounding stays far below its bound). And the freezing commit's
own code, run on the machine this section was written on, misses its frozen numbers by about as
much: rounding that depends on the machine's floating-point arithmetic. A changed world moves an
MSE by far more (the smallest change tried, plate type 1 re-fitted at $\\pm 10°$, moves
NF-ideal's figure-8 MSE by {prose.percent(refit_moves, 0)}), and the fingerprint check above
catches a changed world or gain before any flight.
""")
views.claim("a changed world moves an MSE a million times more than the rounding",
            abs(refit_moves - 1.0) > 1e6 * frozen_tolerance)

# %% [markdown]
# The picture: the frozen headroom of every world as bars (figure-8 and wave, their
# intervals in the labels beside them), and the position error of the three structures along
# one crooked-plate figure-8 flight of the run above, flown again (the three in one batch)
# with their logs kept.

# %%
crooked_features, crooked_gains = ideal_features(crooked), adaptive_gains(crooked.name)
error_flights = {s: Flight(headroom_study.ideal_controller(s, crooked_features, crooked_gains),
                           make_trajectory("figure8"), REPRODUCE.duration, REPRODUCE.seeds[0],
                           crooked.scenario(REPRODUCE.condition), keep_log=True)
                 for s in headroom_study.STRUCTURES}
results = Simulator().fly_batch(error_flights.values(), transient=REPRODUCE.transient)
error_logs = {s: result.log for s, result in zip(error_flights, results)}
flown_mse = {s: result.summary.mse for s, result in zip(error_flights, results)}
run_mse = {r["controller"]: r["mse_m2"] for r in here_results.records
           if r["scenario"] == "figure8" and r["seed"] == REPRODUCE.seeds[0]}
assert flown_mse == run_mse, "the logged flights are the run's flights"
print("figure-8, seed 0, MSE [mm^2]: "
      + ", ".join(f"{s} {1e6 * v:.3f}" for s, v in flown_mse.items()))

with views.open_recording("08_ideal_headroom", OUT) as headroom_rec:
    names = list(design)
    for offset, path in ((-0.4, "figure8"), (0.0, "wave")):
        h = [design[n].headroom(path) for n in names]
        views.log_bars(headroom_rec, f"headroom/{path}", [x["geometric_mean"] for x in h],
                       labels=[f"{n} [{x['low']:.3f}, {x['high']:.3f}]" for n, x in zip(names, h)],
                       abscissa=np.arange(len(names)) + offset, widths=np.full(len(names), 0.4),
                       color=(230, 85, 13) if path == "figure8" else (77, 175, 74))
    for structure, fl in error_logs.items():
        views.log_series(headroom_rec, f"error/{structure}", fl.t, 1e3 * fl.position_error(),
                         names=[f"{structure} |p - p_d| [mm]"])
    headroom_rec.blueprint(blueprints.chapter5_headroom())
print(f"Recording saved: {headroom_rec.path}")

# %% tags=["remove-input"]
views.figure(headroom_rec.path, view="headroom per world: figure-8 (orange), wave (green)",
             caption="Frozen headroom (HMAC-ideal over the better one-block structure) of "
                     "every world and candidate: all near 1, none near the 0.75 target.",
             alt="Bars of height about 1 for five worlds, two per world.")
views.figure(headroom_rec.path, view="position error of NF-ideal, NF5-ideal, HMAC-ideal [mm]",
             caption="The three structures' position error along one crooked-plate figure-8 "
                     "flight: the curves lie on top of each other.",
             alt="Three nearly identical error curves over time.")
# %% [markdown]
# ## The premise test
#
# A second, slow block can only pay for a part of the latent force $f_r$ that the fast block
# cannot hold. The fast block adapts $\phi_m^*$'s coefficients within about a second
# (chapter 5's estimate bandwidth), so whatever of $f_r$ lies in $\phi_m^*$'s span over a
# window of that length, it holds itself: no slow block is needed for it. That is a
# property of the world, measurable before any controller is compared. On a world's test
# flights (logged, with the true $f_r$), fit $f_r$ by $\phi_m^*$ in each window $w$ of
# $T$ seconds by least squares, per axis (eq. 14's separate coefficients), and measure the
# share of $f_r$'s square the fits hold:
#
# $$ R^2(f_r \mid \Phi, T) = 1 - \frac{\sum_w \sum_{k \in w} \lVert f_{r,k} - \Phi(x_k)\,
#    \hat a_w \rVert^2}{\sum_w \sum_{k \in w} \lVert f_{r,k} \rVert^2}. $$
#
# It is uncentred: $\phi_m^*$ has the constant feature, so a window's mean is held, as the
# fast block holds it. With $T = 2$ s, about twice the fast block's time scale, it says how
# much of $f_r$ a fast $\phi_m^*$ block could follow; over the whole flight, how much one set
# of coefficients holds; with $[\phi_m^*, \phi_r^*]$ over the whole flight, what the ideal
# latent shapes add. **A world is a candidate for the hierarchy only if
# $R^2(f_r \mid \phi_m^*, 2\text{ s}) < 0.8$** on every path. The fit, as the library computes
# it (`hmac_mini/studies/headroom/premise.py`):

# %%
from hmac_mini.studies.headroom import premise

views.show_source(premise.held_sums)

# %% [markdown]
# The test on the book's two worlds, on the headroom's flights (wind3, figure-8 and wave,
# HMAC-ideal flying; quick mode: 2 seeds of 12 s, full mode: 4 seeds of 60 s), beside each
# world's frozen headroom:

# %%
PREMISE_SEEDS, PREMISE_S, PREMISE_SKIP = ((0, 1), 12.0, 4.0) if QUICK else ((0, 1, 2, 3), 60.0, 5.0)
premises = {w: premise.world_premise(w, PREMISE_SEEDS, PREMISE_S, PREMISE_SKIP, jobs=JOBS)
            for w in GAIN_WORLDS}
premise_rows = [[w, path, f"{1e3 * e['rms_N']:.1f}", f"{e['window']:.3f}",
                 f"{e['window_centred']:.3f}",
                 f"{e['flight']:.3f}", f"{e['flight_with_phi_r']:.3f}", interval(e["headroom"]),
                 "yes" if premise.is_candidate(per) else "no"]
                for w, per in premises.items() for path, e in per.items()]
views.show_table(premise_rows, ["world", "path", "f_r RMS [mN]", "R² phi_m*, 2 s",
                                "same, centred", "R² phi_m*, flight", "R² +phi_r*, flight",
                                "frozen headroom", "candidate?"],
                 caption="The premise test: the share of the latent force phi_m* holds")

# %% tags=["remove-input"]
window_r2 = [e["window"] for per in premises.values() for e in per.values()]
centred_r2 = [e["window_centred"] for per in premises.values() for e in per.values()]
added = [e["flight_with_phi_r"] - e["flight"] for per in premises.values() for e in per.values()]
no_candidate = not any(premise.is_candidate(per) for per in premises.values())
prose.claim("neither of the book's worlds passes the premise test", no_candidate)
views.say(f"Over every 2 s window $\\phi_m^*$ holds {min(window_r2):.3f} to {max(window_r2):.3f} "
          f"of the latent force in both worlds, and {min(centred_r2):.2f} to {max(centred_r2):.2f} "
          "even of its variation within the window (the centred column), far above the gate's "
          f"0.8: {'neither world is a candidate' if no_candidate else 'a world passes'}. Over "
          "the whole flight one set of $\\phi_m^*$ coefficients still holds "
          f"{min(e['flight'] for per in premises.values() for e in per.values()):.2f} or more, "
          f"and the ideal $\\phi_r^*$ adds at most {max(added):.3f} to that. The frozen headroom "
          "of about 1 is what the premise test predicts: a latent force that the fast block's "
          "own features hold over two seconds leaves the slow block nothing to do.")

# %% [markdown]
# ## Where the hierarchy pays: the regime map
#
# The book's two worlds, the benign one and the crooked plate, leave the hierarchy almost
# nothing to win even with *ideal* features, as the frozen headroom above shows (features
# whose spans hold the true forces but for what no
# shape of the network input times a coefficient holds (the plate drag's share from the air
# crossing the plate, the body drag beyond first order; `hmac_mini/studies/headroom/force_parts.py`
# measures them): their *headroom* (`python -m hmac_mini.studies.headroom`, frozen in
# `hmac_mini/studies/headroom/frozen_headroom/`) is about 1. Is that the
# hierarchy, or these worlds? A world is a point among many: the latent force can be small
# or large, its shape inside the fast block's span or outside it, its coefficient nearly
# constant or wandering, the label noisy or clean. The slow-fast argument says where a slow
# block should pay: it holds a coefficient that a fast block would have to re-learn all the
# time, so it should pay most when that coefficient really is slow, when its shape is one that
# the fast block's features cannot make, and when the label is noisy enough that fast
# adaptation is expensive. The map measures this, one condition at a time, instead of
# arguing it.
#
# **The device.** To the benign world add a synthetic latent force whose shape, size and
# time scale we choose (`hmac_mini/world/shaped_force.py`):
#
# $$f_{r,\text{extra}} = a(t)\,\psi_\beta(v), \qquad
#   \psi_\beta = (1-\beta)\,(v_z, v_x) + \beta\,(v_x v_z,\ v_x v_z),$$
#
# with $a(t) = s\,(u + 0.5\,o(t))$: $s$ the **size** [N per unit shape], $u$ drawn per flight
# in $[0.5, 1.5]$ and $o$ a unit Ornstein-Uhlenbeck process of **time scale** $T$. At
# $\beta = 0$ the shape lies in $\phi_m^*$'s span; at $\beta = 1$ it lies outside it and varies
# at the sums and differences of the path's frequencies. The fourth axis, **noise**, is the
# motion-capture velocity noise as a multiple of the book's, which sets the label noise $R$
# and with it how fast the manageable block can adapt. The ideal $\phi_r^*$ holds
# $\psi_\beta$ exactly, and the latent block's gains are recomputed from the synthetic force's
# physics at every point (`regime.latent_gains`). At each point, as for the worlds:
#
# $$H = \frac{\text{MSE}(\text{HMAC-ideal})}{\min\big(\text{MSE}(\text{NF-ideal}),\
#   \text{MSE}(\text{NF5-ideal})\big)},$$
#
# paired by flight seed, with a 95 % interval. Below 1 the hierarchy's structure alone pays.
#
# **The theory beside it.** For a linear-Gaussian model the question has an exact answer:
# `hmac_mini/studies/regime/kalman_theory.py` runs the Riccati recursion of a one-axis version of
# eqs. 7-8, with a manageable coefficient of the book's gains and a latent one of size
# $\sigma_r$ and time scale $T_r$ on a shape $(1-\beta) + \beta\sqrt 2 \sin \omega t$, for three
# filters on the same data: the correctly specified two-block filter (HMAC), one block of
# both shapes adapted fast (NF5) and the manageable shape alone (NF). It propagates each
# filter's exact error covariance, and through eq. 6's closed loop the position error that
# error causes. `hmac_mini/studies/regime/theory.py` maps each point of the map onto the
# theory's parameters: $\beta$, $T$ and the noise directly, the size as the RMS force the
# shape gives along the two paths ($\sigma_r = s\sqrt{1.25}\ \text{RMS}(\psi_\beta)$). The
# mapping is approximate in three places, which is where to look when the two disagree:
# the theory's manageable span is one constant feature, not $\phi_m^*$'s few state features;
# its latent shape is a sinusoid at 2.4 rad/s, not $v_x v_z$; and its coefficient wanders
# as a whole, while the map's has a per-flight offset that never moves. Flights and theory
# are compared as the same ratio, HMAC over the better one-block filter, of the position
# MSE (what the flights measure) and of the force-estimate error (what a Kalman filter
# minimises).

# %%
from hmac_mini.studies.regime import regime_map as regime
from hmac_mini.studies.regime import theory as regime_theory
from hmac_mini.studies.regime import picture as regime_views
from hmac_mini.studies.headroom.headroom import HeadroomConfig

# The book's setting: regime's full axes with 6 seeds of 30 s (the command's own default is
# 10 seeds of 60 s, five times the flying); quick mode: its few points, 2 seeds of 12 s.
BOOK_SEEDS, BOOK_DURATION = 6, 30.0
regime_config = HeadroomConfig.make(QUICK, n_seeds=None if QUICK else BOOK_SEEDS,
                                    duration=None if QUICK else BOOK_DURATION)
PATHS = ("figure8", "wave")
started = time.perf_counter()
regime_results = regime.regime_map(regime_config, QUICK, jobs=JOBS)
regime_points = regime.RegimeMap.from_record(regime_results).points
map_points = [e.point for e in regime_points]
regime_theory_rows = regime_theory.theory_beside(map_points, jobs=JOBS)
theory_at = [regime_theory.TheoryRow(row) for row in regime_theory_rows]
# The theory alone also varies how fast the latent shape varies (the paths fix it in flight).
base_index = map_points.index(regime.BASE)
omega_rows = regime_theory.omega_sweep(regime.BASE, jobs=JOBS)
omega_rows = sorted(omega_rows + [regime_theory_rows[base_index]],
                    key=lambda row: regime_theory.TheoryRow(row).theory_point.omega)
omega_theory = [regime_theory.TheoryRow(row) for row in omega_rows]
regime_wall_s = time.perf_counter() - started
regime_json = output_dir("08_regime") / "regime.json"
regime_json.write_text(json.dumps({**regime_results, "theory": regime_theory_rows}, indent=1))
regime_axes = regime.axes_of(regime_results)
print(f"{len(map_points)} points x {len(regime_config.seeds)} seeds x "
      f"{regime_config.duration:g} s, 3 structures, 2 paths, and the theory at every point: "
      f"{regime_wall_s:.0f} s")

# %%
regime_rows = []
for axis, idx in regime_axes.items():
    for i in idx:
        entry, theory = regime_points[i], theory_at[i]
        regime_rows.append([axis, f"{entry.coordinate(axis):g}",
                            *(interval(entry.headroom(p)) for p in PATHS),
                            f"{1e3 * theory.theory_point.sigma_r:.1f}",
                            f"{theory.position:.3f}", f"{theory.force:.3f}"])
for row in omega_theory:
    regime_rows.append(["omega (theory)", f"{row.theory_point.omega:g} rad/s", "-", "-",
                        f"{1e3 * row.theory_point.sigma_r:.1f}",
                        f"{row.position:.3f}", f"{row.force:.3f}"])
views.show_table(regime_rows, ["axis", "value", "H figure-8", "H wave", "theory σ_r [mN]",
                               "theory: position", "theory: force"],
                 caption="The regime map: headroom H [95 % interval] per axis (the others at the "
                         "base point size 0.05, beta 1, time scale 1000 s, noise x1), and the "
                         "theory's ratios")

# %% tags=["remove-input"]
LABELS = {"size": "size {:g}", "beta": "$\\beta$ = {:g}", "time_scale": "time scale {:g} s",
          "noise": "{:g} times the noise"}


def flown(i):
    """The map's headroom at point i, figure-8 and wave, with their intervals."""
    return " and ".join(prose.ratio_interval(regime_points[i].headroom(p), 2)
                        for p in PATHS)


def means(i):
    """The map's headroom at point i on each path (geometric means over the seeds)."""
    return np.array([regime_points[i].headroom(p)["geometric_mean"] for p in PATHS])


def place(i):
    """Where point i lies on the map: the base point, or the axis it moves along."""
    point = regime_points[i].point
    moved = [k for k, v in point.items() if v != regime.BASE[k]]
    return LABELS[moved[0]].format(point[moved[0]]) if moved else "the base point"


def along(axis, indices):
    """The headroom at some points of one axis, each with its place, in words."""
    return ", ".join(f"{flown(i)} at {LABELS[axis].format(regime_points[i].coordinate(axis))}"
                     for i in indices)


def on_paths(flags):
    """Which paths a per-path finding holds on, in words."""
    held = [p.replace("figure8", "figure-8") for p, f in zip(PATHS, flags) if f]
    ends = {0: "on neither path", len(PATHS): "on both paths"}
    return ends.get(len(held), f"on the {held[0]} only")

# %% tags=["remove-input"]
clear = []  # the points and paths whose interval lies wholly on one side of 1
for i, entry in enumerate(regime_points):
    for p in PATHS:
        h = entry.headroom(p)
        if not h["low"] <= 1.0 <= h["high"]:
            clear.append(f"{place(i)} ({p.replace('figure8', 'figure-8')}, "
                         f"{prose.compare(h, 'below', 'above')} 1)")
best = min(range(len(regime_points)), key=lambda i: means(i).min())
smallest = means(best).min()
seeds_text = f"{len(regime_config.seeds)} seeds of {regime_config.duration:g} s"
views.say(f"""
This run flew every point of the map with {seeds_text} per path and structure
{'(quick mode: a smoke test, with intervals far wider than those of the book, which flies '
 f'every axis with {BOOK_SEEDS} seeds of {BOOK_DURATION:g} s)' if QUICK else
 "(the command's default, 10 seeds of 60 s, flies five times as much for narrower intervals)"}.
{'The headroom interval lies clear of 1 at ' + '; '.join(clear) if clear else
'No interval of the headroom lies clear of 1'}. The smallest headroom,
{prose.number(smallest, 2)} at {place(best)}, makes the hierarchy
{prose.percent(smallest, 0)} {prose.compare(smallest, 'better', 'worse')}, against the paper's
26 % (a headroom of {TARGET}).
""")
views.claim("no point of the map reaches the paper's margin",
            min(means(i).min() for i in range(len(regime_points))) > TARGET)

# %% tags=["remove-input"]
size_axis = regime_axes["size"]
zero, largest = size_axis[0], size_axis[-1]
falls = np.all(np.diff([means(i) for i in size_axis], axis=0) < 0.0, axis=0)
big_sigma = theory_at[largest].theory_point.sigma_r
label_noise = np.sqrt(adaptive_gains("benign").label_variance()[0])  # per sample [N]
reach = [h["low"] <= 1.0 <= h["high"]
         for h in (regime_points[largest].headroom(p) for p in PATHS)]
views.say(f"""
* **Size.** Without the synthetic force it is {flown(zero)} (figure-8, wave), the benign world's
  own finding: one fast block a little better {on_paths(means(zero) > 1.0)}. It falls as the
  force grows {on_paths(falls)}: {along('size', size_axis[1:])}
  (the last an RMS force of {1e3 * big_sigma:.0f} mN along the paths, beside a label noise of
  {1e3 * label_noise:.0f} mN). At {len(regime_config.seeds)} seeds its intervals still reach 1
  {on_paths(reach)}{': the per-flight draw of the coefficient makes some seeds win much more '
  'than others' if any(reach) else ''}.
""")
views.claim("without the synthetic force one fast block is a little better on both paths",
            np.all(means(zero) > 1.0))
views.claim("the headroom falls as the latent force grows, on both paths", np.all(falls))

# %% tags=["remove-input"]
ts_axis, noise_axis, beta_axis = (regime_axes[a] for a in ("time_scale", "noise", "beta"))
fastest_pays = means(ts_axis[0]) < means(ts_axis[-1])
rises = np.all(np.diff([means(i) for i in noise_axis], axis=0) > 0.0, axis=0)
beta_moves = np.ptp([means(i) for i in beta_axis], axis=0).max()
views.say(f"""
* **Time scale.** The coefficient's wander gives {along('time_scale', ts_axis)}: the hierarchy
  pays more with the fastest wander than with the slowest {on_paths(fastest_pays)}.

* **Noise.** More label noise raises the headroom {on_paths(rises)}: the hierarchy pays less or
  *costs*, the opposite of what the slow-fast argument expects: {along('noise', noise_axis[1:])},
  against {flown(noise_axis[0])} at the book's.

* **Shape.** Along $\\beta$ it moves by {prose.number(beta_moves, 2)} at most at this size:
  {along('beta', beta_axis)}.
""")
views.claim("more label noise makes the hierarchy pay less: the headroom rises with the noise "
            "on both paths", np.all(rises))

# %% tags=["remove-input"]
theory_force = [t.force for t in theory_at]
theory_position = [t.position for t in theory_at]
base_rms = {k: 1e3 * theory_at[base_index].force_rms(k) for k in theory_at[base_index].filters}
along_size_ts = [theory_position[i] for a in ("size", "time_scale") for i in regime_axes[a]]
beta_zero = beta_axis[0]
views.say(f"""
The theory says something simpler. At every point of the map the two-block filter has the
smallest force-estimate error, as a correctly specified Kalman filter must (its mean-square ratio
is {prose.number(min(theory_force), 2)} to {prose.number(max(theory_force), 2)};
{prose.number(base_rms['HMAC'], 2)} mN RMS against NF's {prose.number(base_rms['NF'], 2)} and
NF5's {prose.number(base_rms['NF5'], 2)} at the base point), and at none the smallest *position*
error: {prose.number(min(along_size_ts), 2)} to {prose.number(max(along_size_ts), 2)} along size
and time scale, {' and '.join(prose.number(theory_position[i], 2) for i in noise_axis[1:])} with
more noise, {prose.number(theory_position[beta_zero], 2)} at $\\beta = 0$. NF5's second fast
coefficient leaves more error sample by sample, but less in the slow part that the closed loop
passes to the position (the effect chapter 7's force-estimate table showed).
""")
views.claim("at every point of the map the two-block filter has the smallest force-estimate "
            "error", max(theory_force) <= 1.0 + 1e-9)
views.claim("at no point of the map has it the smallest position error", min(theory_position) > 1)

# %% tags=["remove-input"]
noisiest = noise_axis[-1]
costs = {i: means(i) > 1.0 for i in (zero, noisiest)}
departs = [i for i in range(len(regime_points))  # the base point first
           if means(i).max() < 1.0 and theory_position[i] > 1.0]
departs = sorted(departs, key=lambda i: i != base_index)
beta_gap = means(beta_zero) - 1.0, means(beta_zero) - theory_position[beta_zero]
beta_closer_to_1 = np.all(np.abs(beta_gap[0]) < np.abs(beta_gap[1]))
views.say(f"""
Where the theory predicts a cost, the flights show one with no latent force
{on_paths(costs[zero])} (theory {prose.number(theory_position[zero], 2)}; flights
{flown(zero)}) and at {regime_points[noisiest].coordinate('noise'):g} times the noise
{on_paths(costs[noisiest])} (theory {prose.number(theory_position[noisiest], 2)}; flights
{flown(noisiest)}). They depart from it
{'at ' + ', '.join(place(i) for i in departs) if departs else 'nowhere'}: there the flights show
headroom on both paths and the theory none. The mapping is approximate in those places. The
flights' coefficient has a per-flight offset that never moves, which a slow block learns once and
a fast block keeps re-learning, and which the theory's wandering coefficient lacks; and
NF5-ideal's fast block holds $\\psi_\\beta$ beside $\\phi_m^*$'s state features, which one label
must share, where the theory has one constant feature. That is model mismatch, not the Kalman
argument, and it is all the headroom the map finds. The theory's
{prose.number(theory_position[beta_zero], 2)} at $\\beta = 0$, where its two shapes are the same
constant and NF5 becomes one block adapted twice as fast, {'does not appear' if beta_closer_to_1
else 'appears'} in flight ({flown(beta_zero)}, closer to {'1' if beta_closer_to_1 else 'it'}).
""")

# %% tags=["remove-input"]
views.claim("with no latent force the flights show a cost on both paths, as the theory does",
            np.all(costs[zero]))
views.claim("at the largest noise the flights show a cost on both paths, as the theory does",
            np.all(costs[noisiest]))
views.claim("the flights show headroom where the theory shows none at the largest latent force "
            "and the fastest wander", {largest, ts_axis[0]} <= set(departs))
views.claim("the theory's cost at beta = 0 does not appear in flight", beta_closer_to_1)

# %% tags=["remove-input"]
omega_ratio = [row.position for row in omega_theory]
views.say(f"""
The theory has one more axis, the one the paths fix in flight: how fast the latent shape varies
($v_x v_z$ varies at 1.0 to 3.1 rad/s on the book's paths). Along it the theory
{'*does* predict headroom' if min(omega_ratio) < 1.0 else 'predicts no headroom either'}: its
position ratio is """ + ", ".join(f"{prose.number(r, 2)} at {row.theory_point.omega:g} rad/s"
                                  for r, row in zip(omega_ratio, omega_theory)) + """. In the
linear-Gaussian model a slow block pays when its shape changes faster than the path; no point of
the map reaches that, so the map cannot test this prediction.
""")
views.claim("along the shape's frequency the theory's ratio falls, below 1 at the fastest",
            np.all(np.diff(omega_ratio) < 0.0) and omega_ratio[-1] < 1.0)

# %% [markdown]
# The picture: one plot per axis, the headroom on both paths with the ends of its interval,
# the theory's two ratios and the line at 1 (the fifth plot, omega, holds the theory alone).
# (Chapter 7 sets the learned controllers beside the worlds' points.)

# %%
with views.open_recording("08_regime", OUT) as regime_rec:
    drawn = regime_views.log_regime_map(regime_rec, regime_results, regime_theory_rows,
                                        theory_only={"omega": omega_rows})
    # y from everything drawn, clipped to [0.5, 1.5] (quick mode's intervals are far wider);
    # 9 legend rows: both paths' three lines, the theory's two, the line at 1
    y_range = study_blueprints.legend_room([np.clip(v, 0.5, 1.5) for v in drawn.values()], 9)
    omegas = [row.theory_point.omega for row in omega_theory]
    map_axes = {**regime_views.axis_values(regime_results), "omega": omegas}
    layout = study_blueprints.regime_map(map_axes, y_range)
    regime_rec.blueprint(layout, timeline=regime_views.TIMELINE)
print(f"Recording saved: {regime_rec.path}")

# %% tags=["remove-input"]
regime_values = regime_views.axis_values(regime_results)
views.figure(regime_rec.path, view=study_blueprints.regime_view_name("size", regime_values["size"]),
             caption="The regime map along the latent force's size: the headroom on both "
                     "paths with its interval, the theory's position and force ratios, and the "
                     "line at 1.",
             alt="Headroom and the theory's ratios against the latent force's size.")
# %% [markdown]
# ## The theory along the latent dimension
#
# Chapter 7's theory gave the latent force one shape. A fast block pays a variance price
# for every coefficient it adapts: with $d$ latent shapes, NF5 adapts $1 + d$ coefficients at
# the manageable block's rate, while HMAC holds $d$ of them in a slow block. If the slow-fast
# argument is right anywhere, it is along $d$. The one-axis model becomes
#
# $$ \dot a_m = -\lambda_m a_m + w_m, \qquad \dot a_{r,i} = -a_{r,i}/T_r + w_{r,i}, \qquad
#    y_k = a_m + \sum_{i=1}^{d} \phi_{r,i}(t_k)\, a_{r,i} + v_k , $$
#
# with $\phi_{r,i}(t) = (1-\beta) + \beta\sqrt2\sin(\omega_i t + \varphi_i)$: sines and cosines
# at four frequencies in the band the paths' own velocity products span (1.2 to 3.1 rad/s at
# the theory's 2.4), so that more shapes means more shapes, not faster ones. Each coefficient
# has size $\sigma_r/\sqrt d$: the latent force's total size $\sigma_r$ stays the same as $d$
# grows. The three filters, the exact covariance propagation and the closed loop to the
# position are chapter 7's (`hmac_mini/studies/regime/kalman_theory.py`, the same function,
# bit for bit the one-shape theory at $d = 1$). The shapes:

# %%
from hmac_mini.studies.regime import kalman_theory
from hmac_mini.studies.regime import latent_dimension
from hmac_mini.studies.regime import theory as regime_theory

views.show_source(kalman_theory.latent_shapes)

# %% [markdown]
# The theory at the book's noise and at constant coefficients ($T_r$ = 1000 s), for
# $d$ = 1 to 8 and a total latent size from 20 mN, about the worlds' own latent force, to
# 0.2 N, half the vehicle's weight (quick mode: fewer points). The ratio is HMAC's position
# MSE over the better one-block filter's (below 1: two blocks win):

# %%
THEORY_DIMS = (1, 2, 4, 8) if QUICK else tuple(range(1, 9))
THEORY_SIZES = (0.02, 0.2) if QUICK else (0.02, 0.05, 0.1, 0.2)
started = time.perf_counter()
dimension_rows = regime_theory.dimension_sweep(THEORY_DIMS, THEORY_SIZES, jobs=JOBS)
theory_wall_s = time.perf_counter() - started
dimension_theory = [regime_theory.TheoryRow(row) for row in dimension_rows]
along = {size: [r for r in dimension_theory if r.theory_point.sigma_r == size]
         for size in THEORY_SIZES}
views.show_table([[f"{1e3 * size:g}", *(f"{r.position:.3f}" for r in rows)]
                  for size, rows in along.items()],
                 ["total size [mN]", *(f"d = {d}" for d in THEORY_DIMS)],
                 caption="Theory: HMAC's position MSE over the better one-block filter's")
print(f"{len(dimension_rows)} theory points: {theory_wall_s:.0f} s")

# %% tags=["remove-input"]
BOOK_SIZE = latent_dimension.SIZE  # the worlds' latent size, the map's (below)
at_book = [r.position for r in along[BOOK_SIZE]]
beyond_theory = [r.position for r in along[max(THEORY_SIZES)]]
wins = [(size, r.theory_point.latent_dim) for size, rows in along.items() for r in rows
        if r.position < 1.0]
smallest_win = min((s for s, _ in wins), default=None)
prose.claim("at the book's latent size two blocks lose at every number of shapes",
            min(at_book) > 1.0)
prose.claim("beyond it two blocks win, and more shapes win more",
            beyond_theory[-1] < beyond_theory[0] < 1.0)
win_text = ("nowhere in the sweep" if smallest_win is None else
            f"first at {1e3 * smallest_win:g} mN (at "
            f"{prose.count_of(sum(s == smallest_win for s, _ in wins), len(THEORY_DIMS))} "
            "numbers of shapes)")
views.say(f"At the book's latent size, {1e3 * BOOK_SIZE:g} mN, two blocks *lose* at every "
          "number of shapes: "
          f"{min(at_book):.3f} to {max(at_book):.3f}. NF5's extra fast coefficients leave more "
          "error sample by sample but less in the slow part that the closed loop passes to the "
          "position, and more shapes give it more of them. Two blocks win only once the latent "
          f"force is large: {win_text}; at {1e3 * max(THEORY_SIZES):g} mN the ratio falls from "
          f"{beyond_theory[0]:.3f} with one shape to {beyond_theory[-1]:.3f} with "
          f"{THEORY_DIMS[-1]}. So the latent dimension does what the slow-fast argument says, but "
          "only where the latent force is several times the size the book's physics gives it.")

# %% [markdown]
# ## The map along the latent dimension, in flights
#
# The theory's model is one axis with sinusoidal shapes; the flights have two axes, the
# closed loop's own dynamics and $\phi_m^*$'s eight state features. So the map flies it. To
# the benign world add a **shape mixture** (`hmac_mini/world/shaped_force.py`): $d$ latent
# shapes $\psi_i(v)$, products of the velocities of degree 2 to 4 that no $\phi_m^*$ feature
# holds, each scaled to unit RMS along the map's path, with coefficients of their own,
#
# $$ f_{r,\text{extra}} = \frac{\sigma}{\sqrt d} \sum_{i=1}^{d} c_i(t)\,\psi_i(v)
#    \quad\text{on both axes}, $$
#
# $c_i$ zero-mean with unit variance, moving in one of three ways: **constant** (drawn per
# flight), a **walk** (an Ornstein-Uhlenbeck process) or **jumps** (redrawn at random
# instants), the last two with the background draft's time scale, 20 s. Walk and jumps have
# the same autocorrelation $e^{-|t|/T}$: a linear filter meets the same second moments in
# both, so the theory cannot tell them apart, while a jump is the hardest case for a slow
# block. The axes are $d$, the drift and the label noise (the velocity noise times 1 or 3),
# at the total size $\sigma$ = 20 mN, about the worlds' own latent force, and two points at
# 0.2 N where the theory says two blocks win. (A velocity-dependent force also has a velocity
# gradient, which works against the loop's damping $2m\Lambda$; the 0.2 N points show what
# that does.) The path is the non-periodic random one (sums of sinusoids at 0.05 to 0.35 Hz with a
# new draw per flight seed), not the book's periodic two. The ideal $\phi_r^*$ holds the
# mixture's shapes exactly, and HMAC's latent gains follow its physics
# (`latent_dimension.mixture_gains`). The headroom is the same paired ratio as above, over 10
# flight seeds of 30 s a point in full mode, 3 of 12 s in quick mode, with the theory beside
# every point:

# %%
views.show_source(latent_dimension.mixture_gains)

# %%
dimension_config = latent_dimension.config_for(QUICK)
started = time.perf_counter()
dimension_map = latent_dimension.latent_dimension_map(dimension_config, QUICK, jobs=JOBS)
dimension_wall_s = time.perf_counter() - started
dimension_json = output_dir("08_regime") / "latent_dimension.json"
dimension_json.write_text(json.dumps(dimension_map, indent=1))
dimension_points = latent_dimension.LatentDimensionMap.from_record(dimension_map).points
dimension_table = []
for e in dimension_points:
    dimension_table.append([e.dim, e.drift, f"x{e.noise:g}", f"{1e3 * e.size:g}",
                            interval(e.headroom), e.better_one_block.replace("-ideal", ""),
                            f"{e.theory.position:.3f}",
                            len({r["seed"] for r in e.records if r["crashed"]})])  # any
views.show_table(dimension_table, ["d", "drift", "noise", "size [mN]", "headroom H", "vs",
                                   "theory: position", "seeds crashed"],
                 caption="The map along the latent dimension: headroom H [95 % interval] on the "
                         "random path, and the theory at the same point")
print(f"{len(dimension_points)} points x {len(dimension_config.seeds)} seeds x "
      f"{dimension_config.duration:g} s, 3 structures, and the theory beside: "
      f"{dimension_wall_s:.0f} s")

# %% tags=["remove-input"]
book_points = [e for e in dimension_points if e.size == latent_dimension.SIZE]
beyond_points = [e for e in dimension_points if e.size == latent_dimension.BEYOND]


def head_range(entries):
    """The headroom's range over some points, and how many intervals lie below and above 1."""
    h = [e.headroom for e in entries]
    gm = [x["geometric_mean"] for x in h]
    below, above = sum(x["high"] < 1.0 for x in h), sum(x["low"] > 1.0 for x in h)
    return (f"{min(gm):.3f} to {max(gm):.3f}, the interval below 1 at "
            f"{prose.count_of(below, len(h))} and above 1 at {prose.count_of(above, len(h))}")


def crashed_seeds(entry):
    """The flight seeds on which all three structures crashed."""
    seeds = [{r["seed"] for r in entry.records if r["crashed"] and r["controller"] == s}
             for s in ("NF-ideal", "NF5-ideal", "HMAC-ideal")]
    return len(set.intersection(*seeds))


def at_dim(drift, dim):
    """The headroom at the book's size and noise for one drift and number of shapes."""
    return next(e.headroom["geometric_mean"] for e in book_points
                if (e.drift, e.dim, e.noise) == (drift, dim, 1.0))


# %% tags=["remove-input"]
constant = [e for e in book_points if e.drift == "constant"]
moving = [e for e in book_points if e.drift != "constant"]
theory_book = [e.theory.position for e in book_points]
prose.claim("the theory gives two blocks no headroom at any point of the map at the book's size",
            min(theory_book) > 1.0)
flown_drifts = sorted({e.drift for e in book_points}, key=latent_dimension.DRIFTS.index)
few, many = min(e.dim for e in book_points), max(e.dim for e in book_points)
more_pays = np.mean([np.log(at_dim(k, many) / at_dim(k, few)) for k in flown_drifts]) < 0.0
prose.claim("in flight, more latent shapes give the hierarchy more headroom", more_pays)
views.say(f"At the book's latent size the theory beside the map says two blocks lose at every "
          f"point ({min(theory_book):.3f} to {max(theory_book):.3f}). "
          + ("The flights say something else where the coefficients are constant per flight"
             if any(e.headroom["high"] < 1.0 for e in constant) else
             "In flight, where the coefficients are constant per flight")
          + f": headroom {head_range(constant)}. With "
          f"coefficients that walk or jump it is {head_range(moving)}. "
          f"At {latent_dimension.BEYOND:g} N: "
          + ", ".join(f"$d$ = {e.dim}: {interval(e.headroom)} "
                      f"(theory {e.theory.position:.3f}), with "
                      f"{prose.count_of(crashed_seeds(e), len(dimension_config.seeds))} seeds "
                      "crashed for every structure" for e in beyond_points)
          + ". Where the theory's regime begins, this vehicle, on this path, does not "
          + ("" if all(crashed_seeds(e) == len(dimension_config.seeds) for e in beyond_points)
             else "always ")
          + "stay in the air: a latent force that large and that steep in the velocity outruns "
          "the loop.")

# %% tags=["remove-input"]
views.say("Along the latent dimension (book's noise) the flights' headroom goes from "
          + ", ".join(f"{at_dim(k, few):.3f} to {at_dim(k, many):.3f} ({k})" for k in flown_drifts)
          + f" between {few} and {many} shapes: "
          + ("more shapes give the slow block more to hold, the slow-fast argument's direction, "
             "which the theory beside it does not reproduce." if more_pays else
             "more shapes do not give the slow block more to hold."))

# %% [markdown]
# Where flights and theory disagree, look at what the theory leaves out. Its fast block adapts
# $1 + d$ coefficients on one axis; NF5-ideal's adapts $\phi_m^*$'s eight, $\phi_r^*$'s four and
# the mixture's $d$ on each axis, all sharing one label per axis and sample, so each fast
# coefficient costs it more variance than in the theory, and a coefficient that never moves
# is one the slow block learns once. That is the reading chapter 7's map gave its flights'
# headroom at a large, per-flight constant force, and the same caution holds: it is a property
# of these features and this label, not of the Kalman argument. Does the map pass the premise
# test? Its latent force is the benign world's plus the mixture:

# %%
mixture_points = [{"dim": d, "drift": "constant", "noise": 1.0, "size": BOOK_SIZE}
                  for d in (1, max(latent_dimension.QUICK_DIMS))]
mixture_premise = {p["dim"]: latent_dimension.point_premise(p, dimension_config, JOBS)
                   for p in mixture_points}
views.show_table([[d, f"{1e3 * e['rms_N']:.1f}", f"{e['window']:.3f}", f"{e['window_centred']:.3f}",
                   f"{e['flight']:.3f}", f"{e['flight_with_phi_r']:.3f}"]
                  for d, e in mixture_premise.items()],
                 ["d", "f_r RMS [mN]", "R² phi_m*, 2 s", "same, centred", "R² phi_m*, flight",
                  "R² +phi_r*, flight"],
                 caption="The premise test at the map's points (constant coefficients)")

# %% tags=["remove-input"]
mixture_pass = [premise.is_candidate({"random": e}) for e in mixture_premise.values()]
held = [e["window"] for e in mixture_premise.values()]
held_centred = [e["window_centred"] for e in mixture_premise.values()]
views.say("The map's own points do not change the premise much: over 2 s $\\phi_m^*$ still holds "
          f"{min(held):.3f} to {max(held):.3f} of the latent force ({min(held_centred):.2f} to "
          f"{max(held_centred):.2f} of its variation within the window), "
          + ("so they fail the gate too" if not any(mixture_pass) else
             f"and {prose.count_of(sum(mixture_pass), len(mixture_pass))} pass the gate")
          + ", while the ideal $\\phi_r^*$ raises the whole flight's share from "
          f"{min(e['flight'] for e in mixture_premise.values()):.2f} to "
          f"{min(e['flight_with_phi_r'] for e in mixture_premise.values()):.2f} or more. Over two "
          "seconds on the book's slow paths a smooth function of the velocity is nearly linear in "
          "it, and $\\phi_m^*$ holds $1, v_x, v_z$: the fast block follows such a shape locally. "
          "Where the map above shows headroom at such points, the gate, as set, is stricter than "
          "the flights.")

# %% [markdown]
# The picture: on the left the theory along the latent dimension, one line per total size,
# and the line at 1; on the right the flights' headroom along it at the book's size and
# noise, per drift, with the ends of its interval and the theory at the same points.

# %%
with views.open_recording("08_latent_dimension", OUT) as dimension_rec:
    drawn_dimension = regime_views.log_dimension_map(dimension_rec, dimension_rows, dimension_map)
    flown_dims = sorted({e.dim for e in dimension_points})
    dimension_axes = {"theory_dimension": list(THEORY_DIMS), "flights_dimension": flown_dims}
    clipped = [np.clip(v, 0.3, 1.7) for v in drawn_dimension.values()]
    dimension_range = study_blueprints.legend_room(clipped, 10)
    dimension_rec.blueprint(study_blueprints.regime_map(dimension_axes, dimension_range),
                            timeline=regime_views.TIMELINE)
print(f"Recording saved: {dimension_rec.path}")

# %% tags=["remove-input"]
theory_view = study_blueprints.regime_view_name("theory_dimension", list(THEORY_DIMS))
views.figure(dimension_rec.path, view=theory_view,
             caption="The theory along the latent dimension: HMAC's position MSE over the better "
                     "one-block filter's against the number of latent shapes, one line per total "
                     "latent size; only the largest sizes fall below 1.",
             alt="Ratio curves against the number of latent shapes, one per latent size.")
flights_view = study_blueprints.regime_view_name("flights_dimension", flown_dims)
views.figure(dimension_rec.path, view=flights_view,
             caption="The flights along the latent dimension at the book's latent size: the "
                     "headroom per drift with its interval, and the theory at the same points.",
             alt="Headroom curves with interval bands against the number of latent shapes.")

# %% [markdown]
# ## Is there a world to design?
#
# A world for the hierarchy would have to pass the premise test and sit where the theory
# and the map show headroom well below 1 (the aim was 0.85 on the figure-8 and the wave),
# with latent effects of physically motivated shapes and sizes. The design criterion would be
# measured with ideal features only and frozen before any learned controller flew there.
# Whether to try is decided from the theory and the map above, against the size of latent
# force the book's physics gives a 41 g vehicle:

# %% tags=["remove-input"]
world_latent = max(e["rms_N"] for per in premises.values() for e in per.values())
aim = 0.85
reaching = [(size, r.theory_point.latent_dim) for size, rows in along.items() for r in rows
            if r.position <= aim]
smallest_reach = min((s for s, _ in reaching), default=None)
flown_reach = [e for e in dimension_points if e.headroom["high"] <= aim]
physical = smallest_reach is not None and smallest_reach <= 2.0 * world_latent
prose.claim("the theory reaches the aim only beyond twice the worlds' latent force", not physical)
reach_text = ("nowhere in the sweep" if smallest_reach is None else
              f"first at a total latent force of {1e3 * smallest_reach:g} mN, "
              f"{smallest_reach / world_latent:.1f} times the largest latent force of the book's "
              "worlds "
              f"({1e3 * world_latent:.0f} mN RMS on these flights) and "
              f"{100 * smallest_reach / vehicle.weight:.0f} % of the vehicle's weight")
flown_total = len(dimension_points)
flights_text = (f"none of the {flown_total} has an interval wholly at or below {aim}"
                if not flown_reach else
                f"{prose.count_of(len(flown_reach), flown_total)} have an interval wholly at or "
                f"below {aim}: " + ", ".join(f"$d$ = {e.dim}, {e.drift}, "
                                             f"{1e3 * e.size:g} mN"
                                             for e in flown_reach))

# %% tags=["remove-input"]
views.say(f"The theory reaches a ratio of {aim} {reach_text}. Of the map's points in flight, "
          f"{flights_text}. What the flights do show at the book's size, a headroom of "
          f"{min(at_dim(k, many) for k in flown_drifts):.2f} to "
          f"{max(at_dim(k, many) for k in flown_drifts):.2f} with {many} shapes, the theory does "
          "not predict and the premise gate "
          + ("rejects" if not any(mixture_pass) else "lets through")
          + "; a world there would need that many independent latent effects, each with its own "
          "coefficient and a shape outside $\\phi_m^*$'s span, where the book's effects (plate, "
          "battery, draft) put almost all of their force inside it. "
          + ("**So the theory shows no regime for the hierarchy within the physical range of this "
             "vehicle's latent effects, the map only a modest one short of the aim that the theory "
             "does not explain, and no world is designed for it:** the book's worlds stay as they "
             "are." if not physical else
             "The theory shows a regime within twice the worlds' latent force: a world there is "
             "the next step."))

# %% [markdown]
# ## Summary

# %% tags=["remove-input"]
beyond_crashed = sum(crashed_seeds(e) for e in beyond_points)
beyond_flown = len(beyond_points) * len(dimension_config.seeds)
crooked_mean = {p: h["geometric_mean"] for p, h in crooked_h.items()}
views.say(f"""
* With ideal features, HMAC-ideal over the better of NF-ideal and NF5-ideal (the headroom) is
  about 1 in every world tried, the designed crooked-plate world included (full mode:
  {prose.number(crooked_mean['figure8'])} on the figure-8,
  {prose.number(crooked_mean['wave'])} on the wave); the target, {TARGET}, is out
  of reach.

* The premise test says why before any controller flies: over every 2 s window the manageable
  features $\\phi_m^*$ hold nearly all of the latent force in both worlds, far above the gate of
  0.8, and the ideal $\\phi_r^*$ adds almost nothing over a whole flight.

* The regime map along size, shape, time scale and noise, with the linear-Gaussian theory beside
  it, finds the structure alone paying where the theory says it cannot
  ({', '.join(place(i) for i in departs) if departs else 'nowhere'}), by
  {prose.percent(smallest, 0)} at most in this run ({seeds_text} a point), and paying less or
  costing where the label is noisier {on_paths(rises)}.

* Along the latent dimension the theory does what the slow-fast argument says, but only for
  latent forces several times the book's: at the book's size two blocks lose at every number of
  shapes, and where they win {prose.count_of(beyond_crashed, beyond_flown)} flight seeds crash
  for every structure on a non-periodic path. In flight, at the book's size, {many} latent
  shapes give a headroom of {prose.number(min(at_dim(k, many) for k in flown_drifts), 2)} to
  {prose.number(max(at_dim(k, many) for k in flown_drifts), 2)}{
  ' that the theory does not predict' if more_pays else ', no more than fewer shapes give'},
  short of the aim of {aim}.

* The premise test {'rejects even those points' if not any(mixture_pass) else
  'lets some of those points through'}: over two seconds $\\phi_m^*$ holds nearly all of any
  smooth velocity-dependent force. No world is designed for the hierarchy, the book's worlds
  stay as they are, and this chapter is where it says so.
""")

# %% [markdown]
# ## Exercises
#
# **To think about** (not graded):
#
# 1. Run the premise test at every point of the map (`latent_dimension.point_premise`). Which
#    points pass the gate, do those with headroom below 1 all pass it, and is the gate's 0.8
#    the right line?
# 2. In `kalman_theory.TheoryPoint`, set `size_per_shape=True` (each shape keeps its size as
#    $d$ grows). Where do two blocks win now, and what total latent force does that take?
# 3. The theory treats jumps and a walk alike (same second moments). Fly the map's jump
#    points with a jump every 60 s instead of 20 s (`latent_dimension.TIME_SCALE`): does the
#    slow block suffer more from a rare change than from a frequent one?

# %% tags=["remove-cell"]
RESULTS = {
    "headroom": {
        "latent_gains": {n: dataclasses.asdict(adaptive_gains(n).latent) for n in GAIN_WORLDS},
        "frozen": frozen_h,
        "better_one_block": {n: {p: s.better_one_block(p) for p in headroom_study.PATHS}
                             for n, s in design.items()},
        "reaches_target": reaches_target,
        "frozen_mse": {n: s.mses("figure8") for n, s in design.items()},
        "config": dataclasses.asdict(REPRODUCE),
        "here": here_summary.record, "records": here_results.records,
        "frozen_checked": len(checked), "frozen_difference": frozen_difference,
        "frozen_tolerance": frozen_tolerance,
        "flown_mse": flown_mse,
        "recording": str(headroom_rec.path),
    },
    "premise": {"worlds": premises,
                "candidates": {w: premise.is_candidate(p) for w, p in premises.items()},
                "seeds": list(PREMISE_SEEDS), "duration_s": PREMISE_S,
                "mixture": {str(d): e for d, e in mixture_premise.items()}},
}

# %% tags=["remove-cell"]
RESULTS |= {
    "regime": {
        "json": str(regime_json), "seeds": len(regime_config.seeds),
        "duration_s": regime_config.duration, "wall_s": regime_wall_s, "axes": regime_axes,
        "points": [{"point": e.point,
                    "headroom": {p: e.headroom(p) for p in PATHS},
                    "better": {p: e.summary.better_one_block(p) for p in PATHS},
                    "theory": {k: t[k] for k in ("theory_point", "errors", "position", "force")}}
                   for e, t in zip(regime_points, regime_theory_rows)],
        "omega": [{"omega": row.theory_point.omega, "position": row.position,
                   "force": row.force} for row in omega_theory],
        "recording": str(regime_rec.path),
        "size_view": study_blueprints.regime_view_name("size", regime_values["size"]),
    },
    "dimension_theory": [{k: r[k] for k in ("theory_point", "errors", "position", "force")}
                         for r in dimension_rows],
    "dimension_map": {"json": str(dimension_json), "seeds": len(dimension_config.seeds),
                      "duration_s": dimension_config.duration, "wall_s": dimension_wall_s,
                      "points": [{"point": e.point, "summary": e.record["summary"],
                                  "theory": {"position": e.theory.position,
                                             "force": e.theory.force}}
                                 for e in dimension_points],
                      "recording": str(dimension_rec.path), "axes": dimension_axes},
    "more_shapes_pay_in_flight": bool(more_pays),
    "verdict": {"world_latent_rms_N": world_latent, "smallest_size_reaching_aim": smallest_reach,
                "physical": physical, "flown_reaching_aim": len(flown_reach)},
}
