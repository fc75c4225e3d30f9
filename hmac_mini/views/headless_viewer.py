"""Rerun's headless viewer for this process: started on a free port (:func:`start_viewer`),
connected to (:func:`viewer_client`), shared with the processes a build starts
(:func:`shared_viewer`) and stopped (:func:`stop_viewer`). :mod:`hmac_mini.views.stills`
renders its stills through it.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import re
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

# The viewer starts at 1120 x 760 pixels and zooms its interface to UI_ZOOM: a still is
# rendered at twice the width a page shows it (about 560 points of rerun's interface in a
# column of about 660 px), so its text is sharp and a little larger than rerun's own.
WINDOW_SIZE = "1120x760"
UI_ZOOM = 2.0
_ZOOM_STEP = 0.1  # what one "zoom in" command adds to the interface's scale
START_TIMEOUT_S = 30.0
# The viewer's start-up notifications (software renderer, adapter) cover the window's top right
# for its first seconds; the first still waits until they are gone.
NOTIFICATIONS_S = 4.0

_viewer = None  # the one headless viewer of this process (client, process, start time)
SHARED_VIEWER = "HMAC_STILLS_VIEWER"
"""Environment variable: the port of a headless viewer that another process started for this
one to use (:func:`shared_viewer`; the book build starts one for all its chapters)."""


_viewer_port: int | None = None  # the port of the viewer this process started last


class StillsUnavailable(RuntimeError):
    """Rerun's headless viewer cannot render in this environment (the reason is the message)."""


def rerun_executable() -> Path:
    """The ``rerun`` binary shipped inside the rerun-sdk wheel."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).parent / "rerun"
    if not binary.is_file():
        raise StillsUnavailable(f"the rerun binary is missing from rerun-sdk ({binary.name})")
    return binary


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_viewer():
    """Start ``rerun --headless`` on a free port and connect a ViewerClient to it."""
    from rerun.experimental import ViewerClient

    global _viewer_port
    port = _viewer_port = _free_port()
    env = dict(os.environ)
    env.setdefault("XDG_RUNTIME_DIR", "/tmp")
    process = subprocess.Popen(
        [
            str(rerun_executable()),
            "--headless",
            "--window-size",
            WINDOW_SIZE,
            "--port",
            str(port),
            "--hide-welcome-screen",
            "--memory-limit",
            "25%",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    last_error: Exception | None = None
    while time.monotonic() < deadline:
        if process.poll() is not None:
            err = process.stderr.read().decode(errors="replace") if process.stderr else ""
            hint = (
                "no Vulkan driver: install Debian's mesa-vulkan-drivers (`make deps`)"
                if re.search(r"adapter|vulkan|wgpu", err, re.I)
                else err.strip()[-300:]
            )
            raise StillsUnavailable(f"rerun's headless viewer exited ({hint})")
        try:
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            break
        except Exception as error:  # not listening yet
            last_error = error
            time.sleep(0.2)
    else:
        process.kill()
        raise StillsUnavailable(f"rerun's headless viewer did not answer ({last_error})")
    if process.stderr:
        process.stderr.close()  # nothing reads it from here on; the viewer must not block on it
    for _ in range(round((UI_ZOOM - 1.0) / _ZOOM_STEP)):
        client.run_command("ui.zoom_in_ui")
    atexit.register(stop_viewer)
    return client, process, time.monotonic()


def stop_viewer() -> None:
    """End this process's headless viewer, if it started one (a shared one is left running)."""
    global _viewer
    if _viewer is None:
        return
    client, process, _ = _viewer
    _viewer = None
    del client  # a connected (not spawned) client cannot quit the viewer: end the process
    if process is not None and process.poll() is None:  # None: another process's viewer
        process.terminate()
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def viewer_client():
    """The ViewerClient of this process's headless viewer: the shared one (:data:`SHARED_VIEWER`),
    or one started here the first time (again if it died)."""
    global _viewer
    if _viewer is None or (_viewer[1] is not None and _viewer[1].poll() is not None):
        port = os.environ.get(SHARED_VIEWER)
        if port:  # a viewer another process started (and waited out the notifications of)
            from rerun.experimental import ViewerClient

            _viewer = (ViewerClient.connect(f"rerun+http://127.0.0.1:{int(port)}/proxy"), None, 0.0)
        else:
            _viewer = start_viewer()
    return _viewer[0]


@contextlib.contextmanager
def shared_viewer() -> Iterator[str | None]:
    """Start one headless viewer for this process and the processes it starts meanwhile (their
    figures connect to it through :data:`SHARED_VIEWER`): the book build's chapters, which
    would otherwise each start a viewer and wait out its start-up notices. Yields the port,
    or None where stills cannot be rendered here."""
    global _viewer
    try:
        _viewer = start_viewer()
    except StillsUnavailable:
        yield None
        return
    time.sleep(NOTIFICATIONS_S)
    port = _viewer_port
    previous = os.environ.get(SHARED_VIEWER)
    os.environ[SHARED_VIEWER] = str(port)
    try:
        yield str(port)
    finally:
        if previous is None:
            os.environ.pop(SHARED_VIEWER, None)
        else:
            os.environ[SHARED_VIEWER] = previous
        stop_viewer()


def viewer_started_at() -> float:
    """When this process's viewer started (time.monotonic); 0 for a shared one, which its
    starter waited out the start-up notifications of."""
    return 0.0 if _viewer is None else _viewer[2]
