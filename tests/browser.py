"""Headless Chromium for the report tests: found on PATH, or installed from Debian's packages.

`find_chromium()` returns the browser's path, or the reason it cannot be had (the tests
skip with it). `render(chromium, page, folder)` opens a page twice, once for the DOM after
its scripts ran and once for a screenshot, and returns the DOM, the console lines and the
screenshot's path.
"""

import os
import shutil
import subprocess
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--disable-quic", "--hide-scrollbars",
         "--enable-logging=stderr", "--v=0"]


def find_chromium() -> tuple[str | None, str]:
    """(path, "") or (None, why not): installs Debian's chromium when missing and allowed (root, apt-get)."""
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name), ""
    if os.environ.get("ANALYSER_NO_BROWSER_INSTALL"):
        return None, "Chromium is not installed and ANALYSER_NO_BROWSER_INSTALL is set"
    if not shutil.which("apt-get") or os.geteuid() != 0:
        return None, "Chromium is not installed, and apt-get (as root) is not available to install it"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "chromium"]):
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return None, f"installing Chromium failed: {' '.join(cmd)}: {exc}"
        if r.returncode != 0:
            return None, f"installing Chromium failed: {' '.join(cmd)}: {r.stderr.strip().splitlines()[-1:]}"
    path = shutil.which("chromium")
    return (path, "") if path else (None, "apt-get installed chromium but it is not on PATH")


def _run(chromium: str, args: list[str], profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run([chromium, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True,
                          timeout=120)


def render(chromium: str, page: Path, folder: Path, size=(1400, 5200)) -> tuple[str, list[str], Path]:
    """(DOM after the scripts ran, console lines, screenshot PNG) of a local page."""
    url = page.resolve().as_uri()
    dom = _run(chromium, ["--virtual-time-budget=5000", "--dump-dom", url], folder / "profile-dom")
    shot = folder / "screenshot.png"
    pic = _run(chromium, [f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=5000",
                          f"--screenshot={shot}", url], folder / "profile-shot")
    console = [line for line in (dom.stderr + pic.stderr).splitlines() if ":CONSOLE" in line]
    return dom.stdout, console, shot
