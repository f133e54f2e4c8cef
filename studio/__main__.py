"""``python -m studio`` / ``taskrelax-studio``: plan and watch tasks in the browser.

    python -m studio [--scene assistive] [--regions square|circle] [--robot NAME] [--host 127.0.0.1] [--port 8080] [--speed 1]
    python -m studio --replay run.jsonl [--ghost other.jsonl]     # replay a trace on a timeline
    python -m studio --campaign DIR                               # browse a campaign's runs

Binds the loopback interface by default; binding elsewhere makes the studio reachable from other
machines, so it warns. Ctrl-C stops it cleanly.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
import time
from pathlib import Path

from core.cli import add_robot_argument
from core.control.solver_output import without_solver_chatter
from studio.panels import SPEEDS

log = logging.getLogger("studio")

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m studio", description="taskrelax studio: plan and watch LTL pick-and-place tasks")
    p.add_argument("--scene", default="assistive", help="scene name in scenes/ or a path to a .toml file (default: assistive)")
    p.add_argument("--regions", choices=("square", "circle"), default=None, help="region shape (default: the scene file's)")
    add_robot_argument(p)
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default: 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=8080, help="HTTP/websocket port (default: 8080)")
    p.add_argument("--speed", type=float, default=1.0, help=f"initial simulation speed, one of {', '.join(f'{s:g}' for s in SPEEDS)}")
    p.add_argument("--replay", metavar="PATH", default=None,
                   help="open this trace (.jsonl or .npz of core.run --trace, the Run tab's download or core.campaign --only) "
                        "in the Replay tab")
    p.add_argument("--ghost", metavar="PATH", default=None, help="overlay this second trace on the replay (a translucent arm)")
    p.add_argument("--campaign", metavar="DIR", default=None, help="list this campaign directory's runs in the Replay tab")
    args = p.parse_args(argv)
    if args.ghost and not args.replay:
        p.error("--ghost overlays a second trace on --replay PATH: give --replay too")
    for flag, path, kind in (("--replay", args.replay, "file"), ("--ghost", args.ghost, "file"), ("--campaign", args.campaign, "dir")):
        if path is not None and not (Path(path).is_file() if kind == "file" else Path(path).is_dir()):
            p.error(f"{flag}: no {'file' if kind == 'file' else 'directory'} {path!r}")
    if not 0 < args.port < 65536:
        p.error(f"--port must be between 1 and 65535, got {args.port}")
    if args.speed not in SPEEDS:
        p.error(f"--speed must be one of {', '.join(f'{s:g}' for s in SPEEDS)}, got {args.speed:g}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stop = threading.Event()

    def on_signal(signum, _frame):  # Ctrl-C (even during start-up) stops the loop, then we clean up
        log.info("stopping (signal %d)", signum)
        stop.set()

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    from core.cli import RobotChoiceError, with_robot
    from core.planning import load_scene
    from core.scene import SceneError

    try:
        scene = with_robot(load_scene(args.scene, regions=args.regions), args.robot)
    except (SceneError, RobotChoiceError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.host not in LOOPBACK:
        log.warning("binding %s: anyone who can reach this machine on port %d can control the studio", args.host, args.port)

    import viser

    from studio.app import Studio

    if threading.current_thread() is threading.main_thread():  # before the port opens
        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)

    t0 = time.perf_counter()
    try:
        server = viser.ViserServer(host=args.host, port=args.port, label="taskrelax studio", verbose=False)
    except OSError as e:
        print(f"error: cannot listen on {args.host}:{args.port}: {e.strerror or e}; try another --port", file=sys.stderr)
        return 2
    from core.scene import SCENES_DIR
    from studio.served import ServedFolders

    scene_path = Path(args.scene)
    served = ServedFolders(SCENES_DIR, scene_path if scene_path.suffix == ".toml" and scene_path.is_file() else None,
                           args.replay, args.ghost, args.campaign)
    try:
        studio = Studio(server, scene, speed=args.speed, served=served)
        open_runs(studio, args)
    except Exception as e:
        log.exception("the studio could not start")
        server.stop()
        print(f"error: the studio could not start: {e}", file=sys.stderr)
        return 1
    shown = "localhost" if args.host in LOOPBACK else args.host
    port = server.get_port()
    if port != args.port:  # viser moves to the next free port when the asked one is taken
        log.warning("port %d is in use: listening on %d instead", args.port, port)
    log.info("studio ready in %.1f s: open http://%s:%d  (scene %s, %s regions)", time.perf_counter() - t0, shown,
             port, scene.name, scene.region_shape)

    try:
        with without_solver_chatter():  # OSQP's "Polishing not needed" lines (core.control.solver_output)
            studio.serve(stop)
    finally:
        studio.close()
        server.stop()
        log.info("stopped")
    return 0


def open_runs(studio, args: argparse.Namespace) -> None:
    """What --campaign, --replay and --ghost ask for, opened in the Replay tab (a bad trace is said there)."""
    with studio._lock:
        if args.campaign:
            studio.campaign_tab.open_dir(Path(args.campaign).resolve())
        if args.replay and studio.replay_tab.open_file(Path(args.replay).resolve()) and args.ghost:
            studio.replay_tab.open_ghost(str(Path(args.ghost).resolve()))


if __name__ == "__main__":
    sys.exit(main())
