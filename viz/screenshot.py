"""Screenshot of a recording in the Rerun viewer's default layout, for the README.

Run: python -m viz.screenshot RUN.rrd docs/recording.png [SIM_TIME_S]

Needs a viewer that can render offscreen: on a machine without a GPU, Mesa's
software Vulkan driver (Debian: mesa-vulkan-drivers) with WGPU_BACKEND=vulkan.
"""

import os
import sys
import time
from pathlib import Path

import rerun.experimental as rrx

from .recorder import TIMELINE


def main() -> None:
    rrd, png = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    at = float(sys.argv[3]) if len(sys.argv) > 3 else None
    os.environ.setdefault("WGPU_BACKEND", "vulkan")
    viewer = rrx.ViewerClient.spawn(headless=True, hide_welcome_screen=True, port=9877)
    try:
        viewer.open(str(rrd))
        time.sleep(5)
        if at is not None:
            viewer.set_time(TIMELINE, duration=at, play_state="paused")
            time.sleep(3)
        viewer.save_screenshot(str(png))
    finally:
        viewer.quit()
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
