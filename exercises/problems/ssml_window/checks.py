"""Checks of the chapter 4 SSML exercise.

hmac_mini computes this loss inside its training loop (torch, batched): the hidden checks
grade against the instructor's solution, the public ones check properties.
"""

import math

import numpy as np

from exercises import references as ref
from exercises.framework import Check, Exercise, Wrong, as_array, close

EXERCISE = Exercise("ssml_window", 4, "one SSML window step with the movement cost (Alg. 1)")


def _window(rng, k=3, b=12, c=5, d=2, n=2, noise=0.2):
    phi = rng.normal(size=(k, b, d))
    a = rng.normal(size=(k, d, n))
    y = phi @ a + noise * rng.normal(size=(k, b, n))
    adapt = np.stack([rng.permutation(b)[:c] for _ in range(k)]).astype(np.int64)
    return dict(phi=phi, y=y, adapt_index=adapt, theta=rng.normal(size=7), theta_prev=rng.normal(size=7),
                w=0.3, gamma=None, ridge=0.0)


def _call(calls, args, what):
    return as_array(calls.call("ssml_window_loss", **args), (3,), what)


def explained(calls, rng):
    args = _window(rng, noise=0.0)
    args["theta_prev"] = args["theta"].copy()
    got = _call(calls, args, "a window one a_r per flight explains")
    if abs(got[0]) > 1e-10:
        raise Wrong("data term: a window that phi a_k explains exactly must have zero data loss "
                    "(fit each flight's a_k on its own adaptation points)")
    if got[1] != 0.0:
        raise Wrong("movement cost: it must vanish when theta equals theta_prev")
    return "an exactly explained window: correct"


def movement(calls, rng):
    args = _window(rng)
    got = _call(calls, args, "movement cost")
    want = args["w"] * np.sum((args["theta"] - args["theta_prev"]) ** 2)
    close(got[1:2], np.array([want]), "movement cost", hints=[
        (lambda x: np.sqrt(x / args["w"]) * args["w"], "the distance must be squared")])
    if not math.isclose(got[2], got[0] + got[1], rel_tol=1e-12):
        raise Wrong("total: it must be data + movement")
    grad = as_array(calls.call("movement_gradient", theta=args["theta"], theta_prev=args["theta_prev"],
                               w=args["w"]), args["theta"].shape, "movement gradient")
    close(grad, 2 * args["w"] * (args["theta"] - args["theta_prev"]), "movement gradient",
          hints=[(lambda x: x / 2, "a factor 2 is missing")])
    return "movement cost, total and gradient: correct"


### BEGIN HIDDEN TESTS
def _against_solution(calls, args, what):
    want = np.array(ref.instructor("ssml_window").ssml_window_loss(**args))
    return close(_call(calls, args, what), want, what)


def random_windows(calls, rng):
    for i in range(3):
        _against_solution(calls, dict(_window(rng), ridge=1e-4, gamma=3.0), f"random window {i + 1}")
    return "random windows: correct"


def training_points(calls, rng):
    args = _window(rng, b=10, c=4, noise=0.0)
    args["y"][:, :, :] += 0.0
    for k, rows in enumerate(args["adapt_index"]):
        train = np.setdiff1d(np.arange(10), rows)
        args["y"][k, train] += rng.normal(size=(len(train), 2))
    return _against_solution(calls, args, "training points are the rows not used to fit")
### END HIDDEN TESTS


CHECKS = [
    Check("an exactly explained window", 2, explained, seed=14),
    Check("movement cost and its gradient", 2, movement, seed=15),
### BEGIN HIDDEN TESTS
    Check("random windows", 3, random_windows, seed=30, hidden=True),
    Check("training points exclude the adaptation points", 1, training_points, seed=31, hidden=True),
### END HIDDEN TESTS
]
