"""The workbench in Debian's chromium, as a new user would use it: a scene built from blank, saved,
reopened with its own preset and run to success; an out-of-reach location marked; every download
arriving and parsing; the enlarged automaton of task 4 explored."""

from __future__ import annotations

import functools
import io
import json
import time
import tomllib
import xml.etree.ElementTree as ET
import zipfile

import matplotlib.image as mpimg
import pytest
import spot
from test_studio_browser import _need_browser, browser  # noqa: F401 - the shared chromium fixture

from core.execution.trace import Trace
from core.planning import load_scene
from studio.browser import choose_task, open_page, studio_process

pytestmark = pytest.mark.browser

WAIT = 60_000
"""How long (ms) to wait for the page to answer a click: the reach check and the editor's rebuild run
on the server, which shares two cores with the rest of the suite (20 s ran out once under load)."""

PRESET = '''
[[tasks]]
title = "Serve the cup"
sentence = "Bring the cup to the person."
formula = "F(cup.pers)"
'''


def plan_task(page, title, timeout=60_000):
    choose_task(page, title)
    click(page, "Plan")
    page.locator("[data-studio=plan]").wait_for(timeout=timeout)


def fetch_file(page, label, folder):
    """Press a download button; the file as the browser saved it."""
    with page.expect_download() as info:
        click(page, label)
    path = folder / info.value.suggested_filename
    info.value.save_as(path)
    return path


def click(page, name):
    page.get_by_role("button", name=name, exact=True).click()


def field(page, label):
    """The input of a labelled row (viser's text inputs do not point their label at the input)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']/ancestor::div[.//input][1]").locator("input").first


def centre_inputs(page):
    x = page.get_by_label("Centre (x, y)")
    y = x.locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]").locator("input").nth(1)
    return x, y


def red_pixels(page) -> int:
    """Pixels of the 3D view in the out-of-reach red (the scene has no other such red here)."""
    img = mpimg.imread(io.BytesIO(page.locator("canvas").first.screenshot()), format="png")
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 0.6) & (g < 0.35) & (b < 0.35)).sum())


def set_number(box, value):
    box.fill(str(value))
    box.press("Enter")


def test_a_scene_built_from_blank_is_saved_reopened_and_its_preset_runs(browser, tmp_path):
    from playwright.sync_api import expect

    with studio_process("--speed", "8") as (url, _):
        page = open_page(browser, url)
        page.get_by_role("tab", name="Scene").click()
        click(page, "New blank scene")
        page.locator("[data-studio=reach]", has_text="No locations").wait_for(timeout=WAIT)
        for n in (1, 2, 3):
            click(page, "Add location")
            expect(field(page, "Location name")).to_have_value(f"loc{n}", timeout=WAIT)
        # the third location becomes the person's seat: label "pers"
        field(page, "Label").fill("pers")
        click(page, "Apply location")
        page.locator("[data-studio=reach]", has_text="all 3 locations").wait_for(timeout=WAIT)
        # out of reach: the region is marked in the panel and in the 3D view, before any planning
        x, y = centre_inputs(page)
        x0, y0 = x.input_value(), y.input_value()
        set_number(x, 0.75)
        set_number(y, -0.5)
        time.sleep(1.0)
        before = red_pixels(page)
        click(page, "Apply location")
        page.locator("[data-studio=reach] [data-out-of-reach=loc3]").wait_for(timeout=WAIT)
        deadline = time.monotonic() + WAIT / 1000  # the red plate over loc3 appears in the 3D view
        while red_pixels(page) <= before + 300:
            if time.monotonic() > deadline:
                pytest.fail("no red out-of-reach plate in the 3D view")
            time.sleep(0.5)
        set_number(x, x0)
        set_number(y, y0)
        click(page, "Apply location")
        page.locator("[data-studio=reach]", has_text="all 3 locations").wait_for(timeout=WAIT)
        for n in (1, 2):
            click(page, "Add object")
            expect(field(page, "Object name")).to_have_value(f"object{n}", timeout=WAIT)
        field(page, "Object name").fill("cup")
        field(page, "Colour").fill("red")  # refused: said next to the field, nothing applied
        click(page, "Apply object")
        page.locator("[data-studio=edit-error][data-field='object.colour']").wait_for(timeout=WAIT)
        field(page, "Colour").fill("#cc3311")
        click(page, "Apply object")
        page.locator("[data-studio=edit-error]").wait_for(state="detached", timeout=WAIT)
        expect(field(page, "Object")).to_have_value("cup", timeout=WAIT)
        with page.expect_download() as info:
            click(page, "Save scene")
        saved = tmp_path / info.value.suggested_filename
        info.value.save_as(saved)
        page.screenshot(path=str(tmp_path / "editor.png"))
        page.close()
    scene = load_scene(saved)
    assert scene.object_names == ("object1", "cup")  # the second object, selected once added, was renamed
    assert scene.location("loc3").label == "pers" and scene.object("cup").colour == "#cc3311"
    saved.write_text(saved.read_text() + PRESET)

    with studio_process("--speed", "8", "--scene", str(saved)) as (url, _):
        page = open_page(browser, url)
        expect(page.locator("input[role=combobox]:visible").first).to_have_value("Serve the cup", timeout=WAIT)
        page.get_by_text("Bring the cup to the person.").wait_for(timeout=WAIT)
        # a proposition button inserts at the cursor; editing by hand makes the choice Custom
        box = page.locator("textarea").first
        box.fill("F ")
        page.locator("[data-studio=propositions] button[data-prop='cup.pers']").click()
        expect(box).to_have_value("F cup.pers", timeout=WAIT)
        expect(page.locator("input[role=combobox]:visible").first).to_have_value("Custom", timeout=WAIT)
        assert page.get_by_text("Bring the cup to the person.").count() == 0
        choose_task(page, "Serve the cup")
        expect(box).to_have_value("F(cup.pers)", timeout=WAIT)
        click(page, "Plan")
        page.locator("[data-studio=plan]", has_text="move the cup from").wait_for(timeout=30_000)
        page.get_by_role("tab", name="Run").click()
        click(page, "Run")
        page.locator("[data-studio=run-status][data-phase=succeeded]").wait_for(timeout=150_000)
        page.close()


@pytest.fixture(scope="module")
def assistive_url():
    _need_browser()
    with studio_process("--speed", "8") as (url, _proc):
        yield url


def test_every_download_arrives_and_parses(browser, assistive_url, tmp_path):
    page = open_page(browser, assistive_url)
    plan_task(page, "Task 1")
    page.get_by_role("tab", name="Run").click()
    click(page, "Step (one action)")
    page.locator("[data-studio=run-status][data-phase=paused]").wait_for(timeout=60_000)
    fetch = functools.partial(fetch_file, page, folder=tmp_path)

    plan = json.loads(fetch("Plan (JSON)").read_text())
    assert plan["satisfiable"] and len(plan["plan"]["transfers"]) >= 2
    aut = spot.automaton(str(fetch("Automaton (HOA)")))
    assert spot.are_equivalent(aut, spot.formula(plan["formula"]))
    assert ET.parse(fetch("Automaton (SVG)")).getroot().get("data-states") == "3"
    assert len(Trace.load(fetch("Run trace (JSONL)"))) > 10
    with zipfile.ZipFile(fetch("Run report (PNG figures)")) as z:
        assert all(mpimg.imread(io.BytesIO(z.read(n)), format="png").ndim == 3 for n in z.namelist())
        assert len(z.namelist()) >= 3
    page.get_by_role("tab", name="Scene").click()
    toml = fetch("Save scene")
    assert tomllib.loads(toml.read_text())["tasks"][0]["title"] == "Task 1"
    assert load_scene(toml).object_names == ("meat", "salad", "book", "pen")
    page.close()


def test_the_automaton_of_task_4_enlarged_and_explored(browser, assistive_url, tmp_path):
    page = open_page(browser, assistive_url)
    plan_task(page, "Task 4")
    page.get_by_role("tab", name="Run").click()
    aut = spot.automaton(str(fetch_file(page, "Automaton (HOA)", tmp_path)))  # the automaton the page shows, read by Spot
    assert aut.num_states() == 28 and aut.num_edges() == 218
    page.locator("[data-studio=automaton] [data-trx=enlarge]").click()
    full = page.locator("[data-studio=automaton-full]")
    full.wait_for(timeout=WAIT)
    assert full.locator("g.state").count() == 28
    box = full.bounding_box()
    assert box["width"] >= 1500 and box["height"] >= 850  # the whole 1600x900 page
    hit = full.locator("[data-hit]").nth(7)
    hit.dispatch_event("mouseover")
    assert full.locator("[data-studio=edge-label]").inner_text() == hit.get_attribute("data-hit")
    state = 4
    full.locator(f"g.state[data-state='{state}']").click()
    listing = full.locator(f"[data-out-of='{state}']")
    listing.wait_for(timeout=5_000)
    assert listing.locator("li").count() == sum(1 for _ in aut.out(state))
    view = full.locator(".trx-view").bounding_box()
    page.mouse.move(view["x"] + 300, view["y"] + 300)
    page.mouse.wheel(0, -400)
    page.locator("[data-studio=automaton-full] [data-trx=zoom]:not(:text-is('100%'))").wait_for(timeout=5_000)
    full.locator("[data-trx=enlarge]").click()
    full.wait_for(state="detached", timeout=5_000)
    page.close()
