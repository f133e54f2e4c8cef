"""Every download of the page, parsed by a reader that does not share the studio's code: JSON,
Spot's HOA parser, an XML parser, core.execution.trace's loader, PNG decoding; refusals before there is one."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
import zipfile

import matplotlib.image as mpimg
import spot
from test_studio_app import THESIS_TASKS, plan, server, studio, wait_for  # noqa: F401 - fixtures

from core.execution.trace import Trace
from studio.run_state import Phase


def test_downloads_before_a_plan_are_refused_in_the_page(studio):
    send = studio._guard(studio.run_tab.send_download)  # what the buttons call
    for kind in ("plan", "hoa", "svg", "trace", "report"):
        send(kind, None)
        assert "press Plan" in studio.ui.run_status.content or "press Run" in studio.ui.run_status.content


def test_each_download_parses(studio, tmp_path):
    formula = THESIS_TASKS[0].formula
    plan(studio, formula)
    got = json.loads(studio.run_tab.download("plan").content)
    assert got == json.loads(json.dumps(studio.outcome.result.to_json())) and got["formula"] == formula

    hoa = studio.run_tab.download("hoa")
    assert hoa.filename.endswith(".hoa")
    path = tmp_path / hoa.filename
    path.write_bytes(hoa.content)
    aut = spot.automaton(str(path))
    assert aut.num_states() == 3 and spot.are_equivalent(aut, spot.formula(formula))

    svg = ET.fromstring(studio.run_tab.download("svg").content)
    assert svg.tag.endswith("svg") and svg.get("data-states") == "3"

    studio.commands["step"]()  # one action (the pre-move) recorded
    wait_for(lambda: studio.machine.phase is Phase.PAUSED, timeout=60, what="one action", studio=studio)
    trace_file = studio.run_tab.download("trace")
    (tmp_path / trace_file.filename).write_bytes(trace_file.content)
    trace = Trace.load(tmp_path / trace_file.filename)
    assert len(trace) > 10 and trace.meta["formula"] == formula and trace.meta["scene"] == "assistive"

    report = studio.run_tab.download("report")
    with zipfile.ZipFile(io.BytesIO(report.content)) as z:
        names = z.namelist()
        assert names and all(n.endswith(".png") for n in names)
        for n in names:
            img = mpimg.imread(io.BytesIO(z.read(n)), format="png")
            assert img.shape[0] > 100 and img.shape[1] > 100
    # the trace stays downloadable once Reset has closed the run
    studio.commands["reset"]()
    assert studio.run_tab.download("trace").content == trace_file.content
