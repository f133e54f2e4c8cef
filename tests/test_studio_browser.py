"""End-to-end: the studio in Debian's chromium (software WebGL), driven like a person would.

Needs ``/usr/bin/chromium`` and ``playwright`` (pip); never ``playwright install``. Without
chromium the tests skip, except under ``CI=true`` where they fail.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from core.planning import load_scene
from studio.browser import (
    CHROMIUM,
    choose_task,
    launch_browser,
    open_page,
    studio_process,
)

THESIS_TASKS = load_scene("assistive").tasks


pytestmark = pytest.mark.browser

SHOTS = Path(os.environ.get("STUDIO_SCREENSHOTS", "/tmp/taskrelax-studio-screenshots"))


def _need_browser():
    missing = [] if os.path.exists(CHROMIUM) else [CHROMIUM]
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright Python package")
    if missing:
        msg = f"browser test needs {' and '.join(missing)} (apt-get install chromium; pip install playwright)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)


@pytest.fixture(scope="module")
def studio_url():
    _need_browser()
    with studio_process("--speed", "8") as (url, _proc):
        yield url


@pytest.fixture(scope="module")
def browser():
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch_browser(p)
        yield b
        b.close()


def test_malformed_formula_shows_the_error_inline(studio_url, browser):
    page = open_page(browser, studio_url)
    page.locator("textarea").first.fill("F(meat.heat & salad.pers")
    page.get_by_role("button", name="Plan", exact=True).click()
    error = page.locator("[data-studio=task-error]")
    error.wait_for(timeout=20_000)
    assert "Cannot plan" in error.inner_text()
    assert page.locator("[data-studio=error-position] mark").count() == 1
    # an unknown proposition names the valid ones
    page.locator("textarea").first.fill("F meat.oven")
    page.get_by_role("button", name="Plan", exact=True).click()
    page.locator("[data-studio=task-error]", has_text="oven").wait_for(timeout=20_000)
    assert page.locator("[data-studio=plan]").count() == 0
    page.close()


def test_plan_and_run_task_1_to_success(studio_url, browser):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page = open_page(browser, studio_url)
    choose_task(page, "Task 2")
    choose_task(page, "Task 1")
    from playwright.sync_api import expect

    # the formula arrives from the server after the choice: wait for it (it lost the race at times)
    expect(page.locator("textarea").first).to_have_value(THESIS_TASKS[0].formula, timeout=10_000)
    page.get_by_role("button", name="Plan", exact=True).click()
    plan = page.locator("[data-studio=plan]")
    plan.wait_for(timeout=30_000)
    assert re.search(r"move the meat from \w+ to heat", plan.inner_text())
    assert page.locator("[data-studio=automaton] svg g.state").count() == 3

    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Run", exact=True).click()
    page.locator("[data-studio=run-status][data-phase=running]").wait_for(timeout=20_000)
    # a second tab joining mid-run sees the same plan and run
    late = open_page(browser, studio_url)
    late.locator("[data-studio=plan]").wait_for(timeout=30_000)
    late.close()
    page.locator("[data-studio=run-status][data-phase=succeeded]").wait_for(timeout=150_000)
    assert "the task is done" in page.locator("[data-studio=run-status]").inner_text()
    page.screenshot(path=str(SHOTS / "task1-succeeded.png"))
    page.close()


def _pick(page, index: int, option: str) -> None:
    """Open the ``index``-th visible select of the open tab and click ``option``."""
    page.locator("input[role=combobox]:visible").nth(index).click()
    page.get_by_role("option", name=option, exact=True).click()


def test_a_person_moves_an_object_mid_run_and_the_page_reports_the_replan(studio_url, browser):
    page = open_page(browser, studio_url)
    choose_task(page, "Task 1")
    from playwright.sync_api import expect

    expect(page.locator("textarea").first).to_have_value(THESIS_TASKS[0].formula, timeout=10_000)
    page.get_by_role("button", name="Plan", exact=True).click()
    page.locator("[data-studio=plan]").wait_for(timeout=30_000)
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Run", exact=True).click()
    page.locator("[data-studio=run-status][data-phase=running]").wait_for(timeout=20_000)
    page.get_by_role("button", name="Pause", exact=True).click()  # the run at 8x would end before the clicks
    page.locator("[data-studio=run-status][data-phase=paused]").wait_for(timeout=20_000)
    page.get_by_text("A person moves an object").click()
    _pick(page, 2, "meat")  # after the Speed and Relax selects; the robot moves the meat last
    _pick(page, 3, "heat")
    page.get_by_role("button", name="Put it there by hand").click()
    page.get_by_role("button", name="Run", exact=True).click()
    page.locator("[data-studio=run-status][data-phase=succeeded]").wait_for(timeout=150_000)
    status = page.locator("[data-studio=run-status]").inner_text()
    assert "the meat was moved from prep to heat by hand" in status and "replanned" in status, status
    page.close()
