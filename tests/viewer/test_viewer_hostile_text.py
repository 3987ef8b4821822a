"""Markup in a recording's file name, in its image format field and in a palette's description is shown as the
characters it is, in a real browser: no element and no script from it appears on the page."""

from __future__ import annotations

from browser import browser_page, click_button
from small_recordings import small_recording
from t4t_ar.record.schema import RGB_TOPIC
from t4t_ar.render.palette import PALETTE_DIR
from viewer_process import viewer_process

# A file name cannot hold '/', so its markup closes no tag; the other two fields may.
NAME_MARKUP = "<img src=x onerror=document.title='owned-by-name'>"
FIELD_MARKUP = ('<iframe srcdoc="<script>parent.document.title=\'owned-by-{}\'</script>"></iframe>'
                '<img src=x onerror="document.title=\'owned-by-{}\'"> **not bold** [link](javascript:alert(1))')


def _recording(folder):
    """Three frames; the second's colour image is not an image and names its format with markup."""
    def disguise(i: int, topic: str, message) -> None:
        if topic == RGB_TOPIC and i == 1:
            message.format = FIELD_MARKUP.format("format", "format")
            message.data = b"not an image at all"

    return small_recording(folder / f"{NAME_MARKUP}.mcap", 3, disguise)


def _palette(folder):
    lines = (PALETTE_DIR / "high-contrast.toml").read_text().splitlines()
    description = FIELD_MARKUP.format("palette", "palette").replace('"', '\\"')
    text = "\n".join('name = "hostile"' if line.startswith("name =") else
                     f'description = "{description}"' if line.startswith("description =") else line
                     for line in lines)
    path = folder / "hostile.toml"
    path.write_text(text)
    return path


def test_markup_from_files_is_shown_as_text_and_never_runs(tmp_path, free_port):
    recording, palette = _recording(tmp_path), _palette(tmp_path)
    with viewer_process("view", str(recording), "--palette", str(palette), "--palettes", str(tmp_path),
                        "--port", str(free_port)) as viewer, browser_page(viewer.url, settle_canvas=False) as page:
        click_button(page, "frame ▶")  # to the frame whose image cannot be decoded
        page.get_by_text("cannot be read", exact=False).first.wait_for()
        text = page.locator("body").inner_text()
        # Each field is on the page as its own characters...
        assert NAME_MARKUP in text
        assert "<script>parent.document.title='owned-by-format'</script>" in text
        assert "<script>parent.document.title='owned-by-palette'</script>" in text
        assert "**not bold**" in text and "[link](javascript:alert(1))" in text
        # ...and none of it became an element or ran.
        assert page.locator("iframe").count() == 0
        assert page.locator("img[src='x']").count() == 0
        assert page.locator("a[href^='javascript']").count() == 0
        page.wait_for_timeout(500)
        assert "owned" not in page.title()
