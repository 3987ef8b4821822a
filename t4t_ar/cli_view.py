"""`t4t-ar view`: a recording in the browser; also the server behind `t4t-ar run --view`."""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the viewer's modules load only when a command serves a page
    import viser

    from t4t_ar.record import RecordingReader
    from t4t_ar.render.palette import Palette
    from t4t_ar.viewer.app import Viewer
    from t4t_ar.viewer.timeline import TimelineLoader

from t4t_ar.text import terminal_safe

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 8080


def add_view_parser(commands: argparse._SubParsersAction) -> None:
    """The view subcommand."""
    view = commands.add_parser("view", help="a recording in the browser: world view, wearer view, palette panel")
    view.add_argument("recording", metavar="FILE.mcap")
    view.add_argument("--palette", default="high-contrast", help="palette to start with (default: high-contrast)")
    view.add_argument("--wearer", action="store_true", help="start in the wearer view (HoloLens-like)")
    view.add_argument("--display", choices=("video", "optical"),
                      help="see-through display to show (default: the palette's own)")
    add_server_options(view)


def add_server_options(parser: argparse.ArgumentParser) -> None:
    """--host, --port, --palettes, --no-token, --allow-save and --text-size, shared by view and run --view."""
    parser.add_argument("--host", default=LOOPBACK,
                        help=f"address to serve on (default: {LOOPBACK}, this machine only)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default: {DEFAULT_PORT}; the next "
                        "free one if taken)")
    parser.add_argument("--palettes", metavar="DIR",
                        help="where the palette panel finds and saves palettes (default: the palettes/ folder)")
    parser.add_argument("--no-token", action="store_true",
                        help="serve without the token in the address (kiosk use; this machine only)")
    parser.add_argument("--allow-save", action="store_true",
                        help="let visitors save palettes when serving beyond this machine (off there by default)")
    parser.add_argument("--text-size", choices=("normal", "large", "x-large"), default="normal",
                        help="the page's text and controls: normal, large (1.5x) or x-large (2x); also on the page")


@dataclass(frozen=True)
class ServedPage:
    """A started viewer server, the address to open (its token included), whether its page may save palettes and
    the text size it starts with."""

    server: viser.ViserServer
    url: str
    can_save: bool
    text_size: str = "normal"


def serve_page(args: argparse.Namespace) -> ServedPage:
    """The viewer server asked for by --host, --port, --no-token and --allow-save, with its warnings printed."""
    from t4t_ar.cli import UserError
    from t4t_ar.viewer.access import is_loopback, new_token

    loopback = is_loopback(args.host)
    if args.no_token and not loopback:
        raise UserError(f"--no-token: only for a viewer on this machine (--host {LOOPBACK}), not on {args.host}")
    can_save = loopback or args.allow_save
    token = None if args.no_token else new_token()
    server = start_server(args.host, args.port, token)
    if not loopback:
        palettes = terminal_safe(args.palettes or "the palettes folder")
        visitors = (f"visitors can save palette files into {palettes}" if can_save else
                    f"saving palettes is off (--allow-save would let visitors write palette files into {palettes})")
        print(f"t4t-ar: warning: serving on {terminal_safe(args.host)}: anyone who can reach this machine and has "
              f"the address with its token can watch the recording, its camera pictures included; {visitors}",
              file=sys.stderr)
    return ServedPage(server, page_url(server, token), can_save, args.text_size)


def cmd_view(args: argparse.Namespace) -> None:
    from t4t_ar.cli import read_recording
    from t4t_ar.render.palette import load_palette

    palette, palette_dir = load_palette(args.palette), palette_folder(args.palettes)
    with read_recording(args.recording, "showing") as reader:
        notes = [f"{reader.path.name} is damaged: showing the {len(reader)} frames recovered"] if reader.recovered \
            else []
        page = serve_page(args)
        serve_recording(page, reader, palette, palette_dir, notes, wearer=args.wearer, display=args.display)


def serve_recording(page: ServedPage, reader: RecordingReader, palette: Palette, palette_dir: Path,
                    notes: list[str], **view_options: object) -> None:
    """Serves a recording in the viewer until Ctrl-C, then stops the viewer's threads."""
    viewer, loader = open_recording(page.server, reader, palette, palette_dir, notes, can_save=page.can_save,
                                    text_size=page.text_size, **view_options)
    try:
        serve(page, f"{terminal_safe(reader.path.name)}: {len(reader)} frames")
    finally:  # the viewer's threads first: a frame drawn after the server stopped makes viser warn
        viewer.close()
        loader.stop()
        page.server.stop()


def open_recording(server: viser.ViserServer, reader: RecordingReader, palette: Palette, palette_dir: Path,
                   notes: list[str], **view_options: object) -> tuple[Viewer, TimelineLoader]:
    """A Viewer over a recording, with its timeline loading in the background; returns (viewer, loader)."""
    from t4t_ar.perception.scene import SceneAnalyser
    from t4t_ar.render.overlay import OverlayRenderer
    from t4t_ar.viewer.app import RecordingFeed, Viewer
    from t4t_ar.viewer.frame_scene import frame_scene, scene_cloud
    from t4t_ar.viewer.timeline import Timeline, TimelineLoader

    feed = RecordingFeed(reader)
    start = reader.first_readable() or 0  # a damaged first frame must not stop the viewer
    first = feed.scene(start)
    if first.labels is None:
        notes.append("no labels in this recording: shown plainly, nothing highlighted")
    if not first.has_pose:
        notes.append("no poses in this recording: the camera stays at the origin")
    timeline = Timeline(reader.frame_times)
    analyser, renderer = SceneAnalyser(tracking=False), OverlayRenderer(palette)  # frames come in any order

    def map_from_frame(frame):
        return scene_cloud(frame_scene(0, frame, analyser), renderer) if frame.pose is not None else None

    loader = TimelineLoader(reader.path, timeline, map_from_frame).start()
    viewer = Viewer(server, feed, timeline, palette, palette_dir, title=reader.path.name, notes=notes,
                    has_guidance=reader.info().has_guidance, **view_options)
    viewer.seek(start)
    return viewer, loader


def start_server(host: str, port: int, token: str | None) -> viser.ViserServer:
    """A viser server on host:port (the next free port if taken) that answers only its own page, and only with
    `token` (None: no token, for kiosks on this machine)."""
    import logging

    import viser

    from t4t_ar.cli import UserError
    from t4t_ar.viewer.access import PageAccess, guarded_websockets

    if not 0 <= port <= 65535:
        raise UserError(f"--port {port}: a port is 0 to 65535")
    _check_bindable(host)
    logging.getLogger("websockets").setLevel(logging.CRITICAL)
    try:
        with contextlib.redirect_stdout(io.StringIO()), guarded_websockets(PageAccess(host, token)):
            # viser prints its own banner; t4t-ar prints the URL
            server = viser.ViserServer(host=host, port=port, label="t4t-ar", verbose=False)
    except OSError as error:
        raise UserError(f"cannot serve on {host}:{port} ({error.strerror or error})") from None
    return server


def _check_bindable(host: str) -> None:
    """One line when `host` is no address of this machine (viser would try 1000 ports and wait forever)."""
    import socket

    from t4t_ar.cli import UserError

    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)[0]
        with socket.socket(family, kind, proto) as probe:
            probe.bind(address)
    except OSError as error:
        reason = error.strerror or str(error)
        raise UserError(f"--host {terminal_safe(host)}: cannot serve there ({reason}); give an address of this "
                        f"machine, e.g. {LOOPBACK} or 0.0.0.0") from None


def page_url(server: viser.ViserServer, token: str | None) -> str:
    """The address to open, with its token: served on every interface, the machine's own name (0.0.0.0 is no
    address a browser can open)."""
    import socket

    from t4t_ar.viewer.access import TOKEN_PARAMETER, is_loopback

    host = server.get_host()
    if is_loopback(host):
        shown = "localhost"
    elif host in ("0.0.0.0", "::", ""):
        shown = socket.gethostname().lower()
    else:
        shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{server.get_port()}/" + (f"?{TOKEN_PARAMETER}={token}" if token else "")


def serve(page: ServedPage, what: str) -> None:
    """Prints the URL and serves until Ctrl-C (the caller stops the server)."""
    try:
        print(f"viewing {what} at {page.url} (Ctrl-C to stop)", flush=True)
        while True:  # short sleeps: a Ctrl-C delivered to another thread is only seen when this one wakes
            time.sleep(0.25)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)


def palette_folder(name: str | None) -> Path:
    """The folder the palette panel lists and saves into (default: the project's palettes/)."""
    from t4t_ar.cli import UserError
    from t4t_ar.render.palette import PALETTE_DIR

    folder = Path(name) if name else PALETTE_DIR
    if not folder.is_dir():
        raise UserError(f"{folder}: no such folder for palettes")
    return folder

