"""The GUI of the studio: every panel element, created once and shared by every browser tab.

Only layout lives here; :mod:`studio.app` attaches the callbacks and changes the values. A main
panel docked on the right holds the Task, Run and View tabs; a panel on the left holds the
automaton drawing and the live plots.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import viser

from core.control.actions import RELAX_LEVELS
from core.control.params import ControllerParams
from core.scene import Scene
from studio import fragments
from studio.tasks import CUSTOM, preset_titles

CUSTOM_HINT = "*Type a co-safe LTL formula over the propositions below.*"
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)

PRIMITIVES = {
    "planes": "walls and table planes",
    "cylinders": "object cylinders",
    "guards": "held-object guards",
    "z_cylinder": "robot z-axis cylinder",
    "centre_line": "object centre line",
    "line_cone": "line-cone",
}
"""Constraint primitive toggles (Table 6.2), keyed by the family name the view uses."""

DOWNLOADS = {
    "plan": ("Plan (JSON)", "the python -m core.plan --json object"),
    "hoa": ("Automaton (HOA)", "Spot's HOA text of the automaton planned on"),
    "svg": ("Automaton (SVG)", "the drawing of the Automaton panel"),
    "trace": ("Run trace (JSONL)", "every 5 ms control step of the run so far (core.execution.trace)"),
    "report": ("Run report (PNG figures)", "the figures of python -m core.report, in a zip"),
}


@dataclass
class Panels:
    # task tab
    preset: viser.GuiDropdownHandle
    sentence: viser.GuiMarkdownHandle
    formula: viser.GuiTextHandle
    task_error: viser.GuiHtmlHandle
    propositions: viser.GuiHtmlHandle
    prune: viser.GuiCheckboxHandle
    plan: viser.GuiButtonHandle
    cancel: viser.GuiButtonHandle
    progress: viser.GuiProgressBarHandle
    planning_text: viser.GuiMarkdownHandle
    plan_view: viser.GuiHtmlHandle
    # run tab
    run: viser.GuiButtonHandle
    pause: viser.GuiButtonHandle
    step: viser.GuiButtonHandle
    reset: viser.GuiButtonHandle
    speed: viser.GuiDropdownHandle
    run_status: viser.GuiHtmlHandle
    replan: viser.GuiButtonHandle
    downloads: dict[str, viser.GuiButtonHandle]
    """Download buttons by kind (plan, hoa, svg, trace, report): :mod:`studio.downloads`."""
    # view tab
    regions: viser.GuiDropdownHandle
    show_trunk: viser.GuiCheckboxHandle
    show_trail: viser.GuiCheckboxHandle
    drag_mode: viser.GuiCheckboxHandle
    rich_lighting: viser.GuiCheckboxHandle
    detailed_look: viser.GuiCheckboxHandle
    primitives: dict[str, viser.GuiCheckboxHandle]
    # left panel
    show_pruned: viser.GuiCheckboxHandle
    automaton: viser.GuiHtmlHandle
    plots_tab: object
    """The Plots tab (a ``GuiTabHandle``): :class:`studio.plots.LivePlots` fills it."""
    scene_tab: object
    """The Scene tab: :func:`studio.editor_panel.build_editor` fills it."""
    relax: viser.GuiDropdownHandle = None
    """Relax level of the next run (``core.control.actions.RELAX_LEVELS``): the thesis's one relaxed step, or all."""
    tabs: object = None
    """The main panel's tab group (the Replay tab is added to it: :mod:`studio.timeline_view`)."""
    bound: viser.GuiNumberHandle = None
    """Weighted A*'s W (``plan_task(bound=W)``): a plan that costs at most W x the optimum, its proven gap shown."""
    person: dict = field(default_factory=dict)
    """The Run tab's "A person moves" controls: ``object`` and ``to`` dropdowns, ``move`` button
    (what a drag does, to an exact place: during a run the task loop replans)."""
    stop: viser.GuiButtonHandle = None
    """Stop: ends a standing order's run (shown while one is planned)."""
    cycles: viser.GuiHtmlHandle = None
    """A standing order's cycle counter (``data-studio="cycles"``)."""


def build_panels(server: viser.ViserServer, scene: Scene, speed: float) -> Panels:
    gui = server.gui
    gui.configure_theme(control_width="large", show_share_button=False, brand_color=(31, 111, 214))
    gui.main_panel.dock_right()
    gui.main_panel.set_width(400)
    tabs = gui.add_tab_group()

    with tabs.add_tab("Task", viser.Icon.LIST_CHECK):
        first = scene.tasks[0] if scene.tasks else None
        preset = gui.add_dropdown("Task", preset_titles(scene), initial_value=first.title if first else CUSTOM)
        sentence = gui.add_markdown(f"*{first.sentence}*" if first else CUSTOM_HINT)
        formula = gui.add_text("Formula", first.formula if first else "", multiline=True,
                               hint="Spot LTL: F X U G R ! & | ->; propositions object.label")
        task_error = gui.add_html("")
        with gui.add_folder("Propositions", expand_by_default=True):
            propositions = gui.add_html(fragments.propositions(scene.propositions))
        prune = gui.add_checkbox("Prune automaton", False, hint="drop edges that need an object in two places at once (thesis §7.2)")
        bound = gui.add_number("Bound (x optimum)", 1.0, min=1.0, max=10.0, step=0.1,
                               hint="1: optimal; W > 1: weighted A*, a plan at most W x the optimum, its proven gap shown")
        plan = gui.add_button("Plan", icon=viser.Icon.ROUTE)
        cancel = gui.add_button("Cancel", icon=viser.Icon.X, color="red", visible=False)
        progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        planning_text = gui.add_markdown("")
        plan_view = gui.add_html("")

    scene_tab = tabs.add_tab("Scene", viser.Icon.BOX)

    with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
        run = gui.add_button("Run", icon=viser.Icon.PLAYER_PLAY, color="green")
        pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        stop = gui.add_button("Stop the standing order", icon=viser.Icon.PLAYER_STOP, color="red", visible=False,
                              hint="a standing order (G F ...) runs until stopped: end it here")
        step = gui.add_button("Step (one action)", icon=viser.Icon.PLAYER_TRACK_NEXT)
        reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
        speed_dd = gui.add_dropdown(
            "Speed", [f"{s:g}×" for s in SPEEDS], initial_value=f"{speed:g}×", hint="simulated seconds per wall-clock second"
        )
        relax = gui.add_dropdown("Relax", list(RELAX_LEVELS), initial_value=ControllerParams.relax,
                                 hint="place: only the hold into the target region (the thesis); all: every step "
                                 "that can be relaxed (the next Run)")
        run_status = gui.add_html(fragments.run_status("idle", "choose a task and press Plan"))
        cycles = gui.add_html("")
        replan = gui.add_button("Plan again from the current state", icon=viser.Icon.ROUTE)
        with gui.add_folder("A person moves an object", expand_by_default=False):
            person = {
                "object": gui.add_dropdown("Object", scene.object_names or ("-",)),
                "to": gui.add_dropdown("To", scene.location_names or ("-",)),
                "move": gui.add_button("Put it there by hand", icon=viser.Icon.HAND_GRAB,
                                       hint="as a drag: during a run the robot observes the change and replans"),
            }
        with gui.add_folder("Downloads", expand_by_default=True):
            downloads = {kind: gui.add_button(label, icon=viser.Icon.DOWNLOAD, hint=hint)
                         for kind, (label, hint) in DOWNLOADS.items()}

    with tabs.add_tab("View", viser.Icon.EYE):
        regions = gui.add_dropdown("Regions", ["square", "circle"], initial_value=scene.region_shape)
        show_trunk = gui.add_checkbox("Region of interest (trunk)", True)
        show_trail = gui.add_checkbox("End-effector trail", True)
        drag_mode = gui.add_checkbox("Drag objects and regions", False, hint="show transform handles")
        rich_lighting = gui.add_checkbox("Environment lighting and shadows", False,
                                         hint="prettier, but slow with software WebGL")
        detailed_look = gui.add_checkbox("Detailed materials and ground grid", False,
                                         hint="PBR materials and a floor grid; slower with software WebGL")
        with gui.add_folder("Constraint primitives"):
            prims = {k: gui.add_checkbox(label, False) for k, label in PRIMITIVES.items()}

    left = gui.add_panel()
    with left.add_tab("Automaton", viser.Icon.SITEMAP):
        show_pruned = gui.add_checkbox("Show pruned automaton", False)
        automaton = gui.add_html('<div data-studio="automaton" style="color:#666">Plan a task to see its automaton.</div>')
    plots_tab = left.add_tab("Plots", viser.Icon.CHART_LINE)
    left.dock_left()
    left.set_width(370)

    return Panels(
        preset, sentence, formula, task_error, propositions, prune, plan, cancel, progress, planning_text, plan_view,
        run, pause, step, reset, speed_dd, run_status, replan, downloads,
        regions, show_trunk, show_trail, drag_mode, rich_lighting, detailed_look, prims,
        show_pruned, automaton, plots_tab, scene_tab, relax=relax, tabs=tabs, bound=bound, person=person, stop=stop,
        cycles=cycles,
    )
