"""Screenshot of a recording in the Rerun viewer's default layout, for the README.

Run: python -m viz.screenshot RUN.rrd docs/recording.png [SIM_TIME_S] [--view NAME]

``--view`` takes one view of the layout (the first whose name starts with NAME),
e.g. ``--view speedrun`` for the speed profile.

Needs a viewer that can render offscreen: on a machine without a GPU, Mesa's
software Vulkan driver (Debian: mesa-vulkan-drivers) with WGPU_BACKEND=vulkan.
The viewer is started headless on a free port and waited for (it is ready when
it has loaded the recording, and a screenshot returns once painted), then quit.
"""

from __future__ import annotations

import os
import socket
import sys
import tempfile
import time
from pathlib import Path

import rerun.blueprint as rrb

from .recorder import APPLICATION_ID, TIMELINE, default_blueprint, read_back

VULKAN_DRIVER_FOLDERS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d",
                         "/usr/local/share/vulkan/icd.d")
"""Where the Vulkan loader finds drivers (ICD manifests) on Linux."""
LOAD_TIMEOUT_S, LOAD_POLL_S = 120.0, 0.2
"""How long a recording may take to load into the viewer, and how often to look."""


class ScreenshotError(RuntimeError):
    """What is missing or went wrong, in one line."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def check_vulkan() -> None:
    """The viewer renders with Vulkan when headless: without a driver it panics."""
    if not sys.platform.startswith("linux"):
        return
    extra = os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES")
    if extra or any(Path(folder).is_dir() and any(Path(folder).glob("*.json"))
                    for folder in VULKAN_DRIVER_FOLDERS):
        return
    raise ScreenshotError("no Vulkan driver to render with: install Mesa's software one "
                          "(Debian: apt install mesa-vulkan-drivers)")


def _view_named(container, name: str):
    """The first view of the layout whose name starts with ``name``."""
    found = []

    def walk(item):
        if isinstance(item, rrb.View):
            found.append(item)
        for child in getattr(item, "contents", None) or []:
            if not isinstance(child, str):
                walk(child)

    walk(container)
    for view in found:
        if view.name and view.name.startswith(name):
            return view
    raise ScreenshotError(f"no view named {name!r}; the layout has: "
                          + ", ".join(repr(v.name) for v in found))


def _relaid(rrd: Path, out: Path, layout: rrb.Blueprint) -> Path:
    """``rrd``'s data written to ``out`` with ``layout`` as its default layout."""
    import rerun as rr
    from rerun.chunk import RrdReader

    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(out, default_blueprint=layout)
    rec.send_chunks(RrdReader(str(rrd)).stream())
    rec.flush()
    rec.disconnect()
    return out


def _wait_until_loaded(viewer) -> None:
    """The viewer fetches a recording's chunks after its index: wait for them all."""
    deadline = time.monotonic() + LOAD_TIMEOUT_S
    while viewer.get_state().loading:
        if time.monotonic() > deadline:
            raise ScreenshotError(f"the viewer was still loading after {LOAD_TIMEOUT_S:g} s")
        time.sleep(LOAD_POLL_S)


def screenshot(rrd: Path, png: Path, at_s: float | None = None,
               view: str | None = None) -> None:
    """Open ``rrd`` in a headless viewer, put its time cursor at ``at_s`` (the end if
    None) and save what the default layout shows (or its view named ``view``...) to
    ``png``."""
    import rerun.experimental as rrx

    if not rrd.is_file():
        raise ScreenshotError(f"{rrd}: no such recording")
    check_vulkan()
    os.environ.setdefault("WGPU_BACKEND", "vulkan")
    os.environ.setdefault("RUST_LOG", "error")  # the viewer's info lines are not ours
    try:
        viewer = rrx.ViewerClient.spawn(headless=True, hide_welcome_screen=True,
                                        port=free_port())
    except Exception as error:  # the viewer's own errors: one line of them
        raise ScreenshotError(f"the Rerun viewer did not start: {error}") from None
    try:
        with tempfile.TemporaryDirectory() as folder:
            if view is not None:  # the recording again, with that view for its layout
                alone = rrb.Blueprint(_view_named(default_blueprint().root_container, view),
                                      collapse_panels=True)
                rrd = _relaid(rrd, Path(folder) / "view.rrd", alone)
            if at_s is None:
                at_s = read_back(rrd)["last_sim_time_s"]
            viewer.open(str(rrd))  # returns once its index is loaded
            _wait_until_loaded(viewer)
            viewer.set_time(TIMELINE, duration=at_s, play_state="paused")
            _wait_until_loaded(viewer)
            viewer.save_screenshot(str(png))  # returns once painted and saved
    except ScreenshotError:
        raise
    except Exception as error:
        raise ScreenshotError(f"the viewer failed: {str(error).splitlines()[0]}") from None
    finally:
        viewer.quit()


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m viz.screenshot",
                                     description="A screenshot of a recording's layout.")
    parser.add_argument("rrd", metavar="RUN.rrd")
    parser.add_argument("png", metavar="OUT.png")
    parser.add_argument("at_s", metavar="SIM_TIME_S", type=float, nargs="?",
                        help="where to put the time cursor (default: the end)")
    parser.add_argument("--view", metavar="NAME", help="only the view whose name starts so")
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # argparse's usage line and status 2
        return int(stop.code or 0)
    rrd, png = Path(args.rrd).resolve(), Path(args.png).resolve()
    try:
        with tempfile.TemporaryDirectory() as runtime:
            # a headless viewer still wants a runtime folder, and complains without one
            os.environ.setdefault("XDG_RUNTIME_DIR", runtime)
            screenshot(rrd, png, args.at_s, args.view)
    except ScreenshotError as error:
        print(f"viz.screenshot: {error}", file=sys.stderr)
        return 1
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
