"""Lecture demos: ``python -m hmac_mini.demo NAME [--save FILE.rrd] [--duration S] [--seed N]``.

Each demo flies the book's controllers in one of the book's scenarios, side by side in one
lockstep batch (the same wind, latent draws and sensor noise for all), and shows the flights in
rerun: the live viewer where a display exists, else a saved recording and how to open it.
``python -m hmac_mini.demo`` alone lists the demos.

The learned controllers (NF, HMAC) use the book's quick-mode models
(:func:`hmac_mini.studies.book.models.book_models` with ``quick=True``): cached in the output
folder after their first training, which takes a short while once, said on screen.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmac_mini import views
from hmac_mini.command_line import OneLineParser
from hmac_mini.control.factory import make_controller
from hmac_mini.flight.records import FlightLog
from hmac_mini.flight.simulator import Flight, Simulator
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.paths import output_dir
from hmac_mini.views import blueprints
from hmac_mini.world.environment import Scenario
from hmac_mini.world.params import SensorParams
from hmac_mini.world.wind import SteppingWindCondition, WindCondition, wind_condition

ADAPTIVE = ("NF-C", "NF", "HMAC")
LEARNED = ("NF", "HMAC")


@dataclass(frozen=True)
class Demo:
    """One demo: who flies, which path, in which wind, with which air plate, and what is shown."""

    name: str
    summary: str
    controllers: tuple[str, ...]
    trajectory: str
    condition: str | WindCondition  # a name of the book's conditions, or a condition itself
    plate: str
    show_latent: bool = False
    duration: float = 30.0


def _speeds(name: str) -> tuple[float, float, float]:
    return wind_condition(name).fan_speeds


# The latent demo's manageable wind: the fans step between the book's conditions every 10 s.
STEPPING_WIND = SteppingWindCondition(
    "wind1, wind3 from 10 s, wind2 from 20 s",
    _speeds("wind1"),
    steps=((10.0, _speeds("wind3")), (20.0, _speeds("wind2"))),
)

DEMOS = {
    d.name: d
    for d in (
        Demo(
            "wind-gust",
            "NF and HMAC side by side in the same gusty wind (wind3): errors and a^ over time",
            ("NF", "HMAC"),
            "figure8",
            "wind3",
            "type1",
        ),
        Demo(
            "figure8",
            "every controller on the figure-8 in the test condition (wind3, plate type 1)",
            ("PID", "INDI", "NF-C", "NF", "HMAC", "oracle"),
            "figure8",
            "wind3",
            "type1",
        ),
        Demo(
            "transfer",
            "NF and HMAC trained with plate type 1, flown with air plate type 2",
            ("NF-C", "NF", "HMAC"),
            "figure8",
            "wind3",
            "type2",
        ),
        Demo(
            "latent",
            "HMAC while the fans step (wind1, wind3 at 10 s, wind2 at 20 s): the latent force "
            "(battery, draft, plate) drifting beside the stepping manageable wind force; a^_m and "
            "a^_r follow them",
            ("HMAC",),
            "figure8",
            STEPPING_WIND,
            "type1",
            show_latent=True,
        ),
    )
}


@dataclass
class DemoFlight:
    log: FlightLog
    history: dict | None  # adaptive controllers: t, a (a^ per tick), force (Phi a^)


def load_features(controllers) -> dict[str, dict]:
    """The quick-mode book features of the learned controllers among ``controllers``."""
    if not any(c in LEARNED for c in controllers):
        return {}
    from hmac_mini.studies.book.models import book_models  # late: it imports torch

    print(
        "Loading the book's quick-mode models (NF, HMAC): from the cache in "
        f"{display_path(output_dir('models'))} if there, else trained now (a short while, once)...",
        flush=True,
    )
    started = time.perf_counter()
    models = book_models(True, output_dir())
    print(f"  models ready in {time.perf_counter() - started:.1f} s", flush=True)
    return {name: models[name].features() for name in LEARNED}


def fly_all(demo: Demo, duration: float, seed: int) -> dict[str, DemoFlight]:
    """Fly every controller of ``demo`` through the same wind, latent draws and sensor noise,
    all at once: one lockstep batch, one flight per controller."""
    features = load_features(demo.controllers)
    sensors = SensorParams()
    sim = Simulator(Scenario(demo.condition, demo.plate), sensors=sensors)
    controllers = {}
    for name in demo.controllers:
        options = {"sensors": sensors, "record": True} if name in ADAPTIVE else {}
        controllers[name] = make_controller(
            name,
            features=features.get(name),
            truth=sim.truth_probe() if name == "oracle" else None,
            **options,
        )
    trajectory = make_trajectory(demo.trajectory)
    started = time.perf_counter()
    results = sim.fly_batch(
        [Flight(c, trajectory, duration, seed, keep_log=True) for c in controllers.values()]
    )
    flights = {}
    for (name, controller), result in zip(controllers.items(), results):
        print(
            f"  {name:7s} {'crashed' if result.status.crashed else 'flew'} {duration:.0f} s",
            flush=True,
        )
        flights[name] = DemoFlight(result.log, controller.history() if name in ADAPTIVE else None)
    print(
        f"  {len(flights)} flight(s) side by side in {time.perf_counter() - started:.1f} s",
        flush=True,
    )
    return flights


def condition_of(demo: Demo) -> WindCondition:
    """The demo's wind condition (looked up by name for the book's conditions)."""
    return (
        demo.condition
        if isinstance(demo.condition, WindCondition)
        else wind_condition(demo.condition)
    )


def write_demo_recording(rec, demo: Demo, flights: dict[str, DemoFlight], duration: float) -> None:
    """Log the room, each flight, its error, a^ and force estimate, and the demo's layout."""
    condition = condition_of(demo)
    views.log_fans(rec, condition)  # the fans' speeds at the start
    views.log_wind_field(rec, condition)
    views.log_reference(
        rec,
        demo.trajectory,
        make_trajectory(demo.trajectory).sample(np.linspace(0, duration, 2000)),
    )
    for i, (name, flight) in enumerate(flights.items()):
        log, color = flight.log, views.flight_colors(name, i)
        views.log_flight_path(rec, name, log, index=i)
        views.log_vehicle_animation(rec, name, log, index=i)
        views.log_series(
            rec,
            f"error/{name}",
            log.t,
            1000 * log.position_error(),
            names=[f"{name} error [mm]"],
            colors=[color],
        )
        if flight.history is not None and len(flight.history["t"]):
            h = flight.history
            a = h["a"]
            views.log_series(
                rec,
                f"a_hat/{name}",
                h["t"],
                a,
                names=[f"{name} a^[{k}]" for k in range(a.shape[1])],
            )
            views.log_series(
                rec,
                f"force/{name}",
                h["t"],
                h["force"][:, 0],
                names=[f"{name}: Phi a^, x [N]"],
                colors=[color],
            )
    first = next(iter(flights.values())).log
    views.log_series(
        rec,
        "force/true",
        first.t,
        first.f_true[:, 0],
        names=["true force, x [N]"],
        colors=[(230, 230, 230)],
    )
    if demo.show_latent:
        views.log_series(
            rec,
            "latent/f_m",
            first.t,
            first.f_m,
            names=["manageable f_m,x [N]", "manageable f_m,z [N]"],
            colors=[(70, 140, 255), (150, 200, 255)],
        )  # blues: the fans
        views.log_series(
            rec,
            "latent/f_r",
            first.t,
            first.f_r,
            names=["latent f_r,x [N]", "latent f_r,z [N]"],
            colors=[(255, 140, 40), (255, 210, 120)],
        )  # oranges: the latent part
        views.log_series(
            rec, "latent_state/kappa", first.t, first.kappa, names=["battery factor kappa"]
        )
        views.log_series(
            rec,
            "latent_state/draft",
            first.t,
            first.draft,
            names=["draft x [m/s]", "draft z [m/s]"],
        )
        if isinstance(condition, SteppingWindCondition):
            speeds = np.array([condition.speeds_at(t) for t in first.t])
            views.log_series(
                rec,
                "fans",
                first.t,
                speeds,
                names=["bottom fan [m/s]", "middle fan [m/s]", "top fan [m/s]"],
                colors=[(70, 140, 255), (120, 170, 255), (170, 200, 255)],
            )
    rec.blueprint(
        blueprints.demo(
            list(flights),
            show_latent=demo.show_latent,
            stepping_fans=isinstance(condition, SteppingWindCondition),
        )
    )


SETTLE_S = 5.0
"""Seconds a flight needs after an event (a step of the fans) to show the response to it."""


def events(demo: Demo) -> list[float]:
    """The times [s] of the events a demo is about: the steps of a stepping wind."""
    condition = condition_of(demo)
    return [t for t, _ in condition.steps] if isinstance(condition, SteppingWindCondition) else []


def cut_off_note(demo: Demo, duration: float) -> str | None:
    """What a flight of ``duration`` seconds misses of the demo's events, or None."""
    missed = [t for t in events(demo) if t + SETTLE_S > duration]
    if not missed:
        return None
    needed = max(events(demo)) + SETTLE_S
    return (
        f"note: a {duration:g} s flight ends before it shows the fans' step"
        f"{'s' if len(missed) > 1 else ''} at {', '.join(f'{t:g} s' for t in missed)} "
        f"(each needs {SETTLE_S:g} s to show its response); --duration {needed:g} shows them all."
    )


def viewer_command(path: Path) -> str:
    """The command that opens ``path`` in rerun's viewer from here: the ``rerun`` script of this
    Python's environment (``.venv/bin/rerun`` in the README's set-up), else ``python -m rerun``."""
    script = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if script.is_file():
        return f"{display_path(script)} {display_path(path)}"
    return f"{display_path(Path(sys.executable))} -m rerun {display_path(path)}"


def has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def display_path(path: Path) -> str:
    """``path`` relative to the working folder when below it (what a user types), else as is."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def listing() -> str:
    lines = ["Lecture demos (python -m hmac_mini.demo NAME [--save FILE.rrd] [--duration S]):"]
    lines += [f"  {d.name:10s} {d.summary}" for d in DEMOS.values()]
    return "\n".join(lines)


class _Parser(OneLineParser):
    """The book's one-line parser; a bad argument also lists the demos."""

    def error(self, message: str):
        self.exit(2, f"{self.one_line(message)}\n{listing()}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m hmac_mini.demo",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", nargs="?", help="the demo (omit it to list them)")
    parser.add_argument(
        "--save",
        type=Path,
        metavar="FILE.rrd",
        help="save the recording to FILE.rrd (a new file) instead of opening the viewer",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="seconds of flight (default: the demo's own, 30 s)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="the flight's random seed (wind, latent, noise)"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.name is None:
        print(listing())
        return 0
    if args.name not in DEMOS:
        print(f"error: unknown demo {args.name!r}.\n{listing()}", file=sys.stderr)
        return 2
    demo = DEMOS[args.name]
    duration = demo.duration if args.duration is None else args.duration
    if not duration > 0:
        print(f"error: --duration must be positive, got {duration}", file=sys.stderr)
        return 2
    if args.save is not None:
        if args.save.suffix != ".rrd":
            print(
                f"error: --save needs a file name ending in .rrd, got {args.save}", file=sys.stderr
            )
            return 2
        if args.save.exists():
            print(
                f"error: {args.save} exists already; remove it or choose another name",
                file=sys.stderr,
            )
            return 2
        if not args.save.resolve().parent.is_dir():
            print(
                f"error: the folder of {args.save} does not exist; create it first", file=sys.stderr
            )
            return 2

    print(f"Demo {demo.name}: {demo.summary}", flush=True)
    note = cut_off_note(demo, duration)
    if note:
        print(note, flush=True)
    flights = fly_all(demo, duration, args.seed)
    stem = f"demo_{demo.name.replace('-', '_')}"
    if args.save is not None:  # written under a name of its own, then moved to FILE.rrd
        stem += f"_saving_{os.getpid()}"
    with views.open_recording(stem, output_dir()) as rec:
        write_demo_recording(rec, demo, flights, duration)
    path = rec.path
    if args.save is not None:
        shutil.move(str(path), str(args.save))
        print(
            f"Recording saved: {display_path(args.save)}  (open it with: "
            f"{viewer_command(args.save)})"
        )
        if note:
            print(note)
        return 0
    if has_display():
        from hmac_mini.views.headless_viewer import rerun_executable

        subprocess.Popen([str(rerun_executable()), str(path)], start_new_session=True)
        print(f"Opened the viewer on {display_path(path)}")
    else:
        print(
            f"No display here: the recording is saved at {display_path(path)}. Open it on a "
            f"machine with a screen: {viewer_command(path)}  (or: python -m hmac_mini.demo "
            f"{demo.name} --save FILE.rrd, and copy the file)"
        )
    if note:
        print(note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
