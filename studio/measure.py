"""``python -m studio.measure``: what the page sees, measured in Debian's chromium (software WebGL).

* **Plan latency**: for each thesis task, the time from the Plan button's click (dispatched in the
  page, ``performance.now()``) to the new plan appearing in the DOM (a MutationObserver), median of
  ``--repeats`` presses.
* **Frame rate** during a run of task 1: the page's rendering rate (``requestAnimationFrame``
  callbacks per second) and the rate of websocket messages from the server that carry scene
  updates (frames received per second).

* With ``--replay TRACE`` (and ``--ghost TRACE``), in the same session after the live run: the time
  from clicking Open run to the replay's first frame in the page, and the same two rates while the
  replay plays at 1× and while a person scrubs (the slider dragged back and forth in the page).
  With ``--campaign DIR --run N`` also the time from clicking run N (one with a trace) in the campaign
  table to its first frame. ``--screenshots DIR`` then saves ``studio-replay.png`` only: the trace at
  its failure with the ghost.

``--screenshots DIR`` also saves the README pictures: the scene mid-run (relaxed hold, trunk
visible), the live plots, the automaton panel, task 4's automaton enlarged to the page, and the
Scene tab with a location out of the arm's reach. Prints one JSON object (``--json``) or a table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from core.planning import load_scene
from studio.browser import choose_task, launch_browser, open_page, studio_process

PLAN_LATENCY_JS = """(prev) => new Promise((resolve, reject) => {
  const btn = [...document.querySelectorAll('button')].find(b => b.textContent.trim() === 'Plan');
  const done = () => {
    const el = document.querySelector('[data-studio=plan]');
    return el && el.dataset.planId !== String(prev) ? el : null;
  };
  const t0 = performance.now();
  const obs = new MutationObserver(() => {
    const el = done();
    if (el) { obs.disconnect(); resolve([performance.now() - t0, Number(el.dataset.planId)]); }
  });
  obs.observe(document.body, {childList: true, subtree: true, attributes: true});
  setTimeout(() => { obs.disconnect(); reject(new Error('no plan within 30 s')); }, 30000);
  btn.click();
})"""

RAF_JS = """(ms) => new Promise(resolve => {
  // animation frames per second over ms; resolves on time even if the page draws no frame at all
  let n = 0, on = true; const t0 = performance.now();
  function f() { if (!on) return; n++; requestAnimationFrame(f); }
  requestAnimationFrame(f);
  setTimeout(() => { on = false; resolve(n * 1000 / (performance.now() - t0)); }, ms);
})"""


PRIMITIVE_LABELS = ("robot z-axis cylinder", "object centre line", "line-cone")


def plan_id(page) -> int:
    el = page.locator("[data-studio=plan]")
    return int(el.get_attribute("data-plan-id")) if el.count() else -1


FIRST_FRAME_JS = """(row) => new Promise((resolve, reject) => {
  // row null: press Open run (the Run file box); row N: click run N of the campaign table
  const target = row === null ? [...document.querySelectorAll('button')].find(b => b.textContent.trim() === 'Open run')
                              : document.querySelector(`[data-studio=campaign] tr[data-run="${row}"]`);
  if (!target) { reject(new Error(row === null ? 'no Open run button' : `no campaign row ${row}`)); return; }
  const done = () => document.querySelector('[data-studio=replay-status][data-kind=replay][data-time]');
  const before = document.querySelector('[data-studio=replay-status]');
  if (before) before.dataset.kind = 'stale';
  const t0 = performance.now();
  const obs = new MutationObserver(() => { if (done()) { obs.disconnect(); resolve(performance.now() - t0); } });
  obs.observe(document.body, {childList: true, subtree: true, attributes: true});
  setTimeout(() => { obs.disconnect(); reject(new Error('no replay frame within 30 s')); }, 30000);
  target.click();
})"""
"""Milliseconds from a click that opens a run to the page showing the replay's first frame (its status
with the time shown)."""

SCRUB_JS = """(ms) => new Promise((resolve, reject) => {
  // a person dragging the timeline slider back and forth for ms (mouse events every 25 ms, sweeps of
  // 40 steps), counting animation frames meanwhile; the events go to the slider as a real drag's would
  const shown = [...document.querySelectorAll('.mantine-Slider-root')].filter(r => r.offsetParent !== null);
  const root = shown.find(r => r.closest('.mantine-Flex-root')?.textContent.includes('Time [s]')) || shown[0];
  if (!root) { reject(new Error('no timeline slider in the visible tab')); return; }
  const box = root.getBoundingClientRect(), y = box.y + box.height / 2;
  const at = (frac) => ({clientX: box.x + 4 + frac * (box.width - 8), clientY: y, bubbles: true, button: 0, buttons: 1, view: window});
  let n = 0, k = 0, on = true; const t0 = performance.now(), times = new Set();
  const f = () => { if (!on) return; n++; requestAnimationFrame(f); }; requestAnimationFrame(f);
  (root.querySelector('.mantine-Slider-trackContainer') || root).dispatchEvent(new MouseEvent('mousedown', at(0)));
  const move = () => {
    if (performance.now() - t0 >= ms) {
      on = false; document.dispatchEvent(new MouseEvent('mouseup', at(0)));
      resolve({fps: n * 1000 / (performance.now() - t0), moves: k, shown: times.size}); return;
    }
    const i = k % 40, frac = Math.floor(k / 40) % 2 === 0 ? i / 39 : 1 - i / 39;
    document.dispatchEvent(new MouseEvent('mousemove', at(frac))); k++;
    times.add(document.querySelector('[data-studio=replay-status]')?.dataset.time);
    setTimeout(move, 25);
  };
  setTimeout(move, 25);
})"""


def labelled_input(page, label: str):
    return (page.get_by_text(label, exact=True).locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]")
            .locator("input:visible").last)


PRESS_JS = """(label) => { const b = [...document.querySelectorAll('button')].find(b => b.textContent.trim() === label
  && b.offsetParent !== null); if (!b) throw new Error('no button ' + label); b.click(); }"""


def press(page, label: str) -> None:
    """Click a visible button from inside the page (no wait for the page to settle: it keeps redrawing)."""
    page.evaluate(PRESS_JS, label)


def step(text: str) -> None:
    print(f"{time.strftime('%H:%M:%S')} measure: {text}", file=sys.stderr, flush=True)


def measure_replay(page, ws_frames: list, trace: str, ghost: str | None, out: dict, campaign_run: int | None = None) -> None:
    """Open ``trace`` in the Replay tab; the time to its first frame, then the rates playing and scrubbing.
    With ``campaign_run``, first the time from clicking that run (it has a trace) in the campaign table."""
    page.get_by_role("tab", name="Replay").click()
    if campaign_run is not None:
        page.locator(f"[data-studio=campaign] tr[data-run='{campaign_run}']").wait_for(timeout=30_000)
        times = [page.evaluate(FIRST_FRAME_JS, campaign_run) for _ in range(3)]
        out["replay_click_run_to_first_frame_ms"] = {"run": campaign_run, "median": round(statistics.median(times), 1),
                                                     "max": round(max(times), 1)}
    step("campaign row timed" if campaign_run is not None else "replay tab")
    labelled_input(page, "Run file").fill(trace)
    times = [page.evaluate(FIRST_FRAME_JS, None) for _ in range(3)]
    out["replay_open_to_first_frame_ms"] = {"median": round(statistics.median(times), 1), "max": round(max(times), 1)}
    out["replay_trace_seconds"] = float(page.locator("[data-studio=replay-status]").inner_text().split(" of ")[1].split(" s")[0])
    step("Open run timed")
    if ghost:
        labelled_input(page, "Ghost file").fill(ghost)
        page.get_by_role("button", name="Overlay ghost").click()
        page.locator("[data-studio=replay-status]", has_text="ghost:").wait_for(timeout=20_000)
    step("playing")
    press(page, "Play")
    time.sleep(1.0)
    n0, t0 = len(ws_frames), time.perf_counter()
    out["replay_play_render_fps"] = round(page.evaluate(RAF_JS, 4000), 1)
    out["replay_play_update_frames_per_s"] = round((len(ws_frames) - n0) / (time.perf_counter() - t0), 1)
    step("play measured")
    press(page, "Pause replay")
    page.locator("[data-studio=replay-status]:not(:has-text('playing'))").wait_for(timeout=30_000)
    n0, t0 = len(ws_frames), time.perf_counter()
    got = page.evaluate(SCRUB_JS, 5000)
    out["replay_scrub_render_fps"] = round(got["fps"], 1)
    out["replay_scrub_moves"] = got["moves"]
    out["replay_scrub_times_shown"] = got["shown"]  # distinct times the page showed during the drag (the drag scrubs)
    out["replay_scrub_update_frames_per_s"] = round((len(ws_frames) - n0) / (time.perf_counter() - t0), 1)
    step("scrub measured")


def measure(url: str, repeats: int, shots: Path | None, width: int, height: int, primitives=(),
            replay: str | None = None, ghost: str | None = None, campaign_run: int | None = None) -> dict:
    from playwright.sync_api import sync_playwright

    out: dict = {"viewport": [width, height], "plan_latency_ms": {}, "renderer": "SwiftShader (software WebGL)"}
    with sync_playwright() as p:
        browser = launch_browser(p)
        page = open_page(browser, url, width, height)
        ws_frames = []
        page.on("websocket", lambda ws: ws.on("framereceived", lambda _payload: ws_frames.append(time.perf_counter())))
        page.reload()
        page.get_by_role("button", name="Plan", exact=True).wait_for(timeout=60_000)
        time.sleep(2.0)
        out["idle_render_fps"] = round(page.evaluate(RAF_JS, 3000), 1)
        for task in load_scene("assistive").tasks:
            choose_task(page, task.title)
            times = []
            for _ in range(repeats):
                ms, _ = page.evaluate(PLAN_LATENCY_JS, plan_id(page))
                times.append(ms)
            out["plan_latency_ms"][task.title] = {"median": round(statistics.median(times), 1), "max": round(max(times), 1)}

        # a run of task 1: render rate and update rate while the arm moves
        choose_task(page, "Task 1")
        page.evaluate(PLAN_LATENCY_JS, plan_id(page))
        page.get_by_role("tab", name="View").click()
        for label in primitives:
            page.get_by_label(label).check()
        page.get_by_role("tab", name="Run").click()
        page.get_by_role("button", name="Run", exact=True).click()
        page.locator("[data-studio=run-status][data-phase=running]").wait_for(timeout=20_000)
        time.sleep(1.0)
        n0, t0 = len(ws_frames), time.perf_counter()
        out["run_render_fps"] = round(page.evaluate(RAF_JS, 4000), 1)
        out["run_update_frames_per_s"] = round((len(ws_frames) - n0) / (time.perf_counter() - t0), 1)
        if replay is not None:
            measure_replay(page, ws_frames, replay, ghost, out, campaign_run)
            if shots is not None:
                shots.mkdir(parents=True, exist_ok=True)
                replay_screenshot(page, shots)
            browser.close()
            return out
        if shots is not None:
            shots.mkdir(parents=True, exist_ok=True)
            close = page.locator(".mantine-Notification-closeButton")
            if close.count():
                close.first.click()
            page.locator("input[role=combobox]:visible").first.click()  # the Speed select of the Run tab
            page.get_by_role("option", name="0.25×", exact=True).click()
            page.locator("[data-studio=plan] .current", has_text="relaxed hold meat @ heat").wait_for(state="attached", timeout=240_000)
            time.sleep(0.8)
            page.get_by_role("button", name="Pause", exact=True).click()
            time.sleep(1.0)
            page.screenshot(path=str(shots / "studio-run.png"))
            page.get_by_role("button", name="Run", exact=True).click()
            time.sleep(2.0)
            page.get_by_role("tab", name="Plots").click()
            time.sleep(1.0)
            page.screenshot(path=str(shots / "studio-plots.png"))
            choose_task(page, "Task 2")
            page.evaluate(PLAN_LATENCY_JS, plan_id(page))
            page.get_by_role("tab", name="Automaton").click()
            time.sleep(0.5)
            page.locator("[data-studio=automaton]").screenshot(path=str(shots / "studio-automaton.png"))
            # task 4's automaton enlarged to the whole page, one state clicked, one edge hovered
            choose_task(page, "Task 4")
            page.evaluate(PLAN_LATENCY_JS, plan_id(page))
            page.locator("[data-studio=automaton] [data-trx=enlarge]").click()
            full = page.locator("[data-studio=automaton-full]")
            full.locator("g.state[data-state='4']").click()
            full.locator("[data-hit]").nth(12).dispatch_event("mouseover")
            time.sleep(0.5)
            page.screenshot(path=str(shots / "studio-automaton-full.png"))
            full.locator("[data-trx=enlarge]").click()
            # the Scene tab with one location dragged out of the arm's reach
            page.get_by_role("tab", name="Scene").click()
            x = page.get_by_label("Centre (x, y)")
            y = x.locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]").locator("input").nth(1)
            for box, value in ((x, "0.75"), (y, "-0.5")):
                box.fill(value)
                box.press("Enter")
            page.get_by_role("button", name="Apply location", exact=True).click()
            page.locator("[data-studio=reach] [data-out-of-reach]").wait_for(timeout=20_000)
            page.mouse.move(700, 120)  # no hint tooltip over the fields
            time.sleep(1.5)
            page.screenshot(path=str(shots / "studio-editor.png"))
        browser.close()
    return out


def replay_screenshot(page, shots: Path) -> None:
    """The README picture: the replay at its failure (Jump to the failure mark), the ghost's arm beside."""
    close = page.locator(".mantine-Notification-closeButton")
    for _ in range(close.count()):
        close.first.click()
    labelled_input(page, "Jump to").click()
    option = page.get_by_role("option").filter(has_text="failure")
    if option.count():
        option.first.click()
    page.get_by_role("tab", name="Plots").click()
    page.mouse.move(700, 120)
    time.sleep(2.0)
    page.screenshot(path=str(shots / "studio-replay.png"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studio.measure", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="Plan presses per task (median reported)")
    ap.add_argument("--speed", default="1", help="simulation speed of the measured run")
    ap.add_argument("--regions", choices=("square", "circle"), default="square")
    ap.add_argument("--screenshots", type=Path, default=None, help="save the README screenshots here")
    ap.add_argument("--size", default="1600x900", help="browser viewport WxH")
    ap.add_argument("--primitives", action="store_true", help="show the z-axis cylinder, centre line and line-cone during the run")
    ap.add_argument("--replay", default=None, help="also measure a replay of this trace (after the live run, same session); "
                    "with --screenshots: studio-replay.png only")
    ap.add_argument("--ghost", default=None, help="overlay this second trace on the measured replay")
    ap.add_argument("--campaign", default=None, help="serve this campaign directory (with --replay and --run)")
    ap.add_argument("--run", type=int, default=None, help="with --campaign: also time clicking this run (it has a trace) to its first frame")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    if (args.run is not None or args.campaign) and not (args.campaign and args.replay and args.run is not None):
        ap.error("--campaign and --run go together, with --replay")
    served = [a for path, flag in ((args.replay, "--replay"), (args.ghost, "--ghost"), (args.campaign, "--campaign")) if path
              for a in (flag, path)]
    replay = str(Path(args.replay).resolve()) if args.replay else None
    ghost = str(Path(args.ghost).resolve()) if args.ghost else None
    with studio_process("--speed", args.speed, "--regions", args.regions, *served) as (url, _proc):
        out = measure(url, args.repeats, args.screenshots, w, h,
                      PRIMITIVE_LABELS if args.primitives else (), replay, ghost, args.run)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"viewport {w}x{h}, {out['renderer']}")
        print(f"render rate idle {out['idle_render_fps']} fps, during a run {out['run_render_fps']} fps; "
              f"scene updates received during a run {out['run_update_frames_per_s']} per s")
        if "replay_click_run_to_first_frame_ms" in out:
            v = out["replay_click_run_to_first_frame_ms"]
            print(f"campaign run {v['run']} clicked -> first frame {v['median']} ms median, {v['max']} ms max")
        if "replay_open_to_first_frame_ms" in out:
            print(f"replay of a {out['replay_trace_seconds']:g} s trace: Open run -> first frame "
                  f"{out['replay_open_to_first_frame_ms']['median']} ms median; render rate playing {out['replay_play_render_fps']} fps, "
                  f"scrubbing {out['replay_scrub_render_fps']} fps; scene updates received playing "
                  f"{out['replay_play_update_frames_per_s']} per s, scrubbing {out['replay_scrub_update_frames_per_s']} per s "
                  f"({out['replay_scrub_moves']} drag moves, {out['replay_scrub_times_shown']} times shown)")
        for task, v in out["plan_latency_ms"].items():
            print(f"{task}: Plan pressed -> plan shown {v['median']} ms median, {v['max']} ms max")
    return 0


if __name__ == "__main__":
    sys.exit(main())
