"""Real-browser helpers for the viewer's tests: Debian's chromium, headless, WebGL on SwiftShader.

Two ways in: `chromium_screenshot` (one chromium subprocess, one PNG) and `browser_page`
(a Playwright page driving viser's GUI). Never a downloaded browser: both use `find_chromium()`.
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image

if TYPE_CHECKING:
    import viser
    from playwright.sync_api import Locator, Page

# SwiftShader gives headless chromium a software WebGL2 on machines without a GPU.
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
)

# Mounted in the control panel's header only while viser's websocket state is "connected".
CONNECTED_SELECTOR = "svg.tabler-icon-cloud-check"
# viser's default environment map holds the WebGL canvas at opacity 0.05 until the map has loaded,
# then fades it in over five frames; before that, screenshots show washed-out colours.
CANVAS_SETTLED_JS = """() => {
  const canvases = [...document.querySelectorAll("canvas")];
  return canvases.length > 0 && canvases.every((c) => getComputedStyle(c).opacity === "1");
}"""
# A visible generated GUI element: an input's label (`<p><label for=uuid>`), a button (`id` = uuid)
# or a folder's header (first child of a bordered Paper). viser's own hidden server controls match none.
GUI_SELECTOR = (
    "p > label[for]:visible, button.mantine-Button-root[id]:visible,"
    " [data-with-border='true'] > .mantine-Paper-root:first-child:visible"
)


def find_chromium() -> str | None:
    """Path of Debian's chromium, or None if it is not installed."""
    if Path("/usr/bin/chromium").is_file():
        return "/usr/bin/chromium"
    return shutil.which("chromium")


def viewer_url(server: viser.ViserServer) -> str:
    """The HTTP address of a server started with host="127.0.0.1" (port=0 picks a free port)."""
    return f"http://127.0.0.1:{server.get_port()}/"


def chromium_screenshot(
    url: str,
    path: Path,
    *,
    width: int = 1280,
    height: int = 800,
    budget_ms: int = 15000,
    timeout_s: float = 90,
) -> Path:
    """Screenshot url with a chromium subprocess after `budget_ms` of virtual time; returns path."""
    # Virtual time does not wait for viser's asynchronous work, so the shot may predate a background
    # image's decode (black canvas) or end the canvas's fade-in; use screenshot_until for colours.
    chromium = find_chromium()
    assert chromium is not None, "chromium is not installed (apt-get install chromium)"
    path = Path(path).resolve()
    path.unlink(missing_ok=True)
    profile = tempfile.mkdtemp(prefix="t4t-ar-chromium-")
    try:
        argv = [
            chromium,
            "--headless",
            *CHROMIUM_ARGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            # Without a virtual-time budget chromium shoots at load, before viser's client has drawn
            # anything (an all-white page).
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={path}",
            url,
        ]
        # Own session, so a hung chromium can be killed with its renderer and GPU processes.
        process = subprocess.Popen(
            argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
        )
        try:
            _, stderr = process.communicate(timeout=timeout_s)
            outcome = f"exit {process.returncode}"
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            _, stderr = process.communicate()
            outcome = f"killed after {timeout_s} s"
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    if not path.is_file() or path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
        # Headless chromium logs a stream of D-Bus failures on a machine without a session bus.
        tail = "\n".join([line for line in stderr.splitlines() if "dbus" not in line][-20:])
        raise AssertionError(f"chromium wrote no PNG at {path} ({outcome}); stderr tail:\n{tail}")
    return path


@contextmanager
def browser_page(
    url: str,
    *,
    width: int = 1280,
    height: int = 800,
    ready: str | None = None,
    settle_canvas: bool = True,
    timeout_ms: float = 60000,
) -> Iterator[Page]:
    """A Playwright page on url once viser is connected, its GUI (or text `ready`) shows and,
    with settle_canvas, the 3D canvas has faded in; timeout_ms bounds each wait and later action."""
    from playwright.sync_api import sync_playwright

    chromium = find_chromium()
    assert chromium is not None, "chromium is not installed (apt-get install chromium)"
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium, headless=True, args=list(CHROMIUM_ARGS)
        )
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.set_default_timeout(timeout_ms)
            page.goto(url)
            page.locator(CONNECTED_SELECTOR).wait_for(state="visible")
            # The GUI arrives in the messages after "connected", so wait for it separately.
            if ready is None:
                page.locator(GUI_SELECTOR).first.wait_for()
            else:
                page.get_by_text(ready, exact=True).and_(page.locator("*:visible")).first.wait_for()
            if settle_canvas:
                # Also waits out the environment map's decode, which blocks the page for 10-15 s
                # under SwiftShader; clicks sent meanwhile stall until it is done.
                page.wait_for_function(CANVAS_SETTLED_JS)
            yield page
        finally:
            browser.close()


def folder(scope: Page | Locator, label: str) -> Locator:
    """The viser GUI folder whose header reads label (its descendants include nested folders)."""
    return scope.locator(
        "xpath=.//div[@data-with-border='true']"
        f"[./div[contains(@class, 'mantine-Paper-root') and normalize-space(text())={_xpath_str(label)}]]"
    )


def open_folder(scope: Page | Locator, label: str) -> Locator:
    """Expand the folder labelled label (no-op if already open); returns the folder."""
    found = folder(scope, label)
    header = found.locator("xpath=./div[contains(@class, 'mantine-Paper-root')]")
    if header.locator("svg.tabler-icon-chevron-down").count():
        header.click()
    # The content is the folder's second child, a Mantine Collapse that drops aria-hidden when open.
    found.locator("xpath=./div[2][not(@aria-hidden='true')]").wait_for(state="attached")
    return found


def gui_row(scope: Page | Locator, label: str) -> Locator:
    """The row (label plus input) of the viser input labelled label."""
    # Mantine's TextInput and ColorInput get generated ids, so `label[for]` can't find them.
    return scope.locator(
        "xpath=.//div[contains(@class, 'mantine-Flex-root')]"
        f"[./div/p/label[normalize-space(.)={_xpath_str(label)}]]"
    )


def click_button(scope: Page | Locator, label: str) -> None:
    """Click the viser GUI button whose visible text is label."""
    scope.get_by_role("button", name=label, exact=True).click()


def set_text(scope: Page | Locator, label: str, value: str) -> None:
    """Fill the viser text input labelled label; viser sends every change, blur just settles it."""
    field = gui_row(scope, label).locator("input:not([type='hidden']), textarea")
    field.fill(value)
    field.blur()


def set_rgb(scope: Page | Locator, label: str, colour: str | tuple[int, int, int]) -> None:
    """Set the viser RGB input labelled label to "#RRGGBB" or (r, g, b); Enter commits it."""
    if not isinstance(colour, str):
        colour = "#{:02X}{:02X}{:02X}".format(*colour)
    field = gui_row(scope, label).locator("input:not([type='hidden'])")
    field.fill(colour)
    # viser commits hex text on Enter (or blur), which also closes the picker popover.
    field.press("Enter")


def set_checkbox(scope: Page | Locator, label: str, checked: bool) -> None:
    """Tick or untick the viser checkbox labelled label."""
    gui_row(scope, label).locator("input[type='checkbox']").set_checked(checked)


def select_dropdown(scope: Page | Locator, label: str, option: str) -> None:
    """Choose option in the viser dropdown labelled label."""
    gui_row(scope, label).locator("input[role='combobox']").click()
    # Mantine renders the options in a portal at the end of <body>, outside any scope.
    page = getattr(scope, "page", scope)
    page.get_by_role("option", name=option, exact=True).click()


def wait_until(predicate: Callable[[], bool], *, timeout_s: float = 10.0, what: str = "condition") -> None:
    """Poll predicate until true; AssertionError after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not met within {timeout_s} s")
        time.sleep(0.05)


def screenshot_until(
    page: Page, accept: Callable[[np.ndarray], bool], *, timeout_s: float = 15.0
) -> np.ndarray:
    """The first page screenshot (RGB) that accept() takes; AssertionError after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        # Textures (e.g. background images) decode asynchronously, after the GUI is up.
        image = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
        if accept(image):
            return image
        if time.monotonic() > deadline:
            raise AssertionError(f"no screenshot accepted within {timeout_s} s")
        time.sleep(0.2)


def canvas_pixels(png_path: Path) -> np.ndarray:
    """An image file as an (H, W, 3) RGB uint8 array."""
    with Image.open(png_path) as image:
        return np.asarray(image.convert("RGB"))


def colour_share(image: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 8) -> float:
    """Fraction of pixels whose every channel is within tolerance of rgb."""
    pixels = image[..., :3].astype(np.int16)
    return float(np.all(np.abs(pixels - np.asarray(rgb, np.int16)) <= tolerance, axis=-1).mean())


def _xpath_str(text: str) -> str:
    """text as an XPath 1.0 string literal (which has no escapes)."""
    if "'" not in text:
        return f"'{text}'"
    if '"' not in text:
        return f'"{text}"'
    return "concat(" + ", \"'\", ".join(f"'{part}'" for part in text.split("'")) + ")"
