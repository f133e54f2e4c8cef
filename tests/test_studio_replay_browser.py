"""End-to-end: a campaign's failed run replayed in Debian's chromium, driven like a person would.

A small real campaign (two runs, one of which runs out of time) is opened with ``--campaign DIR``;
the page filters the failures, opens the failed run (it has no trace: the studio reruns it through
``--only`` with a progress bar), reads the action at the failure time, scrubs to a time and checks the
arm the browser draws (three.js world positions of the link frames) against Pinocchio's placements at
the trace's joint angles read from the file with numpy, and overlays run 1 as a ghost.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from core.planning import load_scene
from core.robots import Jaco
from studio.browser import ROOT, launch_browser, open_page, studio_process
from studio.robot_view import pose_of
from tests.test_studio_browser import _need_browser

pytestmark = pytest.mark.browser

CAMPAIGN = ["--runs", "2", "--seed", "1", "--transfers", "1-1", "--action-time-limit", "2.5", "--workers", "1"]
"""Run 0 of this campaign runs out of time in its relaxed hold, run 1 succeeds (the rows are deterministic)."""

LINK_POSITIONS_JS = """(prefix) => {
  // world positions of the link frames, in the frame of viser's root node (three.js is y-up, the scene z-up)
  const refs = window.__viserMutable.nodeRefFromName, root = refs[''], out = {};
  for (const [name, obj] of Object.entries(refs)) {
    if (!obj || !name.startsWith(prefix) || name.split('/').length !== 3) continue;
    obj.updateWorldMatrix(true, false);
    const v = obj.position.clone(); obj.getWorldPosition(v); root.updateWorldMatrix(true, false); root.worldToLocal(v);
    out[name.split('/')[2]] = [v.x, v.y, v.z];
  }
  return out;
}"""


def field(page, label: str):
    """The input of a labelled control of the visible tab (viser lays a label beside its input)."""
    return (page.get_by_text(label, exact=True).locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]")
            .locator("input:visible").last)


def read_npz(path):
    with np.load(path) as z:
        header = json.loads(str(z["__header__"]))
        return z["time"].copy(), z["q"].copy(), header


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    _need_browser()
    out = tmp_path_factory.mktemp("campaign") / "c"
    for extra in ([], ["--only", "1"]):  # run 1 gets a trace (the ghost); run 0 is rerun from the page
        subprocess.run([sys.executable, "-m", "core.campaign", *CAMPAIGN, "--out", str(out), "--no-progress", *extra],
                       cwd=ROOT, check=True, capture_output=True, timeout=600)
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert [r["reason"] for r in rows] == ["time_limit", None], rows
    return out


def test_a_failed_campaign_run_replays_at_its_failure_scrubs_and_takes_a_ghost(campaign):
    from playwright.sync_api import sync_playwright

    robot = Jaco.from_scene(load_scene("assistive"))
    with studio_process("--campaign", str(campaign)) as (url, _proc), sync_playwright() as p:
        browser = launch_browser(p)
        page = open_page(browser, url)
        page.get_by_role("tab", name="Replay").click()
        table = page.locator("[data-studio=campaign]")
        table.locator("tr[data-run]").nth(1).wait_for(timeout=30_000)
        assert table.locator("tr[data-run]").count() == 2
        # filter the failures
        field(page, "Reason").click()
        page.get_by_role("option", name="failures (1)", exact=True).click()
        page.wait_for_function("document.querySelectorAll('[data-studio=campaign] tr[data-run]').length === 1", timeout=20_000)
        row = table.locator("tr[data-run]").first
        assert row.get_attribute("data-reason") == "time_limit"
        # open it: no trace yet, so it is rerun through --only (a progress bar), then replayed at its failure
        row.click()
        page.locator("[data-studio=campaign-note][data-kind=rerun]").wait_for(timeout=20_000)
        status = page.locator("[data-studio=replay-status][data-kind=replay][data-time]")
        status.wait_for(timeout=180_000)
        trace = campaign / "runs" / "0" / "trace.npz"
        times, q, header = read_npz(trace)
        failure = next(e for e in header["events"] if e["kind"] == "failure")
        page.wait_for_function(f"Math.abs(Number(document.querySelector('[data-studio=replay-status]')?.dataset.time) - {failure['time']}) < 0.006",
                               timeout=20_000)
        failed = header["meta"]["actions"][failure["action_index"]]
        current = page.locator("[data-studio=replay-actions] .current").inner_text()
        assert f"{failure['action_index'] + 1}. {failed['kind'].replace('_', ' ')} {failed['object']} @ {failed['location']}" in current
        assert "✖" in current
        # scrub to a time: the arm the browser draws is Pinocchio's at the trace's joint angles then
        for t in (1.2, 3.3):
            box = field(page, "Time [s]")
            box.fill(f"{t}")
            box.press("Enter")
            page.wait_for_function(f"Math.abs(Number(document.querySelector('[data-studio=replay-status]')?.dataset.time) - {t}) < 0.006",
                                   timeout=20_000)
            page.wait_for_timeout(500)  # the frame after the status reaches the canvas
            i = int(np.flatnonzero(times <= t + 1e-9)[-1])
            drawn = page.evaluate(LINK_POSITIONS_JS, "/robot/")
            expected = robot.link_placements(q[i])
            assert set(drawn) >= {"j2s6s200_link_3", "j2s6s200_link_6"}
            for link, pos in drawn.items():
                np.testing.assert_allclose(pos, pose_of(expected[link])[1], atol=1e-4, err_msg=f"{link} at t = {t}")
        # overlay run 1 as a ghost: a second, translucent arm at its own joint angles, and its curves in the plots
        field(page, "Ghost file").fill("runs/1/trace.npz")
        page.get_by_role("button", name="Overlay ghost").click()
        page.locator("[data-studio=replay-status]", has_text="ghost:").wait_for(timeout=20_000)
        g_times, g_q, _ = read_npz(campaign / "runs" / "1" / "trace.npz")
        box = field(page, "Time [s]")
        box.fill("2.5")
        box.press("Enter")
        page.wait_for_function("Math.abs(Number(document.querySelector('[data-studio=replay-status]')?.dataset.time) - 2.5) < 0.006",
                               timeout=20_000)
        page.wait_for_timeout(500)
        ghost = page.evaluate(LINK_POSITIONS_JS, "/ghost/")
        j = int(np.flatnonzero(g_times <= 2.5 + 1e-9)[-1])
        assert ghost, "no ghost arm in the page"
        for link, pos in ghost.items():
            np.testing.assert_allclose(pos, pose_of(robot.link_placements(g_q[j])[link])[1], atol=1e-4)
        page.get_by_role("tab", name="Plots").click()
        labels = page.evaluate("() => Object.values(window.__viserTestpoints?.uplots || {}).flatMap(u => u.chart.series.map(s => s.label))")
        assert "ghost angle" in labels and "now" in labels
        browser.close()
