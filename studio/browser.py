"""Driving the studio from Debian's chromium with Playwright: shared by the browser tests and
``python -m studio.measure``.

:func:`studio_process` starts ``python -m studio`` on a free port and waits until it listens;
:func:`open_page` opens it with software WebGL (SwiftShader), the only kind this machine has.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]
ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def studio_process(*args: str, port: int | None = None, timeout: float = 60.0):
    """``python -m studio --port P *args`` in a subprocess; yields (url, process); stops it after."""
    port = port or free_port()
    log = open(os.devnull, "w") if os.environ.get("STUDIO_QUIET") else None
    proc = subprocess.Popen(
        [sys.executable, "-m", "studio", "--port", str(port), *args],
        cwd=ROOT, stdout=log, stderr=subprocess.STDOUT if log else None,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        t0 = time.monotonic()
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"the studio exited with code {proc.returncode} before listening")
            try:
                urllib.request.urlopen(url, timeout=1.0).read(16)
                break
            except OSError:
                if time.monotonic() - t0 > timeout:
                    raise RuntimeError(f"the studio did not listen on {url} within {timeout:.0f} s") from None
                time.sleep(0.2)
        yield url, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        if log:
            log.close()


def launch_browser(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)


def open_page(browser, url: str, width: int = 1600, height: int = 900):
    """A page on the studio, once the panel is connected and the 3D canvas exists."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(url)
    page.get_by_role("button", name="Plan", exact=True).wait_for(timeout=60_000)
    page.locator("canvas").first.wait_for(timeout=60_000)
    return page


def choose_task(page, title: str) -> None:
    """Pick a preset in the Task dropdown the way a person does: open it, click the option."""
    page.get_by_role("tab", name="Task").click()
    box = page.locator("input[role=combobox]:visible").first  # the first select of the Task tab
    box.click()
    page.get_by_role("option", name=title, exact=True).click()
