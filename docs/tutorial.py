# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # culture_sim from Python, the Mesa way
#
# This tutorial builds a small population of Rabit arms, steps it as any Mesa model, reads
# what its `DataCollector` recorded, plots it with seaborn, and runs a small batch with
# `mesa.batch_run`. It is a plain Python script in jupytext's percent format: run it with
# `python docs/tutorial.py` from the repository's root, or open it as a notebook
# (`jupytext --to notebook docs/tutorial.py`, or any editor that knows `# %%` cells).
# The test suite runs it (`tests/test_tutorial.py`), so what it shows works.
#
# Figures go to `$CULTURE_SIM_TUTORIAL_OUT` (default `reports/tutorial/`).

# %%
import inspect
import os
import tempfile
import warnings
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import mesa
import pandas as pd
import seaborn as sns

from culture_sim import CultureModel, ScenarioModel, load_scenario, read_results, run_scenario
from culture_sim.alice import AliceSettings
from culture_sim.model import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

OUT = Path(os.environ.get("CULTURE_SIM_TUTORIAL_OUT", "reports/tutorial"))
OUT.mkdir(parents=True, exist_ok=True)
print("Mesa", mesa.__version__)

# %% [markdown]
# ## 1. A model: one demonstrator and a chain of two imitators
#
# A demonstrator is an arm with a scripted behaviour (here the paper's pattern (c), 72
# actions: one exposure); the others are ALICE imitators. With no graph given, each arm
# observes the one before it. The metric is the paper's 1/2 action + 1/2 state (§7) with
# loose matching (`docs/alice.md` explains every setting).

# %%
alice = AliceSettings.of({"metric": {"action": 1, "state": 1}, "looseness": 0.1})
arms = [
    AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c")),
    AgentSpec("imitator0", (20, 20, 20), alice=alice),
    AgentSpec("imitator1", (10, 10, 10, 10, 10, 10), alice=alice),  # a 6-joint arm
]
model = CultureModel(arms, exposures=8, rng=7)
print(model.total_ticks, "ticks")

# %% [markdown]
# ## 2. Step it as any Mesa model
#
# One `step()` is one tick; `running` turns False after the last one, so the usual loop (or
# `model.run_model()`) ends. `model.run()` does the same in one call, faster.

# %%
while model.running:
    model.step()
print("ended at tick", model.tick, "after", model.steps, "steps")

# %% [markdown]
# The arms are Mesa agents in an `AgentSet`: select, read and aggregate them.

# %%
imitators = model.agents.select(lambda a: a.role == "imitator")
for arm in imitators:
    keys, actions = arm.library_size
    print(
        f"{arm.name}: lengths {arm.lengths.tolist()}, tip at {arm.pose[-1].round(1).tolist()},"
        f" watched {arm.attended}, last error {arm.error:.2f}, library {keys} keys"
    )
print("worst last error:", imitators.agg("error", max))

# %% [markdown]
# ## 3. What the DataCollector holds
#
# It collects at the end of each exposure of the whole population, not every tick: one row
# of model reporters per exposure, and one row per exposure and agent, indexed by Mesa's
# `(Step, AgentID)` (the `Step` is the tick the exposure ended).

# %%
per_exposure = model.datacollector.get_model_vars_dataframe()
per_agent = model.datacollector.get_agent_vars_dataframe()
print(per_exposure[["exposure", "tick", "mean_error", "traditions", "majority_share"]])
print(per_agent.head(6))

# %%
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.5), layout="constrained")
sns.lineplot(data=per_exposure, x="exposure", y="mean_error", marker="o", ax=left)
left.set(title="mean imitation error", ylabel="error")
sns.lineplot(
    data=per_agent.reset_index().dropna(subset=["error"]),
    x="exposure",
    y="error",
    hue="agent",
    marker="o",
    ax=right,
)
right.set(title="each imitator's error")
fig.savefig(OUT / "learning.png", dpi=150)

# %% [markdown]
# The exposures table (the rows of `exposures.csv`) holds the same numbers, plus the
# fidelity measures of `docs/measures.md`:

# %%
rows = pd.DataFrame(model.result().exposures)
print(rows[["agent", "exposure", "error", "distinct_actions", "shape_disparity_to_model"]].tail(4))

# %% [markdown]
# ## 4. A small batch with `mesa.batch_run`
#
# `ScenarioModel(scenario=..., replicate=0, **params)` builds the model of a scenario file
# (or mapping). A keyword parameter is a top-level key of the scenario (`exposures`), a key of
# one of its blocks by its short name (`looseness`, `proposals`, `conformity`, `noise`,
# `choice`, `every`, ...) or a dotted path passed with `**{"graph.params.p": 0.2}`; each is
# checked as if written in the file. One step is one exposure, so `batch_run` stops at each
# model's end, long before `max_steps`. `data_collection_period=1` returns every exposure
# (the default, -1, only the last); there is one row per agent and exposure.
#
# A keyword on a path the scenario sweeps (here `alice.looseness`, swept over `[0.0, 0.1]` by
# `scenarios/sweep.yaml`) picks that point of the sweep, and `replicate` that replicate: the
# model is the run `culture-sim run` makes for them, with its seed. Any other keyword is a
# setting, as `--set` is (here `exposures`), and keeps the seeds.

# %%
results = mesa.batch_run(
    ScenarioModel,
    parameters={
        "scenario": "scenarios/sweep.yaml",  # the paper's §7.1: exact against loose matching
        "exposures": 6,
        "looseness": [0.0, 0.1],  # the file's own sweep of alice.looseness
        "replicate": range(4),
    },
    data_collection_period=1,
    number_processes=1,
    display_progress=False,
)
batch = pd.DataFrame(results)
print(batch[["RunId", "looseness", "replicate", "Step", "agent", "error", "mean_error"]].tail(4))

# %% [markdown]
# The same point and replicate of `culture-sim run` (here through `culture_sim.run_scenario`,
# with the same two settings) give the same rows:

# %%
sweep = load_scenario("scenarios/sweep.yaml", ["exposures=6", "replicates=4"])
with tempfile.TemporaryDirectory() as folder:
    run_scenario(sweep, Path(folder) / "sweep", workers=1, plots=False, progress=False)
    cli = pd.read_csv(Path(folder) / "sweep" / "exposures.csv", dtype={"agent": str})
keys = ["alice.looseness", "replicate", "agent", "exposure"]
both = batch.rename(columns={"looseness": "alice.looseness"}).merge(
    cli, on=keys, suffixes=("_mesa", "_cli")
)
same = both["error_mesa"].fillna(-1) == both["error_cli"].fillna(-1)
print(f"{int(same.sum())} of {len(batch)} rows equal ({len(cli)} rows in exposures.csv)")
assert same.all() and len(both) == len(batch) == len(cli)

# %% [markdown]
# A value off the sweep's grid (`looseness=0.05`) runs too: its seed is the one
# `culture-sim run` gives it once 0.05 is added to the sweep (a run's seed depends only on the
# swept values, `docs/scenarios.md`). `point` and `point_id` say where a model is:

# %%
off = ScenarioModel("scenarios/sweep.yaml", replicate=0, looseness=0.05)
on = ScenarioModel("scenarios/sweep.yaml", replicate=0, looseness=0.1)
print(off.point, off.point_id, "|", on.point, on.point_id, on.run_seed)

# %% [markdown]
# A mapping (a `turnover` block, a `graph`) is one value, but `batch_run` iterates any
# parameter it is given, a mapping over its keys: pass it as a list of mappings, one or
# more (`None` is "no turnover"). A mapping given directly is refused with that advice.

# %%
turnover = pd.DataFrame(
    mesa.batch_run(
        ScenarioModel,
        parameters={
            "scenario": "scenarios/small_world.yaml",  # 60 arms, one demonstrator
            "exposures": 6,
            "turnover": [None, {"every": 2, "count": 1}],
            "replicate": range(2),
        },
        number_processes=1,
        display_progress=False,
    )
)
turnover["turnover"] = turnover["turnover"].map(lambda t: "none" if t is None else "every 2")
runs = turnover.drop_duplicates("RunId")  # the model reporters of each run's last exposure
print(runs.groupby("turnover")[["mean_error", "traditions", "majority_share"]].mean())
# the agent reporters include acquired (a demonstrator's tradition performed), distance and
# phase_identity_to_origin (identity to the origin at the best cyclic shift, docs/measures.md)
print(turnover[["agent", "error", "acquired", "distance", "phase_identity_to_origin"]].head(3))

# %% [markdown]
# Mesa 3.5 deprecates `batch_run`'s `iterations=` in favour of `rng=`, a list of seeds (one
# run per seed); `ScenarioModel` then uses each seed instead of the replicate's:

# %%
if "rng" in inspect.signature(mesa.batch_run).parameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        seeded = pd.DataFrame(
            mesa.batch_run(
                ScenarioModel,
                parameters={"scenario": "scenarios/sweep.yaml", "exposures": 6},
                rng=[1, 2],
                number_processes=1,
                display_progress=False,
            )
        )
    print(seeded.groupby("iteration")["mean_error"].first())

# %%
curves = batch.drop_duplicates(["RunId", "Step"])  # model reporters: one value per exposure
fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
sns.lineplot(data=curves, x="Step", y="mean_error", hue="looseness", marker="o", ax=ax)
ax.set(title="exact (0) against loose (0.1) matching, 4 replicates", xlabel="exposure")
fig.savefig(OUT / "batch.png", dpi=150)
print("figures in", OUT)

# %% [markdown]
# ## 5. A results folder, read with one type per column
#
# `culture-sim run` (or `run_scenario` from Python) writes a results folder: the tables of
# `docs/results.md`. `read_results` reads every one of them, CSV or Parquet, with one type
# per column: agent ids stay text, `acquired` is a nullable boolean (empty for
# demonstrators), counts are nullable integers. Every table carries `point_id` and a column
# per swept path; `points.csv` gives each point a readable `label`.

# %%
folder = OUT / "sweep"
run_scenario(
    "scenarios/sweep.yaml",
    folder,
    workers=1,
    progress=False,
    plots=False,
    overrides=["replicates=2", "exposures=4"],
    resume=folder.exists(),  # run again, the tutorial completes (and keeps) the folder
)
tables = read_results(folder)
print(sorted(tables), tables.paths["runs"].name)
print(tables.exposures[["agent", "model", "exposure", "error", "acquired"]].dtypes)
labelled = tables.exposures.merge(tables.points[["point_id", "label"]], on="point_id")
print(labelled.groupby(["label", "exposure"])["error"].mean().unstack("label").round(3))
