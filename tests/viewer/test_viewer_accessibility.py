"""The viewer for the people it is for, in a real browser (Debian's chromium): axe-core's WCAG 2.2 A/AA rules on
every view, panel text at 7:1, larger text, 200% zoom, the keyboard alone, the caption and the live status, and
labels that never overlap one another or the panel."""

from __future__ import annotations

import itertools
import re
import socket
from pathlib import Path

import numpy as np
import pytest

from browser import browser_page, find_chromium, open_folder, select_dropdown, set_checkbox, wait_until
from conftest import Opened
from t4t_ar.render.label_layout import boxes_overlap
from t4t_ar.viewer.event_labels import caption_band
from t4t_ar.viewer.wearer_picture import caption_rows, page_aspect

AXE = Path(__file__).parents[1] / "browser-tools" / "node_modules" / "axe-core" / "axe.min.js"
WCAG_22_AA = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "wcag22a", "wcag22aa"]

pytestmark = [
    pytest.mark.skipif(find_chromium() is None, reason="Debian's chromium is not installed (scripts/setup)"),
    pytest.mark.skipif(not AXE.is_file(), reason="axe-core is not installed (scripts/setup installs it)"),
]

# Every visible text in the docked panel, its colour and the first opaque background behind it (opacity folded in).
PANEL_CONTRASTS_JS = """() => {
  const panel = document.querySelector("[data-dock-region]");
  const rgba = (text) => (text.match(/[\\d.]+/g) || []).map(Number);
  const luminance = ([r, g, b]) => [r, g, b].map((v) => { v /= 255; return v <= 0.03928 ? v / 12.92 :
    ((v + 0.055) / 1.055) ** 2.4; }).reduce((sum, v, i) => sum + v * [0.2126, 0.7152, 0.0722][i], 0);
  const background = (element) => {
    for (let e = element; e; e = e.parentElement) {
      const c = rgba(getComputedStyle(e).backgroundColor);
      if (c.length === 3 || (c.length === 4 && c[3] > 0.99)) return c.slice(0, 3);
    }
    return [0, 0, 0];
  };
  const out = [];
  const walker = document.createTreeWalker(panel, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const element = node.parentElement;
    const box = element.getBoundingClientRect();
    if (!node.textContent.trim() || box.width === 0 || getComputedStyle(element).visibility !== "visible") continue;
    if (element.closest("[hidden], [aria-hidden='true']")) continue;
    let [r, g, b, a = 1] = rgba(getComputedStyle(element).color);
    for (let e = element; e; e = e.parentElement) a *= Number(getComputedStyle(e).opacity);
    const back = background(element);
    const front = [r, g, b].map((v, i) => v * a + back[i] * (1 - a));
    const [hi, lo] = [luminance(front), luminance(back)].sort((x, y) => y - x);
    out.push([node.textContent.trim().slice(0, 40), (hi + 0.05) / (lo + 0.05)]);
  }
  return out;
}"""
# The boxes of the panel's visible controls (what a pointer or a finger must hit).
TARGETS_JS = """() => [...document.querySelectorAll(
    "[data-dock-region] :is(button, input:not([type='hidden']), [role='slider'], [role='button'], [role='combobox'])")]
  .map((e) => [e.getAttribute("aria-label") || e.textContent.trim().slice(0, 30) || e.tagName,
               e.type === "checkbox" ? e.closest(".mantine-Checkbox-body") : e])
  .filter(([, e]) => e && e.getBoundingClientRect().width > 0)
  .map(([name, e]) => { const b = e.getBoundingClientRect(); return [name, b.left, b.top, b.right, b.bottom]; })"""
FOCUSED_JS = """() => { const e = document.activeElement; const s = getComputedStyle(e);
  const name = (e.labels && e.labels.length ? e.labels[0].textContent : "") || e.getAttribute("aria-label") ||
               e.textContent;
  return [name.trim().slice(0, 40), e.tagName, parseFloat(s.outlineWidth), s.outlineStyle]; }"""


@pytest.fixture(scope="module")
def viewer(run_recording, tmp_path_factory):
    """The viewer, in this process, on a run recording with guidance and speech."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    opened = Opened(run_recording[0], port, tmp_path_factory.mktemp("palettes"))
    opened.url = f"http://127.0.0.1:{port}/"
    wait_until(lambda: len(opened.viewer.timeline.events()) == 3, timeout_s=60, what="the recording's 3 events loaded")
    yield opened
    opened.close()


def axe_violations(page, rules: list[str] | None = None) -> list[str]:
    """axe-core's violations on the page as it is, one line per rule and node."""
    if not page.evaluate("typeof axe !== 'undefined'"):
        page.add_script_tag(path=str(AXE))
    only = {"type": "rule", "values": rules} if rules else {"type": "tag", "values": WCAG_22_AA}
    found = page.evaluate("""async (only) => (await axe.run(document, {runOnly: only})).violations.flatMap((v) =>
        v.nodes.map((n) => `${v.id} (${v.impact}): ${n.target.join(" ")}: ${n.failureSummary.split("\\n")[1]}`))""",
                          only)
    return found


def status_text(page) -> str:
    return page.locator("[data-t4t-status]").inner_text()


def frame_shown(page) -> int:
    return int(re.match(r"Frame (\d+) of", status_text(page)).group(1))


def test_every_view_passes_wcag_22_aa_and_panel_text_reaches_7_to_1(viewer):
    with browser_page(viewer.url, settle_canvas=False) as page:
        assert axe_violations(page) == [], "world view"
        contrasts = page.evaluate(PANEL_CONTRASTS_JS)
        assert len(contrasts) > 30
        low = [(text, round(ratio, 2)) for text, ratio in contrasts if ratio < 7.0]
        assert low == [], f"panel text below 7:1: {low}"
        assert axe_violations(page, ["color-contrast-enhanced"]) == []

        set_checkbox(page, "Wearer view", True)
        wait_until(lambda: viewer.viewer.wearer.value, what="the wearer view")
        assert axe_violations(page) == [], "wearer view"
        set_checkbox(page, "Wearer view", False)

        door = open_folder(page, "glass door")
        door.get_by_text("Outline width").wait_for()
        assert axe_violations(page) == [], "palette panel with a class expanded"
        assert axe_violations(page, ["color-contrast-enhanced"]) == []

        page.get_by_role("combobox", name="Guidance events").click()
        page.get_by_role("option").first.wait_for()
        assert page.get_by_role("option").count() == len(viewer.viewer.timeline.events()) >= 2
        assert axe_violations(page) == [], "event list"


def test_playback_and_palette_work_from_the_keyboard_alone(viewer):
    events = [frame for frame, _ in viewer.viewer.timeline.events()]
    with browser_page(viewer.url, settle_canvas=False) as page:
        viewer.viewer.seek(0)
        wait_until(lambda: frame_shown(page) == 1, what="frame 1")
        # Tab walks the controls in the panel's order, each with a visible focus ring.
        order = []
        for _ in range(40):
            page.keyboard.press("Tab")
            name, tag, outline, style = page.evaluate(FOCUSED_JS)
            if tag == "BODY":  # past the last control, before the first one again
                continue
            if tag != "AUDIO":  # the audio player's own buttons draw their own ring
                assert outline >= 2 and style == "solid", f"no focus ring on {name!r} ({tag})"
            order.append(name)
        wanted = ["Play", "Speed", "Frame", "◀ frame", "frame ▶", "Guidance events", "◀ event", "event ▶",
                  "Speech audio", "View", "Text size", "Wearer view", "Display", "Keyboard shortcuts"]
        assert set(wanted) <= set(order), order
        positions = [order.index(name) for name in wanted]
        assert positions == sorted(positions), order

        # Enter and Space on a focused button; single keys elsewhere.
        page.get_by_role("button", name="frame ▶", exact=True).focus()
        page.keyboard.press("Enter")
        wait_until(lambda: frame_shown(page) == 2, what="Enter on 'frame ▶'")
        page.keyboard.press("Space")
        wait_until(lambda: frame_shown(page) == 3, what="Space on 'frame ▶'")
        page.evaluate("document.activeElement.blur()")
        page.keyboard.press(",")
        wait_until(lambda: frame_shown(page) == 2, what="',' a frame back")
        page.keyboard.press("]")
        after = min(frame for frame in events if frame > 1)
        wait_until(lambda: frame_shown(page) == after + 1, what="']' to the next event")
        page.keyboard.press("[")
        wait_until(lambda: frame_shown(page) < after + 1, what="'[' to the event before")
        page.keyboard.press("k")
        page.get_by_role("button", name="Pause", exact=True).wait_for()
        page.keyboard.press("k")
        page.get_by_role("button", name="Play", exact=True).wait_for()

        # H collapses the panel and brings it back; the view takes the room.
        width = page.evaluate("document.querySelector('canvas').getBoundingClientRect().width")
        page.keyboard.press("h")
        wait_until(lambda: page.evaluate("document.querySelector('canvas').getBoundingClientRect().width")
                   > width + 200, what="the panel collapsed by H")
        page.keyboard.press("h")
        wait_until(lambda: abs(page.evaluate("document.querySelector('canvas').getBoundingClientRect().width") - width)
                   < 2, what="the panel back after H")

        # A palette class, opened and changed with the keyboard only.
        header = page.get_by_role("button", name="glass door", exact=True)
        header.focus()
        assert header.get_attribute("aria-expanded") == "false"
        page.keyboard.press("Enter")
        wait_until(lambda: header.get_attribute("aria-expanded") == "true", what="Enter opens the folder")
        door = open_folder(page, "glass door")
        box = door.locator("input[type='checkbox']").first
        box.focus()
        page.keyboard.press("Space")
        wait_until(lambda: not viewer.viewer.panel.palette.classes["glass door"].show,
                   what="Space unticks the glass door's Highlight")
        page.keyboard.press("Space")
        wait_until(lambda: viewer.viewer.panel.palette.classes["glass door"].show, what="and ticks it again")

        # The shortcuts can be turned off (WCAG 2.1.4), after which a key is only a key.
        set_checkbox(page, "Keyboard shortcuts", False)
        page.evaluate("document.activeElement.blur()")
        shown = frame_shown(page)
        page.keyboard.press(".")
        page.wait_for_timeout(600)
        assert frame_shown(page) == shown


def test_the_spoken_sentence_is_captioned_and_the_status_is_a_live_region(viewer):
    frame, event = viewer.viewer.timeline.events()[-1]
    with browser_page(viewer.url, settle_canvas=False) as page:
        caption = page.locator("#t4t-ar-caption")
        viewer.viewer._go_to_event(frame)
        caption.wait_for(state="visible")
        said = ". ".join(e.text for at, e in viewer.viewer.timeline.events() if at == frame)
        assert event.text in said and caption.inner_text() == said, "the sentence of the event jumped to"
        size = page.evaluate("parseFloat(getComputedStyle(document.getElementById('t4t-ar-caption')).fontSize)")
        assert size >= 24
        colours = page.evaluate("[getComputedStyle(document.getElementById('t4t-ar-caption')).color, "
                                "getComputedStyle(document.getElementById('t4t-ar-caption')).backgroundColor]")
        assert colours == ["rgb(255, 255, 255)", "rgb(0, 0, 0)"]  # the overlay's own label style
        caption.wait_for(state="hidden", timeout=25000)  # gone once the clip has played

        region = page.get_by_role("status", name="What is on screen")
        wait_until(lambda: f"Frame {frame + 1} of {len(viewer.reader)}" in region.text_content(), what="live status")
        text = region.text_content()
        assert re.search(r"glass door \d+\.\d m ahead, \d+ o'clock", text), text
        canvas = page.locator("canvas").first
        assert canvas.get_attribute("role") == "img" and canvas.get_attribute("aria-describedby") == "t4t-ar-status"


def test_larger_text_has_44_px_targets_and_200_percent_zoom_keeps_everything_on_the_page(viewer):
    root_px = "parseFloat(getComputedStyle(document.documentElement).fontSize)"
    with browser_page(viewer.url, settle_canvas=False) as page:
        normal = page.evaluate(root_px)
        select_dropdown(page, "Text size", "x-large (2×)")
        wait_until(lambda: page.evaluate(root_px) == pytest.approx(2 * normal, abs=0.1), what="the page at 2x text")
        page.wait_for_timeout(500)
        small = [t for t in page.evaluate(TARGETS_JS) if t[3] - t[1] < 44 - 0.5 or t[4] - t[2] < 44 - 0.5]
        assert small == [], f"targets under 44 px at x-large: {small}"
        assert axe_violations(page) == [], "x-large text"
        select_dropdown(page, "Text size", "large (1.5×)")
        wait_until(lambda: page.evaluate(root_px) == pytest.approx(1.5 * normal, abs=0.1), what="the page at 1.5x")
        page.wait_for_timeout(500)
        small = [t for t in page.evaluate(TARGETS_JS) if t[3] - t[1] < 44 - 0.5 or t[4] - t[2] < 44 - 0.5]
        assert small == [], f"targets under 44 px at large: {small}"
        viewer.viewer.text_size.value = "normal"  # as the next page should find it (a value set here calls nothing)
        viewer.viewer._resize_text()
        wait_until(lambda: page.evaluate(root_px) == normal, what="normal text again")

    # 200% browser zoom of a 1280x800 window: half the CSS pixels, twice the device pixels.
    with browser_page(viewer.url, width=640, height=400, settle_canvas=False) as page:
        page.wait_for_timeout(500)
        targets = page.evaluate(TARGETS_JS)
        assert len(targets) > 10
        width = page.evaluate("window.innerWidth")
        outside = [t for t in targets if t[1] < 0 or t[3] > width + 0.5]
        assert outside == [], f"controls off the page at 200% zoom: {outside}"
        overlapping = [(a[0], b[0]) for a, b in itertools.combinations(targets, 2)
                       if min(a[3], b[3]) - max(a[1], b[1]) > 1 and min(a[4], b[4]) - max(a[2], b[2]) > 1
                       and not _nested(a, b)]
        assert overlapping == [], overlapping
        view = page.evaluate("document.querySelector('canvas').getBoundingClientRect().width")
        assert view >= 200, "the view must keep some room beside the panel"
        # The panel scrolls: its last control can be brought onto the page.
        bottom = page.evaluate(
            """() => { const all = document.querySelectorAll("[data-dock-region] :is(button, input)");
            const last = [...all].filter((e) => e.getBoundingClientRect().width > 0).pop();
            last.scrollIntoView(); return last.getBoundingClientRect().bottom; }""")
        assert 0 < bottom <= page.evaluate("window.innerHeight")


def _nested(a, b) -> bool:
    """One box inside the other (a slider inside its row, say), which is not an overlap of two controls."""
    inside = lambda p, q: p[1] >= q[1] - 1 and p[2] >= q[2] - 1 and p[3] <= q[3] + 1 and p[4] <= q[4] + 1  # noqa: E731
    return inside(a, b) or inside(b, a)


def test_no_label_overlaps_another_or_lies_under_the_panel_on_any_frame(viewer):
    with browser_page(viewer.url) as page:
        panel = page.evaluate("(() => { const b = document.querySelector('[data-dock-region]')"
                              ".getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; })()")
        view = page.evaluate("(() => { const b = document.querySelector('canvas').getBoundingClientRect(); "
                             "return [b.left, b.top, b.right, b.bottom]; })()")
        assert view[2] <= panel[0] + 1, "the view lies beside the panel, not under it"
        client = next(iter(viewer.server.get_clients().values()))
        labels = viewer.viewer.event_labels
        most = (0, -1)
        for index in range(len(viewer.reader)):
            viewer.draw(lambda index=index: viewer.viewer.seek(index), index)
            placed = labels.placed.get(client.client_id, [])
            boxes = [label.box for label, _ in placed]
            width, height = int(client.camera.image_width), int(client.camera.image_height)
            assert (width, height) == (round(view[2] - view[0]), round(view[3] - view[1]))
            for a, b in itertools.combinations(boxes, 2):
                assert not boxes_overlap(a, b), (index, a, b)
            for x0, y0, x1, y1 in boxes:
                assert 0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height, (index, boxes)
                assert not boxes_overlap((x0, y0, x1, y1), caption_band(width, height)), (index, boxes)
            most = max(most, (len(boxes), index))
        assert most[0] >= 2, "the walk's last frames show several recent events"

        # In the page itself: each placed box is where the browser drew a light label.
        viewer.draw(lambda: viewer.viewer.seek(most[1]), most[1])
        page.wait_for_timeout(1500)
        shot = np.asarray(_screenshot(page))
        for label, _ in labels.placed[client.client_id]:
            x0, y0, x1, y1 = label.box
            inside = shot[y0:y1, x0:x1].mean(axis=-1) > 170  # the label's light background
            # The box is an upper bound of the drawn label: a good part of it light, its middle row too.
            assert inside.mean() > 0.25 and inside[inside.shape[0] // 2].mean() > 0.25, (label.lines, label.box)

        # The wearer view: no 3D labels over the picture, and the picture's own labels clear of the caption.
        set_checkbox(page, "Wearer view", True)
        wait_until(lambda: viewer.viewer.wearer.value, what="the wearer view")
        for index in range(len(viewer.reader)):
            viewer.draw(lambda index=index: viewer.viewer.seek(index), index)
            assert labels.placed.get(client.client_id, []) == []
            renderer = viewer.viewer.panel.renderer(viewer.viewer.display_model)
            boxes = renderer.last_label_boxes
            band = caption_rows(viewer.viewer.drawn.frame.intrinsics, page_aspect(client))
            assert band, "at this window's shape the caption covers part of the picture"
            for a, b in itertools.combinations(boxes, 2):
                assert not boxes_overlap(a, b), (index, a, b)
            assert not any(boxes_overlap(box, band[0]) for box in boxes), (index, boxes, band)
        set_checkbox(page, "Wearer view", False)


def _screenshot(page):
    import io

    from PIL import Image

    return Image.open(io.BytesIO(page.screenshot())).convert("RGB")
