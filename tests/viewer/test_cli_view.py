"""`t4t-ar view` as a user runs it: served on loopback, one line for each mistake, a damaged file viewed with a
warning, Ctrl-C a clean stop."""

from __future__ import annotations

import re
import urllib.request

from cli_runner import assert_user_error, t4t_ar, write_foreign_mcap
from small_recordings import small_recording
from t4t_ar.record.schema import RGB_TOPIC
from viewer_process import viewer_process


def _listening_addresses(port: int) -> set[str]:
    """The local addresses listening on `port`, from the kernel's own table (IPv4, hex as /proc writes them)."""
    found = set()
    with open("/proc/net/tcp") as table:
        lines = table.read().splitlines()[1:]
    for line in lines:
        local, state = line.split()[1], line.split()[3]
        address, port_hex = local.split(":")
        if int(port_hex, 16) == port and state == "0A":  # 0A: LISTEN
            found.add(".".join(str(int(address[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return found




def test_view_serves_the_page_on_loopback_only_and_stops_cleanly(run_recording, free_port):
    path, _ = run_recording
    with viewer_process("view", str(path), "--port", str(free_port)) as viewer:
        assert re.fullmatch(rf"http://127\.0\.0\.1:{free_port}/\?token=[\w-]{{32}}", viewer.url), viewer.url
        assert _listening_addresses(free_port) == {"127.0.0.1"}
        page = urllib.request.urlopen(viewer.url, timeout=10).read().decode()
        assert "<html" in page.lower()
        assert "viser" not in viewer.stdout.split("viewing")[0]  # our one line, not viser's banner
    assert viewer.process.returncode == 0
    assert "Traceback" not in viewer.stderr


def test_serving_beyond_this_machine_is_said_plainly(run_recording, free_port):
    path, _ = run_recording
    with viewer_process("view", str(path), "--host", "0.0.0.0", "--port", str(free_port)) as viewer:
        assert _listening_addresses(free_port) == {"0.0.0.0"}
        assert "0.0.0.0" not in viewer.url  # the printed address is one a browser can open
        assert urllib.request.urlopen(viewer.url, timeout=10).status == 200
    warning = viewer.stderr.splitlines()[0]
    assert "serving on 0.0.0.0: anyone who can reach this machine and has the address with its token can watch" \
        in warning
    assert "saving palettes is off (--allow-save would let visitors write palette files" in warning


def test_a_damaged_recording_is_viewed_with_a_warning(run_recording, tmp_path, free_port):
    path, _ = run_recording
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with viewer_process("view", str(cut), "--port", str(free_port)) as viewer:
        frames = int(viewer.stdout.split(": ")[1].split(" frames")[0])
        assert 0 < frames < 30
        assert urllib.request.urlopen(viewer.url, timeout=10).status == 200
    assert viewer.process.returncode == 0
    assert "damaged" in viewer.stderr and f"the {frames} frames recovered" in viewer.stderr


def test_view_mistakes_get_one_line(run_recording, tmp_path):
    path, _ = run_recording
    (tmp_path / "notes.mcap").write_text("not a recording at all")
    write_foreign_mcap(tmp_path / "other.mcap")
    cases = [
        (["view", str(tmp_path / "missing.mcap")], ["missing.mcap: no such recording"]),
        (["view", str(tmp_path / "notes.mcap")], ["notes.mcap"]),
        (["view", str(tmp_path / "other.mcap")], ["other.mcap", "another program"]),
        (["view", str(path), "--palette", "no-such-palette"], ["no-such-palette", "no such palette"]),
        (["view", str(path), "--palettes", str(tmp_path / "nowhere")], ["nowhere: no such folder for palettes"]),
        (["view", str(path), "--port", "70000"], ["--port 70000"]),
        (["view", str(path), "--host", "0.0.0.0", "--no-token"], ["--no-token", "only for a viewer on this machine"]),
    ]
    for args, fragments in cases:
        assert_user_error(t4t_ar(*args), *fragments)


def test_a_recording_whose_first_frame_is_damaged_opens_at_the_first_readable_one(tmp_path, free_port):
    def damage_the_first_picture(i: int, topic: str, message) -> None:
        if topic == RGB_TOPIC and i == 0:
            message.data = b"not an image"

    path = small_recording(tmp_path / "first-damaged.mcap", 4, damage_the_first_picture)
    with viewer_process("view", str(path), "--port", str(free_port)) as viewer:
        assert urllib.request.urlopen(viewer.url, timeout=10).status == 200
    assert viewer.process.returncode == 0 and "Traceback" not in viewer.stderr
