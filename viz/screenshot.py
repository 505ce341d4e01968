"""Screenshot of a recording in the Rerun viewer's default layout, for the README.

Run: python -m viz.screenshot RUN.rrd docs/recording.png [SIM_TIME_S]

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
from pathlib import Path

from .recorder import TIMELINE

VULKAN_DRIVER_FOLDERS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d",
                         "/usr/local/share/vulkan/icd.d")
"""Where the Vulkan loader finds drivers (ICD manifests) on Linux."""
USAGE = "usage: python -m viz.screenshot RUN.rrd OUT.png [SIM_TIME_S]"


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


def screenshot(rrd: Path, png: Path, at_s: float | None = None) -> None:
    """Open ``rrd`` in a headless viewer, put its time cursor at ``at_s`` (the end if
    None) and save what the default layout shows to ``png``."""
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
        viewer.open(str(rrd))  # returns once loaded
        if at_s is not None:
            viewer.set_time(TIMELINE, duration=at_s, play_state="paused")
        viewer.save_screenshot(str(png))  # returns once painted and saved
    except Exception as error:
        raise ScreenshotError(f"the viewer failed: {str(error).splitlines()[0]}") from None
    finally:
        viewer.quit()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (2, 3):
        print(USAGE, file=sys.stderr)
        return 2
    try:
        at_s = float(args[2]) if len(args) == 3 else None
    except ValueError:
        print(f"viz.screenshot: SIM_TIME_S must be a number, not {args[2]!r}", file=sys.stderr)
        return 2
    rrd, png = Path(args[0]).resolve(), Path(args[1]).resolve()
    try:
        with tempfile.TemporaryDirectory() as runtime:
            # a headless viewer still wants a runtime folder, and complains without one
            os.environ.setdefault("XDG_RUNTIME_DIR", runtime)
            screenshot(rrd, png, at_s)
    except ScreenshotError as error:
        print(f"viz.screenshot: {error}", file=sys.stderr)
        return 1
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
