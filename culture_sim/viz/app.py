"""The SolaraViz page: watch ALICE arms learn, traces converge and behaviours spread.

``culture-sim view SCENARIO.yaml [--port N]`` calls :func:`serve`, which starts a Solara server
on 127.0.0.1 whose page (:func:`Page`) is a Mesa ``SolaraViz`` of a
:class:`~culture_sim.viz.view.ViewModel` built from the scenario file. That model is the run
itself (a :class:`~culture_sim.scenario.mesa_model.ScenarioModel` stepped tick by tick), not a
wrapper around one:

- the sidebar has Mesa's controls (Reset, play/pause, Step, play and render intervals) and the
  model parameters: looseness, proposals, synchronize, which run of the sweep, how many arms
  to draw. Parameters take effect on Reset, as everywhere in SolaraViz;
- the main area shows the sampled arms (pose and the last exposures' paint traces, fading),
  the whole observation graph coloured by behaviour class, and live plots of the mean error per
  exposure and of the emergence measures.

The page needs the ``[viz]`` extra: without it, importing this module fails on ``solara``
(``culture-sim view`` then says which package is missing and starts nothing).
"""

from __future__ import annotations

import os
from pathlib import Path

import solara  # the [viz] extra
import uvicorn
from mesa.visualization import SolaraViz

from ..alice.settings import AliceSettings
from ..scenario.load import load_scenario
from .components import ArmsView, EmergenceView, ErrorView, GraphView, StatusView
from .guard import OwnAddressOnly
from .view import ENV_SCENARIO, ViewModel, alice_defaults

__all__ = ["serve", "model_params", "ENV_SCENARIO", "Page", "CulturePage", "ViewLayout"]


def model_params(source, *, runs: int = 1, n_agents: int | None = None, defaults=None) -> dict:
    """SolaraViz ``model_params`` for a :class:`ViewModel` of ``source``.

    Args:
        source: Scenario path (or mapping), passed through as a fixed parameter.
        runs: Number of runs the scenario expands to (a run slider when more than one).
        n_agents: Population size (bounds the sample slider).
        defaults: ``AliceSettings`` whose values start the sliders (the scenario's).
    """
    d = defaults or AliceSettings()
    n = n_agents or 9
    params = {
        "source": source,
        "looseness": _slider("SliderFloat", float(d.looseness), 0.0, 1.0, 0.05, "looseness"),
        "proposals": _slider("SliderInt", int(d.proposals), 1, 10, 1, "proposals per tick"),
        "synchronize": {
            "type": "Checkbox",
            "value": bool(d.synchronize),
            "label": "synchronize (reset pose each exposure)",
        },
        "sample": _slider("SliderInt", min(9, n), 1, max(1, min(25, n)), 1, "arms shown"),
    }
    if runs > 1:
        params["run"] = _slider("SliderInt", 0, 0, runs - 1, 1, "run (sweep point x replicate)")
    return params


def _slider(kind: str, value, low, high, step, label: str) -> dict:
    """A SolaraViz slider parameter (``kind``: ``SliderInt`` or ``SliderFloat``)."""
    return {"type": kind, "value": value, "min": low, "max": high, "step": step, "label": label}


@solara.component
def ViewLayout(model):
    """The main area: status, arms beside the graph, then the two live plots."""
    StatusView(model)
    with solara.Columns([3, 2], gutters_dense=True):
        ArmsView(model)
        GraphView(model)
    with solara.Columns([1, 1], gutters_dense=True):
        ErrorView(model)
        EmergenceView(model)


@solara.component
def CulturePage(source, play_interval: int = 150):
    """The page for one scenario file (or scenario mapping).

    SolaraViz draws the sidebar (controls, model parameters) and owns the reactive model,
    which its Reset replaces; the main area is laid out here rather than in SolaraViz's
    grid of fixed-height cells, which would crop the arms.
    """

    def setup():
        first = ViewModel(source)
        params = model_params(
            source,
            runs=first.n_runs,
            n_agents=first.n_agents,
            defaults=alice_defaults(first),
        )
        return solara.reactive(first), params, first.scenario_name

    model, params, name = solara.use_memo(setup, [source])
    SolaraViz(
        model,
        components=[],
        model_params=params,
        name=f"culture-sim view: {name}",
        play_interval=play_interval,
    )
    ViewLayout(model.value)


@solara.component
def Page():
    """The served page: the scenario named by ``$CULTURE_SIM_VIEW_SCENARIO``."""
    source = os.environ.get(ENV_SCENARIO)
    if not source:
        solara.Error(
            f"no scenario: start the page with `culture-sim view SCENARIO.yaml` "
            f"(or set {ENV_SCENARIO})"
        )
        return
    CulturePage(source)


def serve(path, host: str = "127.0.0.1", port: int = 8765, *, log_level: str = "warning") -> None:
    """Serve the page for scenario file ``path`` on ``host:port`` until interrupted.

    The scenario is loaded (and so validated) before the server starts, so a bad file fails
    with the scenario layer's message and no server.
    """
    path = Path(path).resolve()
    load_scenario(path)
    os.environ[ENV_SCENARIO] = str(path)
    os.environ["SOLARA_APP"] = "culture_sim.viz.app"
    os.environ.setdefault("SOLARA_TELEMETRY_MIXPANEL_ENABLE", "False")
    os.environ["SERVER_NAME"], os.environ["SERVER_PORT"] = host, str(port)
    from solara.server import settings  # after the environment above: read on import

    settings.telemetry.mixpanel_enable = False  # no calls home from a closed network
    print(f"culture-sim view: http://{host}:{port}  ({path.name}; Ctrl+C stops)", flush=True)
    from solara.server.starlette import app as solara_app  # reads SOLARA_APP on import

    app = OwnAddressOnly(solara_app, host, int(port))  # no DNS rebinding, no cross-site socket
    uvicorn.run(app, host=host, port=int(port), log_level=log_level)
